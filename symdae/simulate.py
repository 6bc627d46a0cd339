"""``simulate``: the one entry point of a run.

It validates the request (:class:`~symdae.runtime.plan.RunOptions`), resolves the split
(by default the analysis's recommendation for the model, method and step, cached), makes
the immutable :class:`~symdae.runtime.plan.Plan` (:func:`~symdae.runtime.plan.make_plan`)
and runs it on a backend (:mod:`symdae.runtime.backends`).

What does not depend on a run's start, span and inputs is a :class:`Setup` (the resolved
split, the prepared backend with its library, the split's layout in the C runtime), made
once by :func:`setup` and kept for the next call with the same system (the same object),
method, step and split request (:func:`simulate`): a warm call only makes its plan, resets
the kept C integrator (:mod:`symdae.runtime.compiled`) and builds the :class:`Solution`.
"""

from __future__ import annotations

import logging
import os
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from symdae.analysis.choice import RESOLUTION_LIMIT, recommended_split
from symdae.analysis.prediction import predict_h_max
from symdae.errors import MethodError, SolverError, SymdaeError
from symdae.methods import Method
from symdae.methods.registry import requested_name
from symdae.model.system import System
from symdae.runtime import backends
from symdae.runtime.guards import check_plan
from symdae.runtime.inputs import Signal, signals
from symdae.runtime.layout import SplitLayout, split_layout
from symdae.runtime.plan import DEFAULT_MAX_STEPS, Plan, RawResult, RunOptions, check_request, make_plan, solver_error
from symdae.solution import Solution, Stats
from symdae.spectra import DENSE_EIG_MAX
from symdae.splits import Split, make_split
from symdae.structure import consistent_point, reduced_jacobian, structure_of

log = logging.getLogger(__name__)


def is_analysed(method: Method, split: str | Split | np.ndarray | None) -> bool:
    """True when :func:`resolve_split` asks the analysis: an exponential method and ``None``/``"auto"``."""
    return method.exponential and (split is None or (isinstance(split, str) and split == "auto"))


def resolve_split(system: System, method: Method, split: str | Split | np.ndarray | None, step: float,
                  stiff_param: str | None = None, backend: str = "compiled") -> Split:
    """The split a run uses: ``S = 0`` for classical methods; for exponential methods the
    requested one, or (``None``/``"auto"``, :func:`is_analysed`) the analysis's recommendation for the step."""
    if not method.exponential:
        if not (split is None or (isinstance(split, str) and split in ("none", "auto", "declared"))):
            log.warning("method %s is not exponential: split %r ignored, S = 0", method.name, getattr(split, "name", split))
        return make_split(system, "none")
    if is_analysed(method, split):
        return recommended_split(system, method, step, backend=backend)
    return make_split(system, split, **({"stiff_param": stiff_param} if stiff_param else {}))


def split_step(options: RunOptions) -> float:
    """The step a split is chosen for: the step, or an adaptive run's largest step (default 1e-3)."""
    return options.h_max if options.adaptive and options.h_max is not None else options.step


def split_for_run(system: System, options: RunOptions, split: str | Split | np.ndarray | None,
                  stiff_param: str | None = None, backend: str = "compiled") -> Split:
    """The split of a run: the request checked against the system before any expensive work
    (:func:`~symdae.runtime.plan.check_request`), then :func:`resolve_split`.  Before the
    analysis is asked (:func:`is_analysed`), a model that is not index 1 at the start is
    refused (:class:`~symdae.errors.IndexError1` naming the singular loop and the file: a
    smaller step cannot cure it); the backends judge it at the start of every run
    (:func:`~symdae.runtime.plan.check_start`)."""
    t_start, x_start, _, _ = check_request(system, options)
    if is_analysed(options.method, split) and structure_of(system).loops:
        consistent_point(system, t_start, x_start)
    return resolve_split(system, options.method, split, split_step(options), stiff_param, backend)


