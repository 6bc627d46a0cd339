"""Error-control benchmark of issue 12: the cost of the error estimate, its quality, and tolerance proportionality.

(a) Cost of the estimate in fixed-step mode: the rotor (models/rotor.toml, Ks = 3e4), T = 10,
    h = 1e-3, heerk4 (declared split and dominant split) and herk4, integration time
    (Solution.stats.wall_s) with the estimate vs the same method without an embedded solution
    (``dataclasses.replace(get_method(m), embedded=(), embedded_order=0)``: no estimate), runs
    interleaved, median of ``--repeats`` (>= 7) each.  Checked on the way: the f-evaluations
    differ by exactly 1 (the FSAL stage at the end of the last step) and the solutions are
    bit-identical.
(b) Estimate vs true error: ``Solution.relative_error_estimate()`` (the accumulated local
    estimate of each state over its largest magnitude on the grid; max over the compared
    states) against the true global error with the same normalisation (max over time and
    states of |x - x_exact| / max|x| per state, common.true_error_relative), for fixed steps
    (three per problem and method) and rtol runs (1e-3, 1e-6, 1e-9); ratio = estimate / true.
    Problems and references:
      rotor Ks = 3e4, 3e6   blade angles phi1..phi4 (the states the cached DOP853 references of
                            benchmarks/data hold), grid 0.01, T = 10; also the thesis's rel RMS
      heat (n = 50)         models/heat.py, all 51 states, T = 10, grid 0.1, reference CasADi idas
                            (reltol 1e-12, abstol 1e-14) on the DAE form
      water tanks           models/water_tanks.toml, analytic solution (B.3) of its header, T = 10,
                            every (accepted) step stored (no output grid capping the step)
      Robertson             models/robertson.toml, t = 40 only (the reference of
                            tests/data/robertson_reference.json), states y1, y2
(c) Tolerance proportionality: the achieved error for rtol = 1e-3, 1e-5, 1e-7, 1e-9 per problem
    and method and the factor by which it falls per 100x tighter rtol (issue 12: >= 10x).
    Achieved error: rotor rel RMS (thesis convention), heat and tanks the true error of (b),
    Robertson the relative error at t = 40, max over y1, y2, y3 (common.final_relative_error).
atol = ATOL_RATIO[problem] * rtol throughout.

Usage
  python benchmarks/error_control.py            # full run (~3-6 min on a quiet 2-core machine)
  python benchmarks/error_control.py --quick    # smoke run (~1 min): fewer repeats, rotor Ks = 3e4 only
Output: tables on stdout, benchmarks/out/error_control.json and .md.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import logging
import math
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import cases
import common
import references
from common import log

from symdae.errors import SymdaeError
from symdae.methods import get_method
from symdae.model.loader import load
from symdae.simulate import simulate
from symdae.splits import make_split
from symdae.structure import newton_outputs

#: (a): the fixed-step runs whose estimate is timed: (method, split).
OVERHEAD_RUNS = (("heerk4", "declared"), ("heerk4", "dominant"), ("herk4", None))
OVERHEAD_H, OVERHEAD_KS, OVERHEAD_GOAL = 1e-3, 3e4, 10.0
#: (b), (c): tolerances.
ESTIMATE_RTOLS = (1e-3, 1e-6, 1e-9)
PROPORTIONALITY_RTOLS = (1e-3, 1e-5, 1e-7, 1e-9)
PROPORTIONALITY_GOAL = 10.0
#: (d) (``--table``, issue 24): tolerances, splits (None: the default), the band of achieved / rtol and the slope.
TABLE_RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
TABLE_SPLITS = (None, "declared", "full", "dominant", "relinearised")
TABLE_BAND, TABLE_SLOPE = (0.1, 10.0), 0.8
HEAT_N, HEAT_T, HEAT_DT = 50, 10.0, 0.1
TANKS_T = 10.0


@dataclasses.dataclass(frozen=True)
class Problem:
    """A test problem of (b)/(c): a model, its span and output grid, the methods with their
    fixed steps, the compared states and how to get the exact values on a solution's grid.

    ``dt_out``: the output grid of the runs (:func:`common.symdae_options`; None: every step,
    for a problem whose exact solution is known at any time).  ``exact(sol)`` returns ``(rows, x_exact)``: the row indices of ``sol.x`` where the exact
    states are known and the exact values of the ``cols`` there; ``achieved(sol)`` is the
    error of (c).
    """

    name: str
    system: Any
    until: float
    dt_out: float | None
    atol_ratio: float
    methods: tuple[tuple[str, Any, tuple[float, ...]], ...]
    cols: tuple[int, ...]
    exact: Callable[[Any], tuple[np.ndarray, np.ndarray]]
    achieved: Callable[[Any], float]
    achieved_name: str
    reference: str


def rotor_problem(Ks: float) -> Problem:
    system = load(common.ROTOR_DAE, Ks=Ks)
    t_ref, phi_ref = common.reference(Ks)
    cols = tuple(common.phi_columns(system))

    def exact(sol: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(len(sol.t)), phi_ref[common.on_grid(sol.t, t_ref)]

    def achieved(sol: Any) -> float:
        return common.errors_on_reference(t_ref, phi_ref, sol.t, sol.x[:, list(cols)]).thesis

    return Problem(f"rotor Ks={Ks:g}", system, common.T_END, common.DT_OUT, 1e-3,
                   (("heerk4", make_split(system, "declared"), (2e-3, 1e-3, 5e-4)), ("herk4", None, (2e-3, 1e-3, 5e-4))),
                   cols, exact, achieved, "rel RMS (thesis, phi1..phi4)", "benchmarks/data DOP853 rtol 1e-13 (phi1..phi4)")


def heat_problem() -> Problem:
    system = load(common.MODELS / "heat.py", n=HEAT_N)
    grid = np.arange(round(HEAT_T / HEAT_DT) + 1) * HEAT_DT
    dae = {"x": system.x_sym, "z": system.y_sym, "t": system.t_sym, "ode": system.numeric(system.f_sym),
           "alg": system.numeric(system.g_sym) - system.y_sym}
    options = {k: v for k, v in common.CASADI_OPTIONS.items() if k not in common.JIT_OPTIONS}
    F, _, _ = common.casadi_integrator("heat_ref", "idas", dae, grid[0], grid, {"rtol": 1e-12, "atol": 1e-14}, options)
    x_ref = np.array(F(x0=system.x0, z0=newton_outputs(system, system.t0, system.x0))["xf"]).T
    if x_ref.shape[0] == len(grid) - 1:  # CasADi versions that omit the initial point
        x_ref = np.vstack([system.x0[None, :], x_ref])
    cols = tuple(range(system.n_x))

    def exact(sol: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(len(sol.t)), x_ref[common.on_grid(sol.t, grid)]

    def achieved(sol: Any) -> float:
        rows, ex = exact(sol)
        return common.true_error_relative(sol.x[rows], ex)

    return Problem(f"heat n={HEAT_N}", system, HEAT_T, HEAT_DT, 1e-3,
                   (("heerk4", make_split(system, "structural"), (0.05, 0.02, 0.01)), ("herk4", None, (2e-3, 1e-3, 5e-4))),
                   cols, exact, achieved, "true error (max over t and states, rel. to max|x|)", "CasADi idas reltol 1e-12, abstol 1e-14")


def tanks_problem() -> Problem:
    system = load(common.MODELS / "water_tanks.toml")
    p = system.parameters
    rate = p["beta"] * p["alpha"] - p["alpha"]

    def exact(sol: Any) -> tuple[np.ndarray, np.ndarray]:
        x1 = p["x1_0"] * np.exp(rate * (sol.t - system.t0))
        return np.arange(len(sol.t)), np.column_stack([x1, p["x1_0"] + p["x2_0"] - x1])

    def achieved(sol: Any) -> float:
        rows, ex = exact(sol)
        return common.true_error_relative(sol.x[rows], ex)

    return Problem("water tanks", system, TANKS_T, None, 1e-3,
                   (("heerk4", make_split(system, "none"), (0.2, 0.1, 0.05)), ("herk4", None, (0.2, 0.1, 0.05))),
                   (0, 1), exact, achieved, "true error (max over t and states, rel. to max|x|)", "analytic (B.3)")


def robertson_problem() -> Problem:
    system = load(common.ROBERTSON)
    t_end, ref = common.robertson_reference()

    def exact(sol: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.array([len(sol.t) - 1]), ref[None, :2]

    def achieved(sol: Any) -> float:
        return common.final_relative_error(np.array([sol["kinetics.y1"][-1], sol["kinetics.y2"][-1], sol["balance.y3"][-1]]), ref)

    return Problem("Robertson", system, t_end, t_end, 1e-6,
                   (("heerk4", make_split(system, "relinearised"), (2e-3, 1e-3, 5e-4)), ("herk4", None, (6e-4, 4e-4, 2e-4))),
                   (0, 1), exact, achieved, "rel. error at t = 40 (max over y1, y2, y3)", "tests/data/robertson_reference.json (t = 40)")


# ----------------------------------------------------------------------------- (a)
def overhead(repeats: int) -> list[dict[str, Any]]:
    """(a): integration time with and without the estimate, interleaved, and the two checks."""
    system = load(common.ROTOR_DAE, Ks=OVERHEAD_KS)
    out = []
    for name, split_name in OVERHEAD_RUNS:
        split = make_split(system, split_name) if split_name else None
        with_est = get_method(name)
        without = dataclasses.replace(with_est, embedded=(), embedded_order=0)
        def run(m: Any, split: Any = split) -> Any:
            return simulate(system, method=m, step=OVERHEAD_H, until=common.T_END, split=split, backend="compiled")

        a, b = run(with_est), run(without)  # warm-up (builds, caches)
        walls: dict[str, list[float]] = {"with": [], "without": []}
        for _ in range(repeats):
            a = run(with_est)
            walls["with"].append(a.stats.wall_s)
            b = run(without)
            walls["without"].append(b.stats.wall_s)
        med = {k: statistics.median(v) for k, v in walls.items()}
        row = {"method": name, "split": split_name or "none", "h": OVERHEAD_H, "Ks": OVERHEAD_KS, "T": common.T_END,
               "repeats": repeats, "wall_with_s": med["with"], "wall_without_s": med["without"],
               "walls_with_s": walls["with"], "walls_without_s": walls["without"],
               "overhead_pct": 100.0 * (med["with"] - med["without"]) / med["without"],
               "f_with": a.stats.f_evaluations, "f_without": b.stats.f_evaluations,
               # the estimate's own stages per step (heerk4: one) and the last FSAL stage
               "f_extra_expected": 1 + (with_est.stage_count - with_est.solution_stages) * a.stats.steps,
               "f_extra_as_expected": a.stats.f_evaluations - b.stats.f_evaluations
               == 1 + (with_est.stage_count - with_est.solution_stages) * a.stats.steps,
               "bit_identical": bool(np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y) and np.array_equal(a.t, b.t)),
               # heerk4's estimate needs phi_4: the coefficients round differently (docs/methods-and-error-control.md)
               "max_rel_difference": float(np.max(np.abs(a.x - b.x)) / np.max(np.abs(b.x))),
               "estimate_without": dict(b.stats.error_estimate)}
        row["goal_met"] = row["overhead_pct"] <= OVERHEAD_GOAL
        out.append(row)
        log(f"  (a) {name} {row['split']}: with {med['with'] * 1e3:.2f} ms, without {med['without'] * 1e3:.2f} ms, "
            f"overhead {row['overhead_pct']:.1f} %, f {row['f_with']} vs {row['f_without']}, bit-identical {row['bit_identical']}, "
            f"max rel difference {row['max_rel_difference']:.2g}")
    return out


# ----------------------------------------------------------------------------- (b), (c)
def measure(problem: Problem, method: str, split: Any, setting: dict[str, float]) -> dict[str, Any]:
    """One run of a problem: true error, estimate (same states, same normalisation), their ratio, work."""
    try:
        run = common.run_symdae(problem.system, method, setting, problem.until, problem.dt_out, split, repeats=1)
    except SymdaeError as exc:
        return {"status": "failed", "message": str(exc).split(";")[0][:160]}
    sol = run.solution
    rows, ex = problem.exact(sol)
    scale = np.max(np.abs(sol.x[:, list(problem.cols)]), axis=0)
    true = common.true_error_relative(sol.x[np.ix_(rows, problem.cols)], ex, scale)
    est_all = sol.relative_error_estimate()
    est = max(est_all[problem.system.x_names[i]] for i in problem.cols)
    achieved = problem.achieved(sol)
    return {"status": "ok", "true_error": true, "estimate": est, "ratio": est / true if true > 0 else math.inf,
            "achieved": achieved, "ratio_achieved": est / achieved if achieved > 0 else math.inf,
            "estimate_all_states_max": max(est_all.values()), **common.symdae_counters(sol)}


def quality(problems: list[Problem]) -> list[dict[str, Any]]:
    """(b) and (c): every problem and method over its fixed steps and the union of the rtol lists."""
    rtols = sorted(set(ESTIMATE_RTOLS) | set(PROPORTIONALITY_RTOLS), reverse=True)
    out = []
    for pb in problems:
        for method, split, steps in pb.methods:
            settings = [{"h": h} for h in steps] + [{"rtol": r, "atol": pb.atol_ratio * r} for r in rtols]
            for st in settings:
                r = {"problem": pb.name, "method": method, "split": getattr(split, "name", "none"), "setting": _label(st), **st,
                     **measure(pb, method, split, st)}
                out.append(r)
                log(f"  (b) {pb.name:14s} {method} {r['split']:14s} {r['setting']:24s} true={common.fmt(r.get('true_error'))}"
                    f" est={common.fmt(r.get('estimate'))} ratio={common.fmt(r.get('ratio'))} achieved={common.fmt(r.get('achieved'))}")
    return out


def _label(setting: dict[str, float]) -> str:
    return f"h={setting['h']:g}" if "h" in setting else f"rtol={setting['rtol']:g}, atol={setting['atol']:g}"


def proportionality(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """(c): per problem and method, the achieved error at PROPORTIONALITY_RTOLS and its fall per 100x."""
    out = []
    for key in dict.fromkeys((r["problem"], r["method"], r["split"]) for r in rows):
        errs = {}
        for rt in PROPORTIONALITY_RTOLS:
            r = next((r for r in rows if (r["problem"], r["method"], r["split"]) == key and math.isclose(r.get("rtol", 0.0), rt)), None)
            errs[rt] = r["achieved"] if r and r["status"] == "ok" else None
        falls = [errs[a] / errs[b] if errs[a] and errs[b] else None for a, b in itertools.pairwise(PROPORTIONALITY_RTOLS)]
        out.append({"problem": key[0], "method": key[1], "split": key[2], "achieved": {f"{k:g}": v for k, v in errs.items()},
                    "fall_per_100x": falls, "met": all(f is not None and f >= PROPORTIONALITY_GOAL for f in falls)})
    return out


# ----------------------------------------------------------------------------- (d)
def case_problem(name: str) -> Problem:
    """A problem of benchmarks/cases.py with its cached reference (references.py): the achieved
    error is the rel RMS (thesis convention) over its compared states on the reference grid."""
    case = cases.PROBLEMS[name]
    system = load(case.model, **case.parameters)
    ref = references.reference(case, system)
    names = case.compare or ref.names
    cols = tuple(system.x_names.index(n) for n in names)
    x_ref = ref.columns(tuple(names))

    def exact(sol: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.arange(len(sol.t)), x_ref[common.on_grid(sol.t, ref.t)]

    def achieved(sol: Any) -> float:
        return common.errors_on_reference(ref.t, x_ref, sol.t, sol.x[:, list(cols)]).thesis

    return Problem(case.name, system, case.until, case.dt, 1e-3, (), cols, exact, achieved, "rel RMS (thesis)",
                   f"benchmarks/data/cases ({ref.info.get('solver', case.method)})")


def tolerance_table(problems: list[Problem], max_steps: int, method: Any = "heerk4") -> list[dict[str, Any]]:
    """(d), issue 24: heerk4 with every split the analysis may choose, achieved error / rtol over
    TABLE_RTOLS, and the slope of log(error) against log(rtol)."""
    out = []
    for p in problems:
        for split in TABLE_SPLITS:
            runs = []
            for rtol in TABLE_RTOLS:
                start = time.perf_counter()
                try:
                    sol = simulate(p.system, method=method, rtol=rtol, atol=p.atol_ratio * rtol, until=p.until,
                                   output_step=p.dt_out, split=split, max_steps=max_steps)
                except SymdaeError as exc:
                    runs.append({"rtol": rtol, "status": f"{type(exc).__name__}: {str(exc).splitlines()[0][:140]}"})
                    continue
                err = p.achieved(sol)
                runs.append({"rtol": rtol, "status": "ok", "achieved": err, "ratio": err / rtol, "steps": sol.stats.steps,
                             "rejected": sol.stats.rejected_steps, "split": str(sol.split), "wall_s": time.perf_counter() - start})
            ok = [r for r in runs if r["status"] == "ok" and r["achieved"] > 0]
            slope = (float(np.polyfit(np.log([r["rtol"] for r in ok]), np.log([r["achieved"] for r in ok]), 1)[0])
                     if len(ok) >= 2 else None)
            within = len(ok) == len(TABLE_RTOLS) and all(TABLE_BAND[0] <= r["ratio"] <= TABLE_BAND[1] for r in ok)
            out.append({"problem": p.name, "split": split or "default", "runs": runs, "slope": slope,
                        "within_band": within, "slope_met": slope is not None and slope >= TABLE_SLOPE})
            log(f"[table] {p.name} {split or 'default'}: slope {common.fmt(slope)}, "
                + " ".join(common.fmt(r.get("ratio")) if r["status"] == "ok" else "x" for r in runs))
    return out


def table_markdown(rows: list[dict[str, Any]]) -> str:
    return common.markdown_table(
        ["problem", "split", *[f"{x:g}" for x in TABLE_RTOLS], "slope", f"all in [{TABLE_BAND[0]:g}, {TABLE_BAND[1]:g}]",
         f"slope >= {TABLE_SLOPE:g}"],
        [[r["problem"], r["split"], *[x["ratio"] if x["status"] == "ok" else "failed" for x in r["runs"]], r["slope"],
          "met" if r["within_band"] else "missed", "met" if r["slope_met"] else "missed"] for r in rows])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: 3 repeats in (a), rotor Ks = 3e4 and the water tanks only in (b)/(c)")
    ap.add_argument("--repeats", type=int, default=9, help="(a): repeats of each run (>= 7 for the issue's measurement)")
    ap.add_argument("--out", type=Path, default=common.OUT)
    ap.add_argument("--table", action="store_true",
                    help="(d) only, issue 24: achieved error / rtol for rtol 1e-3 .. 1e-10, every split, the rotor at five Ks, "
                         "the heat rod, the water tanks, Robertson, Pollution and OREGO")
    ap.add_argument("--max-steps", type=int, default=500_000, help="(d): attempted steps per run")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    mach = common.machine()
    log(f"machine: {common.machine_line(mach)}")
    t_start = time.perf_counter()
    if args.table:
        problems = [*(rotor_problem(ks) for ks in cases.KS_LEVELS), heat_problem(), tanks_problem(), robertson_problem(),
                    case_problem("pollution"), case_problem("orego")]
        rows = tolerance_table(problems, args.max_steps)
        text = "\n".join([
            "# Tolerance proportionality (issue 24): achieved error / rtol, heerk4, every split\n",
            f"Machine: {common.machine_line(mach)}; load average at the end {common.fmt(common.load_average()[0])}\n",
            "Command: `python benchmarks/error_control.py" + " ".join(["", *(argv if argv is not None else sys.argv[1:])]) + "`\n",
            "Achieved error: " + "; ".join(f"{p.name}: {p.achieved_name}" for p in problems) + ". atol = 1e-3 rtol "
            "(Robertson 1e-6 rtol). 'failed': the run stopped (refused split, step size, max steps).\n",
            table_markdown(rows), ""])
        print("\n" + text)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "tolerance_table.md").write_text(text)
        common.write_json(args.out / "tolerance_table.json", {"machine": mach, "rows": rows, "wall_s": time.perf_counter() - t_start})
        return 0
    over = overhead(3 if args.quick else args.repeats)
    problems = [rotor_problem(3e4), tanks_problem()] if args.quick else [rotor_problem(3e4), rotor_problem(3e6), heat_problem(), tanks_problem(), robertson_problem()]
    rows = quality(problems)
    prop = proportionality(rows)
    load_end = common.load_average()
    t_over = common.markdown_table(
        ["method", "split", "with estimate [ms]", "without [ms]", "overhead [%]", f"<= {OVERHEAD_GOAL:g} %", "f with / without",
         "bit-identical", "max rel difference"],
        [[r["method"], r["split"], r["wall_with_s"] * 1e3, r["wall_without_s"] * 1e3, r["overhead_pct"], "met" if r["goal_met"] else "missed",
          f"{r['f_with']} / {r['f_without']}", r["bit_identical"], r["max_rel_difference"]] for r in over])
    t_est = common.markdown_table(
        ["problem", "method", "split", "setting", "true error", "estimate", "estimate / true", "achieved (c)", "estimate / achieved", "steps", "rejected"],
        [[r["problem"], r["method"], r["split"], r["setting"], r.get("true_error"), r.get("estimate"), r.get("ratio"), r.get("achieved"),
          r.get("ratio_achieved"), r.get("steps"), r.get("rejected_steps")] for r in rows
         if r.get("status") != "ok" or "h" in r or any(math.isclose(r["rtol"], x) for x in ESTIMATE_RTOLS)])
    t_prop = common.markdown_table(
        ["problem", "method", "split", *[f"rtol {x:g}" for x in PROPORTIONALITY_RTOLS], "fall per 100x", f">= {PROPORTIONALITY_GOAL:g}x"],
        [[r["problem"], r["method"], r["split"], *r["achieved"].values(), ", ".join(common.fmt(f) for f in r["fall_per_100x"]),
          "met" if r["met"] else "missed"] for r in prop])
    md = [
        "# Error control (issue 12): cost of the estimate, estimate vs true error, tolerance proportionality\n",
        f"Machine: {common.machine_line(mach)}; load average at the end {common.fmt(load_end and load_end[0])}\n",
        "Command: `python benchmarks/error_control.py" + " ".join(["", *(argv if argv is not None else sys.argv[1:])]) + "`\n",
        (f"## (a) Fixed-step cost of the estimate: rotor Ks = {OVERHEAD_KS:g}, h = {OVERHEAD_H:g}, T = {common.T_END:g}, "
         f"integration time (Solution.stats.wall_s), median of {over[0]['repeats']} interleaved repeats\n"),
        t_over,
        "",
        "## (b) Estimate vs true error (both: max over the compared states of the error over max|x| of the state on the grid)\n",
        "Compared states and references: " + "; ".join(f"{p.name}: {p.reference}" for p in problems) + ".\n",
        t_est,
        "",
        "## (c) Tolerance proportionality: achieved error per rtol and its fall per 100x tighter rtol\n",
        "Achieved error: " + "; ".join(f"{p.name}: {p.achieved_name}" for p in problems) + ".\n",
        t_prop,
        "",
    ]
    text = "\n".join(md)
    print("\n" + text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "error_control.md").write_text(text)
    common.write_json(args.out / "error_control.json", {
        "machine": mach, "load_average_start": mach["load_average"], "load_average_end": load_end, "quick": args.quick,
        "overhead": over, "estimate_vs_true": rows, "proportionality": prop,
        "problems": [{"name": p.name, "until": p.until, "dt_out": p.dt_out, "atol_ratio": p.atol_ratio, "reference": p.reference,
                      "achieved_error": p.achieved_name} for p in problems],
        "wall_s": time.perf_counter() - t_start,
    })
    log(f"wrote {args.out / 'error_control.json'} ({time.perf_counter() - t_start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
