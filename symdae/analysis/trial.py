"""Predicted error of a split at a step: a step triple over a short trial window.

A linear-stability bound says nothing about accuracy, and the frozen linearisation misses
what decides accuracy on real models (the nonlinear remainder, explicit time dependence,
how ``J`` moves).  So the analysis runs each candidate split for real, on the backend,
over a trial window ``[t0, t0 + K h]`` with the steps ``h``, ``h / 2`` and ``h / 4``, and
predicts the error of the run at ``h`` by Richardson's argument: for a method of order
``p``, ``x_h - x(t) ~ C h^p``, so

    e(h) ~ ||x_h - x_{h/4}|| / (1 - 4^-p)

with the relative RMS error of thesis Definition A.3.5 (:mod:`symdae.metrics`) over the
window's grid points, per state (states identically zero on the window in a run are left out), in
the thesis's convention (the mean over the states) with the stacked variant beside it.
Against ``h / 4`` rather than ``h / 2``, order reduction to ``q = 1`` costs a factor 1.33
instead of 2.  The middle run checks that the step is in the asymptotic range: if
``||x_h - x_{h/2}||`` is not at least :data:`CONVERGENCE_RATIO` times
``||x_{h/2} - x_{h/4}||`` (it is ``2^p`` there), the runs do not converge at ``h`` (on HIRES
at ``h = 100`` all three jump to the slow manifold alike and agree to 0.3 % while all are
80 % off), and the trial reports that instead of an error.  A candidate that diverges or
fails in any run gets an infinite error and the failure's message.

The window is the analysis's preliminary run length (``K = preliminary / h`` steps, at least
:data:`TRIAL_MIN_STEPS`), so the slower changes of ``J`` along the trajectory (the rotor's hub
turning, the fold of a stiff Van der Pol oscillator at t = 0.81) show in the error of a split
frozen at ``t0`` as they would in the run.  ``K`` is at most :data:`TRIAL_MAX_STEPS`, and up to
:data:`TRIAL_LONG_STEPS` where the costliest candidate's three runs stay within
:data:`TRIAL_WINDOW_OPS` operations (a small model at a small step: Van der Pol at
``h = 1e-4`` needs 10 000 steps to reach the fold, which 2000 steps missed).

A candidate's own finer runs can share its error: a split frozen at ``t0`` whose ``S`` has
drifted from ``J`` errs alike at ``h``, ``h/2`` and ``h/4`` while the steps are far from
resolving the drift (the rotor at Ks = 3e8, h = 1e-2: ``full``'s triple predicted 2.7e-6 over
all states in [0, 1] where its error against a fine run was 2.8e-2, 4.8e-4 on the lag angles
over 10 s).  So the analysis passes a *common reference* where it has one (the ``h/4`` run of
``relinearised``, whose ``S = J(t_n, x_n)`` follows the drift, :func:`symdae.analysis.choice.trials`),
and a candidate's predicted error is the larger of its Richardson estimate and its run's
distance from that reference (the reference's own error, about ``4^-p`` of its run at ``h``,
bounds how small a distance can be told apart).

The prediction is an estimate, not a bound: order reduction (an error ``~ h^q`` with
``q < p``) makes it low by ``(1 - 4^-p) / (1 - 4^-q)`` (at most 1.33 for ``q >= 1``), and a
longer run can accumulate more than the window shows.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from symdae.errors import SolverError
from symdae.methods import Method
from symdae.metrics import rms_errors
from symdae.model.system import System
from symdae.runtime import backends
from symdae.runtime.plan import RunOptions, make_plan
from symdae.splits import Split

log = logging.getLogger(__name__)

#: Fewest and most steps of ``h`` in a trial window.
TRIAL_MIN_STEPS = 4
TRIAL_MAX_STEPS = 2000
#: Most steps of a window whose three runs cost at most :data:`TRIAL_WINDOW_OPS` operations.
TRIAL_LONG_STEPS = 20000
TRIAL_WINDOW_OPS = 2e9
#: Least ratio of successive step differences (``2^p`` in the asymptotic range) that counts as converging.
CONVERGENCE_RATIO = 2.0
#: Differences below this (relative) are round-off: no convergence check.
ROUNDOFF = 1e-11


@dataclass(frozen=True)
class Trial:
    """The step triple of one split (module docstring).

    Attributes
    ----------
    h
        The step predicted for.
    steps
        Steps of ``h`` in the window ``[t0, t0 + steps h]``.
    error, error_stacked
        Predicted relative RMS error of the run at ``h`` over the window (thesis convention
        and stacked); ``inf`` when a run failed.
    failure
        The failure's message, or None.
    newton_per_stage
        Newton iterations per stage in the run at ``h`` (for the cost prediction).
    wall_s
        Integration time of the three runs (information only: the choice never uses timings).
    fine
        The states of the run at ``h/4`` on the window's grid (not cached; the common reference
        of the other candidates when this is ``relinearised``'s trial), or None.
    """

    h: float
    steps: int
    error: float
    error_stacked: float
    failure: str | None = None
    newton_per_stage: float = 1.0
    wall_s: float = 0.0
    fine: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def window(self) -> float:
        """Length of the trial window."""
        return self.steps * self.h

    def to_dict(self) -> dict[str, object]:
        return {"h": self.h, "steps": self.steps, "window": self.window, "error": self.error,
                "error_stacked": self.error_stacked, "failure": self.failure,
                "newton_per_stage": self.newton_per_stage, "wall_s": self.wall_s}

    @classmethod
    def from_dict(cls, d: dict[str, object]) -> Trial:
        return cls(h=float(d["h"]), steps=int(d["steps"]), error=float(d["error"]), error_stacked=float(d["error_stacked"]),
                   failure=d.get("failure"), newton_per_stage=float(d.get("newton_per_stage", 1.0)),
                   wall_s=float(d.get("wall_s", 0.0)))


def trial_steps(h: float, preliminary: float, ops_per_step: float = math.inf) -> int:
    """Steps of ``h`` in the trial window: ``preliminary / h``, at least ``TRIAL_MIN_STEPS``,
    at most ``TRIAL_MAX_STEPS`` or, where the costliest trial's ``ops_per_step`` allows it
    (``7 K ops_per_step <= TRIAL_WINDOW_OPS``: the runs at h, h/2, h/4), ``TRIAL_LONG_STEPS``."""
    k = math.ceil(preliminary / h * (1 - 1e-12)) if preliminary > 0 else TRIAL_MIN_STEPS
    affordable = TRIAL_WINDOW_OPS / (7.0 * ops_per_step) if ops_per_step > 0 else math.inf
    cap = max(TRIAL_MAX_STEPS, min(TRIAL_LONG_STEPS, affordable))
    return int(min(cap, max(TRIAL_MIN_STEPS, k)))


def triple_error(runs: tuple[np.ndarray, np.ndarray, np.ndarray], order: int,
                 reference: np.ndarray | None = None) -> tuple[float, float, str | None]:
    """Richardson's estimate of the error of the first of three runs at ``h``, ``h/2``, ``h/4``
    (states on the same grid), thesis and stacked convention, and why it is not an estimate
    (the runs do not converge) or None (module docstring); with a common ``reference`` (states
    on the same grid), the larger of that estimate and the first run's distance from it."""
    coarse, mid, fine = runs
    keep = np.any(mid != 0.0, axis=0) & np.any(fine != 0.0, axis=0)
    # the distance from the reference over the states that move in it (relative errors need a non-zero reference)
    near = None if reference is None else np.any(reference != 0.0, axis=0)
    if not np.any(keep):
        return 0.0, 0.0, None
    full_coarse = coarse
    coarse, mid, fine = coarse[:, keep], mid[:, keep], fine[:, keep]
    err = rms_errors(coarse, fine)
    scale = 1.0 / (1.0 - 4.0 ** (-order))
    d1, d2 = rms_errors(coarse, mid).thesis, rms_errors(mid, fine).thesis
    if d1 > ROUNDOFF and not d1 >= CONVERGENCE_RATIO * d2:
        return math.inf, math.inf, (f"the runs at h, h/2, h/4 do not converge (differences {d1:.2g} and {d2:.2g}, "
                                    f"relative RMS): the step does not resolve the dynamics")
    thesis, stacked = err.thesis * scale, err.stacked * scale
    if reference is not None and np.any(near):
        far = rms_errors(full_coarse[:, near], reference[:, near])
        thesis, stacked = max(thesis, far.thesis), max(stacked, far.stacked)
    return thesis, stacked, None


