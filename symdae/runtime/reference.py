"""Reference backend: the half-explicit (exponential) Runge-Kutta stepper in NumPy.

Easy to read and trusted; the compiled C stepper checks itself against it.  One step
(thesis (2.3.6) with the half-explicit treatment of Sections 2.2 and 2.4)::

    X_1 = x_n,  Y_1 = y_n
    X_i = E_i x_n + h sum_{j<i} A_ij N_j          (E_i = e^{c_i h S})
    Y_i : Y_i = g(t_n + c_i h, X_i, Y_i)          (direct outputs / simplified Newton)
    N_i = f(t_n + c_i h, X_i, Y_i) - S X_i
    x_{n+1} = e^{hS} x_n + h sum_i B_i N_i,  y_{n+1} = solved at (t_{n+1}, x_{n+1})

A split that follows the solution (:class:`~symdae.splits.types.Tracking`) recomputes
``S`` from the reduced Jacobian at the start of every ``update_every``-th step of a
segment (the first step included), with the same algorithm as the C stepper, and the
coefficients by :meth:`~symdae.methods.tableau.Method.coefficients` (augmented-matrix
phi-functions of ``hS``, or of the r x r core ``hL`` of a dominant split): an independent
check of the C stepper's Taylor and closed-form kernels.
"""

from __future__ import annotations

import logging
import time
import warnings
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla

from symdae.splits.tracking import DominantPart, track_dominant
from symdae.splits.types import SplitKind
from symdae.structure import equilibrate, reduced_jacobian
from symdae.errors import FailureInfo, FailureKind, SolverError, SplitError, SymdaeError
from symdae.methods import Coefficients
from symdae.runtime.plan import Plan, RawResult, solver_error

log = logging.getLogger(__name__)

Progress = Callable[[int, int], None]
#: A pivot of the equilibrated loop matrix at or below this is singular (as in sd_stepper.c).
SINGULAR_PIVOT = 1e-14


class _Counters:
    __slots__ = ("newton", "jac", "f", "g")

    def __init__(self) -> None:
        self.newton = self.jac = self.f = self.g = 0


class _OutputSolver:
    """Solve ``y = g(t, x, y)`` block by block (structure order) with simplified Newton."""

    def __init__(self, plan: Plan, counters: _Counters) -> None:
        self.plan = plan
        self.system = plan.system
        self.g = plan.system.g
        self.jac = plan.system.jac_g_y
        self.count = counters
        self.blocks = [(np.array(b.indices), b.loop, b.affine) for b in plan.structure.blocks]

    def solve(self, t: float, x: np.ndarray, y_start: np.ndarray, step: int) -> np.ndarray:
        y = y_start.copy()
        for idx, loop, affine in self.blocks:
            if not loop:
                self.count.g += 1
                y[idx] = np.asarray(self.g(t, x, y)).ravel()[idx]
                continue
            self._newton(t, x, y, idx, affine, step)
        return y

    def _newton(self, t: float, x: np.ndarray, y: np.ndarray, idx: np.ndarray, affine: bool, step: int) -> None:
        plan = self.plan
        self.count.jac += 1
        Jy = np.asarray(self.jac(t, x, y))[np.ix_(idx, idx)]
        A = np.eye(len(idx)) - Jy
        if not np.all(np.isfinite(A)):
            raise self._fail(FailureKind.SINGULAR, t, y, idx, step)
        rs, cs, B = equilibrate(A)
        with warnings.catch_warnings():
            # A singular matrix is reported below as a SolverError, not as a warning.
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            lu = sla.lu_factor(B, check_finite=False)
        if not np.min(np.abs(np.diag(lu[0]))) > SINGULAR_PIVOT:
            raise self._fail(FailureKind.SINGULAR, t, y, idx, step)
        for _ in range(plan.newton_max_iter):
            self.count.g += 1
            self.count.newton += 1
            r = y[idx] - np.asarray(self.g(t, x, y)).ravel()[idx]
            dy = cs * sla.lu_solve(lu, rs * r, check_finite=False)
            y[idx] -= dy
            # Converged when every component meets |dy_k| <= tol (1 + |y_k|); NaN counts as infinite.
            rel = np.nan_to_num(np.abs(dy) / (1.0 + np.abs(y[idx])), nan=np.inf)
            if not np.all(np.isfinite(rel)):
                break
            if affine or np.max(rel) <= plan.newton_tol:
                return
        worst = idx[int(np.argmax(rel))]
        raise self._fail(FailureKind.NEWTON, t, y, np.array([worst]), step)

    def _fail(self, kind: FailureKind, t: float, y: np.ndarray, idx: np.ndarray, step: int) -> SolverError:
        k = int(idx[0])
        info = FailureInfo(kind=kind, step=step, time=float(t), variable=self.system.y_names[k], value=float(y[k]))
        return solver_error(self.plan, info)