@dataclass(frozen=True)
class Setup:
    """What the runs of one system, method, step and split request share (:func:`setup`).

    Attributes
    ----------
    system
        The system.
    split
        The resolved split.
    backend
        The prepared backend (the library built or loaded).
    layout
        The split's layout in the C runtime (compiled backend), else None.
    """

    system: System
    split: Split
    backend: backends.Backend
    layout: SplitLayout | None
    #: The plans :meth:`plan` has checked (keys of :meth:`_check_key`; a Runner shares one set).
    checked: set = field(default_factory=set, repr=False, compare=False)

    def plan(self, options: RunOptions, inputs: Mapping[str, Signal] | None = None) -> Plan:
        """The plan of a run with ``options`` (its start, span and solver settings) and the signals
        of the external inputs (:func:`~symdae.runtime.inputs.signals`).

        A plan the backend cannot run (a split it does not support, coefficients that do not
        fit into memory) is refused (:func:`~symdae.runtime.guards.check_plan`, once per number
        of segments and kind of run)."""
        plan = make_plan(self.system, self.split, options, signals(self.system, inputs))
        key = self._check_key(plan, options)
        if key not in self.checked:
            check_plan(plan, self.backend.name, options.force, self.layout)
            self.checked.add(key)
        return plan

    def _check_key(self, plan: Plan, options: RunOptions) -> tuple:
        """What :func:`~symdae.runtime.guards.check_plan` depends on beyond the method (fixed here)."""
        structure = self.layout.structure if self.layout is not None else self.split.name
        return structure, len(plan.segments), plan.tolerance is None, options.force

    def run(self, plan: Plan, progress: Callable[[int, int], None] | None = None) -> RawResult:
        """Integrate ``plan`` (one of :meth:`plan`'s)."""
        return self.backend.run(plan, progress, self.layout)


def setup(system: System, options: RunOptions, split: str | Split | np.ndarray | None, stiff_param: str | None = None,
          backend: str = "compiled", inputs: Mapping[str, Signal] | None = None) -> tuple[Setup, Plan]:
    """The :class:`Setup` of runs of ``system`` with ``options`` and ``split``, and the plan of
    the first: the split resolved (:func:`split_for_run`), the plan checked against what the
    backend can run before the library is built (:func:`~symdae.runtime.guards.check_plan`),
    then the backend prepared (:func:`~symdae.runtime.backends.prepare`).

    :func:`simulate` and the batch runner (:mod:`symdae.batch`) make their plans this way, so a
    run of either is the same computation.
    """
    sp = split_for_run(system, options, split, stiff_param, backend)
    name = backends.resolved(backend)
    layout = split_layout(system, sp) if name == "compiled" else None
    plan = make_plan(system, sp, options, signals(system, inputs))
    check_plan(plan, name, options.force, layout)
    ready = backends.prepare(system, plan.structure, backend, options.force)
    out = Setup(system, sp, ready, layout if ready.build is not None else None)
    out.checked.add(out._check_key(plan, options))
    return out, plan


#: Setups kept for warm calls of :func:`simulate` (each holds its system and split request alive).
KEEP_SETUPS = 16
_SETUPS: OrderedDict[tuple, tuple[object, object, Setup]] = OrderedDict()


def _request_key(split: str | Split | np.ndarray | None) -> object:
    """A key of a split request: a name as itself, a matrix by its bytes, a Split by identity."""
    if split is None or isinstance(split, str):
        return split
    if isinstance(split, Split):
        return ("split", id(split))
    arr = np.asarray(split)
    return ("matrix", arr.shape, arr.dtype.str, arr.tobytes())


def _environment() -> tuple[str | None, str | None, str, str]:
    """What the prepared backend of a request depends on outside the call: the compiler command and
    the search path (:func:`~symdae.runtime.backends.resolved`: compiled, or the reference without a
    compiler) and the build folder (:func:`~symdae.codegen.build.default_root`, relative to the working
    directory by default: where the library and the analysis's cached choices live)."""
    env = os.environ
    return env.get("CC"), env.get("PATH"), env.get("SYMDAE_GENERATED", "generated"), os.getcwd()


def _kept_setup(system: System, options: RunOptions, split: str | Split | np.ndarray | None, stiff_param: str | None,
                backend: str, inputs: Mapping[str, Signal] | None) -> tuple[Setup, Plan, float]:
    """The kept :class:`Setup` of this request and a plan of it, or (first call) new ones; and the
    time it took to prepare the backend (0 when kept)."""
    key = (id(system), _request_key(split), options.method, split_step(options), options.adaptive, stiff_param,
           backend, options.force, *_environment())
    kept = _SETUPS.get(key)
    if kept is not None:
        _SETUPS.move_to_end(key)
        return kept[2], kept[2].plan(options, inputs), 0.0
    made, plan = setup(system, options, split, stiff_param, backend, inputs)
    _SETUPS[key] = (system, split, made)
    while len(_SETUPS) > KEEP_SETUPS:
        _SETUPS.popitem(last=False)
    return made, plan, made.backend.prepare_s


