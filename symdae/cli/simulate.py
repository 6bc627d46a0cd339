"""``symdae simulate``: integrate, write CSV/NPZ, plot, JSON summary."""

from __future__ import annotations

import argparse
import json

from symdae.analysis.choice import CHOSEN_BY_ANALYSIS
from symdae.cli.common import ProgressBar, load_model
from symdae.errors import InputError, MethodError, SplitError, UnknownVariableError
from symdae.fileio import check_output_file
from symdae.model.system import System
from symdae.runtime.inputs import parse_input_options, read_inputs_csv, require_all
from symdae.simulate import simulate
from symdae.solution import SAVE_SUFFIXES, Solution
from symdae.splits import make_split

#: Most final values the text summary prints without ``--vars``: all states, then all
#: outputs, up to this many; a line then says how many were left out and how to get them.
MAX_PRINTED = 25


def _variables(text: str | None, system: System) -> list[str] | None:
    """The ``--vars`` selection, checked against the model's states and outputs."""
    variables = [v.strip() for v in text.split(",") if v.strip()] if text else None
    for v in variables or []:
        if v not in system.x_index and v not in system.y_index:
            raise UnknownVariableError(v, (*system.x_names, *system.y_names), where="--vars")
    return variables


def _drive(args: argparse.Namespace, system: System) -> dict:
    """The ``--input NAME=EXPR`` and ``--inputs FILE.csv`` signals (an input in both is an error)."""
    drive = read_inputs_csv(args.inputs, system) if args.inputs else {}
    for name, sig in parse_input_options(args.input, system).items():
        if name in drive:
            raise InputError(f"--input {name}: input '{name}' is also a column of --inputs {args.inputs}; give it once")
        drive[name] = sig
    if args.inputs:
        require_all(system, drive, f"--inputs {args.inputs}")
    return drive


def _final_lines(sol: Solution, variables: list[str] | None) -> list[str]:
    """The ``final NAME = VALUE`` lines: the ``--vars``, or all states then all outputs, at most
    :data:`MAX_PRINTED` of them, with a line naming what is left out."""
    names = variables or [*sol.x_names, *sol.y_names]
    shown = names if variables else names[:MAX_PRINTED]
    lines = [f"  final {name} = {sol[name][-1]:.10g}" for name in shown]
    left = len(names) - len(shown)
    if left:
        lines.append(f"  ({left} more final values not printed, of {len(sol.x_names)} states and {len(sol.y_names)} "
                     "outputs: choose them with --vars, or write them all with --out FILE.csv)")
    return lines


def run(args: argparse.Namespace) -> int:
    """``symdae simulate``: integrate, optionally write CSV/NPZ, a plot and a JSON summary."""
    if args.out:
        check_output_file(args.out, "--out", SAVE_SUFFIXES)
    if args.plot or args.plot_steps:
        import symdae.plotting as plotting  # matplotlib only when a plot is asked for

        for option, path in (("--plot", args.plot), ("--plot-steps", args.plot_steps)):
            if path:
                check_output_file(path, option, plotting.PLOT_SUFFIXES)
        if args.plot_steps and args.rtol is None:
            raise MethodError("--plot-steps needs --rtol (an adaptive run); a fixed-step run has one step size")
    system = load_model(args)
    variables = _variables(args.vars, system)
    drive = _drive(args, system)
    split = args.split
    if args.update_every is not None:
        if split not in ("dominant", "relinearised"):
            raise SplitError(f"--update-every applies to --split dominant or relinearised, not to {split or 'the default'}")
        split = make_split(system, split, update_every=args.update_every)
    with ProgressBar(args.quiet) as progress:
        sol = simulate(system, method=args.method, step=args.step, until=args.until, split=split,
                       backend=args.backend, every=args.every, progress=progress, stiff_param=args.stiff_param,
                       force=args.force, rtol=args.rtol, atol=args.atol, h0=args.h0, h_max=args.h_max,
                       output_step=args.output_step, max_steps=args.max_steps, inputs=drive, estimate=args.estimate)
    if args.out:
        sol.save(args.out, variables)
    if args.plot:
        plotting.plot_solution(sol, args.plot, variables)
    if args.plot_steps:
        plotting.plot_steps(sol, args.plot_steps)
    if args.json:
        print(json.dumps(sol.summary(), indent=2))
        return 0
    st = sol.stats
    chosen = ", the analysis's choice" if sol.split_reason.startswith(CHOSEN_BY_ANALYSIS) else ""
    if sol.tolerance is None:
        how = f"h = {sol.step:g}"
    else:
        atol = sol.tolerance["atol"]
        how = f"rtol = {sol.tolerance['rtol']:g}, atol = {f'{atol:g}' if isinstance(atol, float) else 'per state'}"
    print(f"{system.name}: {sol.method_label} (split {sol.split}{chosen}, backend {sol.backend}), {how}, "
          f"t = {sol.t[0]:g} .. {sol.t[-1]:g}")
    steps = (f"{st.steps} steps" if sol.tolerance is None
             else f"{st.steps} steps ({st.rejected_steps} rejected), h = {st.h_min:.3g} .. {st.h_max_used:.3g}")
    print(f"  {steps}, {st.stages} stages, {st.newton_iterations} Newton iterations "
          f"({st.newton_iterations / max(st.stages, 1):.2f} per stage), {st.f_evaluations} f and {st.g_evaluations} g evaluations")
    if sol.predicted_error is not None:
        print(f"  predicted error (the analysis's trial of the split, steps h, h/2, h/4): {sol.predicted_error:.2e} "
              "(relative RMS, Definition A.3.5, mean over the states)")
    if st.error_estimate:
        rel = sol.relative_error_estimate()
        worst = max(rel, key=rel.get)
        print(f"  local error indicator (sum of the local error estimates relative to max|x|, not a bound on the "
              f"global error): {rel[worst]:.2e} at {worst} (order-{st.error_estimate_order} estimate)")
    print(f"  integration wall time {st.wall_s:.3f} s ({1e6 * st.wall_s / max(st.steps, 1):.2f} us/step), set-up {st.setup_s:.3f} s")
    print("\n".join(_final_lines(sol, variables)))
    if args.out:
        print(f"  wrote {args.out}")
    for path in (args.plot, args.plot_steps):
        if path:
            print(f"  wrote {path}")
    return 0
