"""The C phi-function kernel ``runtime/c/sd_phi.c`` on NumPy arrays (tests, benchmarks).

The stepper calls the kernel from C; this module compiles ``sd_phi.c`` on its own into a
shared library (with the compiler and flags of :mod:`symdae.codegen.build`) and exposes
each C function on NumPy arrays (through :mod:`symdae.runtime.binding`, which types and
checks the library), so that it can be checked against
:mod:`symdae.methods.phi` and timed.  :func:`taylor_theta` derives the kernel's table of
scaling thresholds (``sd_phi_theta``), so the table in C can be checked against its
definition.
"""

from __future__ import annotations

import ctypes as C
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from symdae.codegen.build import compile_shared
from symdae.codegen.emit import stepper_sources
from symdae.errors import SolverError
from symdae.runtime import binding
from symdae.runtime.binding import SdTableau
from symdae.runtime.coeff_table import TableauData, phi_coeffs_work

PHI_FILES = ("sd_phi.c", "sd_phi.h")
LIBRARY = "libsdphi.so"
#: Unit roundoff of IEEE double, the target of the truncation bound.
UNIT_ROUNDOFF = 2.0**-53


def _d(a: np.ndarray) -> int:
    """The address of a contiguous float64 array."""
    return a.ctypes.data


def tableau_struct(tab: TableauData) -> tuple[SdTableau, list[np.ndarray]]:
    """An ``sd_tableau`` pointing into copies of the arrays of a :class:`TableauData`, and the
    copies (keep them alive while the struct is used)."""
    keep = [np.ascontiguousarray(a, dtype=dt) for a, dt in ((tab.c, float), (tab.start, np.int32), (tab.w, float),
                                                             (tab.k, np.int32), (tab.ic, np.int32))]
    c, start, w, k, ic = (a.ctypes.data for a in keep)
    return SdTableau(tab.ns, len(tab.c), tab.pmax, tab.nerr, c, start, w, k, ic), keep


def taylor_bound(theta: float, d: int, p: int) -> float:
    """Relative truncation bound of the kernel's Taylor approximants at ``||X||_1 = theta``.

    ``max_k k! e^theta sum_{j > d+p-k} theta^j / (j+k)!`` for ``k = 0..p``: the degree-``d``
    Taylor polynomial of ``phi_p`` and, by the recurrence ``T_k = X T_{k+1} + I/k!``, that
    of degree ``d + p - k`` of ``phi_k`` (sd_phi.c, after Skaflestad & Wright, Appl. Numer.
    Math. 59 (2009) and Higham, SIAM J. Matrix Anal. Appl. 26 (2005)).  The factor
    ``k! e^theta`` bounds ``1 / ||phi_k(X)||`` (see :func:`taylor_theta`).
    """
    worst = 0.0
    for k in range(p + 1):
        first = d + p - k + 1
        tail = math.fsum(math.exp(j * math.log(theta) - math.lgamma(j + k + 1)) for j in range(first, first + 80))
        worst = max(worst, math.factorial(k) * math.exp(theta) * tail)
    return worst


def taylor_theta(d: int, p: int, u: float = UNIT_ROUNDOFF) -> float:
    """Largest ``theta`` with :func:`taylor_bound` ``<= u`` (bisection; the bound increases).

    Notes
    -----
    The bound is relative because ``||phi_k(X)|| >= rho(phi_k(X)) >= min_{|z| <= theta}
    |phi_k(z)|``, which is at least ``e^-theta / k!`` for the thresholds in the table (the
    tests check this on the circle ``|z| = theta``, where the minimum modulus of the
    zero-free ``phi_k`` lies).
    """
    lo, hi = 1e-6, 50.0
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if taylor_bound(mid, d, p) <= u:
            lo = mid
        else:
            hi = mid
    return lo


