"""The one binding of the C runtime (``runtime/c/sd_stepper.h``, ``sd_phi.h``): the ctypes
mirrors of its structs, the signatures of its functions and the constants it exports.

:func:`load` opens a compiled library (a model library, or the phi kernel alone), declares
the signature of every function it has, and checks the library against this module
before anything is called:

* every struct the library lists (``sd_fields``, ``sd_phi_fields``: name, offset and size of
  each field, and the struct's size) has a mirror here whose fields have the same names,
  offsets and sizes, so that swapping two fields of the same type in a header, or adding
  one, fails at load with a :class:`~symdae.errors.BindingError` naming the field;
* the constants Python declares upstream of any library (the split kinds of
  :class:`~symdae.splits.types.SplitKind`, the dominant split's largest rank, the tableau's
  largest number of scalings) equal the library's; the others (failure codes, ``SD_MORE``,
  the coefficient-cache limit, the phi kernel's limits) are read from it
  (:attr:`Library.constants`).

Pointers in the mirrors are addresses (``c_void_p``): the callers set them from NumPy
arrays' ``ctypes.data``, which costs a fraction of a ``POINTER`` conversion per call.
"""

from __future__ import annotations

import ctypes as C
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from symdae.errors import BindingError, FailureKind
from symdae.runtime.coeff_table import NC_MAX, PHI_WORK_MATRICES
from symdae.runtime.controller import LATTICE_DIVISIONS
from symdae.splits.tracking import RANK_MAX
from symdae.splits.types import SplitKind

_P = C.c_void_p
#: This module, named in the messages of a mismatch.
HERE = "symdae/runtime/binding.py"
HEADERS = "symdae/runtime/c/sd_stepper.h and sd_phi.h"


class SdTableau(C.Structure):
    """``sd_tableau`` (sd_phi.h): a method's coefficient terms."""

    _fields_ = [("ns", C.c_int), ("nc", C.c_int), ("pmax", C.c_int), ("nerr", C.c_int), ("c", _P), ("start", _P), ("w", _P),
                ("k", _P), ("ic", _P)]


class SdMethod(C.Structure):
    """``sd_method``: the terms, the stage nodes and the scalar coefficients at ``S = 0``."""

    _fields_ = [("tab", _P), ("c", _P), ("az", _P), ("bz", _P), ("dz", _P), ("nsol", C.c_int)]


class SdModal(C.Structure):
    """``sd_modal``: the modal blocks of a constant split (:mod:`symdae.runtime.modal`)."""

    _fields_ = [
        ("nmod", C.c_int), ("size", _P), ("idx", _P), ("Q", _P), ("lam", _P), ("d", _P), ("npair", _P), ("pair", _P),
        ("general", _P), ("W", _P), ("nread", _P), ("read", _P),
        ("nrow", _P), ("row", _P), ("sparse", C.c_int), ("state_blk", _P), ("state_pos", _P), ("nother", C.c_int),
        ("other", _P),
    ]


class SdSplit(C.Structure):
    """``sd_split``: the blocks of a constant ``S``, or a split that follows the solution."""

    _fields_ = [
        ("kind", C.c_int), ("nblk", C.c_int), ("blk_size", _P), ("blk_idx", _P), ("blk_S", _P), ("modal", _P),
        ("update_every", C.c_int), ("rank", C.c_int), ("iterations", C.c_int), ("scale", _P), ("V0", _P), ("W0", _P),
    ]


class SdInputs(C.Structure):
    """``sd_inputs``: the external inputs' table of a run."""

    _fields_ = [("n", C.c_long), ("t", _P), ("v", _P), ("fn", _P)]


class SdOptions(C.Structure):
    """``sd_options``: Newton's stopping rules and the divergence factor."""

    _fields_ = [("newton_tol", C.c_double), ("newton_max", C.c_int), ("init_tol", C.c_double), ("init_max", C.c_int),
                ("blowup_factor", C.c_double)]


