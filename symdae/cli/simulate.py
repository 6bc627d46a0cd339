"""``symdae simulate``: integrate, write CSV/NPZ, plot, JSON summary."""

from __future__ import annotations

import argparse
import json

from symdae.cli.common import (
    ProgressBar,
    add_model_args,
    finite_float,
    load_model,
    nonnegative_float,
    positive_float,
    positive_int,
)
from symdae.analysis.choice import CHOSEN_BY_ANALYSIS
from symdae.errors import InputError, MethodError, SplitError, UnknownVariableError
from symdae.fileio import check_output_file
from symdae.model.system import System
from symdae.runtime.inputs import parse_input_options, read_inputs_csv, require_all
from symdae.runtime.limits import MAX_STEPS, MAX_STORED_BYTES
from symdae.runtime.plan import DEFAULT_MAX_STEPS
from symdae.solution import SAVE_SUFFIXES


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


def run(args: argparse.Namespace) -> int:
    """``symdae simulate``: integrate, optionally write CSV/NPZ, a plot and a JSON summary."""
    from symdae.simulate import simulate
    from symdae.splits import make_split

    if args.out:
        check_output_file(args.out, "--out", SAVE_SUFFIXES)
    if args.plot or args.plot_steps:
        from symdae import plotting  # matplotlib only when a plot is asked for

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
                       output_step=args.output_step, max_steps=args.max_steps, inputs=drive)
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
    how = (f"h = {sol.step:g}" if sol.tolerance is None
           else f"rtol = {args.rtol:g}, atol = {sol.tolerance['atol'] if isinstance(sol.tolerance['atol'], float) else 'per state'}")
    print(f"{system.name}: {sol.method_label} (split {sol.split}{chosen}, backend {sol.backend}), {how}, "
          f"t = {sol.t[0]:g} .. {sol.t[-1]:g}")
    steps = (f"{st.steps} steps" if sol.tolerance is None
             else f"{st.steps} steps ({st.rejected_steps} rejected), h = {st.h_min:.3g} .. {st.h_max_used:.3g}")
    print(f"  {steps}, {st.stages} stages, {st.newton_iterations} Newton iterations "
          f"({st.newton_iterations / max(st.stages, 1):.2f} per stage), {st.f_evaluations} f and {st.g_evaluations} g evaluations")
    if st.error_estimate:
        rel = sol.relative_error_estimate()
        worst = max(rel, key=rel.get)
        print(f"  estimated error (sum of local error estimates, relative to max|x|): {rel[worst]:.2e} at {worst} "
              f"(order-{st.error_estimate_order} estimate)")
    print(f"  integration wall time {st.wall_s:.3f} s ({1e6 * st.wall_s / max(st.steps, 1):.2f} us/step), set-up {st.setup_s:.3f} s")
    for name in (variables or system.x_names[:6]):
        print(f"  final {name} = {sol[name][-1]:.10g}")
    if args.out:
        print(f"  wrote {args.out}")
    for path in (args.plot, args.plot_steps):
        if path:
            print(f"  wrote {path}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help="integrate with a half-explicit (exponential) RK method, fixed steps or --rtol",
                       description="Integrate a model with a HERK/HEERK method, with a fixed step (--step) or steps chosen "
                       "by the error control (--rtol), and report the work done and the estimated error. "
                       "Methods: herk1..herk4 (classical), heerk1..heerk4 (exponential; use the split's S).")
    add_model_args(p)
    p.add_argument("--method", default="heerk4", help="integration method (default heerk4); see README for the table")
    p.add_argument("--step", type=positive_float, default=None, help="fixed step size h (default 1e-3 without --rtol)")
    p.add_argument("--until", type=finite_float, default=10.0, help="end time (default 10)")
    p.add_argument("--rtol", type=positive_float, default=None,
                   help="adaptive steps: relative tolerance of the local error estimate (weighted RMS norm over the states)")
    p.add_argument("--atol", type=nonnegative_float, default=None, help="adaptive steps: absolute tolerance (default 1e-3 rtol)")
    p.add_argument("--h0", type=positive_float, default=None, help="adaptive steps: first step (default automatic)")
    p.add_argument("--h-max", type=positive_float, default=None, help="adaptive steps: largest step (default the whole span)")
    p.add_argument("--output-step", type=positive_float, default=None, metavar="DT",
                   help="adaptive steps: store the solution at t0 + k DT (steps end exactly there); default: every accepted step")
    p.add_argument("--max-steps", type=positive_int, default=DEFAULT_MAX_STEPS,
                   help=f"adaptive steps: most attempted steps (default {DEFAULT_MAX_STEPS:.0e})")
    p.add_argument("--split", default=None,
                   help="stiffness split for exponential methods. Default (or auto): the split 'symdae analyze' recommends "
                   "for the model, method and step (computed once, cached under generated/splits/). Constant: declared, "
                   "none, structural, column, block, full. Following the solution (updated in the C time loop): dominant "
                   "(rank-r stiff part of J(t_n, x_n)), relinearised (S_n = J(t_n, x_n))")
    p.add_argument("--update-every", type=positive_int, default=None, metavar="K",
                   help="state-following splits: update S every K steps (default 1)")
    p.add_argument("--stiff-param", default=None, metavar="NAME", help="stiffness parameter of the column split, e.g. Ks")
    p.add_argument("--backend", default="compiled", choices=["compiled", "python"],
                   help="compiled (generated C, default; cached under generated/) or python (NumPy reference)")
    p.add_argument("--input", action="append", default=[], metavar="NAME=EXPR",
                   help="drive an external input with an expression of t (repeatable), e.g. --input 'F=sin(3*t)'; "
                   "inputs not driven hold their defaults")
    p.add_argument("--inputs", metavar="FILE.csv", help="drive external inputs from a CSV file: a time column (t or time) "
                   "and one column per input; linear interpolation, held outside the time range")
    p.add_argument("--every", type=positive_int, default=1, help="store every k-th grid point (default 1)")
    p.add_argument("--force", action="store_true",
                   help=f"run even above the limits of {MAX_STEPS:.0e} steps and {MAX_STORED_BYTES / 2**30:g} GiB "
                   "of stored output, of the available memory for the split's coefficients, and of the size of the "
                   "generated code")
    p.add_argument("--out", help="write t and the --vars (default: all states and outputs) to a .csv or .npz file "
                   "(its folder must exist)")
    p.add_argument("--plot", help="write a .png, .pdf or .svg plot of the --vars (default: the first 8 states), "
                   "one panel per group of similar scale")
    p.add_argument("--vars", help="comma-separated global names of states/outputs to print, write with --out and plot, "
                   "e.g. blades.phi1,blades.phi2")
    p.add_argument("--plot-steps", help="adaptive steps: write a .png, .pdf or .svg plot of the step size h(t)")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
