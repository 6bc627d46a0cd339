"""Compiled backend: the whole time loop runs in C, in the integrator object of
``runtime/c/sd_stepper.h`` (``sd_integrator``).

An :class:`Integrator` owns the C integrator's memory (a NumPy buffer whose size the library
reports, ``sd_integrator_size``) and the structs it points to (:mod:`symdae.runtime.binding`):
the method, the split's blocks, the options. It is made once per library, method, split
structure and kind of run, kept (:func:`integrator`), and every run only resets it: the
parameter values, the split's values (``S`` of these parameters; the coefficient sets cached
per step size are computed again only when they changed), the inputs and the initial state.
A fixed-step run is one ``sd_steps`` call per segment (:mod:`symdae.runtime.plan`), an
adaptive one ``sd_evolve`` calls in chunks of stored rows. The trajectory comes back in NumPy
arrays; failures are reported exactly like the reference backend (the same
:class:`~symdae.errors.SolverError` text and :class:`~symdae.errors.FailureInfo`).

The coefficients of the dense blocks of ``S`` (phi-functions of ``h S_b`` by the kernel of
sd_phi.c, closed forms for 1 x 1 and 2 x 2 blocks; diagonal ones for modal blocks) and the
consistent initial outputs are computed in C.
"""

from __future__ import annotations

import ctypes as C
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from symdae.codegen.build import Build
from symdae.errors import BindingError, FailureInfo, LimitError, SolverError, force_hint, option
from symdae.methods import Method
from symdae.runtime import binding
from symdae.runtime.binding import (
    INPUT_FN,
    PROGRESS,
    Library,
    SdAdapt,
    SdController,
    SdFail,
    SdInputs,
    SdMethod,
    SdModal,
    SdOptions,
    SdOutput,
    SdReport,
    SdSplit,
    SdTableau,
)
from symdae.runtime.inputs import InputTable, SignalInputs
from symdae.runtime.layout import MethodArrays, SplitLayout, method_arrays, split_layout
from symdae.runtime.limits import CHUNK_ROWS, MAX_STORED_BYTES, stored_rows
from symdae.runtime.modal import modal_estimate_bound, modal_states
from symdae.runtime.plan import BLOWUP_FACTOR, Plan, RawResult, Tolerance, solver_error
from symdae.structure import INIT_NEWTON_MAX_ITER, INIT_NEWTON_TOL, judge_loop, newton_outputs

log = logging.getLogger(__name__)

#: The memory the coefficient sets of an adaptive run may take (at most ``SD_NSLOT_MAX`` sets).
CACHE_BYTES = 256 * 2**20
#: Integrators kept for reuse (each holds its model's work arrays).
KEEP = 16


def _addr(a: np.ndarray | None) -> int:
    """The address of a contiguous array's data (0 for None or an empty array)."""
    return a.ctypes.data if a is not None and a.size else 0


#: The values of a modal layout (:class:`~symdae.runtime.modal.ModalBlocks`) that follow ``S``; the others are its structure.
_MODAL_VALUES = ("Q", "lam", "d", "pair", "W")


def _array(a: np.ndarray, dtype: type) -> np.ndarray:
    """A contiguous copy of ``a`` (at least one element, so that its address is valid)."""
    out = np.array(a, dtype=dtype).ravel()
    return out if out.size else np.zeros(1, dtype=dtype)