class SdController(C.Structure):
    """``sd_controller``: the step-size controller (:class:`~symdae.runtime.controller.Controller`)."""

    _fields_ = [("safety", C.c_double), ("alpha", C.c_double), ("beta", C.c_double), ("fac_max", C.c_double),
                ("fac_min", C.c_double), ("reject_alpha", C.c_double), ("fail_factor", C.c_double),
                ("err_floor", C.c_double), ("err_min", C.c_double), ("h_min_rel", C.c_double),
                ("lattice", C.c_double * LATTICE_DIVISIONS)]


class SdAdapt(C.Structure):
    """``sd_adapt``: the error control of an adaptive run."""

    _fields_ = [("rtol", C.c_double), ("atol", _P), ("h0", C.c_double), ("h_max", C.c_double), ("t_end", C.c_double),
                ("max_steps", C.c_long), ("grid", _P), ("ngrid", C.c_long), ("stops", _P), ("nstops", C.c_long),
                ("dense", C.c_int), ("order", C.c_int), ("control", SdController)]


class SdOutput(C.Structure):
    """``sd_output``: where ``sd_steps`` and ``sd_evolve`` store rows, steps and the error estimate."""

    _fields_ = [("cap", C.c_long), ("t", _P), ("x", _P), ("y", _P), ("z", _P), ("rows", C.c_long), ("cap_steps", C.c_long),
                ("step_t", _P), ("step_h", _P), ("steps", C.c_long), ("est_sum", _P), ("est_max", _P), ("x_absmax", _P),
                ("progress", _P)]


class SdCounts(C.Structure):
    """``sd_counts``: work counters."""

    _fields_ = [("newton", C.c_long), ("jac", C.c_long), ("f", C.c_long), ("g", C.c_long)]


class SdStats(C.Structure):
    """``sd_stats``: steps taken and rejected, coefficient sets computed, smallest and largest step."""

    _fields_ = [("accepted", C.c_long), ("rejected", C.c_long), ("coeff_sets", C.c_long), ("h_min", C.c_double),
                ("h_max", C.c_double)]


class SdFail(C.Structure):
    """``sd_fail``: where and why a run stopped."""

    _fields_ = [("kind", C.c_int), ("step", C.c_long), ("time", C.c_double), ("is_output", C.c_int), ("index", C.c_int),
                ("value", C.c_double)]


class SdReport(C.Structure):
    """``sd_report``: the counters, statistics and failure of an integrator."""

    _fields_ = [("counts", SdCounts), ("stats", SdStats), ("fail", SdFail)]


class _Constant(C.Structure):
    _fields_ = [("name", C.c_char_p), ("value", C.c_long)]


class _Field(C.Structure):
    _fields_ = [("type", C.c_char_p), ("field", C.c_char_p), ("offset", C.c_long), ("size", C.c_long)]


#: The mirror of every C struct a library lists in its field tables.
MIRRORS: dict[str, type[C.Structure]] = {
    "sd_tableau": SdTableau, "sd_method": SdMethod, "sd_modal": SdModal, "sd_split": SdSplit, "sd_inputs": SdInputs,
    "sd_options": SdOptions, "sd_controller": SdController, "sd_adapt": SdAdapt, "sd_output": SdOutput,
    "sd_counts": SdCounts, "sd_stats": SdStats, "sd_fail": SdFail, "sd_report": SdReport,
}

#: ``progress(done, total)`` callbacks (``sd_output.progress``).
PROGRESS = C.CFUNCTYPE(None, C.c_long, C.c_long)
#: ``fn(t, piece, u)`` input callbacks (``sd_inputs.fn``; ``piece`` NaN outside an adaptive step).
INPUT_FN = C.CFUNCTYPE(None, C.c_double, C.c_double, C.POINTER(C.c_double))
_TABLE = (C.c_long, [_P])

