"""The command line of every subcommand: argument types and options, nothing else.

Building the parser imports only this module, :mod:`argparse` and the light
:mod:`symdae.runtime.limits` (for the limits the help texts quote), so that
``symdae --help`` and ``symdae <command> --help`` start fast.  Each subcommand records
the function that runs it as ``"module:function"`` (``args.run``, the dispatch table);
:func:`symdae.cli.main` imports that module only when the command runs.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from symdae.runtime.limits import DEFAULT_MAX_STEPS, MAX_STEPS, MAX_STORED_BYTES


# ---------------------------------------------------------------------------------- argument types
def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be positive and finite, got '{text}'")
    return v


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got '{text}'")
    return v


def nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f"must be non-negative and finite, got '{text}'")
    return v


def positive_int(text: str) -> int:
    """A count >= 1, also written as an integral float (``--every 1e3``)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v) or v < 1 or v != int(v):
        raise argparse.ArgumentTypeError(f"must be a positive integer, got '{text}'")
    return int(v)


def add_model_args(p: argparse.ArgumentParser) -> None:
    """The model file and its ``--set`` overrides (every subcommand)."""
    p.add_argument("model", help="model file (.toml or .py)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable), e.g. --set Ks=3e5")


# ---------------------------------------------------------------------------------- subcommands
def check(sub: argparse._SubParsersAction) -> None:
    """Add the ``check`` subcommand."""
    p = sub.add_parser("check", help="structure: sizes, connections, algebraic loops, index 1, y0, eigenvalues",
                       description="Load a model and print its structure: submodels, dimensions, connections, algebraic loops, "
                       "the index-1 verdict with cond(I - dg/dy), consistent y0 and the eigenvalues of the linearised reduced system.")
    add_model_args(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--eigs", type=int, default=8, help="how many eigenvalues to print in text mode (default 8)")
    p.set_defaults(run="symdae.cli.check:run")


def simulate(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser("simulate", help="integrate with a half-explicit (exponential) RK method, fixed steps or --rtol",
                       description="Integrate a model with a HERK/HEERK method, with a fixed step (--step) or steps chosen "
                       "by the error control (--rtol), and report the work done and the estimated error. "
                       "Methods: herk1..herk4 (classical), heerk1..heerk4 (exponential; use the split's S).")
    add_model_args(p)
    p.add_argument("--method", default="heerk4", help="integration method (default heerk4); see docs/methods-and-error-control.md for the table")
    p.add_argument("--step", type=positive_float, default=None, help="fixed step size h (default 1e-3 without --rtol)")
    p.add_argument("--until", type=finite_float, default=10.0, help="end time (default 10)")
    _adaptive_args(p)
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
    _estimate_arg(p)
    p.set_defaults(run="symdae.cli.simulate:run")


def _estimate_arg(p: argparse.ArgumentParser) -> None:
    """``--no-estimate`` (``simulate`` and ``sweep``)."""
    p.add_argument("--no-estimate", dest="estimate", action="store_false",
                   help="fixed steps: no local error estimate (heerk4: one f evaluation less per step)")


def _adaptive_args(p: argparse.ArgumentParser) -> None:
    """The options of adaptive runs (``simulate`` and ``sweep``)."""
    p.add_argument("--rtol", type=positive_float, default=None,
                   help="adaptive steps: relative tolerance of the local error estimate (weighted RMS norm over the states), "
                   "0 < rtol < 1")
    p.add_argument("--atol", type=nonnegative_float, default=None, help="adaptive steps: absolute tolerance (default 1e-3 rtol)")
    p.add_argument("--h0", type=positive_float, default=None, help="adaptive steps: first step (default automatic)")
    p.add_argument("--h-max", type=positive_float, default=None, help="adaptive steps: largest step (default the whole span)")
    p.add_argument("--output-step", type=positive_float, default=None, metavar="DT",
                   help="adaptive steps: store the solution at t0 + k DT (steps end exactly there); default: every accepted step")
    p.add_argument("--max-steps", type=positive_int, default=DEFAULT_MAX_STEPS,
                   help=f"adaptive steps: most attempted steps (default {DEFAULT_MAX_STEPS:.0e})")


def _method_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--method", default="heerk4", help="integration method (default heerk4)")
    p.add_argument("--step", type=positive_float, default=1e-3, help="fixed step size h (default 1e-3)")
    p.add_argument("--split", default=None, help="stiffness split for exponential methods (compile: default the analysis's "
                   "choice, as simulate; export: the same default and every split simulate runs, those that follow the solution up "
                   "to 64 states; a constant split other than declared fixes the parameters its S depends on; an unstable baked "
                   "step is refused)")


def compile(sub: argparse._SubParsersAction) -> None:  # noqa: A001 (the subcommand's name)
    """Add the ``compile`` subcommand."""
    p = sub.add_parser("compile", help="generate C for f, g, dg/dy and build the stepper library (cached)",
                       description="Generate C (CasADi) for the model functions, compile them with the C stepper into "
                       "generated/<model>-<hash>/ (reused when nothing changed). Compiler: $CC or cc.")
    add_model_args(p)
    _method_args(p)
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--force", action="store_true", help="compile even a model whose generated functions are above the "
                   "size limit (symdae.codegen.limits: about ten minutes of compiling)")
    p.set_defaults(run="symdae.cli.compile:run_compile")


def export(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` subcommand."""
    p = sub.add_parser("export", help="write a self-contained C bundle (model, stepper, baked coefficients, main.c, Makefile)",
                       description="Write a C bundle that builds with 'make' using only a C compiler and libm.")
    add_model_args(p)
    _method_args(p)
    p.add_argument("-o", "--output", required=True, help="output folder (created if missing); with --fmu the file NAME.fmu "
                   "(NAME: a C identifier, the FMU's model identifier)")
    p.add_argument("--fmu", action="store_true", help="write an FMI 2.0 Co-Simulation FMU (modelDescription.xml, sources/, "
                   "binaries/linux64/NAME.so) instead of a C bundle")
    p.add_argument("--until", type=finite_float, default=10.0, help="default end time of the example main.c, or the FMU's "
                   "default experiment (default 10)")
    p.set_defaults(run="symdae.cli.compile:run_export")


def analyze(sub: argparse._SubParsersAction) -> None:
    """Add the ``analyze`` subcommand."""
    p = sub.add_parser("analyze", help="stiffness analysis: candidate splits S, predicted stable steps, where the stiffness hides",
                       description="Build every split strategy (none, declared, structural, column, block, full, dominant, "
                       "relinearised), report the "
                       "largest eigenvalue moduli of S, J and J - S, block structure, and the predicted largest stable step "
                       "of the method (a linear-stability bound: spectral radius of the amplification matrix vs the exact flow, "
                       "worst case over J sampled along a short preliminary run) with an accuracy hint h_acc (one-step error "
                       "on the frozen linearisation <= 1e-3 per period of the fastest mode of J; forcing frequencies are not "
                       "in J: h <= kappa / w) and its stiff leak along the samples; recommend one for the method at --step (what "
                       "simulate uses by default and with --split auto: stable at the step, leaving no stiffness explicit, "
                       "cheapest) and warn about stiff modes the declared split does not capture.")
    add_model_args(p)
    p.add_argument("--method", default="heerk4", help="integration method whose stability is predicted (default heerk4)")
    p.add_argument("--step", type=positive_float, default=1e-3,
                   help="the step the recommendation is for (default 1e-3, the default of simulate)")
    p.add_argument("--stiff-param", default=None, metavar="NAME", help="stiffness parameter for the column split, e.g. Ks")
    p.add_argument("--samples", type=positive_int, default=5, help="number of Jacobian samples along the preliminary run (default 5)")
    p.add_argument("--preliminary", type=positive_float, default=1.0, help="length of the preliminary run (default 1)")
    p.add_argument("--horizon", type=positive_float, default=10.0, help="run length the prediction is for (default 10)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="DIR", help="write spectra, rho(R(h)) and stability-region plots to DIR (created if missing)")
    p.set_defaults(run="symdae.cli.analyze:run")


def sweep(sub: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` subcommand."""
    p = sub.add_parser("sweep", help="parameter study: many runs over a grid or Monte-Carlo samples (Dask)",
                       description="Run a model for every parameter set of a grid (--grid, cartesian product) or of "
                       "Monte-Carlo samples (--samples with --dist), in this process, on a local Dask cluster "
                       "(--workers) or on a running one (--scheduler). Failed runs are rows with their status. "
                       "--out DIR gets study.json, one file per finished chunk, results.zarr (xarray Dataset), "
                       "summary.csv and summary.parquet; --resume continues an interrupted study.")
    add_model_args(p)
    p.add_argument("--grid", action="append", default=[], metavar="NAME=VALUES",
                   help="a grid axis (repeatable): NAME=START:STOP:log|lin:COUNT or NAME=V1,V2,...")
    p.add_argument("--samples", type=positive_int, default=None, metavar="N", help="number of Monte-Carlo runs")
    p.add_argument("--dist", action="append", default=[], metavar="NAME=KIND:A:B",
                   help="a Monte-Carlo distribution (repeatable): uniform:LOW:HIGH, loguniform:LOW:HIGH, normal:MEAN:STD")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte-Carlo samples (default 0)")
    p.add_argument("--method", default="heerk4", help="integration method (default heerk4)")
    p.add_argument("--step", type=positive_float, default=None, help="fixed step size h (default 1e-3 without --rtol)")
    p.add_argument("--until", type=finite_float, default=10.0, help="end time (default 10)")
    _adaptive_args(p)
    _estimate_arg(p)
    p.add_argument("--split", default=None,
                   help="split strategy name (default: the analysis's choice, made once for the base parameter "
                   "values and used for every run; 'declared' runs no analysis)")
    p.add_argument("--every", type=positive_int, default=1, help="store every k-th grid point (default 1)")
    p.add_argument("--backend", default="compiled", choices=["compiled", "python"], help="compiled (default) or python")
    p.add_argument("--reduce", default=None, choices=["final", "minmax"],
                   help="keep only the final values or the min/max per variable (default: whole trajectories; "
                   "with --rtol they need --output-step)")
    p.add_argument("--times", default=None, metavar="T1,T2,...", help="keep only the values at these times")
    p.add_argument("--workers", type=positive_int, default=None, metavar="N",
                   help="start a local Dask cluster of N worker processes (default: run in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use a running Dask scheduler, e.g. tcp://host:8786 (workers need the model file at the same path)")
    p.add_argument("--chunk-size", type=positive_int, default=None, metavar="K",
                   help="runs per task (default: from a pilot run, about 1.5 s per task)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--resume", action="store_true", help="continue the study in --out, computing only unfinished chunks")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run="symdae.cli.sweep:run")


#: The subcommands in the order ``symdae --help`` lists them (each adds its parser).
COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (check, simulate, compile, export, analyze, sweep)