def run_trial(system: System, method: Method, split: Split, h: float, steps: int, backend: str = "compiled",
              reference: np.ndarray | None = None) -> Trial:
    """The step triple of ``split`` at ``h`` over ``steps`` steps from ``(t0, x0)`` (module
    docstring), measured also against a common ``reference`` (states on the window's grid) if given.

    Runs through the runtime directly (:func:`~symdae.runtime.plan.make_plan`), not through
    :func:`symdae.simulate.simulate`, which sits downstream of the analysis.
    """
    until = system.t0 + steps * h
    runs = []
    wall = 0.0
    try:
        for k in (1, 2, 4):
            plan = make_plan(system, split, RunOptions(method, h / k, until, every=k))
            raw = backends.run(plan, backend).raw
            runs.append(raw)
            wall += raw.wall_s
    except SolverError as exc:
        msg = str(exc).split(";")[0]
        log.info("trial of split %s at h = %g failed: %s", split.name, h, msg)
        return Trial(h, steps, math.inf, math.inf, failure=msg, wall_s=wall)
    if len({r.x.shape for r in runs}) != 1:  # a shortened last step would misalign the grids
        raise ValueError(f"trial grids differ: {[r.x.shape for r in runs]}")
    if reference is not None and reference.shape != runs[0].x.shape:
        raise ValueError(f"trial reference grid {reference.shape} differs from the runs' {runs[0].x.shape}")
    error, stacked, why = triple_error(tuple(r.x for r in runs), method.order, reference)
    newton = runs[0].newton_iterations / max(1, steps * method.stage_count)
    return Trial(h, steps, error, stacked, why, float(newton), wall, runs[2].x)
