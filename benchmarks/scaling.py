"""Cost growth of issue 6: setup and per-step cost of heerk4 (compiled) against the model size n.

Model: models/heat.py (a discretised 1-D heat equation, ``n`` states, coupled through an
algebraic loop to a 1-state heater), sizes n = 25 ... 1600.  For each n:

* setup, each phase timed on its own: symbolic build (``load``), split (``structural``,
  falling back to ``declared``), code generation (C sources), compilation (a fresh build
  directory, so it really compiles), ``make_plan``, and the compiled backend's
  phi-functions (``coefficient_set``: for the rod's symmetric Laplacian the modal
  block's eigen-decomposition and diagonal coefficients, symdae.runtime.modal);
* heerk4 compiled: time per step (``stats.wall_s / steps``, median of repeats) with every
  step stored and with every 10th, and the RMS error against a tight reference;
* CasADi IDAS on the DAE form (JIT-compiled functions, as in work_precision.py, direct
  Newton), tuned: rtol ladders for atol = 0.1 rtol and 1e-3 rtol, with the sparse CSparse
  and the dense LAPACK LU; the fastest setting whose error is at most symdae's ("matched
  accuracy") counts, with its integrator-call time per unit of simulated time; symdae's
  integration time per unit simulated time beside it.
The growth exponents ``p`` of ``time ~ n^p`` are fitted (least squares in log-log) over
the sizes measured.

Reference: IDAS at reltol 1e-12, abstol 1e-14 (all states, output grid every 0.1 = the step points).
Errors: relative RMS (Definition A.3.5, common.rms_errors) on that grid, in the thesis's convention:
the mean of the per-state errors (``rel_rms``, the one matched); all states stacked beside it
(``rel_rms_stacked``, JSON).

Elastic rotor (``--model elastic``; issue 15): models/elastic_rotor.py with 4 blades and
``modes`` = 0, 6, 24, 60, 125 elastic lag modes per blade (n = 14, 62, 206, 494, 1014), T = 2:

* set-up per size, each phase on its own: symbolic build (``load``), output structure,
  code generation (C sources), compilation (fresh build root), ``make_plan`` (phi-functions
  of the declared split and the consistent y0); resident memory (VmRSS after the size's
  set-up, and the process's peak ``ru_maxrss``; sizes run in increasing order);
* heerk4 compiled, declared split (the blades' modal 2 x 2 blocks and the mast): cost per
  step at h = 1e-3 (``stats.wall_s / steps``, median of repeats), fitted exponent ``p``;
* at the peer sizes (modes 24 and 125, n = 206 and 1014): the work-precision comparison on
  the blade lag angles ``blade<i>.phi`` (relative RMS, thesis convention: mean of the blades,
  ``common.rms_errors``) on the grid t = 0, 0.01, .., 2: symdae over a step ladder; CasADi
  IDAS on the DAE form (``work_precision.CasadiPeer``: JIT, direct Newton) with the dense
  LAPACK LU and with the sparse CSparse LU, over rtol ladders for atol = 0.1 rtol and
  1e-3 rtol.  The fastest setting that reaches 1e-3 and 1e-5 counts.  CVODES needs the
  monolithic ODE form, which the elastic rotor does not have (its blade loads are outputs
  of an algebraic loop): it is not a peer here.
* reference: IDAS with CSparse, rtol 1e-10, atol 1e-12, no JIT, on the same grid, cached
  in ``benchmarks/out/cache/elastic_ref_<hash>.npz`` (hash of modes, T, grid, parameter
  values, tolerances and the CasADi version; computed on the first run, ~minutes at
  n = 1014); its own error is estimated by the IDAS run at rtol 1e-9 (printed, JSON).

Finite-element-blade rotor (``--model beam``; issue 23): models/beam_rotor.py with 4 blades of
``elements`` = 15, 62, 250 Euler-Bernoulli elements (n = 254, 1006, 4014), T = 2, the same
tables with the **default split** (the analysis's choice, timed as part of the set-up at
h = 1e-3, and chosen again for every step of the ladder), the compared variables the blade
lag angles ``blade<i>.phi`` (outputs of the model: the blades' mean axes), the step ladder
down to 1e-4, and the largest step that reaches rel RMS 1e-5.  The IDAS comparison at
elements = 15 and 62 (``--peers``); the whole-call time of symdae (``simulate()``, the
analysis then cached) beside the integration time, and IDAS's construction and JIT beside
its integrator call.

Usage: python benchmarks/scaling.py [--quick] [--model heat|elastic|beam|all] [--peers N ...]
[--rotor-sizes N ...]  -> tables on stdout, benchmarks/out/scaling.json and scaling.md
(heat), scaling_<family>.json and scaling_<family>.md (rotor families; ``all``: heat and
elastic).
"""

