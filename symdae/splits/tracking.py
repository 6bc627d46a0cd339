"""Splits that follow the solution: ``relinearised`` and ``dominant`` (Hochbruck, Ostermann &
Schweitzer, SIAM J. Numer. Anal. 47 (2009): every step an exponential RK step with a
constant ``S_n``; here ``S_n`` comes from the reduced Jacobian at the step's start).

The functions here are the Python side of ``sd_track`` in ``runtime/c/sd_stepper.c``: the
strategies build the initial :class:`~symdae.splits.types.Split` (with the balancing and
the initial bases of the dominant subspace), :func:`track_dominant` is the update the
reference backend runs (the C stepper runs the same operations), and :func:`split_at`
gives the ``S`` a split uses at a point, for the analysis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from symdae.errors import SplitError
from symdae.model.system import System
from symdae.splits.types import Split, SplitKind, Tracking
from symdae.structure import equilibrate, reduced_jacobian_at


#: A dominant part of rank r needs |lambda_r| >= DOMINANT_GAP |lambda_{r+1}| (eigenvalues of
#: J by decreasing modulus): the subspace iteration then converges by that factor per step.
DOMINANT_GAP = 4.0
#: Subspace iterations per update of a dominant split (from the previous update's bases).
DOMINANT_ITERATIONS = 1
#: Largest rank of a dominant split (``SD_RANK_MAX`` of sd_stepper.h): whole clusters of
#: near-equal moduli (four blades give four at a time) up to 16.
RANK_MAX = 16


def dominant_rank(J: np.ndarray) -> int:
    """Smallest rank ``r <= RANK_MAX`` with a spectral gap ``|lambda_r| >= DOMINANT_GAP |lambda_{r+1}|``
    that keeps conjugate pairs together.

    Raises
    ------
    SplitError
        If no such rank exists (use the ``relinearised`` split then).
    """
    return _rank_of(_moduli(J))


def _moduli(J: np.ndarray) -> np.ndarray:
    """The eigenvalue moduli of ``J``, largest first."""
    return np.sort(np.abs(np.linalg.eigvals(J)))[::-1]


def _rank_of(mod: np.ndarray) -> int:
    """:func:`dominant_rank` from the eigenvalue moduli ``mod`` (largest first)."""
    for r in range(1, min(RANK_MAX, len(mod) - 1) + 1):
        pair_cut = abs(mod[r - 1] - mod[r]) <= 1e-10 * mod[r - 1]
        if not pair_cut and mod[r - 1] > 0 and mod[r - 1] >= DOMINANT_GAP * mod[r]:
            return r
    raise SplitError(
        f"no dominant part of rank <= {RANK_MAX}: the largest eigenvalue moduli of J are "
        f"{', '.join(f'{m:.3g}' for m in mod[:RANK_MAX + 1])} (no gap of {DOMINANT_GAP:g}); use --split relinearised"
    )


def _real_basis(vecs: np.ndarray) -> np.ndarray:
    """Orthonormal real basis of the span of (conjugate-closed) complex eigenvectors."""
    cols = []
    for v in vecs.T:
        cols.append(v.real)
        if np.any(v.imag):
            cols.append(v.imag)
    Q, _ = np.linalg.qr(np.column_stack(cols))
    return Q[:, : vecs.shape[1]]


def dominant_subspace(J: np.ndarray, rank: int) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal right and left bases ``(V, W)`` of the dominant invariant subspace of ``J``."""
    lam, R = np.linalg.eig(J)
    mu, Lv = np.linalg.eig(J.T)
    V = _real_basis(R[:, np.argsort(-np.abs(lam), kind="stable")[:rank]])
    W = _real_basis(Lv[:, np.argsort(-np.abs(mu), kind="stable")[:rank]])
    return V, W