#: Signatures (result, arguments) of the phi kernel's functions (sd_phi.h).
PHI_FUNCTIONS: dict[str, tuple[object, list[object]]] = {
    "sd_phi_dense": (C.c_int, [C.c_int, C.c_int, _P, _P, _P]),
    "sd_phi_table": (C.c_int, [C.c_int, C.c_int, _P, C.c_int, _P, _P, _P]),
    "sd_phi_scalar": (C.c_int, [C.c_int, C.c_double, _P]),
    "sd_phi_2x2": (C.c_int, [C.c_int, _P, _P]),
    "sd_phi_coeffs_dense": (C.c_int, [_P, C.c_int, _P, _P, _P, _P, _P]),
    "sd_phi_coeffs_lowrank": (C.c_int, [_P, C.c_int, _P, _P, _P, _P]),
    "sd_phi_constants": _TABLE,
    "sd_phi_fields": _TABLE,
}
#: Signatures of the stepper's functions (sd_stepper.h): the integrator object.
STEPPER_FUNCTIONS: dict[str, tuple[object, list[object]]] = {
    "sd_integrator_size": (C.c_long, [_P, _P, _P, C.c_int]),
    "sd_integrator_init": (C.c_int, [_P, C.c_long, _P, _P, _P, C.c_int]),
    "sd_set_options": (None, [_P, _P]),
    "sd_set_data": (None, [_P, _P, _P]),
    "sd_split_changed": (None, [_P]),
    "sd_reset": (C.c_int, [_P, C.c_double, _P, _P]),
    "sd_set_outputs": (None, [_P, _P]),
    "sd_set_state": (None, [_P, C.c_double, _P, _P]),
    "sd_update_outputs": (C.c_int, [_P, C.c_double]),
    "sd_loop_matrices": (None, [_P, _P]),
    "sd_coefficients": (C.c_int, [_P, C.c_double]),
    "sd_set_coefficients": (None, [_P, C.c_double, _P]),
    "sd_steps": (C.c_int, [_P, C.c_double, C.c_double, C.c_long, C.c_long, _P]),
    "sd_evolve": (C.c_int, [_P, _P, _P]),
    "sd_report_of": (_P, [_P]),
    "sd_current_set": (_P, [_P]),
    "sd_state_x": (_P, [_P]),
    "sd_state_y": (_P, [_P]),
    "sd_state_t": (C.c_double, [_P]),
    "sd_constants": _TABLE,
    "sd_fields": _TABLE,
}

#: ``SD_FAIL_*`` by name: the failure kinds the codes stand for.
FAILURE_NAMES = {"SD_FAIL_DIVERGED": FailureKind.DIVERGENCE, "SD_FAIL_NEWTON": FailureKind.NEWTON,
                 "SD_FAIL_SINGULAR": FailureKind.SINGULAR, "SD_FAIL_SPLIT": FailureKind.SPLIT,
                 "SD_FAIL_STEPSIZE": FailureKind.STEP_SIZE, "SD_FAIL_MAXSTEPS": FailureKind.MAX_STEPS,
                 "SD_FAIL_NONFINITE": FailureKind.NONFINITE}
#: Constants declared in Python (where no library exists yet) that must equal the library's.
DECLARED = {"SD_SPLIT_CONSTANT": int(SplitKind.CONSTANT), "SD_SPLIT_RELINEARISED": int(SplitKind.RELINEARISED),
            "SD_SPLIT_DOMINANT": int(SplitKind.DOMINANT), "SD_RANK_MAX": RANK_MAX, "SD_PHI_NCMAX": NC_MAX,
            "SD_PHI_WORK_MATRICES": PHI_WORK_MATRICES,
            "SD_LATTICE": LATTICE_DIVISIONS}


@dataclass(frozen=True)
class Library:
    """A loaded and checked C library.

    Attributes
    ----------
    path
        The shared library.
    lib
        Its ``ctypes.CDLL``, every function typed.
    constants
        The constants it exports, by name (``SD_OK``, ``SD_MORE``, ``SD_NSLOT_MAX``, ``SD_PHI_PMAX``, ...).
    model
        The address of its ``sd_the_model`` (a model library), else None.
    """

    path: Path
    lib: C.CDLL
    constants: Mapping[str, int]
    model: int | None

    def failure_kind(self, code: int) -> FailureKind:
        """The :class:`~symdae.errors.FailureKind` of an ``SD_FAIL_*`` code."""
        for name, kind in FAILURE_NAMES.items():
            if self.constants[name] == code:
                return kind
        raise BindingError(f"{self.path}: unknown failure code {code} (the codes are {HEADERS}'s SD_FAIL_*)")


