"""Cost growth of issue 6: setup and per-step cost of heerk4 (compiled) against the model size n.

Model: models/heat.py (a discretised 1-D heat equation, ``n`` states, coupled through an
algebraic loop to a 1-state heater), sizes n = 20 ... 400.  For each n:

* setup, each phase timed on its own: symbolic build (``load``), split (``structural``,
  falling back to ``declared``), phi-functions (the method's coefficients for h S),
  code generation (C sources), compilation (a fresh build directory, so it really
  compiles), and the whole ``make_plan``;
* heerk4 compiled: time per step (``stats.wall_s / steps``, median of repeats) and the
  RMS error against a tight reference;
* CasADi IDAS on the DAE form (JIT-compiled functions, as in work_precision.py): the
  loosest tolerance of a ladder whose error is at most symdae's ("matched accuracy"),
  and its integrator-call time per unit of simulated time; symdae's integration time per
  unit simulated time beside it.
The growth exponents ``p`` of ``time ~ n^p`` are fitted (least squares in log-log) over
the sizes measured.

Reference: IDAS at reltol 1e-12, abstol 1e-14 (all states, output grid every 0.1 = the step points).
Errors: relative RMS (Definition A.3.5, common.rms_errors) on that grid, in the thesis's convention:
the mean of the per-state errors (``rel_rms``, the one matched); all states stacked beside it
(``rel_rms_stacked``, JSON).

Usage: python benchmarks/scaling.py [--quick]  -> table on stdout,
benchmarks/out/scaling.json and scaling.md.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import casadi as ca
import common
from common import fmt, log, markdown_table

from symdae.splits import STRATEGIES, make_split
from symdae.structure import newton_outputs, output_structure
from symdae.codegen.build import build_library, generate
from symdae.methods import get_method
from symdae.model.loader import load
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import simulate

HEAT = common.MODELS / "heat.py"
SIZES_FULL = (20, 50, 100, 200, 400)
SIZES_QUICK = (20, 50)
T_SIM = 10.0
H = 0.1
DT = 0.1
TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)


def heat_system(n: int) -> Any:
    if HEAT.exists():
        return load(HEAT, n=n)
    raise FileNotFoundError(f"{HEAT} is missing")


def split_name() -> str:
    return "structural" if "structural" in STRATEGIES else "declared"


def idas(system: Any, tgrid: np.ndarray, tol: float, jit: bool = True) -> tuple[Any, dict[str, Any]]:
    dae = {"x": system.x_sym, "z": system.y_sym, "t": system.t_sym, "ode": system.numeric(system.f_sym), "alg": system.numeric(system.g_sym) - system.y_sym}
    opts = {"reltol": tol, "abstol": 1e-2 * tol, "max_num_steps": 10**7, **(common.JIT_OPTIONS if jit else {})}
    return ca.integrator("sc_idas", "idas", dae, 0.0, tgrid, opts), {"x0": system.x0, "z0": newton_outputs(system, 0.0, system.x0)}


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
    t0 = time.perf_counter()
    m.coefficients(H * sp.S)
    r["phi_s"] = time.perf_counter() - t0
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
    make_plan(s, make_split(s, sp) if isinstance(sp, str) else sp, RunOptions(m, H, T_SIM))
    r["plan_s"] = time.perf_counter() - t0
    # reference
    tg = np.arange(int(round(T_SIM / DT)) + 1) * DT
    F, args = idas(s, tg, 1e-12, jit=False)
    X_ref = np.array(F(**args)["xf"]).T
    # symdae
    walls, totals, sol = [], [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = simulate(s, m, H, T_SIM, split=sp, every=max(1, round(DT / H)))
        totals.append(time.perf_counter() - t0)
        walls.append(sol.stats.wall_s)
    assert sol is not None
    r["steps"] = sol.stats.steps
    r["wall_s"] = common.median(walls)
    r["total_s"] = common.median(totals)
    r["per_step_s"] = r["wall_s"] / sol.stats.steps
    r["symdae_per_unit_time_s"] = r["wall_s"] / T_SIM
    r.update(common.rms_errors(sol.x, X_ref).as_dict())
    # IDAS at matched accuracy
    r["idas"] = None
    ladder = []
    for tol in out_tols:
        t0 = time.perf_counter()
        F, args = idas(s, tg, tol)
        setup = time.perf_counter() - t0
        tm, _, res = common.median_time(lambda F=F, args=args: F(**args), repeats, budget=5.0)
        err = common.rms_errors(np.array(res["xf"]).T, X_ref)
        stt = F.stats()
        e = {"rtol": tol, "time_s": tm, "setup_s": setup, "rel_rms": err.thesis, "rel_rms_stacked": err.stacked, "steps": int(stt.get("nsteps", 0))}
        ladder.append(e)
        if err.thesis <= r["rel_rms"]:
            r["idas"] = {**e, "per_unit_time_s": tm / T_SIM}
            break
    r["idas_ladder"] = ladder
    return r


def fit_exponent(ns: list[int], ys: list[float]) -> float | None:
    pts = [(math.log(n), math.log(y)) for n, y in zip(ns, ys, strict=True) if y and y > 0 and math.isfinite(y)]
    if len(pts) < 2:
        return None
    x, y = zip(*pts, strict=True)
    return float(np.polyfit(x, y, 1)[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: n = 20, 50, one repeat, short tolerance ladder")
    ap.add_argument("--sizes", type=int, nargs="*")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=common.OUT)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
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
    keys = ("symbolic_s", "split_s", "phi_s", "codegen_s", "compile_s", "per_step_s", "symdae_per_unit_time_s")
    expo = {k: fit_exponent(ns, [r[k] for r in rows]) for k in keys}
    expo["idas_per_unit_time_s"] = fit_exponent(ns, [r["idas"]["per_unit_time_s"] if r["idas"] else math.nan for r in rows])
    table = markdown_table(
        ["n", "symbolic [s]", "split [s]", "phi-fns [s]", "codegen [s]", "compile [s]", "per step [us]", "symdae rel RMS (mean of states)", "symdae [s / unit t]", "IDAS rtol", "IDAS rel RMS (mean of states)", "IDAS [s / unit t]", "IDAS / symdae"],
        [[r["n"], r["symbolic_s"], r["split_s"], r["phi_s"], r["codegen_s"], r["compile_s"], r["per_step_s"] * 1e6, r["rel_rms"], r["symdae_per_unit_time_s"],
          fmt(r["idas"]["rtol"]) if r["idas"] else "not matched", r["idas"] and r["idas"]["rel_rms"], r["idas"] and r["idas"]["per_unit_time_s"],
          (r["idas"]["per_unit_time_s"] / r["symdae_per_unit_time_s"]) if r["idas"] else None] for r in rows],
    )
    etable = markdown_table(["quantity", "growth exponent p (time ~ n^p)"], [[k, fmt(v)] for k, v in expo.items()])
    md = (
        f"# Cost growth: heerk4 compiled on models/heat.py (split {rows[0]['split'] if rows else '?'}, h = {H}, T = {T_SIM})\n\n"
        f"Machine: {common.machine_line()}\n\nCommand: `python benchmarks/scaling.py{' --quick' if args.quick else ''}`\n\n"
        + table + "\n\n" + etable + "\n\n"
        "symdae time = stats.wall_s (integration only); IDAS time = the integrator call (JIT construction excluded), "
        "at the loosest tolerance of the ladder whose rel RMS (mean of states) is at most symdae's. Reference: IDAS reltol 1e-12.\n"
    )
    print("\n" + md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scaling.md").write_text(md)
    common.write_json(args.out / "scaling.json", {"machine": common.machine(), "load_average_start": load_start, "load_average_end": common.load_average(), "quick": args.quick, "h": H, "T": T_SIM, "rows": rows, "exponents": expo, "wall_s": time.perf_counter() - t_start})
    log(f"wrote {args.out / 'scaling.json'} ({time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