def _orthonormalise(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Modified Gram-Schmidt on the columns (the same operations as sd_stepper.c): ``(Q_out, R)``
    with ``Q = Q_out R``, ``R`` upper triangular."""
    Q = Q.copy()
    r = Q.shape[1]
    R = np.zeros((r, r))
    for a in range(r):
        for b in range(a):
            R[b, a] = Q[:, a] @ Q[:, b]
            Q[:, a] -= R[b, a] * Q[:, b]
        nrm = np.sqrt(Q[:, a] @ Q[:, a])
        if not (nrm > 0.0 and np.isfinite(nrm)):
            raise SplitError("dominant split: the tracked subspace degenerated (a basis vector vanished)")
        Q[:, a] /= nrm
        R[a, a] = nrm
    return Q, R


def balancing(J: np.ndarray) -> np.ndarray:
    """The diagonal ``d`` (powers of two) that balances ``J`` (``D^{-1} J D``, LAPACK ``dgebal``
    without permutation, through :func:`scipy.linalg.matrix_balance`)."""
    _, (d, _) = sla.matrix_balance(J, permute=False, separate=True)
    return np.asarray(d, dtype=float)


@dataclass(frozen=True)
class DominantPart:
    """``S = V L Wt^T``: the rank-r part of ``J`` on its tracked dominant invariant subspace.

    ``Vb``, ``Wb`` are the orthonormal bases of the balanced ``B = D^{-1} J D`` that the
    tracking iterates; ``V = D Vb`` and ``Wt = D^{-1} Wb (Wb^T Vb)^{-T}``.
    """

    Vb: np.ndarray
    Wb: np.ndarray
    L: np.ndarray
    V: np.ndarray
    Wt: np.ndarray

    @property
    def S(self) -> np.ndarray:
        return self.V @ self.L @ self.Wt.T


def track_dominant(J: np.ndarray, d: np.ndarray, Vb: np.ndarray, Wb: np.ndarray, iterations: int) -> DominantPart:
    """One update of a dominant split (the algorithm of ``update_dominant`` in sd_stepper.c).

    On the balanced ``B = D^{-1} J D``: ``iterations`` steps of subspace iteration
    ``Vb <- orth(B Vb)``, ``Wb <- orth(B^T Wb)`` from the previous bases; then
    ``S = V L Wt^T`` with ``V = D Vb``, ``Wt = D^{-1} Wb (Wb^T Vb)^{-T}`` and ``L`` the
    Rayleigh quotient ``Vb^T B Vb``, taken from the last step without another product
    (``B Vb_old = Vb R`` by the QR, so ``L = R (Vb_old^T B Vb_old) R^{-1}`` when the
    subspace is invariant): the rank-r part of ``J`` on its dominant invariant subspace
    (``S = J P`` with ``P = V Wt^T`` the spectral projector once converged).  An update
    costs ``2 iterations`` products of ``J`` with ``r`` vectors.  ``iterations = 0`` takes
    the given bases as they are (with the exact Rayleigh quotient).  Balancing matters: on
    the rotor at Ks = 3e8 the stiff pair makes ``J`` restricted to its subspace
    1e8-ill-conditioned, and ``J V`` lost 8 digits to round-off.

    Returns
    -------
    DominantPart
        The new bases and ``S``.
    """
    B = J * d[None, :] / d[:, None]
    L = Vb.T @ B @ Vb
    for _ in range(iterations):
        PV = B @ Vb
        L0 = Vb.T @ PV
        Vb, R = _orthonormalise(PV)
        Wb, _ = _orthonormalise(B.T @ Wb)
        L = R @ L0 @ np.linalg.inv(R)
    M = Wb.T @ Vb
    if _degenerate(M):
        raise SplitError("dominant split: the left and right dominant subspaces became orthogonal")
    return DominantPart(Vb, Wb, L, d[:, None] * Vb, (Wb @ np.linalg.inv(M).T) / d[:, None])


def _degenerate(M: np.ndarray) -> bool:
    """The test of ``update_dominant`` (sd_stepper.c) on ``M = Wb^T Vb``: ``|det M| <= 1e-12`` for
    ``r <= 2``; above, a pivot below 1e-14 in the LU with partial pivoting of ``M`` equilibrated by
    powers of two (``lu_factor``)."""
    if M.shape[0] <= 2:
        return not abs(np.linalg.det(M)) > 1e-12
    _, _, B = equilibrate(M)
    if not np.all(np.isfinite(B)):
        return True
    lu, _ = sla.lu_factor(B, check_finite=False)
    return not bool(np.min(np.abs(np.diag(lu))) > 1e-14)


def split_relinearised(system: System, t: float | None = None, x: np.ndarray | None = None, update_every: int = 1,
                       **_options: object) -> Split:
    """``S_n = J(t_n, x_n)``, the reduced Jacobian recomputed every ``update_every`` steps."""
    J = reduced_jacobian_at(system, t, x)
    return Split("relinearised", J, f"the reduced Jacobian J(t_n, x_n), recomputed every {update_every} step(s)",
                 tracking=Tracking(SplitKind.RELINEARISED, update_every=_positive_int(update_every, "update_every")))


def split_dominant(system: System, t: float | None = None, x: np.ndarray | None = None, update_every: int = 1,
                   rank: int | None = None, **_options: object) -> Split:
    """``S_n``: the rank-r part of ``J(t_n, x_n)`` on its dominant invariant subspace, tracked."""
    J = reduced_jacobian_at(system, t, x)
    lam = _moduli(J)
    r = _rank_of(lam) if rank is None else _positive_int(rank, "rank")
    if r > RANK_MAX:
        raise SplitError(f"dominant split: rank {r} is above the largest supported rank {RANK_MAX}; use --split relinearised")
    d = balancing(J)
    V, W = dominant_subspace(J * d[None, :] / d[:, None], r)
    S = track_dominant(J, d, V, W, 0).S
    return Split(
        "dominant", S,
        f"the rank-{r} part of J(t_n, x_n) on its dominant invariant subspace (|lambda| = {lam[0]:.4g}, next "
        f"{lam[r]:.3g}), tracked every {update_every} step(s)",
        tracking=Tracking(SplitKind.DOMINANT, update_every=_positive_int(update_every, "update_every"), rank=r,
                          iterations=DOMINANT_ITERATIONS, scale=d, V0=V, W0=W),
    )


def _positive_int(v: object, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or int(v) < 1:
        raise SplitError(f"split option {what} must be a positive integer, got {v!r}")
    return int(v)


def split_at(split: Split, J: np.ndarray) -> np.ndarray:
    """The ``S`` that ``split`` uses at a point whose reduced Jacobian is ``J``.

    Constant splits: their ``S``.  ``relinearised``: ``J``.  ``dominant``: the converged
    update, the rank-r part of ``J`` on its dominant invariant subspace (computed from the
    eigendecomposition of the balanced ``J``).
    """
    if split.kind is SplitKind.CONSTANT:
        return split.S
    if split.kind is SplitKind.RELINEARISED:
        return J
    d = balancing(J)
    B = J * d[None, :] / d[:, None]
    V, W = dominant_subspace(B, split.tracking.rank)
    return track_dominant(J, d, V, W, 0).S
