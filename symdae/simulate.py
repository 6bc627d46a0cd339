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

from symdae.analysis.split import Split, fbar_function, make_split
from symdae.analysis.structure import newton_outputs, output_structure
from symdae.codegen.build import build_library, has_compiler
from symdae.errors import MethodError, SolverError, SymdaeError
from symdae.methods import Method, get_method
from symdae.methods.registry import requested_name
from symdae.model.system import System
from symdae.runtime.limits import check_run_size
from symdae.runtime.plan import Plan, solver_error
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
    force: bool = False,
) -> Plan:
    """Validate a run request and compute everything the backends need."""
    m = method if isinstance(method, Method) else get_method(method)
    h = _positive(step, "step")
    t0 = system.t0
    if not math.isfinite(until) or until <= t0:
        raise MethodError(f"end time --until {until} must be finite and after the start time t0 = {t0:g}")
    span = until - t0
    n_steps = round(span / h)
    if n_steps < 1 or abs(n_steps * h - span) > 1e-9 * span:
        n_steps = max(1, math.ceil(span / h - 1e-9))
        log.warning("(until - t0) / step is not an integer: running %d steps, ending at t = %.12g", n_steps, t0 + n_steps * h)
    if int(every) < 1:
        raise MethodError(f"every must be a positive integer, got {every}")
    check_run_size(n_steps, int(every), system.n_x, system.n_y, force)
    if newton_max_iter < 1:
        raise MethodError(f"newton_max_iter must be >= 1, got {newton_max_iter}")
    sp = resolve_split(system, m, split, stiff_param)
    hS = h * sp.S
    coeffs = m.coefficients(hS)
    x0 = system.x0
    y0 = newton_outputs(system, t0, x0)
    blowup = BLOWUP_FACTOR * (1.0 + float(np.max(np.abs(x0), initial=0.0)))
    return Plan(
        system=system,
        method=m,
        split=sp,
        coefficients=coeffs,
        structure=output_structure(system),
        fbar=fbar_function(system, sp),
        h=h,
        n_steps=int(n_steps),
        t0=t0,
        x0=x0,
        y0=y0,
        newton_tol=newton_tolerance(h, m.order) if newton_tol is None else _positive(newton_tol, "newton_tol"),
        newton_max_iter=int(newton_max_iter),
        blowup=blowup,
        every=int(every),
        h_max_hint=_h_max_hint(sp),
    )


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
            J = plan.system.reduced_jacobian(plan.t0, plan.x0, plan.y0)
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
        End time; the grid is ``t0 + k h``.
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
    t_setup = time.perf_counter()
    plan = make_plan(system, method, step, until, split, every, newton_tol, newton_max_iter, stiff_param, force)
    if backend == "compiled" and not has_compiler():
        log.warning("no C compiler found (set CC or install gcc): using the python reference backend")
        backend = "python"
    try:
        if backend == "compiled":
            from symdae.runtime import compiled

            build = build_library(system, plan.structure)
            setup = time.perf_counter() - t_setup
            raw = compiled.run(plan, progress, build)
        else:
            from symdae.runtime import reference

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