def with_prediction(plan: Plan) -> Plan:
    """``plan`` with the predicted stable step as the hint of its failure messages.

    The prediction is the linear stability bound of the method on the frozen Jacobian at
    ``(t0, x0)`` with the run's split (:func:`symdae.analysis.prediction.predict_h_max`),
    so its message says "at t0"; ``plan`` itself where it has a hint already (the
    analysis's, over its samples of J) or none can be computed.  Above
    :data:`~symdae.spectra.DENSE_EIG_MAX` states there is none, as in the analysis's survey
    (``h_max`` is NaN there): the dense bound costs O(n_x^3) per trial step (hours and an
    n_x x n_x matrix of 7.7 GB at 31 000 states, ``benchmarks/large_model_stack.py``).
    """
    if plan.h_max_hint is not None:
        return plan
    if plan.system.n_x > DENSE_EIG_MAX:
        log.info("%s: no predicted stable step above %d states (dense eigenvalues only)", plan.system.name, DENSE_EIG_MAX)
        return plan
    try:
        J = reduced_jacobian(plan.system, plan.t0, plan.x0, plan.y0)
        h_max, _ = predict_h_max(plan.method, np.asarray(plan.split.S), [J])
    except (SymdaeError, np.linalg.LinAlgError, ValueError) as err:
        log.debug("no stability prediction for the failure message: %s", err)
        return plan
    if not np.isfinite(h_max) or h_max <= 0:
        return plan
    return replace(plan, h_max_hint=float(h_max), h_max_basis="linear stability of J at t0 only")


def _with_prediction(plan: Plan, exc: SolverError) -> SolverError:
    """Re-issue a run failure with the predicted stable step in its suggestion (:func:`with_prediction`);
    computed only when a run has failed, so successful runs pay nothing."""
    if exc.info is None:
        return exc
    return solver_error(with_prediction(plan), exc.info)


def _fallback_split(plan: Plan, options: RunOptions, exc: SolverError, backend: str) -> Split:
    """The analysis's choice without the state-following split that broke down in ``plan``'s run
    (thesis-style tracking can lose its subspace where eigenvalues cross, as on a stiff Van der
    Pol oscillator at its fold), with a reason that says what happened; logged as a warning."""
    failed = plan.split.name
    what = str(exc).split(";")[0]
    log.warning("%s: the split '%s' chosen by the analysis broke down (%s); running again with the analysis's "
                "choice without it", plan.system.name, failed, what)
    sp = recommended_split(plan.system, options.method, split_step(options), backend=backend, exclude=(failed,))
    return replace(sp, reason=f"{sp.reason}; replaces '{failed}', chosen first, which broke down in this run: {what}")


def _warn_unresolved(sol: Solution, name: str) -> None:
    """Warn when a fixed-step run's local error indicator (:meth:`Solution.relative_error_estimate`)
    exceeds :data:`~symdae.analysis.choice.RESOLUTION_LIMIT`: the step does not resolve the
    dynamics, and the global error can be larger still."""
    rel = sol.relative_error_estimate()
    worst = max(rel, key=rel.get, default=None)
    if worst is not None and rel[worst] > RESOLUTION_LIMIT:
        log.warning("%s: the local error indicator reaches %.2g at %s (relative to its largest magnitude): the step "
                    "h = %g does not resolve the dynamics, and the global error can be larger; use a smaller step",
                    name, rel[worst], worst, sol.step)


