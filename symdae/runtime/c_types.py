"""ctypes mirrors of the C stepper's structs (``sd_stepper.h``, ``sd_phi.h``).

One place for every struct that Python hands to the C runtime, so that the field order is
written once on this side; :func:`check_layout` compares each mirror's size with
``sizeof`` reported by the compiled library, so a header change that is not mirrored
here fails loudly instead of corrupting memory.
"""

from __future__ import annotations

import ctypes as C

import numpy as np

from symdae.errors import SymdaeError
from symdae.runtime.coeff_table import TableauData

D = C.POINTER(C.c_double)
I = C.POINTER(C.c_int)  # noqa: E741


def dptr(a: np.ndarray) -> C._Pointer:
    """``double*`` into a contiguous float64 array."""
    return a.ctypes.data_as(D)


def iptr(a: np.ndarray) -> C._Pointer:
    """``int*`` into a contiguous int32 array."""
    return a.ctypes.data_as(I)


class Tableau(C.Structure):
    """``sd_tableau`` (sd_phi.h): a method's coefficient terms."""

    _fields_ = [("ns", C.c_int), ("nc", C.c_int), ("pmax", C.c_int), ("c", D), ("start", I), ("w", D), ("k", I), ("ic", I)]


class TableauStruct:
    """An ``sd_tableau`` pointing into the arrays of a :class:`TableauData` (kept alive with it)."""

    def __init__(self, tab: TableauData) -> None:
        self._keep = [np.ascontiguousarray(a, dtype=dt) for a, dt in ((tab.c, float), (tab.start, np.int32), (tab.w, float), (tab.k, np.int32), (tab.ic, np.int32))]
        c, start, w, k, ic = self._keep
        self.struct = Tableau(tab.ns, len(c), tab.pmax, dptr(c), iptr(start), dptr(w), iptr(k), iptr(ic))

    def __enter__(self) -> C._Pointer:
        return C.byref(self.struct)

    def __exit__(self, *exc: object) -> None:
        self._keep.clear()


#: ``SD_TRACK_NX_MAX`` of sd_stepper.h: state-following splits are compiled in up to this n_x.
TRACK_NX_MAX = 64


class Coeffs(C.Structure):
    """``sd_coeffs`` (sd_stepper.h): the constant part of a run's coefficients and solver settings."""

    _fields_ = [
        ("ns", C.c_int), ("h", C.c_double), ("c", D),
        ("nzero", C.c_int), ("zero_idx", I), ("az", D), ("bz", D),
        ("nblk", C.c_int), ("blk_size", I), ("blk_idx", I),
        ("blk_S", D), ("blk_E", D), ("blk_A", D), ("blk_B", D),
        ("newton_tol", C.c_double), ("newton_max", C.c_int), ("blowup", C.c_double), ("blowup_y", C.c_double),
    ]


class Counts(C.Structure):
    """``sd_counts``: work counters."""

    _fields_ = [("newton", C.c_long), ("jac", C.c_long), ("f", C.c_long), ("g", C.c_long)]


class Fail(C.Structure):
    """``sd_fail``: where and why a run stopped."""

    _fields_ = [("kind", C.c_int), ("step", C.c_long), ("time", C.c_double), ("is_output", C.c_int), ("index", C.c_int), ("value", C.c_double)]


#: Mirrors in the order of ``sd_layout(which)`` in sd_stepper.c.
_MIRRORS = (Coeffs, Counts, Fail, Tableau)


def check_layout(lib: C.CDLL) -> None:
    """Compare every mirror's size with the C ``sizeof`` (``sd_layout``) of a loaded library.

    Raises
    ------
    SymdaeError
        If a mirror does not match its C struct (the package's C and Python disagree).
    """
    lib.sd_layout.restype = C.c_long
    lib.sd_layout.argtypes = [C.c_int]
    for which, mirror in enumerate(_MIRRORS):
        size = lib.sd_layout(which)
        if size != C.sizeof(mirror):
            raise SymdaeError(f"internal error: the ctypes mirror of {mirror.__name__} has {C.sizeof(mirror)} bytes, "
                              f"the C struct {size}; symdae/runtime/c_types.py and sd_stepper.h disagree")
