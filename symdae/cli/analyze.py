"""``symdae analyze``: stiffness-split analysis (candidates, predicted stable steps, accuracy hints, warnings)."""

from __future__ import annotations

import argparse
import json
import math

from symdae.analysis.choice import ACCURACY_FACTOR, TRIAL_BUDGET, analyze
from symdae.analysis.plots import plot_analysis
from symdae.analysis.prediction import ACCURACY_TARGET, H_MAX_KIND
from symdae.cli.common import load_model
from symdae.fileio import check_output_dir
from symdae.runtime.modal import phi_methods


def _fmt_h(h: float, capped: bool) -> str:
    if math.isnan(h):
        return "-"
    return (">= " if capped else "") + f"{h:.4g}"


def run(args: argparse.Namespace) -> int:
    """``symdae analyze``: compare the split strategies for a method and choose one."""
    if args.plot:
        check_output_dir(args.plot, "--plot")
    system = load_model(args)
    rep = analyze(system, method=args.method, step=args.step, stiff_param=args.stiff_param, samples=args.samples,
                  preliminary=args.preliminary, horizon=args.horizon)
    written = []
    if args.plot:
        written = [str(p) for p in plot_analysis(system, rep, args.plot)]
    phi = phi_methods(system, rep.chosen_candidate.split)
    if args.json:
        out = rep.to_dict()
        out["phi_functions"] = [b.to_dict() for b in phi]
        if written:
            out["plots"] = written
        print(json.dumps(out, indent=2))
        return 0
    print(f"model {system.name} ({system.source}), method {rep.method}"
          + (f", stiffness parameter {rep.stiff_param}" if rep.stiff_param else ""))
    print(f"  J = dF/dx sampled at t = {', '.join(f'{t:.3g}' for t in rep.sample_times)} (preliminary run: RK4, or heerk4 holding the declared or structural part of a stiff model); "
          f"stable = growth <= exact flow x 1e3 over {rep.horizon:g} time units")
    print(f"  {'split':<13} {'kind':<12} {'h_max':>10} {'h_acc':>10} {'leak':>9} {'rho(S)':>10} {'rho(J-S)':>10} "
          f"{'ops/step':>10} {'error at h':>11}")
    cheapest = min(c.cost.total for c in rep.candidates)
    for c in rep.candidates:
        mark = " <- chosen" if c.name == rep.chosen else ""
        err = ("unstable" if c.trial is None else "failed" if c.trial.failure else f"{c.trial.error:.3g}")
        print(f"  {c.name:<13} {c.split.kind.name.lower():<12} {_fmt_h(c.h_max, c.h_max_capped):>10} "
              f"{_fmt_h(c.h_accuracy, c.h_accuracy_capped):>10} {c.leak:>9.2g} "
              f"{c.rho_S:>10.4g} {c.rho_remainder:>10.4g} {c.cost.total:>10.3g} {err:>11}{mark}")
    trial = next((c.trial for c in rep.candidates if c.trial is not None), None)
    if trial is not None:
        print(f"  error at h: predicted relative RMS error (Definition A.3.5, mean over the states) of the run at h = "
              f"{rep.step:g}, from the steps h, h/2, h/4 over t0 .. t0 + {trial.window:.3g} ({trial.steps} steps), and at "
              f"least the run's distance from relinearised's run at h/4 where that converged; "
              f"'unstable': h > h_max, not run")
    print(f"  ops/step: predicted floating-point operations per step in the compiled stepper (model functions, "
          f"coefficients, tracking; the cheapest candidate costs {cheapest:.3g}); trials above {TRIAL_BUDGET:.2g} "
          f"operations are not run")
    print(f"  choice: among the candidates stable at h whose trial ran, those within {ACCURACY_FACTOR:g}x of the best "
          f"predicted error; of these the cheapest")
    for c in rep.candidates:
        if c.trial is not None and c.trial.failure:
            print(f"    {c.name}: {c.trial.failure}")
    print(f"  h_max: {H_MAX_KIND}")
    print("  leak: stiff dynamics the split leaves explicit along the samples, ||(J_k - S_k) P_k|| / rho(J_k) "
          "(P_k: projector on the stiff modes; the state-following splits use their S_k at each sample)")
    print(f"  h_acc: accuracy hint, one-step error on the frozen linearisation accumulated over one period "
          f"{rep.accuracy_period:.3g} of the fastest mode of J <= {ACCURACY_TARGET:g} relative")
    print(f"  forcing: explicit time dependence (e.g. sin(w t)) is not visible in J; to resolve an angular "
          f"frequency w to the same accuracy with {rep.method} also take h <= {rep.forcing_resolution:.3g} / w")
    print(f"  chosen for h = {rep.step:g}: {rep.chosen}: {rep.reason}; accuracy hint h_acc = "
          f"{_fmt_h(rep.chosen_candidate.h_accuracy, rep.chosen_candidate.h_accuracy_capped)}")
    for c in rep.candidates:
        print(f"    {c.name}: {c.split.reason}")
    print(f"  phi-functions of {rep.chosen} in the compiled stepper:")
    for b in phi:
        print(f"    {b.states:>6} state(s): {b.kind}: {b.detail}")
    for w in rep.warnings:
        print(f"  warning: {w}")
    for p in written:
        print(f"  wrote {p}")
    return 0