class PhiKernel:
    """The compiled kernel; every method mirrors one C function of sd_phi.h (``lib``: the CDLL,
    typed and checked by :func:`symdae.runtime.binding.load`).

    Parameters
    ----------
    library : Path
        A shared library built by :func:`build_phi_kernel`.

    Attributes
    ----------
    pmax, ndeg, work_matrices
        ``SD_PHI_PMAX``, ``SD_PHI_NDEG`` and ``SD_PHI_WORK_MATRICES`` of the library.
    degrees, theta
        Its tables ``sd_phi_degree`` and ``sd_phi_theta``.
    """

    def __init__(self, library: Path) -> None:
        loaded = binding.load(Path(library))
        lib = loaded.lib
        self.lib = lib
        self.pmax = loaded.constants["SD_PHI_PMAX"]
        self.ndeg = loaded.constants["SD_PHI_NDEG"]
        self.work_matrices = loaded.constants["SD_PHI_WORK_MATRICES"]
        self._ok = loaded.constants["SD_PHI_OK"]
        self.degrees = tuple((C.c_int * self.ndeg).in_dll(lib, "sd_phi_degree"))
        table = (C.c_double * (self.ndeg * (self.pmax + 1))).in_dll(lib, "sd_phi_theta")
        self.theta = np.ctypeslib.as_array(table).reshape(self.pmax + 1, self.ndeg).copy()

    def _check(self, rc: int, what: str) -> None:
        if rc != self._ok:
            raise SolverError(f"{what} returned error code {rc}")

    def dense(self, Z: np.ndarray, p: int) -> np.ndarray:
        """``sd_phi_dense``: ``out[k] = phi_k(Z)``, shape ``(p+1, n, n)``."""
        Z = np.ascontiguousarray(Z, dtype=float)
        n = Z.shape[0]
        out = np.empty((p + 1, n, n))
        work = np.empty(self.work_matrices * n * n)
        self._check(self.lib.sd_phi_dense(n, p, _d(Z), _d(out), _d(work)), "sd_phi_dense")
        return out

    def table(self, Z: np.ndarray, p: int, cs: np.ndarray) -> np.ndarray:
        """``sd_phi_table``: ``out[i, k] = phi_k(cs[i] Z)``, shape ``(len(cs), p+1, n, n)``."""
        Z = np.ascontiguousarray(Z, dtype=float)
        cs = np.ascontiguousarray(cs, dtype=float)
        n = Z.shape[0]
        out = np.empty((len(cs), p + 1, n, n))
        work = np.empty(self.work_matrices * n * n)
        self._check(self.lib.sd_phi_table(n, p, _d(Z), len(cs), _d(cs), _d(out), _d(work)), "sd_phi_table")
        return out

    def scalar(self, z: float, p: int) -> np.ndarray:
        """``sd_phi_scalar``: ``phi_0(z)..phi_p(z)``."""
        out = np.empty(p + 1)
        self._check(self.lib.sd_phi_scalar(p, float(z), _d(out)), "sd_phi_scalar")
        return out

    def pair(self, Z: np.ndarray, p: int) -> np.ndarray:
        """``sd_phi_2x2``: ``out[k] = phi_k(Z)`` for a real 2 x 2 ``Z``."""
        Z = np.ascontiguousarray(Z, dtype=float)
        out = np.empty((p + 1, 2, 2))
        self._check(self.lib.sd_phi_2x2(p, _d(Z), _d(out)), "sd_phi_2x2")
        return out

    def coeffs_dense(self, tab: TableauData, hS: np.ndarray) -> np.ndarray:
        """``sd_phi_coeffs_dense``: entry-ordered matrices, shape ``(n_entry, n, n)``."""
        hS = np.ascontiguousarray(hS, dtype=float)
        n = hS.shape[0]
        out = np.empty((tab.n_entry, n, n))
        work = np.empty(phi_coeffs_work(tab, n))
        E, A, B = out[: tab.ns + 1], out[tab.ns + 1 : tab.ns + 1 + tab.ns**2], out[tab.ns + 1 + tab.ns**2 :]
        st, _keep = tableau_struct(tab)
        self._check(self.lib.sd_phi_coeffs_dense(C.addressof(st), n, _d(hS), _d(E), _d(A), _d(B), _d(work)),
                    "sd_phi_coeffs_dense")
        return out

    def coeffs_lowrank(self, tab: TableauData, hL: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``sd_phi_coeffs_lowrank``: ``(sigma, D)``, entry ``e`` is ``sigma[e] I + V D[e] W^T``."""
        hL = np.ascontiguousarray(hL, dtype=float)
        r = hL.shape[0]
        sigma = np.empty(tab.n_entry)
        D = np.empty((tab.n_entry, r, r))
        work = np.empty(len(tab.c) * (tab.pmax + 2) * r * r + self.work_matrices * r * r)  # SD_PHI_LOWRANK_WORK
        st, _keep = tableau_struct(tab)
        self._check(self.lib.sd_phi_coeffs_lowrank(C.addressof(st), r, _d(hL), _d(sigma), _d(D), _d(work)),
                    "sd_phi_coeffs_lowrank")
        return sigma, D


def build_phi_kernel(folder: Path, extra_c: Sequence[Path] = ()) -> PhiKernel:
    """Compile sd_phi.c (and ``extra_c``, which may include sd_phi.h) into
    ``folder/libsdphi.so`` with :func:`compile_shared` and load it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in stepper_sources(PHI_FILES).items():
        (folder / name).write_text(text, encoding="utf-8")
    extra = [folder / Path(f).name for f in extra_c]
    for src, dst in zip(extra_c, extra, strict=True):
        dst.write_text(Path(src).read_text(encoding="utf-8"), encoding="utf-8")
    compile_shared([folder / "sd_phi.c", *extra], folder / LIBRARY, "sd_phi")
    return PhiKernel(folder / LIBRARY)
