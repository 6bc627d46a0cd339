"""Work-precision benchmark of issue 6: symdae against CasADi/SUNDIALS and SciPy on the rotor.

Problem: the rotor of thesis Section 3.4 (models/rotor.toml, DAE form; models/rotor_monolithic.toml,
monolithic ODE form), T = 10, on the output grid t = 0, 0.01, ..., 10 against the cached
reference of benchmarks/data/ (SciPy DOP853, rtol 1e-13; see benchmarks/data/README.md).
Error: the relative RMS error of thesis Definition A.3.5 (common.rms_errors) in the thesis's
convention, the mean of the per-blade errors of phi1..phi4 (``rel_rms``; it reproduces
Table 3.4.3); all four blades stacked into one vector beside it (``rel_rms_stacked``).
The error targets refer to ``rel_rms``.

Contenders
  symdae heerk4 declared   compiled backend, DAE form, declared split (mast S2)
  symdae heerk4 auto       the same with split "auto" (only if that strategy exists)
  symdae heerk4 dominant/1 the same with the state-following split "dominant" (S recomputed
                           in the C time loop: the rank-2 part of the reduced Jacobian on its
                           dominant invariant subspace), updated every step; own step ladder
                           TRACK_STEPS (2e-2 .. 1.25e-3)
  symdae heerk4 dominant/2 the same, S updated every 2 steps
  symdae herk4             compiled backend, DAE form (classical: S = 0, a split is ignored)
  symdae heerk4 declared rtol, symdae heerk4 dominant rtol, symdae herk4 rtol
                           issue 12: the same methods and splits with tolerance-driven steps
                           (simulate(..., rtol=, atol=, output_step=0.01): the output times
                           t = 0, 0.01, ..., 10 are hit exactly, the grid the fixed runs store
                           with every = 0.01 / h; so the adaptive step is at most 0.01), rtol
                           ladder RTOLS_FULL (1e-3 .. 1e-9, half decades), atol = r rtol for r in
                           ATOL_RATIOS as for the peers; these and their fixed-step counterparts
                           run down to COMPARE_FLOOR (1e-9) instead of ERR_FLOOR
  symdae heerk4 mono+col   compiled backend, monolithic form, the thesis's column split
                           S_mon (3.4.8), built from the Jacobian at (t0, x0) as (3.4.8)
                           describes (common.rotor_column_split)
  casadi idas              DAE form (x, z = y, alg = g(t, x, z) - z)
  casadi cvodes            monolithic form
  scipy Radau / BDF        monolithic form, exact Jacobian (CasADi jacobian Function)
Peers are tuned as a capable user would: ladders over rtol AND over atol (atol = r * rtol,
r in ATOL_RATIOS; the angles are ~1e-2 rad), and the fastest setting that reaches a target
counts.  CasADi integrators (CASADI_OPTIONS): JIT-compiled DAE functions and derivatives
(common.JIT_OPTIONS: compiler "shell", gcc -O3; the PyPI wheel has no clang JIT), the
dense LU of LAPACK as linear solver (n = 14: dense is right), the direct Newton scheme,
max_num_steps 1e7.  SciPy: rhs and Jacobian JIT-compiled CasADi Functions called from Python.

Timing (two tables)
  Integration: symdae ``time`` = Solution.stats.wall_s (the integration's own time);
      peers ``time`` = the integrator call only (F(x0=..) / solve_ivp(..)).
  Whole call: symdae ``total`` = wall time of the whole simulate() call with a warm build
      cache (plan, phi-functions, consistent y0, loading the cached C library,
      integration; the split analysis of "auto"/"column", done once per model, is added);
      the one-off cold call (C build if not cached) is reported as ``first_call_s``.
      Peers: ``call`` = ``time`` (construction excluded) and ``total`` = construction +
      call (CasADi: ca.integrator(..), which includes its JIT compilation, since CasADi
      keeps no build cache; SciPy: JIT-compiling rhs and Jacobian, once per Ks).
  Every time is the median over repeats (``--repeats``, fewer for slow settings).  The
  JSON records the load average at start and end.

Tables printed (also in work_precision.md)
  Table 1  integration time: per Ks and error target, symdae's best setting (any symdae
           contender, tracking splits included), the fastest peer, the speed-up, and the goal
           of the cell: 10x at both targets, 100x at Ks >= 3e6 (marked "met"/"missed").
  Table 2  whole call: symdae's whole simulate() (warm cache) vs the peer's call, and vs the
           peer's construction + call.
  Table 3  the tracking-split target: heerk4, dominant split (updated every step), h = 1e-2,
           T = 10, rel RMS (thesis convention) <= 1e-5 at every Ks: value per Ks, pass/fail.
  Table 4  issue 12, tolerance mode vs fixed steps: per Ks and accuracy target (ACCURACY_TARGETS,
           1e-3 .. 1e-8), the fewest f-evaluations of the rtol ladder (any atol ratio) that reach it
           vs the fewest of the fixed-step ladder(s) of the same method and split (COMPARISONS),
           "met" when the rtol ladder needs no more; beside it both ladders' f-evaluations for exactly
           the target, interpolated on their work-precision fronts (log-log).
  Table 5  issue 12, tolerance proportionality: achieved rel RMS / rtol for rtol 1e-3 .. 1e-8 at
           atol = 1e-3 rtol (symdae's default), "met" when every ratio lies in [0.1, 10].
  then per Ks: every setting (time, setup, total, both errors, work counters incl. rejected steps
  and the error estimate) and the fastest setting of every contender per target.
  Figure per Ks: error vs f-evaluations and error vs time, fixed-step ladders (solid), rtol
  ladders (dashed, one line per atol ratio) and the peers (markers).

Usage
  python benchmarks/work_precision.py            # full run, all five Ks: estimated 25-40 min on a quiet 2-core machine
                                                 # (see FULL_RUN_ESTIMATE; the JSON records the actual wall_s)
  python benchmarks/work_precision.py --quick    # smoke run, Ks = 3e4 only (~30-60 s)
  python benchmarks/work_precision.py --ks 3e8   # one stiffness level (~1/5 of the full run)
  python benchmarks/work_precision.py --only-rtol  # issue 12's part only (Tables 4-5 and the figures with
                                                 # heerk4 declared/dominant, herk4 and the CasADi peers)
References: python benchmarks/make_rotor_reference.py.
Output: tables on stdout, benchmarks/out/work_precision.json, .md and
benchmarks/out/work_precision_ks<Ks>.png.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import casadi as ca
import common
from common import DT_OUT, T_END, log
from scipy.integrate import solve_ivp

# All symdae imports of this script (update here when modules move).
from symdae.splits import STRATEGIES, make_split
from symdae.structure import newton_outputs
from symdae.errors import SymdaeError
from symdae.model.loader import load
from symdae.simulate import simulate

STEPS_FULL = (0.1, 0.05, 0.02, 0.01, 0.005, 0.0025, 0.002, 0.00125, 0.001, 5e-4, 4e-4, 2.5e-4, 2e-4, 1.25e-4, 1e-4, 5e-5)
STEPS_QUICK = (0.01, 0.002, 0.001)
#: Step ladder of the state-following (tracking) splits: they are accurate at large steps.
TRACK_STEPS_FULL = (0.02, 0.01, 0.005, 0.0025, 0.00125, 6.25e-4)
TRACK_STEPS_QUICK = (0.02, 0.01)
#: issue 11's target for the dominant split: at this step, rel RMS (thesis) <= TRACK_TARGET at every Ks.
TRACK_TARGET_H, TRACK_TARGET = 0.01, 1e-5
TRACK_TARGET_CONTENDER = "symdae heerk4 dominant/1"
#: Speed-up goal of a Table 1 cell (on integration time): 10x at both targets, 100x at Ks >= 3e6.
def speedup_goal(Ks: float) -> float:
    return 100.0 if Ks >= 3e6 else 10.0


#: Estimated duration of the full run (quiet 2-core machine): about 1/5 per Ks level.  The
#: before-atol-ladder run took ~12-13 min; the peers' three atol ladders roughly double their
#: part (CasADi constructs and JIT-compiles one integrator per setting, ~1 s each; SciPy is capped
#: at SCIPY_TIME_CAP per ladder); the two tracking-split ladders add < 1 min.
FULL_RUN_ESTIMATE = "25-40 min"
TOLS_FULL = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
TOLS_QUICK = (1e-4, 1e-6)
#: SciPy's solvers run their Newton iterations in Python: a shorter ladder and time cap.
SCIPY_TOLS_FULL = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
SCIPY_TOLS_QUICK = (1e-3,)
SCIPY_TIME_CAP = 8.0
#: atol = ratio * rtol; each ratio is its own rtol ladder.
ATOL_RATIOS_FULL = (1e-1, 1e-2, 1e-3)
ATOL_RATIOS_QUICK = (1e-1, 1e-3)
#: Options of the CasADi integrators besides the tolerances (common.CASADI_OPTIONS).
CASADI_OPTIONS = common.CASADI_OPTIONS
TARGETS = (1e-3, 1e-5)
#: stop refining a ladder once the error is below this (two decades past the tighter target).
ERR_FLOOR = 1e-7
SYMDAE_PREFIX = "symdae"
#: issue 12: the rtol ladder of symdae's tolerance contenders (atol = ratio * rtol, the peers' ATOL_RATIOS).
RTOLS_FULL = (1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9)
RTOLS_QUICK = (1e-3, 1e-5)
#: Accuracy targets (rel RMS, thesis convention) of the rtol-vs-fixed comparison, and the error
#: floor of the compared contenders' ladders (a decade past the tightest target).
ACCURACY_TARGETS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
COMPARE_FLOOR = 1e-9
#: issue 12's tolerance-proportionality target: rel RMS / rtol within this factor for rtol in RATIO_RTOLS,
#: read at symdae's default atol = RATIO_ATOL * rtol.
RATIO_FACTOR, RATIO_RTOLS, RATIO_ATOL = 10.0, (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8), 1e-3
#: (tolerance contender, the fixed-step contenders of the same method and split) compared in the rtol table.
COMPARISONS = (
    ("symdae heerk4 declared rtol", ("symdae heerk4 declared",)),
    ("symdae heerk4 dominant rtol", ("symdae heerk4 dominant/1", "symdae heerk4 dominant/2")),
    ("symdae herk4 rtol", ("symdae herk4",)),
)


# ----------------------------------------------------------------------------- contenders
class Symdae:
    """A symdae contender: a model form, a method and a split, over a step ladder or, with
    ``adaptive``, over rtol ladders (``simulate(..., rtol=, atol=, output_step=DT_OUT)``).

    ``err_floor``: the ladder stops once the error is below it (:data:`ERR_FLOOR`; the
    contenders of the rtol-vs-fixed comparison go to :data:`COMPARE_FLOOR`).
    """

    kind = "symdae"

    def __init__(self, name: str, model: Path, method: str, split: Any, Ks: float, note: str = "",
                 split_options: dict[str, Any] | None = None, steps: dict[bool, tuple[float, ...]] | None = None,
                 adaptive: bool = False, err_floor: float | None = None) -> None:
        self.name, self.method, self.split_arg, self.note = name, method, split, note
        #: own step ladders {quick: steps} (None: the common ladder)
        self.own_steps = steps
        self.adaptive = adaptive
        self.err_floor = ERR_FLOOR if err_floor is None else err_floor
        self.system = load(model, Ks=Ks)
        # A split that needs analysis is computed once per model (timed); simulate() gets the
        # Split object, and the analysis time is added to every run's "total".
        self.split_s = 0.0
        if split == "column":
            t0 = time.perf_counter()
            self.split_arg = common.rotor_column_split(self.system)
            self.split_s = time.perf_counter() - t0
        elif split == "default":
            # simulate's default: the analysis's recommendation for the step, cached on disk
            # after the first call at each step (warmed up, untimed, in run()).
            self.split_arg = None
            self.note = "; ".join(x for x in (note, "the default split: the analysis's recommendation for each h (cached)") if x)
        elif split not in (None, "declared", "none"):
            t0 = time.perf_counter()
            self.split_arg = make_split(self.system, split, **(split_options or {}))
            self.split_s = time.perf_counter() - t0
            self.note = "; ".join(x for x in (note, f"split analysis {self.split_s:.2f} s (once; in 'total'): {self.split_arg.name}: {self.split_arg.reason[:120]}") if x)
        self.cols = common.phi_columns(self.system)
        # The cold call builds (or loads) the C library; every timed call below has a warm cache.
        t0 = time.perf_counter()
        simulate(self.system, method=self.method, step=1e-4, until=1e-3, split=self.split_arg, backend="compiled")
        self.first_call_s = time.perf_counter() - t0
        self.note = "; ".join(x for x in (self.note, f"first (cold) call {common.fmt(self.first_call_s)} s, includes the C build if not cached") if x)

    def ladders(self, steps: tuple[float, ...], tols: tuple[float, ...], ratios: tuple[float, ...]) -> list[list[dict[str, float]]]:
        """The fixed steps ``h`` (the contender's own ladder if it has one), or for a tolerance
        contender one rtol ladder (:data:`RTOLS_FULL`) per atol ratio."""
        quick = steps == STEPS_QUICK
        if self.adaptive:
            return common.tolerance_ladders(RTOLS_QUICK if quick else RTOLS_FULL, ratios)
        if self.own_steps is not None:
            steps = self.own_steps[quick]
        return [[{"h": h} for h in steps]]

    def run(self, setting: dict[str, float], t_ref: np.ndarray, phi_ref: np.ndarray, repeats: int, budget: float) -> dict[str, Any]:
        if self.split_arg is None and "h" in setting:  # warm the cached recommendation for this h
            h = setting["h"]
            try:
                simulate(self.system, method=self.method, step=h, until=min(T_END, 10 * h), split=None, backend="compiled")
            except SymdaeError:
                pass
        try:
            run = common.run_symdae(self.system, self.method, setting, T_END, DT_OUT, self.split_arg, repeats, budget, self.split_s)
        except SymdaeError as exc:
            return {"status": "diverged", "message": str(exc).split(";")[0][:160]}
        sol = run.solution
        if sol.backend != "compiled":
            self.note += "; WARNING: fell back to the python backend"
        err = common.errors_on_reference(t_ref, phi_ref, sol.t, sol.x[:, self.cols])
        return {
            "status": "ok" if math.isfinite(err.thesis) else "diverged",
            "time_s": run.time_s,
            "total_s": run.total_s,
            "setup_s": run.total_s - run.time_s,
            "repeats": run.repeats,
            **err.as_dict(),
            **common.symdae_counters(sol),
        }


class CasadiPeer:
    """CasADi ``integrator`` (SUNDIALS) on the DAE form (idas) or the monolithic form (cvodes)."""

    kind = "peer"
    err_floor = ERR_FLOOR

    def __init__(self, plugin: str, Ks: float = 3e4, system: Any = None, cols: list[int] | None = None,
                 linear_solver: str | None = None, outputs: bool = False) -> None:
        """The rotor at ``Ks`` (the form ``plugin`` needs), or any ``system`` with the compared state ``cols``
        (output ``cols`` with ``outputs``, DAE form only).

        ``linear_solver`` replaces the dense ``lapacklu`` of :data:`CASADI_OPTIONS` (e.g.
        ``csparse``, CasADi's sparse direct LU) and is named in the contender's name.
        """
        self.plugin = plugin
        self.name = f"casadi {plugin}" + (f" {linear_solver}" if linear_solver else "")
        self.options = {**CASADI_OPTIONS, **({"linear_solver": linear_solver} if linear_solver else {})}
        s = system if system is not None else load(common.ROTOR_DAE if plugin == "idas" else common.ROTOR_MONO, Ks=Ks)
        self.args: dict[str, Any] = {"x0": s.x0}
        if plugin == "idas":
            self.dae = {"x": s.x_sym, "z": s.y_sym, "t": s.t_sym, "ode": s.numeric(s.f_sym), "alg": s.numeric(s.g_sym) - s.y_sym}
            self.args["z0"] = newton_outputs(s, s.t0, s.x0)
        else:
            self.dae = {"x": s.x_sym, "t": s.t_sym, "ode": s.numeric(s.f_sym)}
        self.cols = cols if cols is not None else common.phi_columns(s)
        self.outputs = outputs
        self.x0_phi = (self.args["z0"] if outputs else s.x0)[self.cols]
        form = "DAE form" if plugin == "idas" else "monolithic form"
        self.note = f"{form}; options {self._options_text()}"

    def _options_text(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.options.items() if k != "jit_options") + " (gcc -O3)" * bool(self.options.get("jit"))

    def ladders(self, steps: tuple[float, ...], tols: tuple[float, ...], ratios: tuple[float, ...]) -> list[list[dict[str, float]]]:
        return common.tolerance_ladders(tols, ratios)

    def run(self, setting: dict[str, float], t_ref: np.ndarray, phi_ref: np.ndarray, repeats: int, budget: float) -> dict[str, Any]:
        F, setup, used = common.casadi_integrator(f"wp_{self.plugin}", self.plugin, self.dae, t_ref[0], t_ref, setting, self.options)
        if used is not self.options:
            self.options = used
            self.note = f"{self.note.split('; options')[0]}; options {self._options_text()} (JIT failed)"
        try:
            tm, times, res = common.median_time(lambda: F(**self.args), repeats, budget)
        except RuntimeError as exc:
            return {"status": "failed", "message": str(exc).strip().splitlines()[-1][:160], "setup_s": setup}
        st = F.stats()
        phi = np.array(res["zf" if self.outputs else "xf"])[self.cols, :].T
        if phi.shape[0] == len(t_ref) - 1:  # CasADi versions that omit the initial point
            phi = np.vstack([self.x0_phi[None, :], phi])
        err = common.rms_errors(phi, phi_ref)
        return {
            "status": "ok" if st.get("success", True) and math.isfinite(err.thesis) else "failed",
            "time_s": tm,
            "setup_s": setup,
            "total_s": setup + tm,
            "repeats": len(times),
            **err.as_dict(),
            "steps": int(st.get("nsteps", 0)),
            "f_evals": int(st.get("nfevals", 0)),
            "jac_evals": int(st.get("nlinsetups", 0)),
        }


class ScipyPeer:
    """SciPy ``solve_ivp`` (Radau or BDF) on the monolithic form with the exact Jacobian."""

    kind = "peer"
    err_floor = ERR_FLOOR

    def __init__(self, method: str, Ks: float) -> None:
        self.method = method
        self.name = f"scipy {method}"
        s = load(common.ROTOR_MONO, Ks=Ks)
        self.x0 = s.x0
        fx = s.numeric(s.f_sym)
        t0 = time.perf_counter()
        f, how = common.jit_function("wp_f", [s.t_sym, s.x_sym], [fx])
        J, _ = common.jit_function("wp_J", [s.t_sym, s.x_sym], [ca.densify(ca.jacobian(fx, s.x_sym))])
        self.setup_s = time.perf_counter() - t0
        self.fun = lambda t, x: np.asarray(f(t, x)).ravel()
        self.jac = lambda t, x: np.asarray(J(t, x))
        self.cols = common.phi_columns(s)
        self.note = f"monolithic form, exact Jacobian; rhs and Jacobian CasADi Functions {how}, called from Python; setup (once per Ks) {self.setup_s:.2f} s"

    def ladders(self, steps: tuple[float, ...], tols: tuple[float, ...], ratios: tuple[float, ...]) -> list[list[dict[str, float]]]:
        return common.tolerance_ladders(SCIPY_TOLS_QUICK if tols == TOLS_QUICK else SCIPY_TOLS_FULL, ratios)

    def run(self, setting: dict[str, float], t_ref: np.ndarray, phi_ref: np.ndarray, repeats: int, budget: float) -> dict[str, Any]:
        def call() -> Any:
            return solve_ivp(self.fun, (t_ref[0], t_ref[-1]), self.x0, method=self.method, t_eval=t_ref, rtol=setting["rtol"], atol=setting["atol"], jac=self.jac)

        tm, times, sol = common.median_time(call, repeats, budget)
        if not sol.success:
            return {"status": "failed", "message": sol.message[:160], "time_s": tm}
        err = common.rms_errors(sol.y[self.cols].T, phi_ref)
        return {"status": "ok", "time_s": tm, "setup_s": self.setup_s, "total_s": self.setup_s + tm, "repeats": len(times), **err.as_dict(),
                "steps": None, "f_evals": int(sol.nfev), "jac_evals": int(sol.njev), "lu": int(sol.nlu)}


# ----------------------------------------------------------------------------- driver
def contenders(Ks: float, only_rtol: bool = False) -> list[Any]:
    """The contenders for one stiffness level (one that cannot be constructed is skipped with a note).

    ``only_rtol``: the rtol-vs-fixed comparison only: the contenders of :data:`COMPARISONS`
    (fixed-step and tolerance ladders) and the CasADi peers.
    """
    floor = {"err_floor": COMPARE_FLOOR}
    track_steps = {False: TRACK_STEPS_FULL, True: TRACK_STEPS_QUICK}
    makers: list[tuple[str, Any]] = [("symdae heerk4 declared", lambda n: Symdae(n, common.ROTOR_DAE, "heerk4", "declared", Ks, **floor))]
    if not only_rtol:
        makers.append(("symdae heerk4 default", lambda n: Symdae(n, common.ROTOR_DAE, "heerk4", "default", Ks)))
    for every in (1, 2):
        if "dominant" in STRATEGIES:
            makers.append((f"symdae heerk4 dominant/{every}", lambda n, k=every: Symdae(
                n, common.ROTOR_DAE, "heerk4", "dominant", Ks, f"state-following split, S updated every {k} step(s)",
                split_options={"update_every": k}, steps=track_steps, **floor)))
        else:
            log(f"  [note] split strategy 'dominant' not available: 'symdae heerk4 dominant/{every}' skipped")
    makers.append(("symdae herk4", lambda n: Symdae(n, common.ROTOR_DAE, "herk4", None, Ks, "classical: S = 0 whatever the split", **floor)))
    tol_note = f"tolerance-driven steps, output at t0 + k {DT_OUT:g} hit exactly"
    makers += [
        ("symdae heerk4 declared rtol", lambda n: Symdae(n, common.ROTOR_DAE, "heerk4", "declared", Ks, tol_note, adaptive=True, **floor)),
        ("symdae heerk4 dominant rtol", lambda n: Symdae(n, common.ROTOR_DAE, "heerk4", "dominant", Ks, f"{tol_note}; S updated every step",
                                                         split_options={"update_every": 1}, adaptive=True, **floor)),
        ("symdae herk4 rtol", lambda n: Symdae(n, common.ROTOR_DAE, "herk4", None, Ks, tol_note, adaptive=True, **floor)),
    ]
    if not only_rtol:
        makers.append(("symdae heerk4 mono+col", lambda n: Symdae(n, common.ROTOR_MONO, "heerk4", "column", Ks, "monolithic form, thesis column split (3.4.8)")))
    makers += [("casadi idas", lambda n: CasadiPeer("idas", Ks)), ("casadi cvodes", lambda n: CasadiPeer("cvodes", Ks))]
    if not only_rtol:
        makers += [("scipy Radau", lambda n: ScipyPeer("Radau", Ks)), ("scipy BDF", lambda n: ScipyPeer("BDF", Ks))]
    out = []
    for name, make in makers:
        try:
            out.append(make(name))
        except Exception as exc:
            log(f"  [note] {name} skipped: cannot be set up ({type(exc).__name__}: {str(exc)[:120]})")
    return out


def setting_label(setting: dict[str, float]) -> str:
    """``h=0.001`` or ``rtol=1e-06, atol=1e-08`` (atol also as a multiple of rtol)."""
    if "h" in setting:
        return f"h={setting['h']:g}"
    return f"rtol={setting['rtol']:g}, atol={setting['atol']:g} ({setting['atol'] / setting['rtol']:g} rtol)"


def run_level(Ks: float, steps: tuple[float, ...], tols: tuple[float, ...], ratios: tuple[float, ...], repeats: int, budget: float, time_cap: float,
              only_rtol: bool = False) -> dict[str, Any]:
    t_ref, phi_ref = common.reference(Ks)
    rows: list[dict[str, Any]] = []
    notes: dict[str, str] = {}
    for c in contenders(Ks, only_rtol):
        cap = min(time_cap, SCIPY_TIME_CAP) if isinstance(c, ScipyPeer) else time_cap
        for ladder in c.ladders(steps, tols, ratios):
            for setting in ladder:
                try:
                    r = c.run(setting, t_ref, phi_ref, repeats, budget)
                except Exception as exc:  # a contender crashing must not end the benchmark
                    r = {"status": "failed", "message": f"{type(exc).__name__}: {str(exc)[:140]}"}
                    traceback.print_exc(limit=2)
                r = {"contender": c.name, "kind": c.kind, "setting": setting_label(setting), **setting, **r}
                rows.append(r)
                log(f"  {c.name:24s} {r['setting']:34s} {r['status']:8s} time={common.fmt(r.get('time_s'))} s"
                    f" total={common.fmt(r.get('total_s'))} s rel_rms={common.fmt(r.get('rel_rms'))}")
                if r["status"] == "ok" and (r["rel_rms"] < c.err_floor or r.get("time_s", 0) > cap):
                    break
        notes[c.name] = c.note
    return {"Ks": Ks, "omega_s": common.omega_s(Ks), "rows": rows, "notes": notes, "targets": targets(rows)}


def _fastest(rows: list[dict[str, Any]], key: str) -> dict[str, Any] | None:
    return min(rows, key=lambda r: r[key]) if rows else None


def targets(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per error target (on ``rel_rms``): the fastest setting reaching it, by integration time and by whole call.

    For each contender: ``best`` (least ``time_s``) and ``best_total`` (least ``total_s``).
    ``speedup`` = fastest peer's call / symdae's best integration; ``speedup_total_vs_call``
    = fastest peer's call (construction excluded) / symdae's best whole simulate() call;
    ``speedup_total_vs_total`` = fastest peer's construction + call / symdae's best whole call.
    """
    out: dict[str, Any] = {}
    names = list(dict.fromkeys(r["contender"] for r in rows))

    def brief(r: dict[str, Any] | None) -> dict[str, Any] | None:
        return r and {k: r.get(k) for k in ("contender", "setting", "time_s", "total_s", "setup_s", "rel_rms", "rel_rms_stacked")}

    for tgt in TARGETS:
        ok = {n: [r for r in rows if r["contender"] == n and r["status"] == "ok" and r["rel_rms"] <= tgt] for n in names}
        entries = {n: {"best": brief(_fastest(v, "time_s")), "best_total": brief(_fastest(v, "total_s"))} for n, v in ok.items()}
        sym = [r for n, v in ok.items() if n.startswith(SYMDAE_PREFIX) for r in v]
        peer = [r for n, v in ok.items() if not n.startswith(SYMDAE_PREFIX) for r in v]
        sb, sbt = _fastest(sym, "time_s"), _fastest(sym, "total_s")
        fp, fpt = _fastest(peer, "time_s"), _fastest(peer, "total_s")
        out[f"{tgt:g}"] = {
            "entries": entries,
            "symdae_best": brief(sb),
            "symdae_best_total": brief(sbt),
            "fastest_peer": brief(fp),
            "fastest_peer_total": brief(fpt),
            "speedup": fp["time_s"] / sb["time_s"] if fp and sb else None,
            "speedup_total_vs_call": fp["time_s"] / sbt["total_s"] if fp and sbt else None,
            "speedup_total_vs_total": fpt["total_s"] / sbt["total_s"] if fpt and sbt else None,
        }
    return out


ERR_HEADERS = ["rel RMS (thesis, mean of blades)", "rel RMS (stacked)"]


def level_markdown(level: dict[str, Any]) -> str:
    Ks = level["Ks"]
    head = f"### Ks = {Ks:g} N m/rad (omega_s = {level['omega_s']:.2f})\n\n"
    rows = []
    for r in level["rows"]:
        work = ", ".join(f"{k}={r[k]}" for k in ("steps", "f_evals", "jac_evals") if r.get(k) is not None)
        rows.append([r["contender"], r["setting"], r["status"], r.get("time_s"), r.get("setup_s"), r.get("total_s"), r.get("rel_rms"), r.get("rel_rms_stacked"), work or r.get("message", "")])
    t1 = common.markdown_table(["contender", "setting", "status", "time [s]", "setup [s]", "total [s]", *ERR_HEADERS, "work / message"], rows)
    trows = []
    for tgt, d in level["targets"].items():
        for n, e in d["entries"].items():
            b, bt = e["best"], e["best_total"]
            trows.append([tgt, n, b["setting"] if b else "not reached", b and b["time_s"], b and b["rel_rms"],
                          bt["setting"] if bt else "not reached", bt and bt["total_s"]])
    t2 = common.markdown_table(["target", "contender", "fastest setting (time)", "time [s]", ERR_HEADERS[0], "fastest setting (total)", "total [s]"], trows)
    notes = "\n".join(f"- {k}: {v}" for k, v in level["notes"].items() if v)
    return head + t1 + "\n\n" + t2 + "\n\nNotes:\n" + notes + "\n"


def _cell(r: dict[str, Any] | None, key: str, short: bool = True) -> str:
    if not r:
        return "not reached"
    name = r["contender"].replace("symdae ", "") if short else r["contender"]
    return f"{r[key]:.3g} ({name}, {r['setting']})"


def _ratio(x: float | None, goal: float | None = None) -> str:
    """``5.3x``; with ``goal``, the cell's speed-up goal (defined on integration time) and whether it is met."""
    if not x:
        return "-" if goal is None else f"- ({goal:g}x goal: missed)"
    return f"{x:.2g}x" + ("" if goal is None else f" ({goal:g}x goal: {'met' if x >= goal else 'missed'})")


def headline(levels: list[dict[str, Any]]) -> str:
    """Table 1: integration time (symdae stats.wall_s vs the peer's integrator call)."""
    rows = []
    for lv in levels:
        row: list[Any] = [f"{lv['Ks']:g}", f"{lv['omega_s']:.2f}"]
        for tgt in TARGETS:
            d = lv["targets"][f"{tgt:g}"]
            row += [_cell(d["symdae_best"], "time_s"), _cell(d["fastest_peer"], "time_s", False), _ratio(d["speedup"], goal=speedup_goal(lv["Ks"]))]
        rows.append(row)
    hdr = ["Ks", "omega_s"]
    for tgt in TARGETS:
        hdr += [f"symdae best @{tgt:g}: integration [s]", f"fastest peer @{tgt:g}: call [s]", "speed-up (goal)"]
    return common.markdown_table(hdr, rows)


def headline_total(levels: list[dict[str, Any]]) -> str:
    """Table 2: symdae's whole simulate() call (warm cache) vs the peer's call and its construction + call."""
    rows = []
    for lv in levels:
        for tgt in TARGETS:
            d = lv["targets"][f"{tgt:g}"]
            rows.append([f"{lv['Ks']:g}", f"{tgt:g}", _cell(d["symdae_best_total"], "total_s"), _cell(d["fastest_peer"], "time_s", False),
                         _ratio(d["speedup_total_vs_call"]), _cell(d["fastest_peer_total"], "total_s", False), _ratio(d["speedup_total_vs_total"])])
    return common.markdown_table(["Ks", "target", "symdae best: whole simulate() [s]", "fastest peer: call only [s]", "speed-up (call / simulate)",
                                  "fastest peer: construction + call [s]", "speed-up (construction + call / simulate)"], rows)


def track_target(levels: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Issue 11's tracking-split target per Ks: the dominant/1 run at h = TRACK_TARGET_H, rel RMS (thesis) <= TRACK_TARGET."""
    out = []
    for lv in levels:
        r = next((r for r in lv["rows"] if r["contender"] == TRACK_TARGET_CONTENDER and math.isclose(r.get("h", 0.0), TRACK_TARGET_H)), None)
        status = "not run" if r is None else r["status"]
        val = r.get("rel_rms") if r is not None and r["status"] == "ok" else None
        out.append({"Ks": lv["Ks"], "omega_s": lv["omega_s"], "status": status, "rel_rms": val,
                    "rel_rms_stacked": r.get("rel_rms_stacked") if val is not None else None,
                    "time_s": r.get("time_s") if val is not None else None, "passed": val is not None and val <= TRACK_TARGET})
    return out


def track_target_table(rows: list[dict[str, Any]]) -> str:
    cells = [[f"{r['Ks']:g}", f"{r['omega_s']:.2f}", r["rel_rms"] if r["rel_rms"] is not None else r["status"], r["rel_rms_stacked"], r["time_s"],
              "pass" if r["passed"] else "FAIL"] for r in rows]
    return common.markdown_table(["Ks", "omega_s", ERR_HEADERS[0], ERR_HEADERS[1], "integration [s]", f"<= {TRACK_TARGET:g}"], cells)


def _ok(rows: list[dict[str, Any]], names: tuple[str, ...]) -> list[dict[str, Any]]:
    return [r for r in rows if r["contender"] in names and r["status"] == "ok"]


def rtol_vs_fixed(levels: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Issue 12's target per Ks (:func:`common.rtol_vs_fixed` on ``rel_rms``, thesis convention)."""
    return [{"Ks": lv["Ks"], **r} for lv in levels for r in common.rtol_vs_fixed(lv["rows"], COMPARISONS, ACCURACY_TARGETS, "rel_rms")]


def rtol_vs_fixed_table(rows: list[dict[str, Any]]) -> str:
    return common.rtol_vs_fixed_table(rows, "Ks")


def tolerance_ratios(levels: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Issue 12's target: achieved rel RMS / rtol for rtol in :data:`RATIO_RTOLS` (at atol = RATIO_ATOL rtol),
    per Ks and tolerance contender; ``met`` when every ratio lies in [1/RATIO_FACTOR, RATIO_FACTOR]."""
    out = []
    for lv in levels:
        for tol_name, _ in COMPARISONS:
            rows = _ok(lv["rows"], (tol_name,))
            if not rows:
                continue
            ratios: dict[str, float | None] = {}
            for rt in RATIO_RTOLS:
                r = next((r for r in rows if math.isclose(r["rtol"], rt) and math.isclose(r["atol"], RATIO_ATOL * rt)), None)
                ratios[f"{rt:g}"] = r["rel_rms"] / rt if r else None
            vals = [v for v in ratios.values() if v is not None]
            met = len(vals) == len(RATIO_RTOLS) and all(1 / RATIO_FACTOR <= v <= RATIO_FACTOR for v in vals)
            out.append({"Ks": lv["Ks"], "contender": tol_name, "ratios": ratios, "min": min(vals, default=None), "max": max(vals, default=None),
                        "met": met, "complete": len(vals) == len(RATIO_RTOLS)})
    return out


def tolerance_ratio_table(rows: list[dict[str, Any]]) -> str:
    cells = []
    for r in rows:
        why = "" if r["met"] else (" (not all run)" if not r["complete"] else
                                   " (> 10x)" if r["max"] > RATIO_FACTOR else " (< 1/10: more accurate than asked)")
        cells.append([f"{r['Ks']:g}", r["contender"].replace("symdae ", ""), *[r["ratios"][f"{t:g}"] for t in RATIO_RTOLS],
                      ("met" if r["met"] else "missed") + why])
    return common.markdown_table(["Ks", "contender", *[f"rtol {t:g}" for t in RATIO_RTOLS], f"within {RATIO_FACTOR:g}x"], cells)


def plot_level(level: dict[str, Any], path: Path) -> None:
    """Error vs f-evaluations and vs time of one Ks (:func:`common.plot_work_precision`)."""
    common.plot_work_precision(level["rows"], path, "rel_rms", "rel RMS (thesis, mean of blades phi1..phi4)",
                               f"rotor, T = 10, Ks = {level['Ks']:g} (omega_s = {level['omega_s']:.2f})", TARGETS)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 epilog=f"Estimated duration: full run {FULL_RUN_ESTIMATE} on a quiet 2-core machine (about 1/5 of it per --ks level); "
                                        "--quick about 30-60 s.")
    ap.add_argument("--quick", action="store_true", help="smoke run: Ks = 3e4 only, 3 steps (tracking splits: 2), 2 tolerances x 2 atol ratios, 1 repeat")
    ap.add_argument("--ks", type=float, nargs="*", help="stiffness levels (default: all five)")
    ap.add_argument("--only-rtol", action="store_true",
                    help="issue 12's part only: the fixed-step and rtol ladders of heerk4 declared, heerk4 dominant and herk4, and the CasADi peers")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--budget", type=float, default=4.0, help="stop repeating a setting after this many seconds")
    ap.add_argument("--time-cap", type=float, default=6.0, help="stop a tolerance/step ladder after a run this slow")
    ap.add_argument("--out", type=Path, default=common.OUT)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    levels = tuple(args.ks) if args.ks else ((3e4,) if args.quick else common.KS_LEVELS)
    steps, tols, ratios = (STEPS_QUICK, TOLS_QUICK, ATOL_RATIOS_QUICK) if args.quick else (STEPS_FULL, TOLS_FULL, ATOL_RATIOS_FULL)
    repeats = 1 if args.quick else args.repeats
    mach = common.machine()
    log(f"machine: {common.machine_line(mach)}")
    results = []
    t_start = time.perf_counter()
    for Ks in levels:
        log(f"Ks = {Ks:g}")
        results.append(run_level(Ks, steps, tols, ratios, repeats, args.budget, 2.0 if args.quick else args.time_cap, args.only_rtol))
    load_end = common.load_average()
    track = track_target(results)
    vs_fixed, tol_ratios = rtol_vs_fixed(results), tolerance_ratios(results)
    n_met = sum(r["met"] is True for r in vs_fixed)
    n_judged = sum(r["met"] is not None for r in vs_fixed)
    md = [
        "# Work-precision: rotor, T = 10, relative RMS error (Def. A.3.5) of phi1..phi4\n",
        f"Machine: {common.machine_line(mach)}; load average at the end {common.fmt(load_end and load_end[0])}\n",
        "Command: `python benchmarks/work_precision.py" + " ".join(["", *(argv if argv is not None else sys.argv[1:])]) + "`\n",
        "Error: rel RMS (thesis, mean of blades) = mean of the four per-blade relative RMS errors (the targets refer to it); "
        "rel RMS (stacked) = all blades stacked into one vector. Medians of repeats.\n",
        "## Integration time\n",
        "symdae: Solution.stats.wall_s; peers: the integrator call only (construction and JIT excluded).\n",
        headline(results),
        "",
        "## Whole call\n",
        "symdae: the whole simulate() call with a warm build cache (plan, phi-functions, consistent y0, loading the cached library, "
        "integration; plus the one-off split analysis of auto/column). Peers: the call only, and construction + call "
        "(CasADi's construction includes its JIT compilation; SciPy's is JIT-compiling rhs and Jacobian).\n",
        headline_total(results),
        "",
        f"## Tracking-split target: heerk4, dominant split, h = {TRACK_TARGET_H:g}, T = {T_END:g}: RMS (thesis convention) <= {TRACK_TARGET:g} at every Ks\n",
        f"Contender '{TRACK_TARGET_CONTENDER}' (S updated every step). "
        + ("All levels pass." if all(r["passed"] for r in track) else f"{sum(r['passed'] for r in track)} of {len(track)} levels pass.") + "\n",
        track_target_table(track),
        "",
        "## Tolerance mode (issue 12): rtol ladder vs fixed-step ladder, f-evaluations\n",
        (f"Per accuracy target (rel RMS, thesis convention, on the grid t = 0, {DT_OUT:g}, ..., {T_END:g}): the fewest f-evaluations of the rtol "
         f"ladder (rtol {RTOLS_QUICK if args.quick else RTOLS_FULL}, atol = r rtol for r in {ratios}, output_step = {DT_OUT:g}) that reach it, vs the "
         "fewest of the fixed-step ladder(s) of the same method and split; 'no more f' is met when the rtol ladder needs no more. "
         "'f interp.': f-evaluations for exactly the target, interpolated on each ladder's work-precision front (log-log). "
         f"{n_met} of {n_judged} cells met.\n"),
        rtol_vs_fixed_table(vs_fixed),
        "",
        f"## Tolerance proportionality (issue 12): achieved rel RMS / rtol, atol = {RATIO_ATOL:g} rtol (symdae's default)\n",
        f"Target: within a factor {RATIO_FACTOR:g} of rtol (ratio in [{1 / RATIO_FACTOR:g}, {RATIO_FACTOR:g}]) for rtol {RATIO_RTOLS[0]:g} ... {RATIO_RTOLS[-1]:g} at every Ks.\n",
        tolerance_ratio_table(tol_ratios),
        "",
    ]
    md += [level_markdown(lv) for lv in results]
    text = "\n".join(md)
    print("\n" + text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "work_precision.md").write_text(text)
    for lv in results:
        try:
            plot_level(lv, args.out / f"work_precision_ks{common.ks_tag(lv['Ks'])}.png")
        except Exception as exc:  # plotting must not lose the measurements
            log(f"[warning] plot failed: {exc}")
    common.write_json(args.out / "work_precision.json", {
        "machine": mach, "load_average_start": mach["load_average"], "load_average_end": load_end,
        "quick": args.quick, "only_rtol": args.only_rtol, "repeats": repeats, "targets": TARGETS, "dt_out": DT_OUT, "T": T_END,
        "atol_ratios": ratios, "casadi_options": CASADI_OPTIONS, "wall_s": time.perf_counter() - t_start, "levels": results,
        "track_target": {"contender": TRACK_TARGET_CONTENDER, "h": TRACK_TARGET_H, "max_rel_rms": TRACK_TARGET, "levels": track,
                         "passed": all(r["passed"] for r in track)},
        "speedup_goals": {f"{lv['Ks']:g}": speedup_goal(lv["Ks"]) for lv in results},
        "rtol_vs_fixed": {"accuracy_targets": ACCURACY_TARGETS, "rtols": RTOLS_QUICK if args.quick else RTOLS_FULL, "rows": vs_fixed,
                          "met": n_met, "judged": n_judged},
        "tolerance_ratios": {"rtols": RATIO_RTOLS, "atol_ratio": RATIO_ATOL, "factor": RATIO_FACTOR, "rows": tol_ratios,
                             "passed": bool(tol_ratios) and all(r["met"] for r in tol_ratios)},
    })
    log(f"wrote {args.out / 'work_precision.json'} ({time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