def simulate(
    system: System,
    *,
    method: str | Method = "heerk4",
    step: float | None = None,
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
    rtol: float | None = None,
    atol: float | np.ndarray | None = None,
    h0: float | None = None,
    h_max: float | None = None,
    output_step: float | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    inputs: Mapping[str, Signal] | None = None,
    estimate: bool = True,
) -> Solution:
    """Integrate a system with a half-explicit (exponential) RK method, with fixed steps or
    (``rtol``) with steps chosen by the error control.

    Parameters
    ----------
    system
        The coupled system (from :func:`symdae.load`).
    method
        Method name (``herk1..4``, ``heerk1..4`` or an alias; see the README table).
    step
        Fixed step size h (default 1e-3 when no ``rtol`` is given).
    until
        End time; the grid is ``t0 + k h``, and the last step is shortened to end exactly
        at ``until`` when ``until - t0`` is not a multiple of ``step``.
    split
        Stiffness split for exponential methods: ``None`` or ``"auto"`` (default: the split
        the analysis recommends for this model, method and step, computed once and cached,
        :func:`symdae.analysis.choice.recommended_split`), a strategy name (``declared``,
        ``none``, ``structural``, ``column``, ``block``, ``full``, ``dominant``,
        ``relinearised``; see :mod:`symdae.splits`), a :class:`~symdae.splits.Split` or a
        matrix.  Classical methods always use ``S = 0``.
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
        Run even above the size limits of :mod:`symdae.runtime.limits` (steps, stored output),
        of the available memory (:mod:`symdae.runtime.guards`) and of the generated code
        (:mod:`symdae.codegen.limits`).
    rtol, atol
        Adaptive steps: relative tolerance and absolute tolerance (a number or one per
        state; default ``1e-3 rtol``) of the weighted RMS norm of the local error estimate
        (``sd_evolve`` in sd_stepper.h; the controller: :mod:`symdae.runtime.controller`); not together with ``step``.
    h0, h_max
        First (default: automatic) and largest step of an adaptive run.
    output_step
        Store an adaptive run at ``t0 + k output_step`` (and ``until``), hitting these times
        exactly; default: every accepted step.
    max_steps
        Limit of attempted steps of an adaptive run.
    inputs
        Signals for the model's external inputs, by name: a number (constant), a callable
        of time (called with an array of times; a scalar-only callable is called point by
        point) or a pair ``(times, values)`` (linear interpolation, held outside).
        Inputs not given hold their defaults.  They are evaluated at every stage time
        (:mod:`symdae.runtime.inputs`): a smooth signal keeps the method's order.
    estimate
        Fixed steps only: ``False`` runs without the local error estimate (no
        ``stats.error_estimate``; for heerk4 one ``f`` evaluation less per step, its estimate
        stage, docs/methods-and-error-control.md).

    Returns
    -------
    Solution

    Raises
    ------
    SolverError
        Divergence, Newton failure or (adaptive) step size underflow (step, time and worst
        variable in ``.info``).
    MethodError, SplitError
        Bad settings (:class:`~symdae.errors.LimitError`, a ``MethodError``: a run above the size limits).
    """
    backends.check_backend(backend)
    if start is not None:
        if t0 is not None or x0 is not None:
            raise MethodError("give either start (a previous Solution) or t0/x0, not both")
        if tuple(start.x_names) != system.x_names:
            raise MethodError(f"start: the solution's states ({', '.join(start.x_names)}) are not those of model {system.name}")
        t0, x0 = float(start.t[-1]), start.x[-1]
    t_setup = time.perf_counter()
    options = RunOptions(method, step, until, every, newton_tol, newton_max_iter, t0, x0, force,
                         rtol, atol, h0, h_max, output_step, max_steps, estimate)
    ready, plan, prepare_s = _kept_setup(system, options, split, stiff_param, backend, inputs)
    planned = time.perf_counter() - t_setup - prepare_s
    try:
        raw = ready.run(plan, progress)
    except SolverError as exc:
        if not (is_analysed(plan.method, split) and plan.split.tracking is not None):
            raise _with_prediction(plan, exc) from None
        ready, plan = setup(system, options, _fallback_split(plan, options, exc, backend), stiff_param, backend, inputs)
        prepare_s += ready.backend.prepare_s
        try:
            raw = ready.run(plan, progress)
        except SolverError as exc2:
            raise _with_prediction(plan, exc2) from None
    backend, setup_s = ready.backend.name, planned + prepare_s
    # the stages a step runs: an estimate's own stages only with the estimate
    s = plan.method.stage_count if plan.method.embedded else plan.method.solution_stages
    tol = plan.tolerance
    if tol is None:
        n_steps, rejected = plan.n_steps, 0
        hs = [seg.h for seg in plan.segments]
        h_min, h_max_used = min(hs), max(hs)
    else:
        n_steps, rejected = len(raw.step_h), raw.rejected
        h_min = float(np.min(raw.step_h)) if n_steps else 0.0
        h_max_used = float(np.max(raw.step_h)) if n_steps else 0.0
    estimate = bool(plan.method.embedded)
    stats = Stats(
        steps=n_steps,
        stages=(n_steps + rejected) * s,
        newton_iterations=raw.newton_iterations,
        jacobian_evaluations=raw.jacobian_evaluations,
        f_evaluations=raw.f_evaluations,
        g_evaluations=raw.g_evaluations,
        wall_s=raw.wall_s,
        setup_s=setup_s,
        rejected_steps=rejected,
        h_min=h_min,
        h_max_used=h_max_used,
        error_estimate=dict(zip(system.x_names, raw.error_sum.tolist(), strict=True)) if estimate else {},
        local_error_max=dict(zip(system.x_names, raw.error_max.tolist(), strict=True)) if estimate else {},
        error_estimate_order=plan.method.estimate_order,
    )
    log.info("%s: %d steps (%d rejected) of %s in %.3f s", system.name, n_steps, rejected, plan.method.name, raw.wall_s)
    tolerance = None
    if tol is not None:
        atol = tol.atol.tolist()
        tolerance = {"rtol": tol.rtol, "atol": atol[0] if len(set(atol)) == 1 else atol}
    sol = Solution(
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
        split_reason=plan.split.reason,
        predicted_error=plan.split.predicted_error,
        tolerance=tolerance,
        step_t=raw.step_t,
        step_h=raw.step_h,
        x_absmax=raw.x_absmax,
    )
    if estimate and tol is None:
        _warn_unresolved(sol, system.name)
    return sol
