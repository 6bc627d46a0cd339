"""Points sampled along a short preliminary run, and the reduced Jacobians there (the
analysis's view of how ``J`` moves).

The run goes through the runtime directly, not through :func:`symdae.simulate.simulate`, so
that the analysis sits upstream of ``simulate`` (which asks it for the default split).  It
uses classical RK4 (``herk4``, ``S = 0``) with ``h = min(1e-3, 0.5 / rho(J(t0)))``; where that
would take more than :data:`EXPLICIT_STEPS_MAX` steps (a stiff model: a beam discretised by
finite elements has ``rho(J) ~ 1e8``), it uses heerk4 with the constant-coefficient linear
part held exactly: the ``declared`` or the ``structural`` split, whichever the cost model
(:mod:`symdae.analysis.cost`) predicts cheaper per step.  Its step is not taken from
``rho(J - S)``, which on a coupled model can be far larger than what the explicit part needs
for stability (the finite-element rotor with 62 elements per blade: ``rho(J - S) = 2.4e5``,
where heerk4 runs stably at ``h = 1e-3``): the run first tries the step that covers the
preliminary length in :data:`PRELIMINARY_STEPS` steps (fewer where they would cost more
than :data:`PRELIMINARY_OPS` operations), and after a failure (divergence, a
Newton failure) a step 4 times smaller over a 4 times shorter span (the same number of
steps), down to ``0.5 / rho(J - S)``.  The sampled span is then shorter than requested (the
analysis says so).
Up to :data:`~symdae.spectra.DENSE_EIG_MAX` states the Jacobians are dense
matrices, above it operators (:func:`~symdae.structure.reduced_jacobian_operator`).
"""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy.sparse.linalg import LinearOperator

from symdae.analysis.cost import step_cost
from symdae.spectra import DENSE_EIG_MAX, spectral_radius
from symdae.errors import SymdaeError
from symdae.methods import get_method
from symdae.model.system import System
from symdae.runtime import backends
from symdae.runtime.plan import RunOptions, make_plan
from symdae.splits import Split, make_split
from symdae.structure import consistent_point, reduced_jacobian, reduced_jacobian_operator

log = logging.getLogger(__name__)

#: Length of the preliminary run that samples J along the trajectory.
DEFAULT_PRELIMINARY = 1.0
#: Number of J samples (including t0).
DEFAULT_SAMPLES = 5
#: Most steps of the preliminary run (it stores about ``4 samples`` of them).
MAX_PRELIMINARY_STEPS = 1_000_000
#: Most steps of an explicit preliminary run before it holds the linear part exactly.
EXPLICIT_STEPS_MAX = 20_000
#: Steps of one attempt of a preliminary run that holds the linear part (module docstring) ...
PRELIMINARY_STEPS = 2_000
#: ... at most this many predicted operations (:mod:`symdae.analysis.cost`; fewer steps, as
#: few as :data:`PRELIMINARY_STEPS_MIN`, on a large model).
PRELIMINARY_OPS = 1e10
PRELIMINARY_STEPS_MIN = 100

#: A point of the trajectory: ``(t, x, y)``.
Point = tuple[float, np.ndarray, np.ndarray]


def jacobian(system: System, point: Point) -> np.ndarray | LinearOperator:
    """``J`` at a point: dense up to ``DENSE_EIG_MAX`` states, an operator above."""
    t, x, y = point
    if system.n_x <= DENSE_EIG_MAX:
        return reduced_jacobian(system, t, x, y)
    return reduced_jacobian_operator(system, t, x, y)


def _held_split(system: System, J0: np.ndarray | LinearOperator) -> tuple[Split, float, int]:
    """The cheaper of ``declared`` (if the model declares any ``S``) and ``structural``, the
    step ``0.5 / rho(J - S)`` that bounds its attempts from below, and the steps of an attempt."""
    method = get_method("heerk4")
    splits = [make_split(system, "structural")]
    if np.any(system.S_declared):
        splits.insert(0, make_split(system, "declared"))
    costs = [step_cost(system, method, sp).total for sp in splits]
    k = int(np.argmin(costs))
    S = splits[k]
    steps = int(min(PRELIMINARY_STEPS, max(PRELIMINARY_STEPS_MIN, PRELIMINARY_OPS / costs[k])))
    remainder = J0 - S.S if isinstance(J0, np.ndarray) else J0 - LinearOperator(J0.shape, matvec=lambda v: S.S @ v)
    return S, min(1e-3, 0.5 / max(spectral_radius(remainder), 1e-12)), steps