from __future__ import annotations

import argparse
import hashlib
import logging
import math
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import casadi as ca
import common
import work_precision
from common import fmt, log, markdown_table

from symdae.splits import STRATEGIES, make_split
from symdae.structure import newton_outputs, output_structure
from symdae.codegen.build import build_library, generate
from symdae.errors import SymdaeError
from symdae.methods import get_method
from symdae.model.loader import load
from symdae.runtime.compiled import coefficient_set
from symdae.runtime.modal import phi_methods
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import resolve_split, simulate

HEAT = common.MODELS / "heat.py"
SIZES_FULL = (25, 50, 100, 200, 400, 800, 1600)
SIZES_QUICK = (20, 50)
T_SIM = 10.0
H = 0.1
DT = 0.1
#: the coarse output grid of the second cost column (every COARSE-th step stored)
COARSE = 10
TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
HEAT_RATIOS = (1e-1, 1e-3)
HEAT_SOLVERS = ("csparse", "lapacklu")
#: a peer call slower than this ends its ladder
HEAT_TIME_CAP = 20.0
#: the dense LU is tried up to this n (above it a tridiagonal operator's dense LU only loses to CSparse)
HEAT_DENSE_MAX = 400


def heat_system(n: int) -> Any:
    if HEAT.exists():
        return load(HEAT, n=n)
    raise FileNotFoundError(f"{HEAT} is missing")


def split_name() -> str:
    return "structural" if "structural" in STRATEGIES else "declared"


def idas(system: Any, tgrid: np.ndarray, tol: float, jit: bool = True, ratio: float = 1e-2,
         solver: str = "csparse") -> tuple[Any, dict[str, Any]]:
    """CasADi IDAS on the DAE form (x, z = y, alg = g - z), rtol ``tol``, atol ``ratio tol``, direct Newton."""
    dae = {"x": system.x_sym, "z": system.y_sym, "t": system.t_sym, "ode": system.numeric(system.f_sym), "alg": system.numeric(system.g_sym) - system.y_sym}
    opts = {"reltol": tol, "abstol": ratio * tol, "max_num_steps": 10**7, "linear_solver": solver, "newton_scheme": "direct",
            **(common.JIT_OPTIONS if jit else {})}
    return ca.integrator("sc_idas", "idas", dae, 0.0, tgrid, opts), {"x0": system.x0, "z0": newton_outputs(system, 0.0, system.x0)}


