"""Modal blocks: large blocks of ``S`` advanced in a basis of their invariant subspaces (``sd_modal``).

For a symmetric block ``S_b = Q diag(lam) Q^T`` (``Q`` orthogonal) every coefficient of an
exponential Runge-Kutta method is ``Q diag(phi(h lam)) Q^T``: in the coordinates
``z = Q^T x_b`` the method is exact diagonal arithmetic. A block that is symmetric after a
diagonal similarity, ``S_b = D Q diag(lam) Q^T D^-1`` (a diffusion operator with non-uniform
capacities), runs the same way in ``z = Q^T D^-1 x_b``, and no ``m x m`` phi-function
matrix is ever formed (the "exact transform" of Hochbruck & Ostermann, Acta Numerica 19
(2010), Sec. 2.3, for operators with a known eigenbasis, such as the discrete Laplacian).

Blocks that are not symmetric run the same way in a real basis ``P`` with ``S_b P = P B``, ``B``
block diagonal with ``2 x 2`` blocks (a pair of modes: ``B = [[0, b01], [b10, b11]]``, which
holds a complex pair or a damped oscillator) followed by ``1 x 1`` ones (real eigenvalues), and
``z = P^-1 x_b``: every coefficient is then ``alpha I + gamma B`` on a pair (Cayley-Hamilton)
and a scalar on a single mode (:func:`decompose`):

* a second-order mechanical block ``[[0, I], [-M^-1 K, -M^-1 C]]`` (positions, then the rates
  they are the derivative of, in any order of the block's states) whose damping is
  proportional, ``C = M Phi diag(c) Phi^-1``: the modes ``Phi`` of ``-M^-1 K`` (the generalised
  eigenvectors of ``(K, M)``) decouple it into ``B_k = [[0, 1], [lam_k, c_k]]`` on
  ``P = diag(Phi, Phi)`` (a finite-element beam with Rayleigh damping, ``models/beam_rotor.py``);
* any other block of at most :data:`EIGEN_MAX` states that is diagonalisable with
  eigenvectors of condition at most :data:`COND_MAX` (a mechanical block with general damping,
  a non-symmetric operator with a well-conditioned eigenbasis): ``S_b = V diag(mu) V^-1``, a
  complex pair ``mu = a +- i b`` with ``v = v_r + i v_i`` on the columns
  ``p_1 = v_r, p_0 = (S_b - 2 a) v_r / |mu|`` and ``B = [[0, |mu|], [-|mu|, 2 a]]``, in the
  coordinates that balance the block (LAPACK's ``dgebal`` scaling).

A highly non-normal block (advection at a large Peclet number) has no well-conditioned
eigenbasis and keeps dense coefficients.

A stage then costs ``O(m)`` per state the model reads and per row where ``N = f - S x``
can be nonzero, instead of the ``O(m^2)`` per coefficient of dense matrices:

* the model reads few states of the block (:attr:`~symdae.model.system.Equations.read_states`):
  the stage values ``X = Q z`` are formed only there;
* ``N`` is structurally zero on the rows where ``f`` is linear in ``x`` with the same
  constant coefficients as ``S`` (:attr:`~symdae.model.system.Equations.coupled_rows`;
  checked here numerically for the run's parameters): ``Q^T N`` is a sum over the few
  other rows, and only those rows of ``f`` are evaluated (the generated ``f_rows``).

Where either does not hold (a *dense* coupling), the stage still costs two ``m x m``
products (``P z`` and ``P^-1 N``) instead of one per coefficient.  The blocks' states are
formed in full only on stored steps.  The decomposition (LAPACK ``dsyevd`` or ``dgeev`` through
NumPy) is done once per ``S``; every one is checked by its residual ``||S_b P - P B||``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import matrix_balance
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from symdae.codegen.functions import MODAL_MIN, has_row_function
from symdae.model.system import System
from symdae.runtime.blas import single_threaded
from symdae.splits.types import Split, SplitKind

log = logging.getLogger(__name__)

#: Largest difference between a linear row of ``S`` and the constant Jacobian row of ``f``,
#: relative to the row's largest entry, for which ``N`` counts as exactly zero there.
ROW_MATCH_RTOL = 4 * np.finfo(float).eps


@dataclass(frozen=True)
class ModalBlocks:
    """The modal blocks of a constant ``S``, in the layout of ``sd_modal`` (sd_stepper.h).

    Attributes
    ----------
    size, idx
        Block sizes and their state indices, block after block (int32).
    Q, lam, d
        Per block the basis ``P = D Q`` (``m x m`` row-major: state, mode; ``Q`` orthonormal and
        ``d`` the diagonal scaling for a block symmetric up to one, ``d = 1`` otherwise), and the
        eigenvalues of its single modes (``lam``, 0 on the modes of pairs).
    npair, pair
        Per block the number of pairs (its first ``2 npair`` modes), and per pair the ``2 x 2``
        block ``B`` (row-major, ``S_b P = P B`` on the pair's two columns, ``B[0, 0] = 0``).
    general, W
        Per block 1 when ``P`` is not ``D Q`` with ``Q`` orthogonal; for those blocks in order
        ``P^-1`` transposed (``W[r m + k] = (P^-1)[k, r]``).
    nread, read
        Per block the positions whose stage values are formed (the states the model reads,
        or every position without ``sparse``).
    nrow, row
        Per block the positions where ``N`` can be nonzero (every position without ``sparse``).
    sparse
        ``N`` is zero outside the model's coupled rows, which the generated ``f_rows`` evaluates.
    state_blk, state_pos
        Per state: ``-1`` zero group, ``0 .. nblk-1`` dense block, ``nblk + b`` modal block ``b``;
        and its position in the block (int32; for ``sparse``).
    other
        The states outside the modal blocks, ascending (int32).
    """

    size: np.ndarray
    idx: np.ndarray
    Q: np.ndarray
    lam: np.ndarray
    d: np.ndarray
    npair: np.ndarray
    pair: np.ndarray
    general: np.ndarray
    W: np.ndarray
    nread: np.ndarray
    read: np.ndarray
    nrow: np.ndarray
    row: np.ndarray
    sparse: bool
    state_blk: np.ndarray
    state_pos: np.ndarray
    other: np.ndarray

    @property
    def n_states(self) -> int:
        """States in modal blocks (the length of ``lam``)."""
        return int(self.lam.size)

    def bases(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per block its state indices and its basis ``P = D Q`` (``x_b = P z``)."""
        out, o, q = [], 0, 0
        for m in self.size.tolist():
            out.append((self.idx[o:o + m], self.Q[q:q + m * m].reshape(m, m) * self.d[o:o + m, None]))
            o, q = o + m, q + m * m
        return out


#: Largest asymmetry of ``D^-1 S_b D``, relative to its largest entry, for which a block counts
#: as symmetric up to a diagonal scaling.
SYMMETRY_RTOL = 8 * np.finfo(float).eps
#: Largest ``max(d) / min(d)`` of that scaling (the transform's condition number).
SCALING_MAX = 1e6
#: Largest 2-norm condition number of a non-orthogonal basis ``P`` (the mechanical modes, or the
#: eigenvectors of a general block): the transforms ``P z`` and ``P^-1 x`` lose at most this
#: factor times the rounding error (so about 1e-12 relative at the limit).
COND_MAX = 1e4
#: Largest residual ``||S_b P - P B||_max / (||S_b||_max ||P||_max)`` of a decomposition.
RESIDUAL_RTOL = 1e-12
#: Largest off-diagonal of ``Phi^-1 (M^-1 C) Phi`` relative to its diagonal for which the damping
#: of a mechanical block counts as proportional (the modes decouple into ``2 x 2`` blocks).
PROPORTIONAL_RTOL = 1e-10
#: Largest block whose general eigen-decomposition is tried (``O(m^3)`` once per ``S``).
EIGEN_MAX = 600


@dataclass(frozen=True)
class Decomposition:
    """``S_b = P B P^-1`` of one modal block (:func:`decompose`).

    Attributes
    ----------
    kind
        ``"symmetric"``, ``"scaled"`` (symmetric after the diagonal similarity ``d``),
        ``"mechanical"`` (proportionally damped second-order block) or ``"eigenvectors"``.
    Q, d
        ``P = D Q`` (``Q`` orthonormal for the first two kinds, ``d = 1`` for the others).
    lam
        Eigenvalues of the single modes (0 on the modes of pairs).
    pairs
        ``(npair, 2, 2)``: the pairs' blocks of ``B``, on the first ``2 npair`` modes.
    W
        ``P^-1`` for the last two kinds, else None (``P^-1 = Q^T D^-1``).
    cond
        The 2-norm condition number of ``P`` (of ``D^-1 P`` for the balancing ``D`` of an
        ``"eigenvectors"`` block; of the scaling ``d`` for a ``"scaled"`` one).
    """

    kind: str
    Q: np.ndarray
    d: np.ndarray
    lam: np.ndarray
    pairs: np.ndarray
    W: np.ndarray | None
    cond: float

    @property
    def general(self) -> bool:
        """Whether ``P^-1`` is stored (``P`` is not a scaled orthogonal matrix)."""
        return self.W is not None


def _packed(S: np.ndarray, block: np.ndarray) -> tuple[int, bytes]:
    return len(block), np.ascontiguousarray(S[np.ix_(block, block)], dtype=float).tobytes()


def _scaling(Sb: np.ndarray) -> np.ndarray | None:
    """The diagonal ``d > 0`` (``d_0 = 1``) with ``D^-1 S_b D`` symmetric, or None.

    ``(D^-1 S D)_ij = S_ij d_j / d_i`` is symmetric when ``(d_j / d_i)^2 = S_ji / S_ij`` on every
    off-diagonal pair: the pattern must be symmetric with equal signs in each pair, and the
    ratios are taken along a breadth-first spanning tree, then checked on every pair (a
    cycle must not contradict them). ``d = 1`` exactly for a symmetric block. Such blocks
    are e.g. the diffusion operators of a rod or plate with non-uniform heat capacity,
    ``C^-1 K`` with ``K`` symmetric and ``C`` diagonal (``d = C^-1/2`` up to a factor)."""
    m = Sb.shape[0]
    if np.array_equal(Sb, Sb.T):
        return np.ones(m)
    off = (Sb != 0) & ~np.eye(m, dtype=bool)
    if not np.array_equal(off, off.T) or np.any(Sb[off] * Sb.T[off] <= 0):
        return None
    order, pred = breadth_first_order(csr_matrix(off), 0, directed=False, return_predecessors=True)
    if len(order) != m:
        return None
    d = np.ones(m)
    for j in order[1:]:
        i = pred[j]
        d[j] = d[i] * np.sqrt(Sb[j, i] / Sb[i, j])
    if not np.max(d) / np.min(d) <= SCALING_MAX:
        return None
    A = Sb * d[None, :] / d[:, None]
    return d if np.max(np.abs(A - A.T)) <= SYMMETRY_RTOL * np.max(np.abs(A)) else None


def _symmetric(Sb: np.ndarray) -> Decomposition | None:
    """The eigen-decomposition of the symmetric part of ``D^-1 S_b D`` (exactly ``S_b`` when symmetric)."""
    d = _scaling(Sb)
    if d is None:
        return None
    A = Sb * d[None, :] / d[:, None]
    with single_threaded():  # see modal_states: 0.19 s instead of 2.2 s at m = 800 on a loaded machine
        lam, Q = np.linalg.eigh(0.5 * (A + A.T))
    return Decomposition("symmetric" if np.all(d == 1.0) else "scaled", np.ascontiguousarray(Q), d, lam,
                         np.zeros((0, 2, 2)), None, float(np.max(d) / np.min(d)))


def _second_order(Sb: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The positions and their rates ``(pos, vel)`` when ``S_b`` is ``[[0, I], [A, C]]`` up to the
    order of its states: every position row holds a single 1 in its rate's column, the rates
    are not positions, and the positions' block is zero."""
    m = Sb.shape[0]
    if m % 2:
        return None
    nz = Sb != 0
    single = np.flatnonzero(nz.sum(axis=1) == 1)
    cols = np.argmax(nz[single], axis=1)
    unit = Sb[single, cols] == 1.0
    pos, vel = single[unit], cols[unit]
    if len(pos) != m // 2 or len(np.unique(vel)) != len(vel) or np.intersect1d(pos, vel).size:
        return None
    return pos, vel


def _basis(Q: np.ndarray, lam: np.ndarray, pairs: np.ndarray, Sb: np.ndarray, kind: str,
           scale: np.ndarray | None = None,
           inverse: Callable[[], tuple[float, np.ndarray]] | None = None) -> Decomposition | str:
    """A non-orthogonal :class:`Decomposition` ``P = diag(scale) Q`` of ``S_b`` from the basis ``Q`` of
    the balanced block ``A = diag(scale)^-1 S_b diag(scale)`` (``scale = 1``: ``A = S_b``), once the
    condition of ``Q`` and the residual ``||A Q - Q B||`` pass (else why not); ``inverse``: the
    condition and the inverse of ``Q`` from its structure (else from ``Q``)."""
    m = len(lam)
    scale = np.ones(m) if scale is None else scale
    A = Sb / scale[:, None] * scale[None, :]
    with single_threaded():
        cond, Qinv = inverse() if inverse is not None else (float(np.linalg.cond(Q)), None)
        if not cond <= COND_MAX:
            return f"{kind}: basis of condition {cond:.3g} > {COND_MAX:.0e}"
        Qinv = np.linalg.inv(Q) if Qinv is None else Qinv
    B = np.diag(lam)
    for j, Bj in enumerate(pairs):
        B[2 * j:2 * j + 2, 2 * j:2 * j + 2] = Bj
    res = float(np.max(np.abs(A @ Q - Q @ B)) / (np.max(np.abs(A)) * np.max(np.abs(Q))))
    if not res <= RESIDUAL_RTOL:
        return f"{kind}: residual {res:.3g} > {RESIDUAL_RTOL:.0e}"
    return Decomposition(kind, np.ascontiguousarray(scale[:, None] * Q), np.ones(m), lam, pairs,
                         Qinv / scale[None, :], cond)


def _mechanical(Sb: np.ndarray) -> Decomposition | str:
    """A second-order block with proportional damping in the modes ``Phi`` of ``A = -M^-1 K``:
    ``P = diag(Phi, Phi)`` (mode ``k``: the columns ``(phi_k, 0)`` and ``(0, phi_k)``, unit norm)
    and ``B_k = [[0, 1], [lam_k, c_k]]`` with ``A phi_k = lam_k phi_k`` and
    ``C phi_k = c_k phi_k``.  ``A`` is similar to the symmetric ``M^-1/2 K M^-1/2``, so its
    eigenvalues are real and ``cond(Phi) = cond(M)^1/2`` for ``M``-orthonormal modes."""
    po = _second_order(Sb)
    if po is None:
        return "not a second-order block [[0, I], [A, C]]"
    pos, vel = po
    A, C = Sb[np.ix_(vel, pos)], Sb[np.ix_(vel, vel)]
    with single_threaded():
        lam, Phi = np.linalg.eig(A)
    if np.iscomplexobj(lam):
        return "second-order block whose stiffness has complex eigenvalues"
    Phi = Phi / np.linalg.norm(Phi, axis=0)
    with single_threaded():
        Cm = np.linalg.solve(Phi, C @ Phi)
    c = np.diag(Cm).copy()
    scale = max(float(np.max(np.abs(c))), float(np.max(np.abs(C))) * np.finfo(float).eps)
    if not np.max(np.abs(Cm - np.diag(c))) <= PROPORTIONAL_RTOL * scale:
        return "second-order block with non-proportional damping"
    k = len(lam)
    m = 2 * k
    Q = np.zeros((m, m))
    Q[pos, 0:m:2] = Phi
    Q[vel, 1:m:2] = Phi
    pairs = np.zeros((k, 2, 2))
    pairs[:, 0, 1] = 1.0
    pairs[:, 1, 0] = lam
    pairs[:, 1, 1] = c

    def inverse() -> tuple[float, np.ndarray]:  # P = diag(Phi, Phi): cond(P) = cond(Phi), P^-1 = diag(Phi^-1, Phi^-1)
        Phinv = np.linalg.inv(Phi)
        W = np.zeros((m, m))
        W[0:m:2, pos] = Phinv
        W[1:m:2, vel] = Phinv
        return float(np.linalg.cond(Phi)), W

    return _basis(Q, np.zeros(m), pairs, Sb, "mechanical", inverse=inverse)


def _eigenvectors(Sb: np.ndarray) -> Decomposition | str:
    """A diagonalisable block's real basis: complex pairs first (module docstring), then the real
    eigenvalues with their eigenvectors; each column pair or column of unit largest norm, in the
    coordinates that balance the block (LAPACK's ``dgebal`` scaling through SciPy: a damped
    second-order block's eigenvectors ``(phi, mu phi)`` are otherwise as ill-conditioned as its
    frequencies are spread)."""
    m = Sb.shape[0]
    if m > EIGEN_MAX:
        return f"eigenvectors not tried above {EIGEN_MAX} states"
    _, (scale, _) = matrix_balance(Sb, permute=False, separate=True)
    A = Sb / scale[:, None] * scale[None, :]
    with single_threaded():
        mu, V = np.linalg.eig(A)
    if not np.iscomplexobj(mu):
        mu, V = mu.astype(complex), V.astype(complex)
    upper = np.flatnonzero(mu.imag > 0)
    real = np.flatnonzero(mu.imag == 0)
    if 2 * len(upper) + len(real) != m:
        return "eigenvectors: the eigenvalues are not in conjugate pairs"
    Q = np.zeros((m, m))
    pairs = np.zeros((len(upper), 2, 2))
    for j, k in enumerate(upper):
        a, r = mu[k].real, abs(mu[k])
        p1 = V[:, k].real
        p0 = (A @ p1 - 2.0 * a * p1) / r
        s = max(np.linalg.norm(p0), np.linalg.norm(p1))
        Q[:, 2 * j], Q[:, 2 * j + 1] = p0 / s, p1 / s
        pairs[j] = [[0.0, r], [-r, 2.0 * a]]
    lam = np.zeros(m)
    o = 2 * len(upper)
    for j, k in enumerate(real):
        Q[:, o + j] = V[:, k].real / np.linalg.norm(V[:, k].real)
        lam[o + j] = mu[k].real
    return _basis(Q, lam, pairs, Sb, "eigenvectors", scale)


ACROSS_SUBMODELS = ("eigenvectors not tried for a block across submodels (a non-orthogonal basis mixes states "
                    "of different scales: accurate only relative to the block's largest state)")


@lru_cache(maxsize=64)
def _decompose(m: int, packed: bytes, general: bool) -> Decomposition | str:
    Sb = np.frombuffer(packed, dtype=float).reshape(m, m)
    sym = _symmetric(Sb)
    if sym is not None:
        return sym
    mech = _mechanical(Sb)
    if isinstance(mech, Decomposition):
        return mech
    eig = _eigenvectors(Sb) if general else ACROSS_SUBMODELS
    if isinstance(eig, Decomposition):
        return eig
    return f"not symmetric, nor after a diagonal scaling; {mech}; {eig}"


def _attempt(S: np.ndarray, block: np.ndarray, owners: np.ndarray | None) -> Decomposition | str | None:
    if len(block) < MODAL_MIN or not np.any(S[np.ix_(block, block)]):
        return None
    general = owners is None or bool(np.all(owners[block] == owners[block[0]]))
    return _decompose(*_packed(S, block), general)


def decompose(S: np.ndarray, block: np.ndarray, owners: np.ndarray | None = None) -> Decomposition | None:
    """How a diagonal block of ``S`` runs modal (module docstring), tried in this order: symmetric
    up to a diagonal scaling, second-order mechanical with proportional damping, diagonalisable
    with a well-conditioned eigenbasis (only for a block inside one submodel when ``owners``,
    the submodel of each state (:func:`state_owners`), is given); None for a block that keeps
    dense coefficients (fewer than :data:`MODAL_MIN` states, zero, or none of these:
    :func:`dense_reason`). Cached per block values.

    The real eigenbasis of a block across submodels (the ``full`` split's whole Jacobian) is
    accurate relative to the block's largest state only: a fuselage position of 4e-9 next to
    blade rates of 0.1 then carries errors of 1e-8 of its own size, where dense coefficients
    keep 2e-10 (``models/beam_rotor.py`` with 2 elements, tests/reliability)."""
    dec = _attempt(S, block, owners)
    return dec if isinstance(dec, Decomposition) else None


def dense_reason(S: np.ndarray, block: np.ndarray, owners: np.ndarray | None = None) -> str:
    """Why a block of at least :data:`MODAL_MIN` states keeps dense coefficients ("" when it does not)."""
    dec = _attempt(S, block, owners)
    return dec if isinstance(dec, str) else ""


def is_modal(S: np.ndarray, block: np.ndarray, owners: np.ndarray | None = None) -> bool:
    """Whether a diagonal block of ``S`` runs as a modal block (:func:`decompose`)."""
    return decompose(S, block, owners) is not None


def state_owners(system: System) -> np.ndarray:
    """The index of the submodel that owns each state."""
    owners = np.zeros(system.n_x, dtype=np.int64)
    for k, blk in enumerate(system.state_blocks):
        owners[blk] = k
    return owners


def split_blocks(system: System, S: np.ndarray, blocks: Sequence[np.ndarray]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The blocks of ``S`` that keep dense coefficients, and the modal ones (:func:`is_modal`)."""
    owners = state_owners(system)
    dense, modal = [], []
    for b in blocks:
        (modal if is_modal(S, np.asarray(b), owners) else dense).append(np.asarray(b))
    return dense, modal


def sparse_coupling(system: System, S: np.ndarray) -> bool:
    """Whether ``N = f - S x`` is exactly zero on every linear row of ``f``
    (:attr:`~symdae.model.system.Equations.linear_rows`, where ``f = J_lin(p) x``): ``S``
    has the row of ``J_lin`` there (to :data:`ROW_MATCH_RTOL`), and the library has the
    generated ``f_rows``."""
    eq = system.equations
    if not has_row_function(system):
        return False
    rows = list(eq.linear_rows)
    if not rows:
        return True
    J = np.asarray(eq.linear_jacobian_fn(system.p_values).full(), dtype=float)
    Sr = S[rows, :]
    scale = np.max(np.abs(J), axis=1, initial=0.0)[:, None]
    return bool(np.all(np.abs(Sr - J) <= ROW_MATCH_RTOL * scale))


def modal_blocks(system: System, S: np.ndarray, dense: Sequence[np.ndarray], modal: Sequence[np.ndarray]) -> ModalBlocks:
    """The ``sd_modal`` data of the ``modal`` blocks of ``S`` (``dense``: the other nonzero blocks, in ``sd_coeffs`` order)."""
    n = system.n_x
    sparse = sparse_coupling(system, S)
    eq = system.equations
    read_set, row_set = set(eq.read_states), set(eq.coupled_rows)
    state_blk = np.full(n, -1, dtype=np.int32)
    state_pos = np.zeros(n, dtype=np.int32)
    dense_nonzero = [b for b in dense if np.any(S[np.ix_(b, b)])]
    for k, b in enumerate(dense_nonzero):
        state_blk[b] = k
        state_pos[b] = np.arange(len(b))
    owners = state_owners(system)
    decs, reads, rows, nread, nrow = [], [], [], [], []
    for k, b in enumerate(modal):
        m = len(b)
        dec = decompose(S, b, owners)
        assert dec is not None
        decs.append(dec)
        state_blk[b] = len(dense_nonzero) + k
        state_pos[b] = np.arange(m)
        rd = [r for r in range(m) if int(b[r]) in read_set] if sparse else list(range(m))
        rw = [r for r in range(m) if int(b[r]) in row_set] if sparse else list(range(m))
        reads.extend(rd)
        rows.extend(rw)
        nread.append(len(rd))
        nrow.append(len(rw))
        log.info("modal block of %d states (%s, %d pairs, condition %.3g): %d read, %d coupled rows%s", m, dec.kind,
                 len(dec.pairs), dec.cond, len(rd), len(rw),
                 "" if sparse else " (dense coupling: N is not zero on the linear rows)")

    def i32(v: Sequence[int]) -> np.ndarray:
        return np.asarray(v, dtype=np.int32)

    def cat(arrays: list[np.ndarray]) -> np.ndarray:
        return np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays]) if arrays else np.zeros(0)

    return ModalBlocks(
        size=i32([len(b) for b in modal]),
        idx=i32(np.concatenate(modal)) if modal else i32([]),
        Q=cat([dec.Q for dec in decs]), lam=cat([dec.lam for dec in decs]), d=cat([dec.d for dec in decs]),
        npair=i32([len(dec.pairs) for dec in decs]), pair=cat([dec.pairs for dec in decs]),
        general=i32([dec.general for dec in decs]), W=cat([dec.W.T for dec in decs if dec.W is not None]),
        nread=i32(nread), read=i32(reads), nrow=i32(nrow), row=i32(rows),
        sparse=sparse, state_blk=state_blk, state_pos=state_pos,
        other=np.flatnonzero(state_blk < len(dense_nonzero)).astype(np.int32),
    )


def modal_estimate_bound(mod: ModalBlocks, est: np.ndarray) -> None:
    """Turn the per-mode accumulated error estimate of the modal blocks (``sd_steps``: mode ``k``
    of a block in the slot of its ``k``-th state) into per-state upper bounds, in place:
    ``sum_n |(P e_n)_r| <= sum_k |P_rk| sum_n |e_n,k|`` (and likewise for the largest value)."""
    for idx, P in mod.bases():
        est[idx] = np.abs(P) @ est[idx]


#: How :func:`phi_methods` describes each kind of :class:`Decomposition`.
BASIS_TEXT = {
    "symmetric": "eigenbasis of the symmetric block, diagonal phi_k",
    "scaled": "eigenbasis of the block, symmetric after a diagonal scaling, diagonal phi_k",
    "mechanical": "modes of the second-order block (proportional damping): {n} 2 x 2 blocks, basis condition {cond:.3g}",
    "eigenvectors": "real eigenbasis: {n} complex pair(s) as 2 x 2 blocks, the rest diagonal, basis condition {cond:.3g}",
}


@dataclass(frozen=True)
class BlockMethod:
    """How the compiled stepper evaluates the phi-functions of one diagonal block of ``S``."""

    states: int
    kind: str
    detail: str

    def to_dict(self) -> dict[str, object]:
        return {"states": self.states, "kind": self.kind, "detail": self.detail}


def modal_states(mod: ModalBlocks, z: np.ndarray, x: np.ndarray) -> None:
    """``x[:, block] = z_block P^T`` for stored rows of modal coordinates ``z`` (rows x
    :attr:`ModalBlocks.n_states`, as ``sd_steps`` stores them): one matrix product per block
    (BLAS level 3, some 20x the speed of the stepper's per-step product), on one thread like
    the stepper (a multithreaded BLAS on a loaded machine was measured 40x slower: 36 ms
    instead of 0.9 ms for 101 rows of 400 states)."""
    o = 0
    with single_threaded():
        for idx, P in mod.bases():
            x[:, idx] = z[:, o:o + len(idx)] @ P.T
            o += len(idx)


def phi_methods(system: System, split: Split) -> tuple[BlockMethod, ...]:
    """The phi-function evaluation of every block of a split, as the compiled stepper chooses it
    from the split's structure (reported by ``symdae analyze``)."""
    n = system.n_x
    if split.tracking is not None:
        tr = split.tracking
        if tr.kind == SplitKind.DOMINANT:
            return (BlockMethod(n, "low rank", f"rank-{tr.rank} cores of the dominant part, every {tr.update_every} step(s)"),)
        return (BlockMethod(n, "dense", f"{n} x {n} matrices by scaling and squaring, every {tr.update_every} step(s)"),)
    S = split.constant_S
    dense, modal = split_blocks(system, S, split.blocks())
    owners = state_owners(system)
    out = []
    zero = [b for b in dense if not np.any(S[np.ix_(b, b)])]
    if zero:
        out.append(BlockMethod(sum(len(b) for b in zero), "scalar", "S = 0: phi_k(0) = 1/k!, one set for all these states"))
    for b in dense:
        m = len(b)
        if not np.any(S[np.ix_(b, b)]):
            continue
        if m <= 2:
            out.append(BlockMethod(m, "closed form", f"{m} x {m}: divided differences of phi_k over the eigenvalues"))
        else:
            why = dense_reason(S, b, owners)
            why = f" ({why})" if why else ""
            out.append(BlockMethod(m, "dense", f"{m} x {m} matrices by scaling and squaring{why}, O(m^2) per coefficient"))
    if modal:
        sparse = sparse_coupling(system, S)
        read_set, row_set = set(system.equations.read_states), set(system.equations.coupled_rows)
        for b in modal:
            states = {int(i) for i in b}
            how = (f"{len(states & read_set)} state(s) read, {len(states & row_set)} coupled row(s): O(m) per stage"
                   if sparse else "dense coupling (N not zero on its linear rows): two m x m products per stage")
            dec = decompose(S, b, owners)
            assert dec is not None
            out.append(BlockMethod(len(b), "modal", f"{BASIS_TEXT[dec.kind].format(n=len(dec.pairs), cond=dec.cond)}; {how}"))
    return tuple(out)
