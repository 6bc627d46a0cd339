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
  for Newton failure, a singular iteration matrix, or divergence (a non-finite state or
  output, ``max|x| > blowup`` or ``max|y| > blowup_y`` after a step), at the step where it
  happens;
* store every ``plan.every``-th grid point (and the last), at the times ``plan.times``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from symdae.analysis.split import Split
from symdae.errors import FailureInfo, SolverError
from symdae.analysis.structure import Structure
from symdae.methods import Coefficients, Method
from symdae.model.system import System


@dataclass(frozen=True)
class Segment:
    """``n_steps`` fixed steps of size ``h`` with the method's coefficients for ``hS``."""

    h: float
    n_steps: int
    coefficients: Coefficients


@dataclass(frozen=True)
class Plan:
    """A fully specified fixed-step run: its segments end exactly at ``t_end``."""

    system: System
    method: Method
    split: Split
    segments: tuple[Segment, ...]
    structure: Structure
    fbar: ca.Function
    t0: float
    t_end: float
    x0: np.ndarray
    y0: np.ndarray
    newton_tol: float
    newton_max_iter: int
    blowup: float
    blowup_y: float
    every: int = 1
    h_max_hint: float | None = None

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
    """What a backend returns: stored grid and counters."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    newton_iterations: int
    jacobian_evaluations: int
    f_evaluations: int
    g_evaluations: int
    wall_s: float


def suggestion(plan: Plan) -> str:
    """What to tell a user whose run failed."""
    if plan.h_max_hint:
        return (f"reduce the step below the predicted stable step h_max = {plan.h_max_hint:.3g} of {plan.method.name} "
                f"with split '{plan.split.name}' (linear stability at t0; see 'symdae analyze')")
    return f"try a smaller step (e.g. {plan.h / 4:.3g}) or an exponential method with a split that holds the stiffness (see 'symdae analyze')"


def solver_error(plan: Plan, info: FailureInfo) -> SolverError:
    """The one message format for run failures, shared by both backends."""
    at = f"at step {info.step} (t = {info.time:.6g})"
    if info.kind == "divergence":
        what = "output" if info.variable in plan.system.y_index else "state"
        msg = f"the solution diverged {at}: {what} '{info.variable}' = {info.value:.3g}"
    elif info.kind == "singular":
        msg = f"I - dg/dy is singular (not index 1 here) {at}, worst output '{info.variable}' = {info.value:.3g}"
    else:
        msg = f"simplified Newton did not converge in {plan.newton_max_iter} iterations {at}, worst output '{info.variable}' = {info.value:.3g}"
    return SolverError(f"{msg}; {suggestion(plan)}", info)
