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
phi-functions of ``hS``) or, for a dominant split ``S = V L Wt^T``, by
:meth:`~symdae.methods.tableau.Method.lowrank_coefficients` (the same phi-functions of the
r x r core ``hL``, lifted exactly): an independent check of the C stepper's Taylor and
closed-form kernels.

Speed (it must stay usable for verification at the shipped models' default settings):
the CasADi Functions are evaluated through their buffers
(:class:`~symdae.model.buffered.BufferedFunction`, the same results as a plain call
without its conversion overhead) and BLAS runs on one thread (:mod:`symdae.runtime.blas`).
On the rotor (n = 14, heerk4) a step costs 0.6 ms of CPU time with the declared split and
1.2-2.6 ms with ``dominant`` or ``relinearised`` (README "Backends",
``benchmarks/reference_cost.py``).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla

from symdae.splits.tracking import DominantPart, track_dominant
from symdae.splits.types import SplitKind
from symdae.structure import equilibrate, jacobian_from_partials
from symdae.errors import FailureInfo, FailureKind, SolverError, SplitError, SymdaeError
from symdae.methods import Coefficients
from symdae.runtime.blas import single_threaded
from symdae.runtime.limits import CHUNK_ROWS
from symdae.model.buffered import BufferedFunction
from symdae.runtime.plan import Plan, RawResult, check_start, solver_error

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
        self.g = BufferedFunction(plan.system.driven.g)
        self.jac = BufferedFunction(plan.system.driven.jac_g_y)
        self.u = plan.inputs.at
        self.count = counters
        self.blocks = [(np.array(b.indices), np.ix_(b.indices, b.indices), b.loop, b.affine) for b in plan.structure.blocks]
        # LAPACK's LU (what scipy.linalg.lu_factor/lu_solve call), without their per-call checks.
        self.getrf, self.getrs = sla.get_lapack_funcs(("getrf", "getrs"), (np.zeros((1, 1)),))

    def solve(self, t: float, x: np.ndarray, y_start: np.ndarray, step: int) -> np.ndarray:
        y = y_start.copy()
        u = self.u(t)
        for idx, square, loop, affine in self.blocks:
            if not loop:
                self.count.g += 1
                y[idx] = self._finite(self.g(t, x, y, u).ravel()[idx], idx, t, step)
                continue
            self._newton(t, x, y, u, idx, square, affine, step)
        return y

    def _finite(self, g: np.ndarray, idx: np.ndarray, t: float, step: int) -> np.ndarray:
        """``g`` (the values of outputs ``idx``), or a ``nonfinite`` failure at the first that is not finite."""
        bad = np.flatnonzero(~np.isfinite(g))
        if bad.size:
            k = int(bad[0])
            info = FailureInfo(kind=FailureKind.NONFINITE, step=step, time=float(t), variable=self.system.y_names[idx[k]],
                               value=float(g[k]))
            raise solver_error(self.plan, info)
        return g

    def _newton(self, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray, idx: np.ndarray,
                square: tuple[np.ndarray, np.ndarray], affine: bool, step: int) -> None:
        plan = self.plan
        self.count.jac += 1
        Jy = self.jac(t, x, y, u)[square]
        rows = np.flatnonzero(~np.isfinite(Jy).all(axis=1))
        if rows.size:
            # A non-finite dg/dy entry: the equation of that row's output (first row, first entry, as sd_stepper.c).
            self._finite(Jy[rows[0]], np.full(len(idx), idx[rows[0]]), t, step)
        A = np.eye(len(idx)) - Jy
        rs, cs, B = equilibrate(A)
        lu, piv, _ = self.getrf(B)
        if not np.min(np.abs(np.diag(lu))) > SINGULAR_PIVOT:
            raise self._fail(FailureKind.SINGULAR, t, y, idx, step)
        for _ in range(plan.newton_max_iter):
            self.count.g += 1
            self.count.newton += 1
            r = y[idx] - self._finite(self.g(t, x, y, u).ravel()[idx], idx, t, step)
            dy = cs * self.getrs(lu, piv, rs * r)[0]
            y[idx] -= dy
            # Converged when every component meets |dy_k| <= tol (1 + |y_k|); NaN counts as infinite.
            rel = np.abs(dy) / (1.0 + np.abs(y[idx]))
            if not np.all(np.isfinite(rel)):
                break
            if affine or np.max(rel) <= plan.newton_tol:
                return
        worst = idx[int(np.argmax(np.nan_to_num(rel, nan=np.inf)))]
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
        self.part: DominantPart | None = None
        self.partials = None if tr is None else BufferedFunction(plan.system.equations.jacobians_fn)
        self.since = 0
        self.h = 0.0
        self.cf: Coefficients | None = None
        self._cache: dict[float, Coefficients] = {}

    def start_segment(self, h: float, cf: Coefficients) -> None:
        self.h, self.since, self.cf = h, 0, cf
        self._cache = {h: cf}

    def set_step(self, h: float) -> None:
        """Coefficients for the step ``h`` (an adaptive run): cached for a constant split,
        recomputed from the current ``S`` for a split that follows the solution."""
        if h == self.h:
            return
        self.h = h
        if self.tracking is not None:
            if self.part is not None or self.tracking.kind != SplitKind.DOMINANT:
                self.cf = self._coefficients()
            return
        if h not in self._cache:
            self._cache[h] = self.plan.method.coefficients(h * self.S)
        self.cf = self._cache[h]

    def before_step(self, t: float, x: np.ndarray, y: np.ndarray, step: int) -> None:
        tr = self.tracking
        if tr is None:
            return
        if self.since % tr.update_every == 0:
            try:
                sys_ = self.plan.system
                J = jacobian_from_partials(sys_, *self.partials(t, x, y, sys_.p_values, self.plan.inputs.at(t)))
                if not np.all(np.isfinite(J)):
                    raise SplitError("the reduced Jacobian is not finite")
                if tr.kind == SplitKind.DOMINANT:
                    self.part = track_dominant(J, tr.scale, self.V, self.W, tr.iterations)
                    self.V, self.W, self.S = self.part.Vb, self.part.Wb, self.part.S
                else:
                    self.S = J
                self.cf = self._coefficients()
            except (SymdaeError, np.linalg.LinAlgError) as exc:
                log.debug("split update failed: %s", exc)
                info = FailureInfo(kind=FailureKind.SPLIT, step=step, time=float(t), variable=self.plan.system.x_names[0], value=float(x[0]))
                raise solver_error(self.plan, info) from None
        self.since += 1

    def _coefficients(self) -> Coefficients:
        """The method's coefficients of ``hS``: dense for a relinearised ``S``; for a dominant
        ``S = V L Wt^T`` from the r x r ``hL`` (:meth:`~symdae.methods.tableau.Method.lowrank_coefficients`)."""
        if self.part is None:
            return self.plan.method.coefficients(self.h * self.S)
        return self.plan.method.lowrank_coefficients(self.part.V, self.h * self.part.L, self.part.Wt)


class _Stepper:
    """One step of the scheme (module docstring) with the local error estimate."""

    def __init__(self, plan: Plan, count: _Counters) -> None:
        self.plan = plan
        self.count = count
        self.outputs = _OutputSolver(plan, count)
        self.split = _SplitState(plan)
        self.c = np.array(plan.method.c)
        self.s = plan.method.stage_count
        self.f = BufferedFunction(plan.system.driven.f)
        #: The time whose input rows a step's stages use (an adaptive step's middle; None: each stage's own).
        self.piece: float | None = None
        self.u = lambda t: plan.inputs.at(t, self.piece)
        self.outputs.u = self.u
        self.N = np.empty((self.s + 1, plan.system.n_x))
        self.fsal: tuple[float, np.ndarray] | None = None

    def step(self, tn: float, t_next: float, h: float, x: np.ndarray, y: np.ndarray, n: int,
             estimate: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``(x_{n+1}, y_{n+1}, estimate, f(t_next, x_{n+1}, y_{n+1}))`` from ``(tn, x, y)``;
        stage 0 reuses :attr:`fsal` when it was computed at exactly ``tn``."""
        sp, s, c, N, sys_ = self.split, self.s, self.c, self.N, self.plan.system
        sp.before_step(tn, x, y, n)
        cf, S = sp.cf, sp.S
        Y = y
        nsol = self.plan.method.solution_stages
        for i in range(s if estimate else nsol):  # the stages after nsol serve only the estimate
            ti = tn + c[i] * h
            if i == 0 and c[0] == 0.0:
                Xi = x
                if self.fsal is not None and self.fsal[0] == ti:
                    N[i] = self._finite(self.fsal[1], ti, n) - S @ Xi
                    continue
            else:
                Xi = cf.E[i] @ x
                for j in range(i):
                    Xi = Xi + h * (cf.A[i][j] @ N[j])
                Y = self.outputs.solve(ti, Xi, Y, n)
            self.count.f += 1
            N[i] = self._finite(self.f(ti, Xi, Y, self.u(ti)).ravel(), ti, n) - S @ Xi
        x_new = cf.E_end @ x
        for i in range(nsol):
            x_new = x_new + h * (cf.B[i] @ N[i])
        _check_divergence(self.plan, x_new, sys_.x_names, self.plan.blowup, n, tn + h)
        y_new = self.outputs.solve(tn + h, x_new, Y, n)
        _check_divergence(self.plan, y_new, sys_.y_names, self.plan.blowup_y, n, tn + h)
        if not estimate:
            return x_new, y_new, None, None
        self.count.f += 1
        f_next = self.f(t_next, x_new, y_new, self.u(t_next)).ravel()
        N[s] = f_next - S @ x_new
        est = np.zeros(sys_.n_x)
        for i in range(s + 1):
            est = est + h * (cf.D[i] @ N[i])
        return x_new, y_new, est, f_next


    def _finite(self, f: np.ndarray, t: float, step: int) -> np.ndarray:
        """``f`` at a stage, or a ``nonfinite`` failure at the first state whose ``f`` is not finite."""
        bad = np.flatnonzero(~np.isfinite(f))
        if bad.size:
            k = int(bad[0])
            info = FailureInfo(kind=FailureKind.NONFINITE, step=step, time=float(t), variable=self.plan.system.x_names[k],
                               value=float(f[k]))
            raise solver_error(self.plan, info)
        return f


def run(plan: Plan, progress: Progress | None = None) -> RawResult:
    """Integrate with the reference stepper (see the module docstring and :mod:`symdae.runtime.plan`),
    with BLAS on one thread (:mod:`symdae.runtime.blas`: its operations are small)."""
    with single_threaded():
        if plan.tolerance is not None:
            return _run_adaptive(plan, progress)
        return _run_fixed(plan, progress)


def _run_fixed(plan: Plan, progress: Progress | None) -> RawResult:
    """The fixed-step run of ``sd_steps``: the segments of the plan, step after step."""
    sys_ = plan.system
    count = _Counters()
    stepper = _Stepper(plan, count)
    estimate = bool(plan.method.embedded)
    est_sum, est_max = np.zeros(sys_.n_x), np.zeros(sys_.n_x)

    keep = plan.grid_indices
    x_out = np.empty((len(keep), sys_.n_x))
    y_out = np.empty((len(keep), sys_.n_y))
    x = plan.x0.astype(float).copy()
    y = plan.y0.astype(float).copy()
    check_start(plan, y)
    x_out[0], y_out[0] = x, y
    slot = 1
    total = plan.n_steps
    report_every = max(1, total // 200)
    start = time.perf_counter()
    n, t_start = 0, plan.t0
    for seg in plan.segments:
        h = seg.h
        stepper.split.start_segment(h, seg.coefficients)
        stepper.fsal = None
        for k in range(seg.n_steps):
            tn, t_next = t_start + k * h, t_start + (k + 1) * h
            x, y, est, f_next = stepper.step(tn, t_next, h, x, y, n + 1, estimate)
            if est is not None:
                stepper.fsal = (t_next, f_next)
                np.add(est_sum, np.abs(est), out=est_sum)
                np.maximum(est_max, np.abs(est), out=est_max)
            n += 1
            if slot < len(keep) and keep[slot] == n:
                x_out[slot], y_out[slot] = x, y
                slot += 1
            if progress is not None and n % report_every == 0:
                progress(n, total)
        t_start = t_start + seg.n_steps * h
    wall = time.perf_counter() - start
    return RawResult(plan.times, x_out, y_out, count.newton, count.jac, count.f, count.g, wall, est_sum, est_max)


def _run_adaptive(plan: Plan, progress: Progress | None) -> RawResult:
    """The adaptive run of ``sd_evolve`` (sd_stepper.h), step for step the same algorithm with
    the same controller (:class:`~symdae.runtime.controller.Controller`)."""
    tol = plan.tolerance
    assert tol is not None
    ctl = tol.controller
    sys_ = plan.system
    count = _Counters()
    stepper = _Stepper(plan, count)
    stepper.split.start_segment(plan.segments[0].h, plan.segments[0].coefficients)
    q = float(tol.order)
    x, y, t = plan.x0.astype(float).copy(), plan.y0.astype(float).copy(), plan.t0
    check_start(plan, y)
    ts, xs, ys, step_t, step_h = [t], [x], [y], [], []
    est_sum, est_max = np.zeros(sys_.n_x), np.zeros(sys_.n_x)
    h_prop, err_prev, reject_prev, worst = tol.h0, ctl.err_floor, False, 0
    next_grid, attempts, accepted, rejected = 0, 0, 0, 0
    span = abs(plan.t_end - plan.t0)
    start = time.perf_counter()
    stops = tol.stops if tol.stops is not None else np.zeros(0)
    grid, dense = tol.grid, tol.grid is not None
    next_stop, chunk_rows, chunk_steps = 0, 0, 0
    p3_prev: tuple[float, np.ndarray] | None = None  # dense output: (h, p3) of the last accepted step
    eint: tuple[float, float] | None = None  # (h, interpolation error) of the last step that could estimate it
    land = False  # the next step ends at the next grid time
    while t < plan.t_end:
        if chunk_rows >= CHUNK_ROWS or chunk_steps >= CHUNK_ROWS:  # where sd_evolve returns SD_MORE
            chunk_rows = chunk_steps = 0
        while next_stop < len(stops) and stops[next_stop] <= t:
            next_stop += 1
        stop = stops[next_stop] if next_stop < len(stops) else math.inf
        h = min(h_prop, tol.h_max)
        end = plan.t_end
        if dense:
            if next_grid + (CHUNK_ROWS - chunk_rows) < len(grid):
                end = grid[next_grid + (CHUNK_ROWS - chunk_rows) - 1]  # the last grid time whose row fits the chunk
            # Past the next grid time only where the interpolation is predicted to meet the tolerance (error ~ h^4);
            # else it is the target (within two steps of it: two even steps, not a sliver).
            r = h / eint[0] if eint is not None else 0.0
            if t + 2.0 * h > grid[next_grid] and (land or eint is None or eint[1] * r * r * r * r > 1.0):
                end = min(end, grid[next_grid])
        target = min(end, stop)
        hits = h >= target - t
        if hits:
            h = target - t
        elif 2.0 * h > target - t:
            h = 0.5 * (target - t)  # two even steps, not a sliver, to the target
        if ctl.too_small(h, t, span):
            info = FailureInfo(kind=FailureKind.STEP_SIZE, step=accepted + 1, time=float(t), variable=sys_.x_names[worst], value=float(x[worst]))
            raise solver_error(plan, info)
        attempts += 1
        if attempts > tol.max_steps:
            info = FailureInfo(kind=FailureKind.MAX_STEPS, step=accepted + 1, time=float(t), variable=sys_.x_names[0], value=float(x[0]))
            raise solver_error(plan, info)
        stepper.split.set_step(h)
        t_next = target if hits else t + h
        stepper.piece = t + 0.5 * (t_next - t)
        try:
            if dense and (stepper.fsal is None or stepper.fsal[0] != t):  # f at the start, for the interpolation
                count.f += 1
                stepper.fsal = (t, stepper._finite(stepper.f(t, x, y, stepper.u(t)).ravel(), t, accepted + 1))
            x_new, y_new, est, f_next = stepper.step(t, t_next, h, x, y, accepted + 1, True)
        except SolverError as exc:
            stepper.piece = None
            if exc.info is None or exc.info.kind not in (FailureKind.NEWTON, FailureKind.DIVERGENCE, FailureKind.NONFINITE):
                raise
            # Not converged, blown up or out of the equations' domain in a trial step: retry with a quarter of the step.
            worst = sys_.x_index.get(exc.info.variable, 0)
            rejected += 1
            h_prop, reject_prev = ctl.failed(tol.h0, h), True
            continue
        stepper.piece = None
        assert est is not None
        sc = tol.atol + tol.rtol * np.maximum(np.abs(x), np.abs(x_new))
        e2 = np.nan_to_num((est / sc) ** 2, nan=np.inf)
        err = math.sqrt(float(np.sum(e2)) / sys_.n_x)
        worst = int(np.argmax(e2))
        if dense and err <= 1.0:
            assert stepper.fsal is not None
            p3 = (12.0 * (x - x_new) / h + 6.0 * (stepper.fsal[1] + f_next)) / (h * h)
            e_int = _dense_error(p3, p3_prev, h, sc)
            if next_grid < len(grid) and grid[next_grid] < t_next and not e_int <= 1.0:
                rejected += 1  # the interpolation would miss the tolerance: end at the grid time
                land = True
                continue
            if not math.isnan(e_int):
                eint = (h, e_int)
        if err <= 1.0:
            h_prop, err_prev = ctl.accepted(tol.h0, h, err, err_prev, q, reject_prev, hits, h_prop)
            reject_prev = False
            if dense:
                assert stepper.fsal is not None
                while next_grid < len(grid) and grid[next_grid] < t_next:
                    xd, yd = _hermite(t, h, x, stepper.fsal[1], x_new, f_next, y, y_new, grid[next_grid])
                    ts.append(grid[next_grid])
                    xs.append(xd)
                    ys.append(stepper.outputs.solve(grid[next_grid], xd, yd, accepted + 1))
                    next_grid += 1
                    chunk_rows += 1
                p3_prev, land = (h, p3), False
            t, x, y = t_next, x_new, y_new
            stepper.fsal = (t_next, f_next)
            if hits and t == stop:  # the inputs may jump here: the outputs with the values from here on
                y = stepper.outputs.solve(t, x, y, accepted + 1)
                stepper.fsal = None
                p3_prev = eint = None  # the derivatives may jump here
            np.add(est_sum, np.abs(est), out=est_sum)
            np.maximum(est_max, np.abs(est), out=est_max)
            accepted += 1
            chunk_steps += 1
            step_t.append(t)
            step_h.append(h)
            if grid is None or (next_grid < len(grid) and t == grid[next_grid]):
                ts.append(t)
                xs.append(x)
                ys.append(y)
                chunk_rows += 1
                if grid is not None:
                    next_grid += 1
            if progress is not None and span > 0:
                progress(int(1000 * abs(t - plan.t0) / span), 1000)
        else:
            rejected += 1
            h_prop, reject_prev = ctl.rejected(tol.h0, h, err, q), True
    wall = time.perf_counter() - start
    return RawResult(np.array(ts), np.array(xs), np.array(ys).reshape(len(ts), sys_.n_y), count.newton, count.jac, count.f,
                     count.g, wall, est_sum, est_max, np.array(step_t), np.array(step_h), rejected)


def _dense_error(p3: np.ndarray, p3_prev: tuple[float, np.ndarray] | None, h: float, sc: np.ndarray) -> float:
    """``dense_error`` of sd_stepper.c: the weighted RMS norm of ``max|x| h^4 / 384``, ``x``
    from the change of the cubic's third derivative ``p3`` since the last accepted step (NaN without one)."""
    if p3_prev is None:
        return math.nan
    w = h * h * h * h / 384.0 / (0.5 * (h + p3_prev[0]))
    e2 = np.nan_to_num((w * np.abs(p3 - p3_prev[1]) / sc) ** 2, nan=np.inf)
    return math.sqrt(float(np.sum(e2)) / len(p3))


def _hermite(t: float, h: float, x0: np.ndarray, f0: np.ndarray, x1: np.ndarray, f1: np.ndarray, y0: np.ndarray,
             y1: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Dense output at ``tau`` inside the step ``(t, t + h)`` (``dense_rows`` in sd_stepper.c, the
    same operations): ``x`` by cubic Hermite interpolation of ``(x0, f0)`` and ``(x1, f1)``, and the
    guess for ``y`` on the straight line between ``y0`` and ``y1``."""
    th = (tau - t) / h
    u = 1.0 - th
    h00, h10, h01, h11 = (1.0 + 2.0 * th) * u * u, th * u * u * h, th * th * (3.0 - 2.0 * th), -th * th * u * h
    return h00 * x0 + h10 * f0 + h01 * x1 + h11 * f1, y0 + th * (y1 - y0)


def _check_divergence(plan: Plan, v: np.ndarray, names: tuple[str, ...], limit: float, step: int, t: float) -> None:
    finite = np.isfinite(v)
    mag = np.where(finite, np.abs(v), np.inf)
    if finite.all() and mag.max(initial=0.0) <= limit:
        return
    k = int(np.argmax(mag))
    info = FailureInfo(kind=FailureKind.DIVERGENCE, step=step, time=float(t), variable=names[k], value=float(v[k]))
    raise solver_error(plan, info)