def _symdae_runs(s: Any, m: Any, sp: Any, every: int, repeats: int) -> tuple[Any, float, float]:
    """(last solution, median integration time, median whole call) of ``repeats`` runs."""
    walls, totals, sol = [], [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = simulate(s, method=m, step=H, until=T_SIM, split=sp, every=every)
        totals.append(time.perf_counter() - t0)
        walls.append(sol.stats.wall_s)
    assert sol is not None
    return sol, common.median(walls), common.median(totals)


def run_size(n: int, repeats: int, out_tols: tuple[float, ...]) -> dict[str, Any]:
    r: dict[str, Any] = {"n": n}
    t0 = time.perf_counter()
    s = heat_system(n)
    _ = s.f, s.g, s.jac_g_y  # the numeric CasADi Functions (symbolic part of the build)
    r["symbolic_s"] = time.perf_counter() - t0
    r["n_x"], r["n_y"] = s.n_x, s.n_y
    m = get_method("heerk4")
    t0 = time.perf_counter()
    sp = make_split(s, split_name())
    r["split_s"] = time.perf_counter() - t0
    r["split"] = sp.name
    r["phi_methods"] = [b.to_dict() for b in phi_methods(s, sp)]
    st = output_structure(s)
    t0 = time.perf_counter()
    generate(s, st)
    r["codegen_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = build_library(s, st)  # fresh SYMDAE_GENERATED root: compiles
    r["build_s"] = time.perf_counter() - t0
    r["compile_s"] = max(0.0, r["build_s"] - r["codegen_s"])
    r["build_reused"] = b.reused
    t0 = time.perf_counter()
    plan = make_plan(s, sp, RunOptions(m, H, T_SIM))
    r["plan_s"] = time.perf_counter() - t0
    # the compiled backend's phi-functions: the eigen-decomposition of a modal block and the
    # diagonal coefficients (or the dense blocks' matrices), as each run computes them
    t0 = time.perf_counter()
    coefficient_set(b, plan, plan.h)
    r["phi_s"] = time.perf_counter() - t0
    # reference
    tg = np.arange(int(round(T_SIM / DT)) + 1) * DT
    F, args = idas(s, tg, 1e-12, jit=False)
    X_ref = np.array(F(**args)["xf"]).T
    # symdae: every step stored (the grid DT = H), and every COARSE-th step
    sol, r["wall_s"], r["total_s"] = _symdae_runs(s, m, sp, max(1, round(DT / H)), repeats)
    _, wall_coarse, _ = _symdae_runs(s, m, sp, COARSE, repeats)
    r["steps"] = sol.stats.steps
    r["per_step_s"] = r["wall_s"] / sol.stats.steps
    r["per_step_coarse_s"] = wall_coarse / sol.stats.steps
    r["symdae_per_unit_time_s"] = r["wall_s"] / T_SIM
    r.update(common.rms_errors(sol.x, X_ref).as_dict())
    # IDAS at matched accuracy: for each linear solver and atol ratio an rtol ladder, stopped at
    # the first setting reaching symdae's error; the fastest such setting counts
    r["idas"] = None
    ladder = []
    for solver in HEAT_SOLVERS if n <= HEAT_DENSE_MAX else ("csparse",):
        for ratio in HEAT_RATIOS:
            for tol in out_tols:
                t0 = time.perf_counter()
                F, args = idas(s, tg, tol, ratio=ratio, solver=solver)
                setup = time.perf_counter() - t0
                tm, _, res = common.median_time(lambda F=F, args=args: F(**args), repeats, budget=5.0)
                err = common.rms_errors(np.array(res["xf"]).T, X_ref)
                stt = F.stats()
                e = {"solver": solver, "rtol": tol, "atol_ratio": ratio, "time_s": tm, "setup_s": setup, "rel_rms": err.thesis,
                     "rel_rms_stacked": err.stacked, "steps": int(stt.get("nsteps", 0))}
                ladder.append(e)
                log(f"    idas {solver} rtol {tol:g} atol {ratio:g} rtol: {tm:.3g} s, rel RMS {err.thesis:.2e}")
                if err.thesis <= r["rel_rms"]:
                    if r["idas"] is None or tm < r["idas"]["time_s"]:
                        r["idas"] = {**e, "per_unit_time_s": tm / T_SIM}
                    break
                if tm > HEAT_TIME_CAP:
                    break
    r["idas_ladder"] = ladder
    return r


def fit_exponent(ns: list[int], ys: list[float]) -> float | None:
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys, strict=True) if y and y > 0 and math.isfinite(y)]
    if len(pts) < 2:
        return None
    x, y = zip(*pts, strict=True)
    return float(np.polyfit(x, y, 1)[0])


# ----------------------------------------------------------------------------- rotor families
@dataclass(frozen=True)
class Family:
    """A rotor model measured over its size parameter: the modal-blade rotor (issue 15) or the
    finite-element-blade rotor (issue 23)."""

    name: str
    path: Path
    size: str                         #: the model's size parameter
    sizes: tuple[int, ...]
    sizes_quick: tuple[int, ...]
    peers: tuple[int, ...]            #: the sizes with the IDAS comparison
    peers_quick: tuple[int, ...]
    split: str | None                 #: the split run (None: the analysis's choice at each step)
    outputs: bool                     #: the blade lag angles ``blade<i>.phi`` are outputs (else states)
    steps: tuple[float, ...]          #: symdae's step ladder (each divides the output spacing)


FAMILIES = {
    "elastic": Family("elastic", common.MODELS / "elastic_rotor.py", "modes", (0, 6, 24, 60, 125), (0, 6), (24, 125), (6,),
                      "declared", False, (1e-2, 5e-3, 2.5e-3, 2e-3, 1.25e-3, 1e-3, 5e-4, 2.5e-4)),
    "beam": Family("beam", common.MODELS / "beam_rotor.py", "elements", (15, 62, 250), (2, 4), (15, 62), (4,),
                   None, True, (1e-2, 5e-3, 2.5e-3, 2e-3, 1.25e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4)),
}
EL_T, EL_DT, EL_H_COST = 2.0, 0.01, 1e-3
EL_TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
EL_RATIOS = (1e-1, 1e-3)
EL_SOLVERS = ("lapacklu", "csparse")
EL_REF_RTOL, EL_REF_ATOL, EL_REF_CHECK_RTOL = 1e-10, 1e-12, 1e-9
#: a ladder stops once its error is below this (a decade past the tighter target) or a call is slower than the cap
EL_ERR_FLOOR, EL_TIME_CAP = 1e-6, 30.0