class _SplitState:
    """``S`` and the method's coefficients for the current step (tracking splits update them)."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.tracking = plan.split.tracking
        self.S = plan.split.constant_S
        tr = self.tracking
        self.V = None if tr is None or tr.V0 is None else np.array(tr.V0, dtype=float)
        self.W = None if tr is None or tr.W0 is None else np.array(tr.W0, dtype=float)
        self.since = 0
        self.h = 0.0
        self.E: list[np.ndarray] = []
        self.A: list[list[np.ndarray]] = []
        self.B: list[np.ndarray] = []
        self.E_end = np.zeros(0)

    def start_segment(self, h: float, cf: Coefficients) -> None:
        self.h, self.since = h, 0
        self._set(cf)

    def _set(self, cf: Coefficients) -> None:
        self.E = [np.asarray(e) for e in cf.E]
        self.A = [[np.asarray(a) for a in row] for row in cf.A]
        self.B = [np.asarray(b) for b in cf.B]
        self.E_end = np.asarray(cf.E_end)

    def before_step(self, t: float, x: np.ndarray, y: np.ndarray, step: int) -> None:
        tr = self.tracking
        if tr is None:
            return
        if self.since % tr.update_every == 0:
            try:
                J = reduced_jacobian(self.plan.system, t, x, y)
                if not np.all(np.isfinite(J)):
                    raise SplitError("the reduced Jacobian is not finite")
                if tr.kind == SplitKind.DOMINANT:
                    part = track_dominant(J, tr.scale, self.V, self.W, tr.iterations)
                    self.V, self.W, self.S = part.Vb, part.Wb, part.S
                    self._set(self._lowrank_coefficients(part))
                else:
                    self.S = J
                    self._set(self.plan.method.coefficients(self.h * J))
            except (SymdaeError, np.linalg.LinAlgError) as exc:
                log.debug("split update failed: %s", exc)
                info = FailureInfo(kind=FailureKind.SPLIT, step=step, time=float(t), variable=self.plan.system.x_names[0], value=float(x[0]))
                raise solver_error(self.plan, info) from None
        self.since += 1

    def _lowrank_coefficients(self, part: DominantPart) -> Coefficients:
        """Every coefficient ``C(hS)`` of ``S = V L Wt^T`` (``Wt^T V = I``) is
        ``C(0) I + V (C(hL) - C(0)) Wt^T``: the method's own coefficients of the r x r ``hL``."""
        m = self.plan.method
        r = part.L.shape[0]
        core, base = m.coefficients(self.h * part.L), m.coefficients(np.zeros((r, r)))
        eye = np.eye(part.V.shape[0])
        lift = lambda c, c0: float(c0[0, 0]) * eye + part.V @ (np.asarray(c) - c0) @ part.Wt.T  # noqa: E731
        return Coefficients(
            E=tuple(lift(c, c0) for c, c0 in zip(core.E, base.E, strict=True)),
            E_end=lift(core.E_end, base.E_end),
            A=tuple(tuple(lift(c, c0) for c, c0 in zip(row, row0, strict=True)) for row, row0 in zip(core.A, base.A, strict=True)),
            B=tuple(lift(c, c0) for c, c0 in zip(core.B, base.B, strict=True)),
        )


def run(plan: Plan, progress: Progress | None = None) -> RawResult:
    """Integrate with the reference stepper (see the module docstring and :mod:`symdae.runtime.plan`)."""
    sys_ = plan.system
    s = plan.method.stage_count
    c = np.array(plan.method.c)
    f = plan.system.f
    count = _Counters()
    outputs = _OutputSolver(plan, count)
    split = _SplitState(plan)

    keep = plan.grid_indices
    x_out = np.empty((len(keep), sys_.n_x))
    y_out = np.empty((len(keep), sys_.n_y))
    x = plan.x0.astype(float).copy()
    y = plan.y0.astype(float).copy()
    x_out[0], y_out[0] = x, y
    slot = 1
    N = np.empty((s, sys_.n_x))
    total = plan.n_steps
    report_every = max(1, total // 200)
    start = time.perf_counter()
    n, t_start = 0, plan.t0
    for seg in plan.segments:
        h = seg.h
        split.start_segment(h, seg.coefficients)
        for k in range(seg.n_steps):
            tn = t_start + k * h
            split.before_step(tn, x, y, n + 1)
            E, A, B, S = split.E, split.A, split.B, split.S
            Y = y
            for i in range(s):
                ti = tn + c[i] * h
                if i == 0 and c[0] == 0.0:
                    Xi = x
                else:
                    Xi = E[i] @ x
                    for j in range(i):
                        Xi = Xi + h * (A[i][j] @ N[j])
                    Y = outputs.solve(ti, Xi, Y, n + 1)
                count.f += 1
                N[i] = np.asarray(f(ti, Xi, Y)).ravel() - S @ Xi
            x_new = split.E_end @ x
            for i in range(s):
                x_new = x_new + h * (B[i] @ N[i])
            _check_divergence(plan, x_new, sys_.x_names, plan.blowup, n + 1, tn + h)
            y = outputs.solve(tn + h, x_new, Y, n + 1)
            _check_divergence(plan, y, sys_.y_names, plan.blowup_y, n + 1, tn + h)
            x = x_new
            n += 1
            if slot < len(keep) and keep[slot] == n:
                x_out[slot], y_out[slot] = x, y
                slot += 1
            if progress is not None and n % report_every == 0:
                progress(n, total)
        t_start = t_start + seg.n_steps * h
    wall = time.perf_counter() - start
    return RawResult(plan.times, x_out, y_out, count.newton, count.jac, count.f, count.g, wall)


def _check_divergence(plan: Plan, v: np.ndarray, names: tuple[str, ...], limit: float, step: int, t: float) -> None:
    finite = np.isfinite(v)
    mag = np.where(finite, np.abs(v), np.inf)
    if finite.all() and mag.max(initial=0.0) <= limit:
        return
    k = int(np.argmax(mag))
    info = FailureInfo(kind=FailureKind.DIVERGENCE, step=step, time=float(t), variable=names[k], value=float(v[k]))
    raise solver_error(plan, info)
