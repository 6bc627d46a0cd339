"""``simulate``: the one entry point both backends share.

It validates the request, chooses the split, computes the method's coefficients once,
solves consistent initial outputs, and hands an immutable
:class:`~symdae.runtime.plan.Plan` to the backend.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from symdae.analysis.split import Split, make_split
from symdae.analysis.structure import newton_outputs, reduced_jacobian, structure_of
from symdae.codegen.build import build_library, has_compiler
from symdae.errors import MethodError, SolverError, SymdaeError
from symdae.methods import Method, get_method
from symdae.methods.registry import requested_name
from symdae.model.system import System
from symdae.runtime import compiled, reference
from symdae.runtime.limits import check_run_size
from symdae.runtime.plan import Plan, Segment, solver_error
from symdae.solution import Solution, Stats

log = logging.getLogger(__name__)

BACKENDS = ("compiled", "python")
#: A state whose magnitude exceeds this (relative to 1 + max|x0|) counts as diverged.
BLOWUP_FACTOR = 1e8


def newton_tolerance(h: float, order: int) -> float:
    """Default stopping tolerance of the stage Newton iterations.

    Theorems 2.2.3/2.2.10 and Lemmas 2.4.2/2.4.4 of the thesis need the algebraic
    equations solved to the local error of the method, ``O(h^(p+1))``.  We use
    ``0.01 h^(p+1)`` (relative), clamped to ``[1e-12, 1e-6]``: below 1e-12 round-off
    dominates (the rotor's loop has cond(I - g_y) ~ 4e3), above 1e-6 the method's accuracy would be spoiled for no gain.
    """
    return float(min(1e-6, max(1e-12, 0.01 * h ** (order + 1))))


def resolve_split(system: System, method: Method, split: str | Split | np.ndarray | None, stiff_param: str | None = None) -> Split:
    """The split a method uses: ``S = 0`` for classical methods, else the requested one.

    The default stays ``declared``: ``auto`` runs the stability analysis of
    :mod:`symdae.analysis.report` (about 1-2 s on the rotor), too slow for every run.
    """
    if not method.exponential:
        if split not in (None, "none"):
            log.warning("method %s is not exponential: split %r ignored, S = 0", method.name, getattr(split, "name", split))
        return make_split(system, "none")
    options = {"method": method.name} | ({"stiff_param": stiff_param} if stiff_param else {})
    return make_split(system, "declared" if split is None else split, **options)


def make_plan(
    system: System,
    method: str | Method = "heerk4",
    step: float = 1e-3,
    until: float = 10.0,
    split: str | Split | np.ndarray | None = None,
    every: int = 1,
    newton_tol: float | None = None,
    newton_max_iter: int = 20,
    stiff_param: str | None = None,
    t0: float | None = None,
    x0: np.ndarray | None = None,
    force: bool = False,
) -> Plan:
    """Validate a run request and compute everything the backends need.

    The run ends exactly at ``until``: when ``until - t0`` is not a whole number of steps
    (to a relative 1e-9), the last step is shortened to reach it, with the method's
    coefficients computed once more for that step.  ``t0``/``x0`` (default: the model's)
    restart a run from another point; the consistent outputs are solved there.
    """
    m = method if isinstance(method, Method) else get_method(method)
    h = _positive(step, "step")
    t_start, x_start = _start(system, t0, x0)
    if not math.isfinite(until) or until <= t_start:
        raise MethodError(f"end time --until {until} must be finite and after the start time t0 = {t_start:g}")
    span = until - t_start
    n_full = round(span / h)
    if n_full < 1 or abs(n_full * h - span) > 1e-9 * span:
        n_full = math.floor(span / h)
        h_last = span - n_full * h
        log.info("(until - t0) / step is not an integer: %d steps of %g and a last step of %.6g to end at t = %.12g",
                 n_full, h, h_last, until)
    else:
        h_last = 0.0
    if int(every) < 1:
        raise MethodError(f"every must be a positive integer, got {every}")
    check_run_size(n_full + (1 if h_last else 0), int(every), system.n_x, system.n_y, force)
    if newton_max_iter < 1:
        raise MethodError(f"newton_max_iter must be >= 1, got {newton_max_iter}")
    sp = resolve_split(system, m, split, stiff_param)
    S = sp.constant_S
    segments = tuple(Segment(hk, nk, m.coefficients(hk * S)) for hk, nk in ((h, n_full), (h_last, 1)) if nk and hk)
    y0 = newton_outputs(system, t_start, x_start)
    return Plan(
        system=system,
        method=m,
        split=sp,
        segments=segments,
        structure=structure_of(system),
        t0=t_start,
        t_end=float(until) if h_last else t_start + n_full * h,
        x0=x_start,
        y0=y0,
        newton_tol=newton_tolerance(h, m.order) if newton_tol is None else _positive(newton_tol, "newton_tol"),
        newton_max_iter=int(newton_max_iter),
        blowup=BLOWUP_FACTOR * (1.0 + float(np.max(np.abs(x_start), initial=0.0))),
        blowup_y=BLOWUP_FACTOR * (1.0 + float(np.max(np.abs(y0), initial=0.0))),
        every=int(every),
        h_max_hint=_h_max_hint(sp),
    )


def _start(system: System, t0: float | None, x0: np.ndarray | None) -> tuple[float, np.ndarray]:
    """The run's start ``(t0, x0)``: the model's, or validated user values (a restart)."""
    t = system.t0 if t0 is None else float(t0)
    if not math.isfinite(t):
        raise MethodError(f"start time t0 must be finite, got {t0!r}")
    if x0 is None:
        return t, system.x0
    x = np.array(x0, dtype=float)
    if x.shape != (system.n_x,):
        raise MethodError(f"x0 has shape {x.shape}; the model {system.name} has {system.n_x} states ({', '.join(system.x_names)})")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise MethodError(f"x0 is not finite at state '{system.x_names[bad[0]]}' ({x[bad[0]]})")
    return t, x


def _h_max_hint(split: Split) -> float | None:
    """The predicted stable step when the split came from the analysis (``auto``), else None."""
    h = getattr(split, "h_max", None)
    return float(h) if h else None


def _with_prediction(plan: Plan, exc: SolverError) -> SolverError:
    """Re-issue a run failure with the predicted stable step in its suggestion.

    The prediction is the linear stability bound of the method on the frozen Jacobian at
    ``(t0, x0)`` with the run's split (:func:`symdae.analysis.report.predict_h_max`);
    it is computed only when a run has failed, so successful runs pay nothing.
    """
    if exc.info is None:
        return exc
    if plan.h_max_hint is None:
        try:
            J = reduced_jacobian(plan.system, plan.t0, plan.x0, plan.y0)
            from symdae.analysis.report import predict_h_max  # the analysis imports simulate

            h_max, _ = predict_h_max(plan.method, np.asarray(plan.split.S), [J])
        except (SymdaeError, np.linalg.LinAlgError, ValueError) as err:
            log.debug("no stability prediction for the failure message: %s", err)
            return exc
        if not np.isfinite(h_max) or h_max <= 0:
            return exc
        plan = replace(plan, h_max_hint=float(h_max))
    return solver_error(plan, exc.info)


def simulate(
    system: System,
    method: str | Method = "heerk4",
    step: float = 1e-3,
    until: float = 10.0,
    split: str | Split | np.ndarray | None = None,
    backend: str = "compiled",
    every: int = 1,
    newton_tol: float | None = None,
    newton_max_iter: int = 20,
    progress: Callable[[int, int], None] | None = None,
    stiff_param: str | None = None,
    t0: float | None = None,
    x0: np.ndarray | None = None,
    start: Solution | None = None,
    force: bool = False,
) -> Solution:
    """Integrate a system with a fixed-step half-explicit (exponential) RK method.

    Parameters
    ----------
    system
        The coupled system (from :func:`symdae.load`).
    method
        Method name (``herk1..4``, ``heerk1..4`` or an alias; see the README table).
    step
        Fixed step size h.
    until
        End time; the grid is ``t0 + k h``, and the last step is shortened to end exactly
        at ``until`` when ``until - t0`` is not a multiple of ``step``.
    split
        Stiffness split for exponential methods: a strategy name (``declared``, ``none``,
        ``structural``, ``column``, ``block``, ``full``, ``auto``; see
        :mod:`symdae.analysis.split`), a :class:`Split` or a matrix; default ``declared``.
        Classical methods always use ``S = 0``.
    backend
        ``"compiled"`` (default: generated C, built once and cached under
        ``generated/``; falls back to ``"python"`` with a warning when no C compiler
        exists) or ``"python"`` (the NumPy reference).
    every
        Store every ``every``-th grid point (and the last).
    newton_tol, newton_max_iter
        Stage Newton stopping rule (default tolerance: :func:`newton_tolerance`).
    progress
        Called as ``progress(steps_done, steps_total)`` during the run.
    stiff_param
        Stiffness parameter of the ``column`` split (and of ``auto``'s column candidate).
    t0, x0
        Start time and state (default: the model's ``t0`` and initial values); the
        consistent outputs are solved there.
    start
        Restart from the end of a previous :class:`Solution` of the same model: its last
        time and state become ``t0`` and ``x0`` (give either ``start`` or ``t0``/``x0``).
    force
        Run even above the size limits of :mod:`symdae.runtime.limits` (steps, stored output).

    Returns
    -------
    Solution

    Raises
    ------
    SolverError
        Divergence or Newton failure (step, time and worst variable in ``.info``).
    MethodError, SplitError
        Bad settings (:class:`~symdae.errors.LimitError`, a ``MethodError``: a run above the size limits).
    """
    if backend not in BACKENDS:
        raise SymdaeError(f"unknown backend '{backend}' (choose from: {', '.join(BACKENDS)})")
    if start is not None:
        if t0 is not None or x0 is not None:
            raise MethodError("give either start (a previous Solution) or t0/x0, not both")
        if tuple(start.x_names) != system.x_names:
            raise MethodError(f"start: the solution's states ({', '.join(start.x_names)}) are not those of model {system.name}")
        t0, x0 = float(start.t[-1]), start.x[-1]
    t_setup = time.perf_counter()
    plan = make_plan(system, method, step, until, split, every, newton_tol, newton_max_iter, stiff_param, t0, x0, force)
    if backend == "compiled" and not has_compiler():
        log.warning("no C compiler found (set CC or install gcc): using the python reference backend")
        backend = "python"
    try:
        if backend == "compiled":
            build = build_library(system, plan.structure)
            setup = time.perf_counter() - t_setup
            raw = compiled.run(plan, progress, build)
        else:
            setup = time.perf_counter() - t_setup
            raw = reference.run(plan, progress)
    except SolverError as exc:
        raise _with_prediction(plan, exc) from None
    s = plan.method.stage_count
    stats = Stats(
        steps=plan.n_steps,
        stages=plan.n_steps * s,
        newton_iterations=raw.newton_iterations,
        jacobian_evaluations=raw.jacobian_evaluations,
        f_evaluations=raw.f_evaluations,
        g_evaluations=raw.g_evaluations,
        wall_s=raw.wall_s,
        setup_s=setup,
    )
    log.info("%s: %d steps of %s in %.3f s", system.name, plan.n_steps, plan.method.name, raw.wall_s)
    return Solution(
        t=raw.t,
        x=raw.x,
        y=raw.y,
        x_names=system.x_names,
        y_names=system.y_names,
        stats=stats,
        method=requested_name(method),
        step=plan.h,
        split=plan.split.name,
        backend=backend,
        parameters=dict(system.parameters),
        tableau=plan.method.name,
    )


def _positive(v: float, what: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise MethodError(f"{what} must be a number, got {v!r}") from None
    if not math.isfinite(f) or f <= 0:
        raise MethodError(f"{what} must be positive and finite, got {v!r}")
    return f