def rss_mib() -> tuple[float, float]:
    """(current VmRSS, peak ru_maxrss) of this process in MiB."""
    cur = math.nan
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                cur = float(line.split()[1]) / 1024
    except OSError:
        pass
    return cur, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def blade_columns(system: Any, fam: Family) -> list[int]:
    """The blade lag angles ``blade<i>.phi`` (the compared variables): output or state indices."""
    names = system.y_names if fam.outputs else system.x_names
    index = {n: k for k, n in enumerate(names)}
    return [index[n] for n in names if n.startswith("blade") and n.endswith(".phi")]


def _idas_reference(system: Any, fam: Family, tgrid: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    dae = {"x": system.x_sym, "z": system.y_sym, "t": system.t_sym, "ode": system.numeric(system.f_sym),
           "alg": system.numeric(system.g_sym) - system.y_sym}
    # z0 below is consistent (Newton on g): IDAS's own IC calculation fails on the beam rotor at n = 1006 (IDA_CONV_FAIL)
    F = ca.integrator("el_ref", "idas", dae, 0.0, tgrid, {"reltol": rtol, "abstol": atol, "linear_solver": "csparse",
                                                         "newton_scheme": "direct", "max_num_steps": 10**8,
                                                         "calc_ic": fam.name != "beam"})
    res = F(x0=system.x0, z0=newton_outputs(system, system.t0, system.x0))
    return np.array(res["zf" if fam.outputs else "xf"])[blade_columns(system, fam)].T


def rotor_reference(system: Any, fam: Family, size: int, tgrid: np.ndarray, cache: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """The blade angles of IDAS at rtol EL_REF_RTOL on ``tgrid``, cached by content hash, and its error estimate."""
    key = repr((size, float(tgrid[0]), float(tgrid[-1]), len(tgrid), sorted(system.parameters.items()), EL_REF_RTOL, EL_REF_ATOL,
                EL_REF_CHECK_RTOL, ca.__version__))
    prefix = "elastic" if fam.name == "elastic" else f"{fam.name}_rotor"  # the elastic rotor's cache files keep their names
    path = cache / f"{prefix}_ref_{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
    if path.exists():
        d = np.load(path)
        return d["phi"], {"path": str(path), "cached": True, "rel_rms_vs_check": float(d["check_err"]), "seconds": float(d["seconds"])}
    t0 = time.perf_counter()
    phi = _idas_reference(system, fam, tgrid, EL_REF_RTOL, EL_REF_ATOL)
    secs = time.perf_counter() - t0
    check = _idas_reference(system, fam, tgrid, EL_REF_CHECK_RTOL, EL_REF_CHECK_RTOL * 1e-2)
    err = common.rms_errors(check, phi).thesis
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, phi=phi, check_err=err, seconds=secs)
    return phi, {"path": str(path), "cached": False, "rel_rms_vs_check": err, "seconds": secs}


def rotor_setup(fam: Family, size: int) -> tuple[Any, Any, dict[str, Any]]:
    """Load, structure, code generation, compilation, the split (the analysis for the default) and
    plan of one size, each timed; memory."""
    r: dict[str, Any] = {fam.size: size}
    t0 = time.perf_counter()
    s = load(fam.path, **{fam.size: size})
    _ = s.f, s.g, s.jac_g_y
    r["symbolic_s"] = time.perf_counter() - t0
    r["n"], r["n_y"] = s.n_x, s.n_y
    t0 = time.perf_counter()
    st = output_structure(s)
    r["structure_s"] = time.perf_counter() - t0
    r["loop_sizes"] = [len(b.indices) for b in st.loops]
    t0 = time.perf_counter()
    sources = generate(s, st)
    r["codegen_s"] = time.perf_counter() - t0
    r["c_bytes"] = sum(len(v) for v in sources.values())
    t0 = time.perf_counter()
    build_library(s, st)
    r["compile_s"] = max(0.0, time.perf_counter() - t0 - r["codegen_s"])
    t0 = time.perf_counter()
    sp = make_split(s, fam.split) if fam.split else resolve_split(s, get_method("heerk4"), None, EL_H_COST)
    r["analysis_s"] = time.perf_counter() - t0
    r["split"] = sp.name
    t0 = time.perf_counter()
    make_plan(s, sp, RunOptions(get_method("heerk4"), EL_H_COST, EL_T))
    r["plan_s"] = time.perf_counter() - t0
    r["setup_s"] = r["symbolic_s"] + r["structure_s"] + r["codegen_s"] + r["compile_s"] + r["analysis_s"] + r["plan_s"]
    r["rss_mib"], r["peak_rss_mib"] = rss_mib()
    r["blocks"] = sorted({len(b) for b in sp.blocks() if np.any(sp.S[np.ix_(b, b)])})
    r["phi_functions"] = sorted({m.kind for m in phi_methods(s, sp)})
    return s, sp, r


def symdae_rotor(system: Any, fam: Family, split: Any, h: float, tgrid: np.ndarray, phi_ref: np.ndarray | None,
                 repeats: int) -> dict[str, Any]:
    """heerk4, compiled, at step ``h`` with ``split`` (the family's, or None: the analysis's choice at
    ``h``): integration time (median), per step, error; the whole call of the first repeat (with
    the analysis at ``h`` for the default split) and of the last."""
    every = max(1, round(EL_DT / h)) if h <= EL_DT else 1
    walls, sol, calls = [], None, []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        sol = simulate(system, method="heerk4", step=h, until=EL_T, split=split, every=every)
        calls.append(time.perf_counter() - t0)
        walls.append(sol.stats.wall_s)
    assert sol is not None
    out = {"h": h, "split": sol.split, "time_s": common.median(walls), "total_s": calls[-1], "first_call_s": calls[0],
           "steps": sol.stats.steps,
           "per_step_s": common.median(walls) / sol.stats.steps, "backend": sol.backend}
    if phi_ref is not None:
        phi = sol.y if fam.outputs else sol.x
        out.update(common.errors_on_reference(tgrid, phi_ref, sol.t, phi[:, blade_columns(system, fam)]).as_dict())
    return out


def _fastest(rows: list[dict[str, Any]], target: float) -> dict[str, Any] | None:
    ok = [r for r in rows if r.get("status", "ok") == "ok" and r.get("rel_rms") is not None and r["rel_rms"] <= target]
    return min(ok, key=lambda r: r["time_s"]) if ok else None


def rotor_peers(system: Any, fam: Family, tgrid: np.ndarray, phi_ref: np.ndarray, repeats: int, quick: bool) -> list[dict[str, Any]]:
    """The IDAS ladders (dense and sparse LU, two atol ratios) at one size."""
    rows = []
    tols = EL_TOLS[:3] if quick else EL_TOLS
    for solver in EL_SOLVERS:
        peer = work_precision.CasadiPeer("idas", system=system, cols=blade_columns(system, fam), linear_solver=solver,
                                         outputs=fam.outputs)
        for ratio in EL_RATIOS:
            for tol in tols:
                setting = {"rtol": tol, "atol": ratio * tol}
                res = peer.run(setting, tgrid, phi_ref, repeats, budget=10.0)
                rows.append({"peer": peer.name, **setting, **res})
                log(f"    {peer.name} rtol {tol:g} atol {ratio * tol:g}: {fmt(res.get('time_s'))} s, rel RMS {fmt(res.get('rel_rms'))} "
                    f"(setup {fmt(res.get('setup_s'))} s)")
                if res.get("status") != "ok" or res["rel_rms"] < EL_ERR_FLOOR or res["time_s"] > EL_TIME_CAP:
                    break
    return rows


def run_rotor(fam: Family, quick: bool, repeats: int, out: Path, peer_sizes: list[int] | None = None,
              ladder_sizes: list[int] | None = None) -> dict[str, Any]:
    """All sizes of a rotor family: set-up and cost per step; the IDAS comparison at ``peer_sizes``,
    symdae's step ladder against the reference alone at ``ladder_sizes``."""
    sizes = fam.sizes_quick if quick else fam.sizes
    if peer_sizes is None:
        peer_sizes = list(fam.peers_quick if quick else fam.peers)
    tgrid = np.arange(int(round(EL_T / EL_DT)) + 1) * EL_DT
    rows, comparisons = [], []
    for size in sizes:
        s, sp, r = rotor_setup(fam, size)
        r["cost"] = symdae_rotor(s, fam, sp, EL_H_COST, tgrid, None, repeats)
        r["per_step_s"] = r["cost"]["per_step_s"]
        log(f"{fam.name} {fam.size}={size} n={r['n']}: setup {r['setup_s']:.2f} s (symbolic {r['symbolic_s']:.2f}, codegen "
            f"{r['codegen_s']:.2f}, compile {r['compile_s']:.2f}, analysis {r['analysis_s']:.2f} -> {r['split']}, plan "
            f"{r['plan_s']:.2f}), RSS {r['rss_mib']:.0f} MiB (peak {r['peak_rss_mib']:.0f}); per step {r['per_step_s'] * 1e6:.1f} us")
        rows.append(r)
        if size in peer_sizes or size in (ladder_sizes or ()):
            phi_ref, ref_info = rotor_reference(s, fam, size, tgrid, out / "cache")
            log(f"  reference {ref_info}")
            sym = []
            for h in fam.steps:
                split = sp if fam.split else None  # the default split: the analysis's choice at each step
                try:
                    res = symdae_rotor(s, fam, split, h, tgrid, phi_ref, repeats)
                except SymdaeError as exc:
                    res = {"h": h, "status": "diverged", "message": str(exc)[:160]}
                sym.append(res)
                log(f"    symdae heerk4 {res.get('split', fam.split or 'default')} h {h:g}: {fmt(res.get('time_s'))} s "
                    f"(whole call {fmt(res.get('total_s'))} s), rel RMS {fmt(res.get('rel_rms'))}")
            peers = rotor_peers(s, fam, tgrid, phi_ref, repeats, quick) if size in peer_sizes else []
            reached = [x for x in sym if x.get("rel_rms") is not None and x["rel_rms"] <= 1e-5]
            cmp_row: dict[str, Any] = {fam.size: size, "n": s.n_x, "reference": ref_info, "symdae": sym, "peers": peers,
                                       "largest_step_1e-5": max((x["h"] for x in reached), default=None)}
            for target in work_precision.TARGETS:
                best, peer = _fastest(sym, target), _fastest(peers, target)
                cmp_row[f"target_{target:g}"] = {"symdae": best, "peer": peer,
                                                 "speedup": (peer["time_s"] / best["time_s"]) if best and peer else None,
                                                 "speedup_whole_call": ((peer["setup_s"] + peer["time_s"]) / best["total_s"])
                                                 if best and peer else None}
            comparisons.append(cmp_row)
    ns = [r["n"] for r in rows]
    keys = ("per_step_s", "symbolic_s", "codegen_s", "compile_s", "analysis_s", "plan_s", "setup_s")
    expo = {k: fit_exponent(ns, [r[k] for r in rows]) for k in keys}
    return {"family": fam.name, "size_parameter": fam.size, "rows": rows, "comparisons": comparisons, "exponents": expo,
            "T": EL_T, "dt": EL_DT, "h_cost": EL_H_COST}


def rotor_markdown(fam: Family, res: dict[str, Any], command: str) -> str:
    rows = res["rows"]
    t1 = markdown_table(
        [fam.size, "n", "loop sizes", "S blocks", "split", "phi-functions", "symbolic [s]", "codegen [s]", "C [MB]", "compile [s]",
         "analysis [s]", "plan [s]", "set-up [s]", "RSS [MiB]", "peak RSS [MiB]", "per step [us]"],
        [[r[fam.size], r["n"], str(r["loop_sizes"]), str(r["blocks"]), r["split"], ", ".join(r["phi_functions"]), r["symbolic_s"],
          r["codegen_s"], r["c_bytes"] / 1e6, r["compile_s"], r["analysis_s"], r["plan_s"], r["setup_s"], r["rss_mib"],
          r["peak_rss_mib"], r["per_step_s"] * 1e6] for r in rows])
    t2 = markdown_table(["quantity", "growth exponent p (time ~ n^p)"], [[k, fmt(v)] for k, v in res["exponents"].items()])
    cells = []
    for c in res["comparisons"]:
        for target in work_precision.TARGETS:
            d = c[f"target_{target:g}"]
            sb, pb = d["symdae"], d["peer"]
            cells.append([c["n"], fmt(target),
                          f"{fmt(sb['time_s'])} s, whole call {fmt(sb['total_s'])} s ({sb['split']}, h = {fmt(sb['h'])})" if sb else "not reached",
                          f"{fmt(pb['time_s'])} s, with set-up {fmt(pb['setup_s'] + pb['time_s'])} s ({pb['peer']}, rtol {fmt(pb['rtol'])}, "
                          f"atol {fmt(pb['atol'])})" if pb else "not reached",
                          f"{d['speedup']:.3g}x" if d["speedup"] else "-",
                          f"{d['speedup_whole_call']:.3g}x" if d["speedup_whole_call"] else "-"])
    t3 = markdown_table(["n", "target rel RMS", "symdae heerk4", "fastest IDAS", "speed-up (integration)", "speed-up (whole call)"], cells)
    largest = "; ".join(f"n = {c['n']}: {fmt(c['largest_step_1e-5']) if c['largest_step_1e-5'] else 'none of the ladder'}"
                        for c in res["comparisons"])
    refs = "; ".join(f"n = {c['n']}: rel RMS of the rtol {EL_REF_CHECK_RTOL:g} run against it {fmt(c['reference']['rel_rms_vs_check'])}"
                     for c in res["comparisons"])
    split = f"{fam.split} split" if fam.split else "the default split (the analysis's choice at each step)"
    return (
        f"# Cost growth and work-precision: heerk4 compiled on {fam.path.relative_to(common.ROOT)} (4 blades, {split}, T = {EL_T:g})\n\n"
        f"Machine: {common.machine_line()}\n\nCommand: `{command}`\n\n"
        f"## Set-up and cost per step (h = {EL_H_COST:g})\n\n" + t1 + "\n\n" + t2 + "\n\n"
        "## Integration time at the error targets (blade lag angles, rel RMS, thesis convention)\n\n" + t3 + "\n\n"
        f"Largest step of the ladder reaching rel RMS 1e-5: {largest}.\n\n"
        "symdae time = stats.wall_s (integration only), whole call = the last repeat's simulate() call (the first, with the "
        "analysis at that step for the default split, is first_call_s in the JSON); "
        "IDAS time = the integrator call, with set-up = construction and JIT. "
        f"Reference: IDAS CSparse rtol {EL_REF_RTOL:g}, atol {EL_REF_ATOL:g} ({refs}).\n"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: n = 20, 50, one repeat, short tolerance ladder")
    ap.add_argument("--sizes", type=int, nargs="*")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=common.OUT)
    ap.add_argument("--model", choices=("heat", "elastic", "beam", "all"), default="all",
                    help="which model family to measure (default: heat and elastic)")
    ap.add_argument("--peers", "--elastic-peers", dest="peers", type=int, nargs="*",
                    help="rotor families: the sizes with the IDAS comparison (default: elastic 24 125, beam 15 62; none: cost table only)")
    ap.add_argument("--rotor-sizes", type=int, nargs="*", help="rotor families: the sizes measured (default: the family's)")
    ap.add_argument("--ladders", type=int, nargs="*", default=[],
                    help="rotor families: sizes with symdae's step ladder against the reference but no IDAS ladders "
                         "(IDAS's JIT set-up takes 20-40 s per setting at n = 254, more above)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    rc = 0
    if args.model in ("heat", "all"):
        rc = run_heat(args)
    for name in (("elastic",) if args.model == "all" else (args.model,) if args.model in FAMILIES else ()):
        fam = FAMILIES[name]
        if args.rotor_sizes:
            fam = replace(fam, sizes=tuple(args.rotor_sizes), sizes_quick=tuple(args.rotor_sizes))
        tmp = Path(tempfile.mkdtemp(prefix="symdae-scaling-"))
        os.environ["SYMDAE_GENERATED"] = str(tmp)  # fresh build root: compile times are real compiles
        load_start, t_start = common.load_average(), time.perf_counter()
        try:
            res = run_rotor(fam, args.quick, 1 if args.quick else args.repeats, args.out, args.peers, args.ladders)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        cmd = f"python benchmarks/scaling.py --model {name}" + (" --quick" if args.quick else "")
        if args.peers is not None:
            cmd += " --peers " + " ".join(str(m) for m in args.peers)
        if args.rotor_sizes:
            cmd += " --rotor-sizes " + " ".join(str(m) for m in args.rotor_sizes)
        if args.ladders:
            cmd += " --ladders " + " ".join(str(m) for m in args.ladders)
        md = rotor_markdown(fam, res, cmd)
        print("\n" + md)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / f"scaling_{name}.md").write_text(md)
        common.write_json(args.out / f"scaling_{name}.json", {"machine": common.machine(), "load_average_start": load_start,
                                                             "load_average_end": common.load_average(), "quick": args.quick, **res,
                                                             "wall_s": time.perf_counter() - t_start})
        log(f"wrote {args.out / f'scaling_{name}.json'} ({time.perf_counter() - t_start:.1f} s)")
    return rc


def run_heat(args: argparse.Namespace) -> int:
    """The heat-rod part (models/heat.py): set-up, cost per step and IDAS at matched accuracy."""
    sizes = tuple(args.sizes) if args.sizes else (SIZES_QUICK if args.quick else SIZES_FULL)
    repeats = 1 if args.quick else args.repeats
    tols = TOLS
    if not HEAT.exists():
        log(f"[error] {HEAT} missing: the scaling benchmark needs the heat model")
        return 1
    tmp = Path(tempfile.mkdtemp(prefix="symdae-scaling-"))
    os.environ["SYMDAE_GENERATED"] = str(tmp)  # fresh build root: compile times are real compiles
    load_start = common.load_average()
    t_start = time.perf_counter()
    rows = []
    try:
        for n in sizes:
            r = run_size(n, repeats, tols)
            rows.append(r)
            log(f"n={n}: setup sym {r['symbolic_s']:.3f} split {r['split_s']:.3f} phi {r['phi_s']:.3f} codegen {r['codegen_s']:.3f} compile {r['compile_s']:.3f} s; "
                f"per step {r['per_step_s'] * 1e6:.1f} us, rel RMS (mean of states) {r['rel_rms']:.2e}; idas {r['idas'] and fmt(r['idas']['per_unit_time_s'])} s per unit time")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ns = [r["n"] for r in rows]
    keys = ("symbolic_s", "split_s", "phi_s", "codegen_s", "compile_s", "per_step_s", "per_step_coarse_s", "symdae_per_unit_time_s")
    expo = {k: fit_exponent(ns, [r[k] for r in rows]) for k in keys}
    expo["idas_per_unit_time_s"] = fit_exponent(ns, [r["idas"]["per_unit_time_s"] if r["idas"] else math.nan for r in rows])
    # the same fits over the sizes whose rod block runs modal (below MODAL_MIN it keeps dense matrices)
    modal_rows = [r for r in rows if max(r["phi_methods"], key=lambda b: b["states"])["kind"] == "modal"]
    for k in ("per_step_s", "per_step_coarse_s", "phi_s"):
        expo[f"{k} (modal sizes, {len(modal_rows)})"] = fit_exponent([r["n"] for r in modal_rows], [r[k] for r in modal_rows])
    def peer(r: dict[str, Any]) -> str:
        p = r["idas"]
        return f"{p['solver']}, rtol {fmt(p['rtol'])}, atol {fmt(p['atol_ratio'])} rtol" if p else "not matched"

    table = markdown_table(
        ["n", "phi method", "symbolic [s]", "split [s]", "phi-fns [s]", "codegen [s]", "compile [s]", "per step [us]",
         f"per step, every {COARSE}th stored [us]", "symdae rel RMS (mean of states)", "symdae [s / unit t]", "fastest IDAS",
         "IDAS rel RMS (mean of states)", "IDAS [s / unit t]", "IDAS / symdae"],
        [[r["n"], max(r["phi_methods"], key=lambda b: b["states"])["kind"], r["symbolic_s"], r["split_s"], r["phi_s"], r["codegen_s"],
          r["compile_s"], r["per_step_s"] * 1e6, r["per_step_coarse_s"] * 1e6, r["rel_rms"], r["symdae_per_unit_time_s"], peer(r),
          r["idas"] and r["idas"]["rel_rms"], r["idas"] and r["idas"]["per_unit_time_s"],
          (r["idas"]["per_unit_time_s"] / r["symdae_per_unit_time_s"]) if r["idas"] else None] for r in rows],
    )
    etable = markdown_table(["quantity", "growth exponent p (time ~ n^p)"], [[k, fmt(v)] for k, v in expo.items()])
    md = (
        f"# Cost growth: heerk4 compiled on models/heat.py (split {rows[0]['split'] if rows else '?'}, h = {H}, T = {T_SIM})\n\n"
        f"Machine: {common.machine_line()}\n\nCommand: `python benchmarks/scaling.py{' --quick' if args.quick else ''}`\n\n"
        + table + "\n\n" + etable + "\n\n"
        f"symdae time = stats.wall_s (integration only, every step stored: the grid t = 0, {DT:g}, ..; the second per-step "
        f"column stores every {COARSE}th step); IDAS time = the integrator call (JIT construction excluded) on the grid of every "
        f"step, the fastest over linear solvers {', '.join(HEAT_SOLVERS)} (the dense LU up to n = {HEAT_DENSE_MAX}) and atol = {', '.join(fmt(q) for q in HEAT_RATIOS)} rtol "
        "of the settings whose rel RMS (mean of states) is at most symdae's (each rtol ladder stops at its first such setting). "
        f"Reference: IDAS reltol 1e-12. Load average {load_start} at the start, {common.load_average()} at the end.\n"
    )
    print("\n" + md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scaling.md").write_text(md)
    common.write_json(args.out / "scaling.json", {"machine": common.machine(), "load_average_start": load_start, "load_average_end": common.load_average(), "quick": args.quick, "h": H, "T": T_SIM, "rows": rows, "exponents": expo, "wall_s": time.perf_counter() - t_start})
    log(f"wrote {args.out / 'scaling.json'} ({time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