def _table(lib: C.CDLL, name: str, row: type[C.Structure]) -> list[C.Structure]:
    ptr = C.c_void_p()
    n = getattr(lib, name)(C.addressof(ptr))
    return list((row * n).from_address(ptr.value)) if n else []


def check_fields(path: Path, fields: list[_Field]) -> None:
    """Compare the C field table of a library with the mirrors, struct by struct and field by field.

    Raises
    ------
    BindingError
        Naming the library, the struct and the field whose name, offset or size differs.
    """
    by_type: dict[str, dict[str, tuple[int, int]]] = {}
    for f in fields:
        by_type.setdefault(f.type.decode(), {})[f.field.decode()] = (f.offset, f.size)
    for ctype, cfields in by_type.items():
        mirror = MIRRORS.get(ctype)
        if mirror is None:
            raise BindingError(f"{path}: the C struct {ctype} has no mirror in {HERE}")
        size = cfields.pop("")[1]
        for name, (offset, nbytes) in cfields.items():
            if not hasattr(mirror, name):
                raise BindingError(f"{path}: field {ctype}.{name} of the C library is missing from its mirror "
                                   f"{mirror.__name__} in {HERE}")
            desc = getattr(mirror, name)
            if (desc.offset, desc.size) != (offset, nbytes):
                raise BindingError(f"{path}: field {ctype}.{name} is at offset {offset} ({nbytes} bytes) in the C library "
                                   f"but at offset {desc.offset} ({desc.size} bytes) in its mirror {mirror.__name__} "
                                   f"({HERE}); {HEADERS} and the mirror disagree")
        extra = [name for name, _ in mirror._fields_ if name not in cfields]
        if extra:
            raise BindingError(f"{path}: field {ctype}.{extra[0]} of the mirror {mirror.__name__} ({HERE}) is not in the "
                               "C library")
        if C.sizeof(mirror) != size:
            raise BindingError(f"{path}: the C struct {ctype} has {size} bytes, its mirror {mirror.__name__} "
                               f"{C.sizeof(mirror)} ({HERE})")


def check_constants(path: Path, constants: Mapping[str, int]) -> None:
    """The constants Python declares (:data:`DECLARED`) against the library's.

    Raises
    ------
    BindingError
        Naming the constant and both values.
    """
    for name, value in DECLARED.items():
        if name in constants and constants[name] != value:
            raise BindingError(f"{path}: constant {name} is {constants[name]} in the C library, {value} in symdae's "
                               "Python (see symdae/runtime/binding.py DECLARED)")


@lru_cache(maxsize=32)
def load(path: Path) -> Library:
    """Open, type and check a compiled library (cached per path).

    Raises
    ------
    BindingError
        The library lacks a function of the binding, or its structs or constants differ
        from the mirrors (:func:`check_fields`, :func:`check_constants`).
    """
    path = Path(path)
    lib = C.CDLL(str(path))
    groups = [PHI_FUNCTIONS] + ([STEPPER_FUNCTIONS] if hasattr(lib, "sd_integrator_size") else [])
    for group in groups:
        for name, (restype, argtypes) in group.items():
            if not hasattr(lib, name):
                raise BindingError(f"{path}: the C function {name} of the binding ({HERE}) is missing")
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes
    tables = [("sd_phi_constants", "sd_phi_fields")] + ([("sd_constants", "sd_fields")] if len(groups) > 1 else [])
    constants: dict[str, int] = {}
    fields: list[_Field] = []
    for const_fn, field_fn in tables:
        constants |= {c.name.decode(): int(c.value) for c in _table(lib, const_fn, _Constant)}
        fields += _table(lib, field_fn, _Field)
    check_fields(path, fields)
    check_constants(path, constants)
    model = C.addressof(C.c_char.in_dll(lib, "sd_the_model")) if hasattr(lib, "sd_the_model") else None
    return Library(path, lib, constants, model)
