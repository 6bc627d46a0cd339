"""The run plan: everything a backend needs, computed once in Python (immutable).

Both backends (the NumPy reference in :mod:`symdae.runtime.reference` and the compiled C
stepper) take a :class:`Plan` and return the same :class:`RawResult`, so
:func:`symdae.simulate` is the one entry point they share.

Contract of a backend ``run(plan, progress) -> RawResult``:

* integrate the segments of ``plan.segments`` in order from ``(t0, x0, y0)``: each is
  ``n_steps`` fixed steps of size ``h`` with its own coefficients (the stage scheme of
  :mod:`symdae.methods.tableau`); a run whose span is not a multiple of the step has a
  second, one-step segment that ends exactly at ``plan.t_end``;
* at each stage compute the outputs block by block in ``plan.structure`` order: direct
  outputs by evaluating ``g``, loop blocks by a simplified Newton iteration (Jacobian
  ``I - dg_L/dy_L`` evaluated and LU-factorised once per stage at the warm start, the
  previous stage's outputs), on the equilibrated matrix (rows, then columns, scaled by
  powers of two; a pivot below 1e-14 is a singular matrix), stopping when every
  component meets ``|dy_k| <= newton_tol * (1 + |y_k|)``; a
  loop that is affine in its own outputs (``Block.affine``) is solved by one Newton step,
  which is exact for it (the compiled backend evaluates that step as one generated
  expression, the reference backend with LU; they agree to round-off);
* raise :class:`~symdae.errors.SolverError` with a :class:`~symdae.errors.FailureInfo`
  for Newton failure, a singular iteration matrix, a non-finite value where it first
  arises (kind ``nonfinite``: in the stage order, an output as it is evaluated, in a
  loop its row of ``dg/dy`` (first row, first entry) before its ``g``, then ``f`` of a
  state at a stage, the FSAL stage's ``f`` where the next step reuses it), or divergence
  (``max|x| > blowup`` or ``max|y| > blowup_y`` after a step, a non-finite state from
  overflow included), at the step where it happens;
* store every ``plan.every``-th grid point (and the last), at the times ``plan.times``;
* estimate the local error of every step as ``h sum_i D_i N_i`` (the method's embedded
  solution, :attr:`~symdae.methods.tableau.Method.embedded`; ``N_s`` the FSAL stage
  ``f(t_{n+1}, x_{n+1}, y_{n+1}) - S x_{n+1}``, which the next step reuses as its stage 0)
  and return its sum of magnitudes and its maximum per state;
* with ``plan.tolerance`` (an adaptive run) choose the steps instead: the controller and the
  step lattice of :mod:`symdae.runtime.controller` (``sd_evolve`` in sd_stepper.h), identical in both backends, storing
  the output times of the tolerance (or every accepted step) and every accepted step's size;
  a step ends at every stop of the tolerance (an input table's row), within a step the inputs
  follow the row interval of its middle (``plan.inputs.at(t, piece)``), and at a stop the
  outputs are solved again and stage 0 of the next step is evaluated anew.
* evaluate ``f`` and ``g`` with the external inputs ``u = plan.inputs.at(t)`` at each
  stage time ``t`` (:mod:`symdae.runtime.inputs`; in a fixed-step run the table holds the
  values at every stage time of the run, :func:`stage_times`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from symdae.errors import FailureInfo, FailureKind, MethodError, SolverError, option
from symdae.methods import Coefficients, Method, get_method
from symdae.model.system import System
from symdae.runtime.controller import CONTROLLER, Controller
from symdae.runtime.inputs import InputTable, SignalInputs, adaptive_inputs, constant_table, tabulate
from symdae.runtime.limits import DEFAULT_MAX_STEPS, MAX_STORED_BYTES, check_input_table, check_run_size
from symdae.splits.types import Split, SplitKind
from symdae.structure import Structure, loop_conditions, newton_outputs, structure_of


log = logging.getLogger(__name__)

#: A state (output) whose magnitude exceeds this, relative to 1 + max|x0| (max|y0|), counts as diverged.
BLOWUP_FACTOR = 1e8


#: The fixed step when neither a step nor a tolerance is given.
DEFAULT_STEP = 1e-3


@dataclass(frozen=True)
class RunOptions:
    """What a user asks of one run (validated on construction; immutable).

    A fixed-step run gives ``step`` (default :data:`DEFAULT_STEP`); an adaptive run gives
    ``rtol`` (in ``(0, 1)``; and optionally ``atol``, a number or one value per state, default
    ``1e-3 rtol``; ``h0``, the first step, default automatic; ``h_max``; ``output_step``,
    the spacing of the stored times, default every accepted step; ``max_steps``) and no
    ``step``.  ``t0``/``x0`` default to the model's; ``force`` lifts the size limits of
    :mod:`symdae.runtime.limits`; ``estimate=False`` runs fixed steps without the error
    estimate (the method without its embedded solution: no estimate stages, no indicator).
    """

    method: Method
    step: float | None
    until: float
    every: int = 1
    newton_tol: float | None = None
    newton_max_iter: int = 20
    t0: float | None = None
    x0: np.ndarray | None = None
    force: bool = False
    rtol: float | None = None
    atol: float | np.ndarray | None = None
    h0: float | None = None
    h_max: float | None = None
    output_step: float | None = None
    max_steps: int = DEFAULT_MAX_STEPS
    estimate: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", self.method if isinstance(self.method, Method) else get_method(self.method))
        self._check_tolerances()
        if not self.estimate:
            if self.rtol is not None:
                raise MethodError(f"an adaptive run ({option('rtol')}) is driven by the error estimate: it cannot run without it")
            object.__setattr__(self, "method", self.method.without_estimate)
        object.__setattr__(self, "step", _positive(DEFAULT_STEP if self.step is None else self.step, "step"))
        if self.newton_tol is not None:
            object.__setattr__(self, "newton_tol", _positive(self.newton_tol, "newton_tol"))
        try:
            every = float(self.every)
        except (TypeError, ValueError):
            raise MethodError(f"{option('every')} must be a positive integer, got {self.every!r}") from None
        if not every.is_integer() or every < 1:
            raise MethodError(f"{option('every')} must be a positive integer, got {self.every}")
        object.__setattr__(self, "every", int(every))
        if int(self.newton_max_iter) < 1:
            raise MethodError(f"{option('newton_max_iter')} must be >= 1, got {self.newton_max_iter}")

    @property
    def adaptive(self) -> bool:
        """True when the steps are chosen by the error control (``rtol`` given)."""
        return self.rtol is not None

    def _check_tolerances(self) -> None:
        if self.rtol is None:
            for name in ("atol", "h0", "h_max", "output_step"):
                if getattr(self, name) is not None:
                    raise MethodError(f"{option(name)} needs {option('rtol')} (an adaptive run)")
            return
        if self.step is not None:
            raise MethodError(f"give either {option('step')} (fixed steps) or {option('rtol')} (adaptive steps), not both")
        object.__setattr__(self, "rtol", _positive(self.rtol, "rtol"))
        if self.rtol >= 1.0:
            raise MethodError(f"{option('rtol', self.rtol)} must be below 1 (e.g. 1e-6 for about six correct digits): "
                              "it is the relative error allowed per step, and at 1 or more the error control accepts "
                              "errors as large as the solution itself")
        if self.atol is not None:
            atol = np.array(self.atol, dtype=float)
            if atol.ndim > 1 or not np.all(np.isfinite(atol)) or np.any(atol < 0):
                raise MethodError(f"{option('atol')} must be a non-negative finite number (or one per state), got {self.atol!r}")
            object.__setattr__(self, "atol", atol)
        for name in ("h0", "h_max", "output_step"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _positive(getattr(self, name), name))
        if self.h0 is not None and self.h_max is not None and self.h0 > self.h_max:
            raise MethodError(f"{option('h0', self.h0)} is larger than {option('h_max', self.h_max)}")
        if not self.method.embedded:
            raise MethodError(f"method {self.method.name} has no error estimate, so it cannot run with {option('rtol')}")
        if int(self.max_steps) < 1:
            raise MethodError(f"{option('max_steps')} must be >= 1, got {self.max_steps}")


@dataclass(frozen=True, eq=False)
class Segment:
    """``n_steps`` fixed steps of size ``h`` with the method's coefficients for ``hS``.

    :attr:`coefficients` (dense ``n x n`` matrices, the reference backend's) are formed on
    first use: the compiled backend forms only those of the blocks of ``S``, in C."""

    h: float
    n_steps: int
    method: Method = field(repr=False)
    S: np.ndarray = field(repr=False)

    @cached_property
    def coefficients(self) -> Coefficients:
        """The method's coefficient matrices for ``h S``."""
        return self.method.coefficients(self.h * self.S)


@dataclass(frozen=True)
class Tolerance:
    """The error control of an adaptive run (see ``sd_evolve`` in sd_stepper.h).

    Attributes
    ----------
    rtol : float
        Relative tolerance.
    atol : ndarray
        Absolute tolerance per state.
    h0 : float
        First step and origin of the step lattice ``h0 2^(k/8)``.
    h_max : float
        Largest step.
    grid : ndarray or None
        Stored times after ``t0`` (ascending, the last is ``t_end``); ``None``: every accepted step.
    max_steps : int
        Limit of attempted steps.
    order : int
        The power of ``h`` in the error estimate (:attr:`Method.estimate_order`).
    max_stored_bytes : float
        Limit of the stored output (``inf`` with ``force``; :mod:`symdae.runtime.limits`).
    controller : Controller
        The step-size controller (:mod:`symdae.runtime.controller`).
    stops : ndarray or None
        Times inside the run where a step must end (the rows of the input tables,
        :func:`~symdae.runtime.inputs.adaptive_inputs`); ``None``: none.
    """

    rtol: float
    atol: np.ndarray
    h0: float
    h_max: float
    grid: np.ndarray | None
    max_steps: int
    order: int
    max_stored_bytes: float
    controller: Controller = CONTROLLER
    stops: np.ndarray | None = None


@dataclass(frozen=True)
class Plan:
    """A fully specified run: fixed-step segments that end exactly at ``t_end``, or (with
    ``tolerance``) an adaptive run whose one segment holds the coefficients of the first step."""

    system: System
    method: Method
    split: Split
    segments: tuple[Segment, ...]
    structure: Structure
    t0: float
    t_end: float
    x0: np.ndarray
    newton_tol: float
    newton_max_iter: int
    blowup: float
    inputs: InputTable | SignalInputs
    every: int = 1
    h_max_hint: float | None = None
    tolerance: Tolerance | None = None
    #: Where :attr:`h_max_hint` holds (said with it in failure messages).
    h_max_basis: str = "linear stability of J sampled by the analysis"

    @property
    def system_at_start(self) -> System:
        """The system with its external inputs at their values at ``t0`` (the system itself without inputs)."""
        return self.system.with_inputs(self.inputs.at(self.t0)) if self.system.n_u else self.system

    @cached_property
    def y0(self) -> np.ndarray:
        """The consistent outputs at ``(t0, x0)`` and the inputs there
        (:func:`~symdae.structure.newton_outputs`; formed on first use: the compiled backend
        solves them in C, with the generated functions)."""
        return newton_outputs(self.system_at_start, self.t0, self.x0)

    @property
    def blowup_y(self) -> float:
        """The output divergence limit for :attr:`y0` (:func:`blowup_limit`)."""
        return blowup_limit(self.y0)

    @property
    def h(self) -> float:
        """The step size of the run (of its first segment; a final segment may be shorter)."""
        return self.segments[0].h

    @property
    def coefficients(self) -> Coefficients:
        """The coefficients for the step ``h``."""
        return self.segments[0].coefficients

    @property
    def n_steps(self) -> int:
        """Steps of all segments."""
        return sum(seg.n_steps for seg in self.segments)

    @property
    def grid_indices(self) -> np.ndarray:
        """Step indices whose results are stored."""
        idx = np.arange(0, self.n_steps + 1, self.every)
        return idx if idx[-1] == self.n_steps else np.append(idx, self.n_steps)

    @property
    def times(self) -> np.ndarray:
        """The stored times (at :attr:`grid_indices`): ``t_start + k h`` within a segment, as
        the backends compute them, and exactly ``t_end`` at the end."""
        idx = self.grid_indices
        out = np.full(len(idx), self.t0)
        first, t_start = 0, self.t0
        for seg in self.segments:
            sel = (idx > first) & (idx <= first + seg.n_steps)
            out[sel] = t_start + seg.h * (idx[sel] - first).astype(float)
            first, t_start = first + seg.n_steps, t_start + seg.n_steps * seg.h
        out[-1] = self.t_end
        return out


@dataclass(frozen=True)
class RawResult:
    """What a backend returns: stored grid, counters and the error estimate.

    ``error_sum``/``error_max``: the sum over the steps of the local error estimate's
    magnitude per state, and its largest magnitude.  ``step_t``/``step_h``: the end time
    and size of every accepted step of an adaptive run (``None`` for a fixed-step run, whose
    steps are ``plan.segments``); ``rejected``: the rejected steps of an adaptive run;
    ``x_absmax``: the largest ``|x|`` per state on the stored grid, where the backend kept it
    while storing (else ``None``).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    newton_iterations: int
    jacobian_evaluations: int
    f_evaluations: int
    g_evaluations: int
    wall_s: float
    error_sum: np.ndarray
    error_max: np.ndarray
    step_t: np.ndarray | None = None
    step_h: np.ndarray | None = None
    rejected: int = 0
    x_absmax: np.ndarray | None = None


def stiffness_advice(plan: Plan) -> str:
    """What besides a smaller step may hold the stiffness, for the run's method and split
    (a clause to follow "or"; empty when the split already follows the solution)."""
    split = plan.split
    if not plan.method.exponential:
        return f"an exponential method (heerk{plan.method.order}) with a split that holds the stiffness"
    if split.tracking is not None:
        if split.tracking.kind is SplitKind.DOMINANT:
            return (f"the split 'relinearised' (the dominant split tracks an invariant subspace of rank "
                    f"{split.tracking.rank}; where eigenvalues of J cross its spectral gap, as at the fold of a "
                    "relaxation oscillation, the tracked part no longer holds the stiffness)")
        return ""
    if not np.any(split.S):
        return f"a split that holds the stiffness (split '{split.name}' has S = 0: everything is explicit)"
    return (f"a split that follows the solution (dominant, relinearised): split '{split.name}' is constant, so "
            "stiffness that moves along the run stays explicit")


def suggestion(plan: Plan) -> str:
    """What to tell a user whose run diverged or whose iteration failed.

    A step below the predicted stable step (:attr:`Plan.h_max_hint`) only when the run's
    step is above it; otherwise the prediction (linear, on the Jacobians it was made for:
    :attr:`Plan.h_max_basis`) does not explain the failure, and what helps is a smaller
    step or, for the method and split of the run, :func:`stiffness_advice`.
    """
    h = plan.tolerance.h_max if plan.tolerance else plan.h
    step = "largest step" if plan.tolerance else "step"
    where = (f"the predicted stable step h_max = {plan.h_max_hint:.3g} of {plan.method.name} with split "
             f"'{plan.split.name}' ({plan.h_max_basis})") if plan.h_max_hint else ""
    if where and h > plan.h_max_hint:
        return f"reduce the {step} h = {h:.3g} below {where}; see 'symdae analyze'"
    advice = stiffness_advice(plan)
    fix = f"try a smaller {step} (e.g. h = {h / 4:.3g})" + (f" or {advice}" if advice else "") + "; see 'symdae analyze'"
    if where:
        return (f"the {step} h = {h:.3g} is below {where}, so that linear prediction does not explain the failure "
                f"(the Jacobian changes along the run, or the failure is not a linear instability): {fix}")
    return fix


def solver_error(plan: Plan, info: FailureInfo) -> SolverError:
    """The one message format for run failures, shared by both backends."""
    at = f"at step {info.step} (t = {info.time:.6g})"
    if info.kind is FailureKind.DIVERGENCE:
        what = "output" if info.variable in plan.system.y_index else "state"
        msg = f"the solution diverged {at}: {what} '{info.variable}' = {info.value:.3g}"
    elif info.kind is FailureKind.NONFINITE:
        where = (f"output '{info.variable}'" if info.variable in plan.system.y_index
                 else f"the right-hand side f of state '{info.variable}'")
        value = "NaN" if math.isnan(info.value) else f"{info.value:+g}"
        return SolverError(f"non-finite value ({value}) first in {where} {at}: its expression is not defined there (a "
                           "sqrt or log of a negative number, a division by zero, an overflow); check the expression and "
                           "the values it reads there or, if the solution overshoots into that region, try a smaller "
                           f"step (e.g. h = {plan.h / 4:.3g})", info)
    elif info.kind is FailureKind.SPLIT:
        msg = (f"the split '{plan.split.name}' could not be updated {at}: the reduced Jacobian is not finite or its "
               "dominant subspace degenerated")
    elif info.kind is FailureKind.STEP_SIZE:
        return SolverError(f"the step size underflowed (below 1e-14 max(|t|, |t_end - t0|)) {at}: the error of state "
                           f"'{info.variable}' (= {info.value:.6g}) cannot be controlled; the problem may be singular there, "
                           "or the tolerance too tight for double precision", info)
    elif info.kind is FailureKind.MAX_STEPS:
        advice = stiffness_advice(plan)
        return SolverError(f"more than {plan.tolerance.max_steps if plan.tolerance else 0} attempted steps {at}; "
                           f"raise {option('max_steps')} or loosen the tolerance" + (f", or use {advice}" if advice else ""),
                           info)
    elif info.kind is FailureKind.SINGULAR:
        k = plan.system.y_index[info.variable]
        loop = next(b for b in plan.structure.loops if k in b.indices)
        names = ", ".join(plan.system.y_names[i] for i in loop.indices)
        return SolverError(f"{plan.system.source}: I - dg/dy of the algebraic loop [{names}] is singular {at} (output "
                           f"'{info.variable}' = {info.value:.3g}): the system is not index 1 there, so a smaller step "
                           "cannot help; the algebraic equations of the loop do not determine its outputs there", info)
    else:
        msg = f"simplified Newton did not converge in {plan.newton_max_iter} iterations {at}, worst output '{info.variable}' = {info.value:.3g}"
    return SolverError(f"{msg}; {suggestion(plan)}", info)


def check_start(plan: Plan, y0: np.ndarray) -> None:
    """Refuse a start at which the system is not index 1 (the backends call it with the
    consistent outputs they solved): the equilibrated condition number of every loop's
    ``I - dg_L/dy_L`` at ``(t0, x0, y0)`` (:func:`~symdae.structure.loop_conditions`).

    Raises
    ------
    IndexError1
        Naming the singular loop and the file (a smaller step cannot cure it).
    """
    if plan.structure.loops:
        loop_conditions(plan.system_at_start, plan.t0, plan.x0, y0)


def blowup_limit(v0: np.ndarray) -> float:
    """A state (output) whose magnitude exceeds this after a step counts as diverged:
    :data:`BLOWUP_FACTOR` ``(1 + max|v0|)`` for the initial states (outputs) ``v0``."""
    return BLOWUP_FACTOR * (1.0 + float(np.max(np.abs(v0), initial=0.0)))


def newton_tolerance(h: float, order: int) -> float:
    """Default stopping tolerance of the stage Newton iterations.

    Theorems 2.2.3/2.2.10 and Lemmas 2.4.2/2.4.4 of the thesis need the algebraic
    equations solved to the local error of the method, ``O(h^(p+1))``.  We use
    ``0.01 h^(p+1)`` (relative), clamped to ``[1e-12, 1e-6]``: below 1e-12 round-off
    dominates (the rotor's loop has cond(I - g_y) ~ 4e3), above 1e-6 the method's accuracy would be spoiled for no gain.
    """
    return float(min(1e-6, max(1e-12, 0.01 * h ** (order + 1))))


def stage_times(t0: float, segments: tuple[Segment, ...], c: tuple[float, ...]) -> np.ndarray:
    """Every time at which a backend evaluates ``f`` or ``g`` (sorted, unique): the grid
    ``t_n = t_start + n h`` (``n = 0 .. n_steps``: the FSAL stage is evaluated there), the
    stage times ``t_n + c_i h`` and the step ends ``t_n + h`` of every segment, computed with
    the same floating-point operations as both backends."""
    parts, t_start = [np.array([t0])], t0
    cc = np.unique(np.asarray(c, dtype=float))
    for seg in segments:
        grid = t_start + np.arange(seg.n_steps + 1, dtype=float) * seg.h
        tn = grid[:-1]
        parts += [grid, tn[:, None] + cc[None, :] * seg.h, (tn + seg.h)[:, None]]
        t_start = t_start + seg.n_steps * seg.h
    return np.unique(np.concatenate([p.ravel() for p in parts]))


def make_plan(system: System, split: Split, options: RunOptions,
              drive: Mapping[str, Callable[[np.ndarray], np.ndarray]] | None = None) -> Plan:
    """Everything the backends need for one run, computed once (an immutable :class:`Plan`).

    A fixed-step run ends exactly at ``until``: when ``until - t0`` is not a whole number of
    steps (to a relative 1e-9), the last step is shortened to reach it, with the method's
    coefficients computed once more for that step.  An adaptive run (``options.rtol``) gets
    its :class:`Tolerance` and the coefficients of its first step.  ``t0``/``x0`` (default:
    the model's) restart a run from another point; the consistent outputs are solved there.
    ``drive`` maps external inputs to signals (:func:`symdae.runtime.inputs.signals`); undriven
    inputs hold their defaults.  A fixed-step run tabulates them at :func:`stage_times`; an
    adaptive run gets them from :func:`~symdae.runtime.inputs.adaptive_inputs` (one exact table
    where all are tables, else evaluated when needed) and ends a step at every table row.
    """
    m, h, until = options.method, options.step, options.until
    t_start, x_start, n_full, h_last = check_request(system, options)
    if split.S.shape != (system.n_x, system.n_x):
        raise MethodError(f"split '{split.name}': S is {split.S.shape}, the system has n_x = {system.n_x}")
    S = split.constant_S
    if not m.exponential and np.any(S != 0):
        raise MethodError(f"{m.name} is a classical method: pass hS = 0 and put S x into fbar")
    inputs: InputTable | SignalInputs = constant_table(system)
    tolerance = None
    if options.adaptive:
        inputs, stops = adaptive_inputs(system, drive or {}, t_start, float(until))
        at_start = system.with_inputs(inputs.at(t_start)) if system.n_u else system
        tolerance = replace(_tolerance(at_start, S, options, t_start, x_start, newton_outputs(at_start, t_start, x_start)),
                            stops=stops)
        segments = (Segment(tolerance.h0, 0, m, S),)
        t_end = float(until)
    else:
        if h_last:
            log.info("(until - t0) / step is not an integer: %d steps of %g and a last step of %.6g to end at t = %.12g",
                     n_full, h, h_last, until)
        segments = tuple(Segment(hk, nk, m, S) for hk, nk in ((h, n_full), (h_last, 1)) if nk and hk)
        t_end = float(until) if h_last else t_start + n_full * h
        if drive:
            check_input_table(sum(seg.n_steps for seg in segments) * (len(set(m.c)) + 1) + 1, system.n_u, options.force)
            inputs = tabulate(system, drive, stage_times(t_start, segments, m.c))
    h_ref = tolerance.h0 if tolerance else h
    return Plan(
        system=system,
        method=m,
        split=split,
        segments=segments,
        structure=structure_of(system),
        t0=t_start,
        t_end=t_end,
        x0=x_start,
        newton_tol=(newton_tolerance(h_ref, m.order) if tolerance is None else _adaptive_newton_tolerance(tolerance.rtol))
        if options.newton_tol is None else options.newton_tol,
        newton_max_iter=int(options.newton_max_iter),
        blowup=blowup_limit(x_start),
        every=options.every,
        h_max_hint=split.h_max,
        tolerance=tolerance,
        inputs=inputs,
    )


def _adaptive_newton_tolerance(rtol: float) -> float:
    """Stage Newton tolerance of an adaptive run: well below the error the steps are controlled
    to (``rtol / 100``), clamped to ``[1e-12, 1e-6]`` as :func:`newton_tolerance`."""
    return float(min(1e-6, max(1e-12, 0.01 * rtol)))


def _tolerance(system: System, S: np.ndarray, options: RunOptions, t0: float, x0: np.ndarray, y0: np.ndarray) -> Tolerance:
    """The :class:`Tolerance` of an adaptive run: per-state ``atol``, output grid, first step."""
    rtol, n = float(options.rtol), system.n_x
    if options.atol is None:
        atol = np.full(n, 1e-3 * rtol)
    elif np.ndim(options.atol) == 0:
        atol = np.full(n, float(options.atol))
    else:
        atol = np.asarray(options.atol, dtype=float)
    if atol.shape != (n,):
        raise MethodError(f"{option('atol')} has {atol.size} values; the model {system.name} has {n} states ({', '.join(system.x_names)})")
    until = float(options.until)
    span = until - t0
    h_max = span if options.h_max is None else min(float(options.h_max), span)
    grid = None
    if options.output_step is not None:
        dt = float(options.output_step)
        k = np.arange(1, math.floor(span / dt * (1 + 1e-12)) + 1)
        grid = t0 + dt * k.astype(float)
        grid = grid[grid < until - 1e-12 * abs(span)]
        grid = np.append(grid, until)
        check_run_size(len(grid), 1, system.n_x, system.n_y, options.force)
    q = options.method.estimate_order
    h0 = min(float(options.h0), h_max) if options.h0 is not None else initial_step(system, S, t0, x0, y0, rtol, atol, q, h_max)
    return Tolerance(rtol=rtol, atol=np.ascontiguousarray(atol), h0=h0, h_max=h_max, grid=grid,
                     max_steps=int(options.max_steps), order=q,
                     max_stored_bytes=math.inf if options.force else float(MAX_STORED_BYTES))


def initial_step(system: System, S: np.ndarray, t0: float, x0: np.ndarray, y0: np.ndarray, rtol: float,
                 atol: np.ndarray, order: int, h_max: float) -> float:
    """The first step of an adaptive run (Hairer, Norsett & Wanner, Solving ODEs I, Sec. II.4,
    "starting step size"), on the part ``N = f - S x`` that the method does not treat exactly.

    ``d0 = ||x0||``, ``d1 = ||N(x0)||``, ``h = 0.01 d0 / d1``; one explicit Euler step gives
    ``d2 = ||N(x1) - N(x0)|| / h`` and ``h1 = (0.01 / max(d1, d2))^(1/q)``; the result is
    ``min(100 h, h1, h_max)``, norms weighted by ``atol + rtol |x0|`` (RMS).
    """
    sc = atol + rtol * np.abs(x0)
    rms = lambda v: float(np.sqrt(np.mean((v / sc) ** 2))) if v.size else 0.0  # noqa: E731
    f = lambda t, x, y: np.asarray(system.f(t, x, y)).ravel()  # noqa: E731
    F0 = f(t0, x0, y0)
    N0 = F0 - S @ x0
    d0, d1 = rms(x0), rms(N0)
    h = 0.01 * d0 / d1 if d0 >= 1e-5 and d1 >= 1e-5 else 1e-6
    h = min(h, h_max)
    x1 = x0 + h * F0
    try:
        y1 = newton_outputs(system, t0 + h, x1)
        d2 = rms(f(t0 + h, x1, y1) - S @ x1 - N0) / h
    except SolverError:
        d2 = math.inf
    big = max(d1, d2)
    h1 = (0.01 / big) ** (1.0 / order) if big > 1e-15 else max(1e-6, 1e-3 * h)
    out = min(100.0 * h, h1, h_max)
    if not (math.isfinite(out) and out > 0.0):
        raise MethodError(f"no usable first step for {system.name} (got {out}); give {option('h0')}")
    return float(out)


def check_request(system: System, options: RunOptions) -> tuple[float, np.ndarray, int, float]:
    """Validate a run against a system before any expensive work (start point, end time, size).

    Returns
    -------
    (t0, x0, n_full, h_last)
        The start, the number of full steps and the length of a shortened last step (0 if none).
    """
    h, until = options.step, options.until
    t_start, x_start = _start(system, options.t0, options.x0)
    if not math.isfinite(until) or until <= t_start:
        raise MethodError(f"end time {option('until', until)} must be finite and after the start time t0 = {t_start:g}")
    span = until - t_start
    if options.adaptive:
        return t_start, x_start, 0, 0.0
    n_full = round(span / h)
    if n_full < 1 or abs(n_full * h - span) > 1e-9 * span:
        n_full = math.floor(span / h)
        h_last = span - n_full * h
    else:
        h_last = 0.0
    check_run_size(n_full + (1 if h_last else 0), options.every, system.n_x, system.n_y, options.force)
    return t_start, x_start, n_full, h_last


def _start(system: System, t0: float | None, x0: np.ndarray | None) -> tuple[float, np.ndarray]:
    """The run's start ``(t0, x0)``: the model's, or validated user values (a restart)."""
    t = system.t0 if t0 is None else float(t0)
    if not math.isfinite(t):
        raise MethodError(f"start time {option('t0')} must be finite, got {t0!r}")
    if x0 is None:
        return t, system.x0
    x = np.array(x0, dtype=float)
    if x.shape != (system.n_x,):
        raise MethodError(f"{option('x0')} has shape {x.shape}; the model {system.name} has {system.n_x} states ({', '.join(system.x_names)})")
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise MethodError(f"{option('x0')} is not finite at state '{system.x_names[bad[0]]}' ({x[bad[0]]})")
    return t, x


def _positive(v: float, name: str) -> float:
    """``v`` as a float, or a :class:`MethodError` naming the option ``name`` (:func:`~symdae.errors.option`)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise MethodError(f"{option(name)} must be a number, got {v!r}") from None
    if not math.isfinite(f) or f <= 0:
        raise MethodError(f"{option(name)} must be positive and finite, got {v!r}")
    return f