class Integrator:
    """A C integrator (``sd_integrator``) of one library, method and split structure.

    Parameters
    ----------
    library
        The loaded model library.
    method
        The run's method.
    layout
        The split's layout (its structure fixes the memory; its values are loaded per run by
        :meth:`load_split`).
    nslot
        Coefficient sets cached (one per step size).
    n_x, n_y
        The model's states and outputs.

    Raises
    ------
    SolverError
        The split cannot run in the compiled stepper (``sd_integrator_init``: a split that
        follows the solution without the generated partial Jacobians).
    """

    def __init__(self, library: Library, method: Method, layout: SplitLayout, nslot: int, n_x: int, n_y: int) -> None:
        self.library = library
        self.lock = threading.Lock()
        lib = library.lib
        ma = method_arrays(method)
        self._method_keep = self._method_struct(ma)
        self._split_arrays(layout)
        size = lib.sd_integrator_size(library.model, C.addressof(self.method), C.addressof(self.split), nslot)
        self.memory = np.zeros(size // 8 + 1)
        self.address = self.memory.ctypes.data
        rc = lib.sd_integrator_init(self.address, size, library.model, C.addressof(self.method), C.addressof(self.split),
                                    nslot)
        if rc:
            raise SolverError(f"the compiled stepper cannot run this split (sd_integrator_init returned {rc}): a split that "
                              "follows the solution needs the generated partial Jacobians (models up to TRACK_NX_MAX "
                              "states), a rank of at most SD_RANK_MAX = 16 and an update interval of at least 1")
        self.report = SdReport.from_address(lib.sd_report_of(self.address))
        self.x = np.ctypeslib.as_array((C.c_double * n_x).from_address(lib.sd_state_x(self.address)))
        self.y = np.ctypeslib.as_array((C.c_double * max(n_y, 1)).from_address(lib.sd_state_y(self.address)))
        self.n_entry = method_arrays(method).tableau.n_entry
        self.options = SdOptions()
        self._options_key: tuple | None = None
        self._inputs_of: InputTable | SignalInputs | None = None
        self.inputs = SdInputs()
        self._inputs_keep: tuple[object, ...] = ()
        #: The first error a signal raised in the input callback (re-raised after the run).
        self.input_errors: list[Exception] = []
        self.p = np.zeros(1)
        #: The loop matrices at the last start that were judged index 1 (the same matrices need no new judgement).
        self._judged = np.zeros(0)

    def _method_struct(self, ma: MethodArrays) -> list[np.ndarray]:
        tab = ma.tableau
        keep = [_array(a, dt) for a, dt in ((tab.c, float), (tab.start, np.int32), (tab.w, float), (tab.k, np.int32),
                                            (tab.ic, np.int32), (ma.c, float), (ma.az, float), (ma.bz, float), (ma.dz, float))]
        c, start, w, k, ic, nodes, az, bz, dz = keep
        self.tableau = SdTableau(tab.ns, len(tab.c), tab.pmax, tab.nerr, _addr(c), _addr(start), _addr(w), _addr(k), _addr(ic))
        self.method = SdMethod(C.addressof(self.tableau), _addr(nodes), _addr(az), _addr(bz), _addr(dz) if ma.dz.size else 0,
                               ma.solution_stages)
        return keep

    def _split_arrays(self, layout: SplitLayout) -> None:
        """Own copies of the split's arrays (fixed addresses; :meth:`load_split` refreshes the values)."""
        lay, mod = layout.blocks, layout.modal
        self.blk_size, self.blk_idx = _array(lay.blk_size, np.int32), _array(lay.blk_idx, np.int32)
        self.blk_S = _array(lay.blk_S, float)
        self.modal = None
        if mod is not None:
            self.modal_arrays = {name: _array(getattr(mod, name), float if name in _MODAL_VALUES else np.int32)
                                 for name in ("size", "idx", "Q", "lam", "d", "npair", "pair", "general", "W", "nread",
                                              "read", "nrow", "row", "state_blk", "state_pos", "other")}
            a = {k: _addr(v) for k, v in self.modal_arrays.items()}
            self.modal = SdModal(len(mod.size), a["size"], a["idx"], a["Q"], a["lam"], a["d"], a["npair"], a["pair"],
                                 a["general"], a["W"], a["nread"], a["read"], a["nrow"], a["row"], int(mod.sparse),
                                 a["state_blk"], a["state_pos"], len(mod.other), a["other"])
        self.tracking = [_array(v, float) if v is not None else np.zeros(1) for v in (layout.scale, layout.V0, layout.W0)]
        scale, V0, W0 = self.tracking
        self.split = SdSplit(int(layout.kind), len(lay.blk_size), _addr(self.blk_size), _addr(self.blk_idx), _addr(self.blk_S),
                             C.addressof(self.modal) if self.modal is not None else 0, layout.update_every, layout.rank,
                             layout.iterations, _addr(scale), _addr(V0), _addr(W0))

    def load_split(self, layout: SplitLayout) -> None:
        """The values of ``layout`` (of the structure this integrator was made for): ``S`` of the
        dense blocks, the modal blocks' eigenvectors, eigenvalues and scaling, the tracking
        split's settings and initial bases; the cached coefficient sets are dropped when ``S``
        changed."""
        fresh = [(self.blk_S, layout.blocks.blk_S)]
        if layout.modal is not None:
            fresh += [(self.modal_arrays[k], getattr(layout.modal, k)) for k in _MODAL_VALUES]
        changed = False
        for own, new in fresh:
            if new.size and not np.array_equal(own[: new.size], new.ravel()):
                own[: new.size] = new.ravel()
                changed = True
        for own, new in zip(self.tracking, (layout.scale, layout.V0, layout.W0), strict=True):
            if new is not None:
                own[: new.size] = new.ravel()
        self.split.update_every, self.split.iterations = layout.update_every, layout.iterations
        if changed:
            self.library.lib.sd_split_changed(self.address)

    def set_run(self, plan: Plan) -> None:
        """Options, parameters and inputs of ``plan``."""
        key = (plan.newton_tol, plan.newton_max_iter)
        if key != self._options_key:
            self.options = SdOptions(plan.newton_tol, plan.newton_max_iter, INIT_NEWTON_TOL, INIT_NEWTON_MAX_ITER, BLOWUP_FACTOR)
            self.library.lib.sd_set_options(self.address, C.addressof(self.options))
            self._options_key = key
        p = plan.system.p_values
        if self.p.size < max(p.size, 1):
            self.p = np.zeros(max(p.size, 1))
        self.p[: p.size] = p
        self.input_errors.clear()
        if plan.inputs is not self._inputs_of:
            if isinstance(plan.inputs, SignalInputs):
                fn = INPUT_FN(_input_callback(plan.inputs, self.input_errors))
                self._inputs_keep = (fn,)
                self.inputs = SdInputs(0, 0, 0, C.cast(fn, C.c_void_p).value)
            else:
                self._inputs_keep = (_array(plan.inputs.t, float), _array(plan.inputs.v, float))
                t, v = self._inputs_keep
                self.inputs = SdInputs(len(plan.inputs.t), _addr(t), _addr(v), 0)
            self._inputs_of = plan.inputs
        self.library.lib.sd_set_data(self.address, _addr(self.p), C.addressof(self.inputs))

    def start(self, plan: Plan) -> np.ndarray:
        """Reset to ``(plan.t0, plan.x0)`` with consistent outputs, solved in C
        (``sd_reset``: full Newton from zero with the stopping rule of
        :func:`~symdae.structure.newton_outputs`); where the C iteration does not converge,
        :func:`~symdae.structure.newton_outputs` decides: its solution is used, or its typed
        error (naming the loop; ``IndexError1`` for a singular ``I - dg/dy``) is raised.
        The system must be index 1 there: every loop's ``I - dg_L/dy_L`` at the start, formed in C
        (``sd_loop_matrices``), is judged by :func:`~symdae.structure.judge_loop`, as
        :func:`~symdae.runtime.plan.check_start` does. Returns the outputs (a copy)."""
        x0 = np.ascontiguousarray(plan.x0, dtype=float)
        rc = self.library.lib.sd_reset(self.address, plan.t0, _addr(x0), 0)
        if rc and plan.system.n_y:
            log.info("initial outputs: the C iteration did not converge (code %d); solving them in Python", rc)
            y = np.ascontiguousarray(newton_outputs(plan.system_at_start, plan.t0, plan.x0), dtype=float)
            self.library.lib.sd_set_outputs(self.address, _addr(y))
        y0 = self.y[: plan.system.n_y].copy()
        loops = plan.structure.loops
        if loops:
            mats = np.empty(sum(len(b.indices) ** 2 for b in loops))
            self.library.lib.sd_loop_matrices(self.address, _addr(mats))
            if np.array_equal(mats, self._judged):
                return y0
            o, system = 0, plan.system_at_start
            for block in loops:
                n = len(block.indices)
                judge_loop(system, mats[o:o + n * n].reshape(n, n).T, np.array(block.indices), plan.t0)
                o += n * n
            self._judged = mats
        return y0

    def coefficients(self, plan: Plan, h: float) -> None:
        """Make the coefficient set of the step ``h`` current (computed in C, or cached).

        Raises
        ------
        SolverError
            If the phi-functions of ``h S`` cannot be formed (``S`` not finite).
        """
        if self.library.lib.sd_coefficients(self.address, h):
            raise SolverError(f"split '{plan.split.name}': the phi-functions of h S (h = {h:g}) cannot be formed; "
                              "S is not finite")

    def failure(self, plan: Plan) -> Exception:
        """The :class:`~symdae.errors.SolverError` of the failure the integrator reports, or the
        error a signal raised in the input callback (which made the steps fail)."""
        if self.input_errors:
            return self.input_errors[0]
        return _solver_error(self.library, plan, self.report.fail)

    def coefficient_set(self, layout: SplitLayout) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """The current coefficient set (after :meth:`coefficients`): per dense block its
        ``(n_entry, m, m)`` entries, per modal block its ``(n_entry, m)`` entries (copies; sd_modal: on a
        pair ``(alpha, gamma)`` of ``alpha I + gamma B``, on a single mode the diagonal entry)."""
        ne = self.n_entry
        dense_m = [int(m) for m in layout.blocks.blk_size]
        modal_m = [] if layout.modal is None else [int(m) for m in layout.modal.size]
        total = ne * (sum(m * m for m in dense_m) + sum(modal_m))
        ptr = self.library.lib.sd_current_set(self.address)
        data = np.ctypeslib.as_array((C.c_double * total).from_address(ptr)) if total else np.zeros(0)
        dense, modal, o = [], [], 0
        for m in dense_m:
            dense.append(data[o:o + ne * m * m].reshape(ne, m, m).copy())
            o += ne * m * m
        for m in modal_m:
            modal.append(data[o:o + ne * m].reshape(ne, m).copy())
            o += ne * m
        return tuple(dense), tuple(modal)


def nslot_of(plan: Plan, layout: SplitLayout, library: Library) -> int:
    """Coefficient sets an integrator of ``plan`` caches: one per segment of a fixed-step run; for
    an adaptive run as many as :data:`CACHE_BYTES` hold, at most ``SD_NSLOT_MAX``."""
    if plan.tolerance is None:
        return len(plan.segments)
    n_entry = method_arrays(plan.method).tableau.n_entry
    nmod = layout.modal.n_states if layout.modal is not None else 0
    slot = n_entry * max(layout.blocks.sum_mm + nmod, 1)
    return int(max(1, min(library.constants["SD_NSLOT_MAX"], CACHE_BYTES // (8 * slot))))


#: Kept integrators by (library, method identity, split structure, nslot), each with its method
#: (held, so that its identity is not reused while kept).
_INTEGRATORS: OrderedDict[tuple, tuple[Method, Integrator]] = OrderedDict()


@contextmanager
def integrator(library: Library, method: Method, layout: SplitLayout, nslot: int, n_x: int, n_y: int) -> Iterator[Integrator]:
    """The kept :class:`Integrator` of this library, method, split structure and ``nslot``,
    made on first use (at most :data:`KEEP` are kept, least recently used dropped); a new one
    while it is in use by another thread. Its split's values are those of ``layout``."""
    key = (library.path, id(method), layout.structure, nslot)
    kept = _INTEGRATORS.get(key)
    if kept is None:
        kept = _INTEGRATORS[key] = (method, Integrator(library, method, layout, nslot, n_x, n_y))
        while len(_INTEGRATORS) > KEEP:
            _INTEGRATORS.popitem(last=False)
    _INTEGRATORS.move_to_end(key)
    it = kept[1]
    if not it.lock.acquire(blocking=False):
        it = Integrator(library, method, layout, nslot, n_x, n_y)
        it.lock.acquire()
    try:
        it.load_split(layout)
        yield it
    finally:
        it.lock.release()


def _input_callback(inputs: SignalInputs, errors: list[Exception]) -> Callable[[float, float, object], None]:
    """``sd_inputs.fn`` for ``inputs``: the values at ``t`` (on the row interval of ``piece``
    unless it is NaN) into ``u``; a signal's error is kept in ``errors`` and NaN given instead,
    so that the step fails and the run stops (the error is raised after it, :meth:`Integrator.failure`)."""
    nu = len(inputs.names)

    def fn(t: float, piece: float, u: object) -> None:
        try:
            values = inputs.at(t, None if piece != piece else piece) if not errors else np.full(nu, np.nan)
        except Exception as exc:  # noqa: BLE001  (any error of a user's signal; C cannot carry it)
            errors.append(exc)
            values = np.full(nu, np.nan)
        for k in range(nu):
            u[k] = values[k]  # type: ignore[index]

    return fn


def load_library(path: Path) -> Library:
    """The model library at ``path``, loaded and checked (:func:`symdae.runtime.binding.load`)."""
    library = binding.load(Path(path))
    if library.model is None:
        raise BindingError(f"{path}: not a model library (no sd_the_model)")
    return library


def run(plan: Plan, progress: Callable[[int, int], None] | None, build: Build,
        layout: SplitLayout | None = None) -> RawResult:
    """Integrate with the compiled stepper (contract: :mod:`symdae.runtime.plan`); ``layout``:
    the split's (:func:`~symdae.runtime.layout.split_layout`, made here if not given).

    Each segment of a fixed-step run is one ``sd_steps`` call that continues from the
    previous one's end; the rows each call stores are merged onto the plan's grid.
    """
    library = load_library(build.library)
    layout = split_layout(plan.system, plan.split) if layout is None else layout
    with integrator(library, plan.method, layout, nslot_of(plan, layout, library), plan.system.n_x, plan.system.n_y) as it:
        it.set_run(plan)
        y0 = it.start(plan)
        if plan.tolerance is not None:
            return _run_adaptive(it, plan, plan.tolerance, y0, progress)
        return _run_fixed(it, plan, layout, y0, progress)


def _run_fixed(it: Integrator, plan: Plan, layout: SplitLayout, y0: np.ndarray,
               progress: Callable[[int, int], None] | None) -> RawResult:
    lib = it.library.lib
    sys_ = plan.system
    nx, ny = sys_.n_x, max(sys_.n_y, 1)
    mod = layout.modal
    est_sum, est_max = np.zeros(nx), np.zeros(nx)
    total, last = plan.n_steps, len(plan.segments) - 1
    # One sd_steps stores the plan's grid: it keeps max |x| (not with modal blocks: their states are formed here).
    absmax = np.abs(np.asarray(plan.x0, dtype=float)) if last == 0 and mod is None else None
    parts, wall, first, t_start = [], 0.0, 0, plan.t0
    for k, seg in enumerate(plan.segments):
        it.coefficients(plan, seg.h)
        rows = stored_rows(seg.n_steps, plan.every) - 1  # sd_steps stores the steps, not the start
        t_out, x_out, y_out = np.empty(rows + 1), np.empty((rows + 1, nx)), np.empty((rows + 1, ny))
        x_out[0], y_out[0, : sys_.n_y] = plan.x0, y0
        z_out = np.empty((rows, mod.n_states)) if mod is not None else None
        cb = PROGRESS(lambda done, _n, off=first: progress(off + done, total)) if progress is not None else None
        out = SdOutput(rows, t_out.ctypes.data + 8, x_out.ctypes.data + 8 * nx, y_out.ctypes.data + 8 * ny, _addr(z_out),
                       0, 0, 0, 0, 0, est_sum.ctypes.data, est_max.ctypes.data, _addr(absmax),
                       C.cast(cb, C.c_void_p).value if cb else 0)
        start = time.perf_counter()
        rc = lib.sd_steps(it.address, t_start, seg.h, seg.n_steps, plan.every, C.addressof(out))
        if rc == 0 and z_out is not None:
            modal_states(mod, z_out, x_out[1:])
            if k < last:  # the next segment starts from the states formed here, as stored
                lib.sd_set_state(it.address, t_start + seg.n_steps * seg.h, _addr(np.ascontiguousarray(x_out[-1])),
                                 _addr(np.ascontiguousarray(y_out[-1])))
        wall += time.perf_counter() - start
        if rc != 0:
            raise it.failure(plan)
        parts.append((first, x_out, y_out))
        first, t_start = first + seg.n_steps, t_start + seg.n_steps * seg.h
    if mod is not None:
        for est in (est_sum, est_max):
            modal_estimate_bound(mod, est)
    if last == 0:  # one sd_steps stored exactly the plan's grid, at the times plan.times computes
        _, x_all, y_all = parts[0]
        times = t_out
        times[0], times[-1] = plan.t0, plan.t_end
    else:
        x_all, y_all = _merged(plan, parts)
        times = plan.times
    counts = it.report.counts
    return RawResult(times, x_all, y_all[:, : sys_.n_y], counts.newton, counts.jac, counts.f, counts.g, wall,
                     est_sum, est_max, x_absmax=absmax)


def _merged(plan: Plan, parts: list[tuple[int, np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The rows of the plan's grid from the segments' stored rows (``parts``: the steps before
    each segment, its rows with its start in row 0)."""
    steps, xs, ys = [np.array([0])], [parts[0][1][:1]], [parts[0][2][:1]]
    for (first, x_out, y_out), seg in zip(parts, plan.segments, strict=True):
        local = np.arange(plan.every, seg.n_steps + 1, plan.every)
        steps.append(first + np.append(local, seg.n_steps)[: len(x_out) - 1])
        xs.append(x_out[1:])
        ys.append(y_out[1:])
    sel = np.searchsorted(np.concatenate(steps), plan.grid_indices)
    return np.concatenate(xs)[sel], np.concatenate(ys)[sel]


def controller_struct(tol: Tolerance) -> SdController:
    """The ``sd_controller`` of a tolerance's :class:`~symdae.runtime.controller.Controller`."""
    ctl = tol.controller
    lattice = (C.c_double * len(ctl.lattice))(*ctl.lattice)
    return SdController(ctl.safety, ctl.alpha, ctl.beta, ctl.fac_max, ctl.fac_min, ctl.reject_alpha, ctl.fail_factor,
                        ctl.err_floor, ctl.err_min, ctl.h_min_rel, lattice)


def _run_adaptive(it: Integrator, plan: Plan, tol: Tolerance, y0: np.ndarray,
                  progress: Callable[[int, int], None] | None) -> RawResult:
    """``sd_evolve`` in chunks of :data:`CHUNK_ROWS` stored rows and accepted steps."""
    lib = it.library.lib
    sys_ = plan.system
    nx, ny = sys_.n_x, max(sys_.n_y, 1)
    atol = np.ascontiguousarray(tol.atol, dtype=float)
    grid = None if tol.grid is None else np.ascontiguousarray(tol.grid, dtype=float)
    stops = None if tol.stops is None else np.ascontiguousarray(tol.stops, dtype=float)
    # Dense output needs the whole f at a step's ends; a sparse modal run evaluates only its coupled rows.
    dense = grid is not None and not (it.modal is not None and it.modal.sparse)
    if grid is not None and not dense:
        log.info("no dense output with the sparse modal blocks of this split: every output time ends a step")
    adapt = SdAdapt(tol.rtol, _addr(atol), tol.h0, tol.h_max, plan.t_end, tol.max_steps, _addr(grid),
                    0 if grid is None else len(grid), _addr(stops), 0 if stops is None else len(stops), int(dense),
                    tol.order, controller_struct(tol))
    est_sum, est_max = np.zeros(nx), np.zeros(nx)
    absmax = np.abs(np.asarray(plan.x0, dtype=float))
    t_out, x_out, y_out = np.empty(CHUNK_ROWS), np.empty((CHUNK_ROWS, nx)), np.empty((CHUNK_ROWS, ny))
    step_t, step_h = np.empty(CHUNK_ROWS), np.empty(CHUNK_ROWS)
    cb = PROGRESS(lambda done, total: progress(done, total)) if progress is not None else None
    out = SdOutput(CHUNK_ROWS, _addr(t_out), _addr(x_out), _addr(y_out), 0, 0, CHUNK_ROWS, _addr(step_t), _addr(step_h), 0,
                   _addr(est_sum), _addr(est_max), _addr(absmax), C.cast(cb, C.c_void_p).value if cb is not None else 0)
    y_first = np.zeros(ny)
    y_first[: sys_.n_y] = y0
    ts, xs, ys, sts, shs = [np.array([plan.t0])], [plan.x0[None, :].copy()], [y_first[None, :]], [], []
    row_bytes, stored = 8 * (1 + nx + ny), 8 * (1 + nx + ny)
    wall = 0.0
    while True:
        start = time.perf_counter()
        rc = lib.sd_evolve(it.address, C.addressof(adapt), C.addressof(out))
        wall += time.perf_counter() - start
        k, j = out.rows, out.steps
        ts.append(t_out[:k].copy())
        xs.append(x_out[:k].copy())
        ys.append(y_out[:k].copy())
        sts.append(step_t[:j].copy())
        shs.append(step_h[:j].copy())
        stored += k * row_bytes
        if rc == it.library.constants["SD_MORE"]:
            if stored > tol.max_stored_bytes:
                raise LimitError(f"the adaptive run stores more than {MAX_STORED_BYTES / 2**30:g} GiB of output; "
                                 f"give {option('output_step')} (store a grid) {force_hint()}")
            continue
        if rc != 0:
            raise it.failure(plan)
        break
    if it.input_errors:
        raise it.input_errors[0]
    counts = it.report.counts
    return RawResult(np.concatenate(ts), np.concatenate(xs), np.concatenate(ys)[:, : sys_.n_y], counts.newton, counts.jac,
                     counts.f, counts.g, wall, est_sum, est_max, np.concatenate(sts), np.concatenate(shs),
                     int(it.report.stats.rejected), absmax)


@dataclass(frozen=True)
class CoefficientSet:
    """The coefficient set of a step size as the compiled stepper computes it (for checks and
    benchmarks): per dense block of the split its ``(n_entry, m, m)`` entries, per modal block
    its ``(n_entry, m)`` diagonal entries, and the layout they belong to."""

    layout: SplitLayout
    h: float
    dense: tuple[np.ndarray, ...]
    modal: tuple[np.ndarray, ...]


def coefficient_set(build: Build, plan: Plan, h: float) -> CoefficientSet:
    """The coefficients of ``h S`` for ``plan``'s split, computed by the library of ``build``.

    Raises
    ------
    SolverError
        If the phi-functions of ``h S`` cannot be formed.
    """
    library = load_library(build.library)
    layout = split_layout(plan.system, plan.split)
    with integrator(library, plan.method, layout, 1, plan.system.n_x, plan.system.n_y) as it:
        it.coefficients(plan, h)
        dense, modal = it.coefficient_set(layout)
    return CoefficientSet(layout, h, dense, modal)


def _solver_error(library: Library, plan: Plan, fail: SdFail) -> SolverError:
    names = plan.system.y_names if fail.is_output else plan.system.x_names
    kind = library.failure_kind(fail.kind)
    info = FailureInfo(kind=kind, step=int(fail.step), time=float(fail.time), variable=names[fail.index], value=float(fail.value))
    return solver_error(plan, info)
