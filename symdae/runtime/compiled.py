"""Compiled backend: the whole time loop runs in C (``runtime/c/sd_stepper.c``).

Python builds (or reuses) the model library, lays the plan's coefficients out in the
block format of ``sd_coeffs`` and calls ``sd_run`` once through :mod:`ctypes`; the
trajectory comes back in NumPy arrays.  Failures are reported exactly like the
reference backend (same :class:`~symdae.errors.SolverError` text and
:class:`~symdae.errors.FailureInfo`).
"""

from __future__ import annotations

import ctypes as C
import logging
import time
from functools import lru_cache
from pathlib import Path

import numpy as np

from symdae.codegen.build import Build, build_library
from symdae.codegen.emit import CoefficientData, coefficient_data
from symdae.errors import FailureInfo, SolverError
from symdae.runtime.plan import Plan, RawResult, Segment, solver_error

log = logging.getLogger(__name__)

_D = C.POINTER(C.c_double)
_I = C.POINTER(C.c_int)
_PROGRESS = C.CFUNCTYPE(None, C.c_long, C.c_long)


class _Coeffs(C.Structure):
    _fields_ = [
        ("ns", C.c_int), ("h", C.c_double), ("c", _D),
        ("nzero", C.c_int), ("zero_idx", _I), ("az", _D), ("bz", _D),
        ("nblk", C.c_int), ("blk_size", _I), ("blk_idx", _I),
        ("blk_S", _D), ("blk_E", _D), ("blk_A", _D), ("blk_B", _D),
        ("newton_tol", C.c_double), ("newton_max", C.c_int), ("blowup", C.c_double), ("blowup_y", C.c_double),
    ]


class _Counts(C.Structure):
    _fields_ = [("newton", C.c_long), ("jac", C.c_long), ("f", C.c_long), ("g", C.c_long)]


class _Fail(C.Structure):
    _fields_ = [("kind", C.c_int), ("step", C.c_long), ("time", C.c_double), ("is_output", C.c_int), ("index", C.c_int), ("value", C.c_double)]


_KINDS = {1: "divergence", 2: "newton", 3: "singular"}


@lru_cache(maxsize=32)
def _load(library: Path) -> C.CDLL:
    lib = C.CDLL(str(library))
    lib.sd_run.restype = C.c_int
    lib.sd_run.argtypes = [C.c_void_p, C.POINTER(_Coeffs), C.c_double, _D, _D, C.c_long, C.c_long, _D, _D, _D,
                           C.POINTER(_Counts), C.POINTER(_Fail), _PROGRESS]
    return lib


def _ptr(a: np.ndarray, kind: type) -> C._Pointer:
    return a.ctypes.data_as(C.POINTER(kind))


def _coeff_struct(data: CoefficientData, plan: Plan) -> tuple[_Coeffs, list[np.ndarray]]:
    keep = [np.ascontiguousarray(a) for a in (data.c, data.zero_idx, data.az, data.bz, data.blk_size, data.blk_idx, data.blk_S, data.blk_E, data.blk_A, data.blk_B)]
    # Empty arrays still need a valid pointer.
    keep = [a if a.size else np.zeros(1, dtype=a.dtype) for a in keep]
    c, zi, az, bz, bs, bi, bS, bE, bA, bB = keep
    st = _Coeffs(
        data.ns, data.h, _ptr(c, C.c_double),
        len(data.zero_idx), _ptr(zi, C.c_int), _ptr(az, C.c_double), _ptr(bz, C.c_double),
        len(data.blk_size), _ptr(bs, C.c_int), _ptr(bi, C.c_int),
        _ptr(bS, C.c_double), _ptr(bE, C.c_double), _ptr(bA, C.c_double), _ptr(bB, C.c_double),
        plan.newton_tol, plan.newton_max_iter, plan.blowup, plan.blowup_y,
    )
    return st, keep


def plan_coefficients(plan: Plan, segment: Segment | None = None) -> CoefficientData:
    """The coefficients of a segment (default: the first, step ``plan.h``) in the C block layout."""
    seg = plan.segments[0] if segment is None else segment
    return coefficient_data(plan.method.c, seg.h, np.asarray(plan.split.S), plan.split.blocks(), seg.coefficients)


def run(plan: Plan, progress=None, build: Build | None = None) -> RawResult:  # noqa: ANN001
    """Integrate with the compiled stepper (contract: :mod:`symdae.runtime.plan`).

    Each segment is one ``sd_run`` call that continues from the previous one's end; the
    rows each call stores are merged onto the plan's grid.
    """
    if plan.method.stage_count > 8:
        raise SolverError(f"method {plan.method.name} has {plan.method.stage_count} stages; the C stepper supports at most 8")
    b = build or build_library(plan.system, plan.structure)
    lib = _load(b.library)
    model = C.c_void_p.in_dll(lib, "sd_the_model")
    sys_ = plan.system
    ny = max(sys_.n_y, 1)
    x = np.ascontiguousarray(plan.x0, dtype=float)
    y = np.ascontiguousarray(plan.y0 if sys_.n_y else np.zeros(1), dtype=float)
    counts, fail = _Counts(), _Fail()
    total = plan.n_steps
    steps, xs, ys = [np.array([0])], [x[None, :]], [y[None, :]]
    wall, first, t_start = 0.0, 0, plan.t0
    for seg in plan.segments:
        coeffs, keep_alive = _coeff_struct(plan_coefficients(plan, seg), plan)
        local = np.arange(plan.every, seg.n_steps + 1, plan.every)
        rows = len(local) + 1 + (local.size == 0 or local[-1] != seg.n_steps)
        t_out, x_out, y_out = np.empty(rows), np.empty((rows, sys_.n_x)), np.empty((rows, ny))
        cb = _PROGRESS(lambda done, _n, off=first: progress(off + done, total)) if progress is not None else _PROGRESS()
        start = time.perf_counter()
        rc = lib.sd_run(C.addressof(model), C.byref(coeffs), t_start, _ptr(x, C.c_double), _ptr(y, C.c_double),
                        seg.n_steps, plan.every, _ptr(t_out, C.c_double), _ptr(x_out, C.c_double), _ptr(y_out, C.c_double),
                        C.byref(counts), C.byref(fail), cb)
        wall += time.perf_counter() - start
        del keep_alive
        if rc != 0:
            fail.step += first
            raise _solver_error(plan, fail)
        steps.append(first + np.append(local, seg.n_steps)[: rows - 1])
        xs.append(x_out[1:])
        ys.append(y_out[1:])
        x, y = np.ascontiguousarray(x_out[-1]), np.ascontiguousarray(y_out[-1])
        first, t_start = first + seg.n_steps, t_start + seg.n_steps * seg.h
    stored = np.concatenate(steps)
    sel = np.searchsorted(stored, plan.grid_indices)
    x_all, y_all = np.concatenate(xs)[sel], np.concatenate(ys)[sel]
    return RawResult(plan.times, x_all, y_all[:, : sys_.n_y], counts.newton, counts.jac, counts.f, counts.g, wall)


def _solver_error(plan: Plan, fail: _Fail) -> SolverError:
    names = plan.system.y_names if fail.is_output else plan.system.x_names
    kind = _KINDS.get(fail.kind, "unknown")
    info = FailureInfo(kind=kind, step=int(fail.step), time=float(fail.time), variable=names[fail.index], value=float(fail.value))
    return solver_error(plan, info)