def backoff(h_min: float, preliminary: float, steps: int = PRELIMINARY_STEPS) -> list[tuple[float, float]]:
    """The ``(step, span)`` attempts of a preliminary run that holds the linear part (module
    docstring): ``steps`` steps over ``preliminary``, then a step and a span 4 times smaller
    after each failure, the last at ``h_min`` (never a step below it)."""
    h, length = max(h_min, preliminary / steps), preliminary
    out = [(h, length)]
    while h > h_min:
        h, length = max(h / 4, h_min), length / 4
        out.append((h, length))
    return out


def _run(system: System, method: str, split: Split, h: float, length: float, samples: int,
         backend: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, x, y)`` stored about ``4 samples`` times along a run of ``length`` at about ``h``."""
    n_steps = max(samples - 1, int(math.ceil(length / h * (1 - 1e-12))))
    every = max(1, n_steps // (4 * max(1, samples - 1)))
    plan = make_plan(system, split, RunOptions(get_method(method), length / n_steps, system.t0 + length, every=every))
    raw = backends.run(plan, backend).raw
    return raw.t, raw.x, raw.y


def sample_points(
    system: System,
    samples: int = DEFAULT_SAMPLES,
    preliminary: float = DEFAULT_PRELIMINARY,
    backend: str = "compiled",
) -> tuple[Point, ...]:
    """``(t0, x0, y0)`` and ``samples - 1`` further points of a short preliminary run.

    The run (module docstring) lasts ``preliminary`` time units, at most
    :data:`MAX_PRELIMINARY_STEPS` steps (a longer run stops there, with a log warning; the
    sample times say how far it got).  If it fails, only ``(t0, x0, y0)`` is returned (with a
    log warning).
    """
    start = consistent_point(system, None, None)
    if samples <= 1 or preliminary <= 0:
        return (start,)
    J0 = jacobian(system, start)
    h = min(1e-3, 0.5 / max(spectral_radius(J0), 1e-12))
    attempts: list[tuple[str, Split, float, float]]
    if preliminary / h <= EXPLICIT_STEPS_MAX:
        attempts = [("herk4", make_split(system, "none"), h, preliminary)]
    else:
        split, h_min, steps = _held_split(system, J0)
        attempts = [("heerk4", split, h, length) for h, length in backoff(h_min, preliminary, steps)]
    for k, (method, split, h, length) in enumerate(attempts):
        length = min(length, MAX_PRELIMINARY_STEPS * h)
        try:
            t, x, y = _run(system, method, split, h, length, samples, backend)
        except SymdaeError as exc:  # divergence, Newton failure, missing compiler ...
            why = str(exc).split(";")[0]
            if k + 1 < len(attempts):
                log.info("preliminary run at h = %.3g failed (%s): trying h = %.3g", h, why, attempts[k + 1][2])
                continue
            log.warning("preliminary run for J samples failed (%s): using J(t0, x0) only", why)
            return (start,)
        if length < preliminary:
            log.warning("the preliminary run samples J only up to t = %.6g (h = %.3g, %s with the %s split), not the "
                        "requested %.6g time units", system.t0 + length, h, method, split.name, preliminary)
        idx = np.unique(np.linspace(0, len(t) - 1, samples).round().astype(int))
        return tuple(start if i == 0 else (float(t[i]), x[i], y[i]) for i in idx)
    return (start,)


def sample_jacobians(
    system: System,
    samples: int = DEFAULT_SAMPLES,
    preliminary: float = DEFAULT_PRELIMINARY,
    backend: str = "compiled",
) -> tuple[tuple[float, ...], tuple[np.ndarray | LinearOperator, ...]]:
    """The times of :func:`sample_points` and ``J`` there (:func:`jacobian`)."""
    points = sample_points(system, samples, preliminary, backend)
    return tuple(p[0] for p in points), tuple(jacobian(system, p) for p in points)
