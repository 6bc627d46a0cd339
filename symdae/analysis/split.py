"""Stiffness splits ``f(t, x, y) = S x + fbar(t, x, y)`` (thesis (1.1.5)).

A :class:`Split` is a constant matrix ``S`` with a name and the reason it was chosen; the
matching ``fbar = f - S x`` is built by :func:`fbar_function`, so every split reproduces
the model exactly by construction.  Strategies are looked up by name in
:data:`STRATEGIES`; each is a function ``(system, **options) -> Split`` (options a
strategy does not use are ignored, so one option set can be passed to every strategy).

Strategies (issue 5; thesis Section 3.4):

``none``
    ``S = 0`` (classical HERK treats everything explicitly).
``declared``
    The block-diagonal ``S`` of the submodels' declared ``S_i`` (the thesis's rotor split).
``structural``
    Per submodel, the part of ``f_i`` that is linear in ``x_i`` with constant coefficients:
    the entries of ``d f_i / d x_i`` (inputs replaced by the coupled outputs) that, once the
    parameter values are substituted, depend on no state, output (input) or time - found
    symbolically.  Block-diagonal; on a discretised PDE it is the whole discrete operator.
``column``
    The columns of the reduced Jacobian ``J = dF/dx`` at ``(t0, x0)`` that depend on a named
    stiffness parameter (option ``stiff_param``), detected *symbolically*: the total
    derivative ``dJ/dp`` (including the dependence of the consistent outputs ``G(t0, x0)``
    on ``p``) is formed with CasADi from the symbolic ``f``, ``g`` and evaluated at
    ``(t0, x0)``; column ``j`` is taken when ``|p dJ_ij/dp|`` exceeds ``1e-9 max|J|`` for
    some ``i``.  Without ``stiff_param``: the columns holding an entry
    ``|J_ij| >= 0.1 max|J|`` (the dominant entries).  ``S`` holds those whole columns
    (the thesis's trick (3.4.8)-(3.4.9), generalised).
``block``
    The submodel-diagonal blocks ``J_ii`` of ``J`` at ``(t0, x0)`` (keeps the block structure
    and includes the stiffness the algebraic coupling creates inside a submodel).
``full``
    ``J`` at ``(t0, x0)`` (a linearisation; not block-diagonal in general).
``auto``
    The candidate with the largest predicted stable step for the method (option
    ``method``, default ``heerk4``) from :func:`symdae.analysis.report.analyze`; ties go to
    block-diagonal and cheaper splits.  The choice and the reason are in ``Split.reason``.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import scipy.linalg as sla
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from symdae.analysis.structure import newton_outputs, reduced_jacobian
from symdae.errors import ParameterError, SplitError
from symdae.model.system import System

log = logging.getLogger(__name__)


class SplitKind(enum.IntEnum):
    """How ``S`` behaves during a run (the values are ``SD_SPLIT_*`` of sd_stepper.h)."""

    CONSTANT = 0
    RELINEARISED = 1
    DOMINANT = 2


@dataclass(frozen=True)
class Tracking:
    """How a state-following split updates ``S`` inside the time loop (see sd_stepper.h).

    Attributes
    ----------
    kind
        :attr:`SplitKind.RELINEARISED` (``S_n = J(t_n, x_n)``) or
        :attr:`SplitKind.DOMINANT` (``S_n = V L W~^T``, the rank-``rank`` part of ``J`` on
        its dominant invariant subspace).
    update_every
        Steps between updates (1: every step).
    rank, iterations
        Dominant split: the rank and the subspace iterations per update.
    scale
        Dominant split: the balancing diagonal ``d`` (powers of two) of ``J(t0, x0)``; the
        subspace iteration runs on ``B = D^{-1} J D``.
    V0, W0
        Dominant split: orthonormal right and left bases of the dominant invariant subspace
        of ``B(t0, x0)`` (``n_x x rank``), the start of the tracking.
    """

    kind: SplitKind
    update_every: int = 1
    rank: int = 0
    iterations: int = 0
    scale: np.ndarray | None = field(default=None, repr=False)
    V0: np.ndarray | None = field(default=None, repr=False)
    W0: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class Split:
    """A linear part ``S``: constant, or following the solution (immutable).

    Attributes
    ----------
    name
        Strategy that produced it (``declared``, ``none``, ...).
    S
        ``n_x x n_x`` matrix: the constant ``S``, or for a state-following split its value
        at ``(t0, x0)`` (used by the analysis and reports).
    reason
        One sentence on how it was found (shown in reports).
    h_max
        Predicted largest stable step of the method it was chosen for (``auto``), else None.
    tracking
        None for a constant split, else how ``S`` is updated during the run.
    """

    name: str
    S: np.ndarray
    reason: str = ""
    h_max: float | None = None
    tracking: Tracking | None = None

    def __post_init__(self) -> None:
        S = np.asarray(self.S, dtype=float)
        if S.ndim != 2 or S.shape[0] != S.shape[1]:
            raise SplitError(f"split '{self.name}': S must be square, got shape {S.shape}")
        if not np.all(np.isfinite(S)):
            raise SplitError(f"split '{self.name}': S has non-finite entries")
        S.setflags(write=False)
        object.__setattr__(self, "S", S)

    @property
    def kind(self) -> SplitKind:
        return SplitKind.CONSTANT if self.tracking is None else self.tracking.kind

    @property
    def constant_S(self) -> np.ndarray:
        """The part of ``S`` that is fixed for the whole run (zero for a state-following split)."""
        return self.S if self.tracking is None else np.zeros_like(self.S)

    def blocks(self) -> tuple[np.ndarray, ...]:
        """Index sets of the diagonal blocks of the constant ``S`` (connected components of its pattern)."""
        S = self.constant_S
        pattern = csr_matrix((S != 0) | (S.T != 0))
        k, labels = connected_components(pattern, directed=False)
        return tuple(np.flatnonzero(labels == c) for c in range(k))


def fbar_function(system: System, split: Split) -> ca.Function:
    """CasADi Function ``fbar(t, x, y) = f(t, x, y) - S x`` for a split."""
    if split.S.shape != (system.n_x, system.n_x):
        raise SplitError(f"split '{split.name}': S is {split.S.shape}, the system has n_x = {system.n_x}")
    x = system.x_sym
    expr = system.numeric(system.f_sym) - ca.mtimes(ca.DM(split.S), x)
    return ca.Function(f"{system.name}_fbar", [system.t_sym, x, system.y_sym], [ca.simplify(expr)], ["t", "x", "y"], ["fbar"])


def split_none(system: System, **_options: object) -> Split:
    """``S = 0``: the whole right-hand side is treated explicitly (classical HERK)."""
    return Split("none", np.zeros((system.n_x, system.n_x)), "S = 0: everything explicit")


def split_declared(system: System, **_options: object) -> Split:
    """The block-diagonal ``S`` from the submodels' declared ``S_i`` (zero blocks elsewhere)."""
    declared = [s.name for s in system.submodels if s.S is not None]
    reason = f"declared by submodel(s) {', '.join(declared)}" if declared else "no submodel declares S: S = 0"
    return Split("declared", system.S_declared, reason)


# ---------------------------------------------------------------------------------- structural
def split_structural(system: System, **_options: object) -> Split:
    """Per submodel, the constant-coefficient linear part of ``f_i`` in ``x_i`` (symbolic).

    Entry ``(k, l)`` of block ``i`` is taken when ``d f_i[k] / d x_i[l]`` depends on no
    symbol but parameters (whose values are substituted), i.e. on none of ``t``, ``x``,
    ``y`` (the coupled inputs).
    """
    n = system.n_x
    S = np.zeros((n, n))
    variables = ca.vertcat(system.t_sym, system.x_sym, system.y_sym)
    per_sub: list[str] = []
    for sub, blk in zip(system.submodels, system.state_blocks, strict=True):
        if sub.n_x == 0:
            continue
        jac = system.numeric(ca.jacobian(system.f_sym[blk.start:blk.stop], system.x_sym[blk.start:blk.stop]))
        rows, cols = jac.sparsity().get_triplet()
        found = 0
        for k, (r, c) in enumerate(zip(rows, cols, strict=True)):
            entry = jac.nz[k]
            if ca.depends_on(entry, variables):
                continue
            value = float(ca.evalf(entry))
            if value != 0.0:
                S[blk.start + r, blk.start + c] = value
                found += 1
        per_sub.append(f"{sub.name}: {found} of {sub.n_x * sub.n_x} entries")
    reason = "constant-coefficient linear part of each f_i in x_i, found symbolically (" + "; ".join(per_sub) + ")"
    return Split("structural", S, reason)


# ---------------------------------------------------------------------------------- Jacobian-based
def _point(system: System, t: float | None, x: np.ndarray | None) -> tuple[float, np.ndarray, np.ndarray]:
    t0 = system.t0 if t is None else float(t)
    x0 = system.x0 if x is None else np.asarray(x, dtype=float)
    if x0.shape != (system.n_x,):
        raise SplitError(f"split: the linearisation point x has shape {x0.shape}, the system has n_x = {system.n_x}")
    # The rotor's loop is ill-conditioned (cond ~ 4e3): a slightly looser tolerance than
    # the default avoids Newton stagnating at round-off (cf. tests/regression/test_rotor_forms.py).
    y0 = newton_outputs(system, t0, x0, tol=1e-11)
    return t0, x0, y0


def reduced_jacobian_at(system: System, t: float | None = None, x: np.ndarray | None = None) -> np.ndarray:
    """``J = dF/dx`` of the reduced system at ``(t, x)`` (default ``(t0, x0)``)."""
    t0, x0, y0 = _point(system, t, x)
    return reduced_jacobian(system, t0, x0, y0)


def jacobian_parameter_derivative(system: System, param: str, t: float | None = None, x: np.ndarray | None = None) -> np.ndarray:
    """Total derivative ``dJ/dp`` of the reduced Jacobian w.r.t. one parameter, symbolically.

    ``J(t, x, y, p) = f_x + f_y (I - g_y)^{-1} g_x`` is formed as a CasADi expression
    with the parameters symbolic; its total derivative at ``(t, x, G(t, x))`` is
    ``dJ/dp = dJ/dp|_y + dJ/dy (I - g_y)^{-1} g_p`` (the consistent outputs move with p).

    Raises
    ------
    SplitError
        If ``param`` names no parameter of the system.
    """
    try:
        gname = system.resolve_parameter(param)
    except ParameterError as exc:
        raise SplitError(f"split 'column': unknown stiffness parameter '{param}' ({exc})") from None
    t0, x0, y0 = _point(system, t, x)
    p = system._param_syms[gname]
    f, g = system.f_sym, system.g_sym
    xs, ys = system.x_sym, system.y_sym
    fx = ca.jacobian(f, xs)
    if system.n_y:
        fy, gx, gy = ca.jacobian(f, ys), ca.jacobian(g, xs), ca.jacobian(g, ys)
        A = ca.SX.eye(system.n_y) - gy
        J = fx + ca.mtimes(fy, ca.solve(A, gx))
        dy_dp = ca.solve(A, ca.jacobian(g, p))
        dJ = ca.jacobian(ca.vec(J), p) + ca.mtimes(ca.jacobian(ca.vec(J), ys), dy_dp)
    else:
        dJ = ca.jacobian(ca.vec(fx), p)
    others = [s for k, s in system._param_syms.items()]
    fn = ca.Function("dJdp", [system.t_sym, xs, ys, ca.vertcat(*others)], [ca.densify(dJ)])
    out = np.array(fn(t0, x0, y0, system.p_values), dtype=float).ravel()
    return out.reshape(system.n_x, system.n_x, order="F")


#: Relative size of ``|p dJ/dp|`` (to ``max|J|``) above which a column counts as depending on p.
PARAM_DEPENDENCE_RTOL = 1e-9
#: Without a stiffness parameter, columns holding an entry of at least this fraction of max|J|.
DOMINANT_FRACTION = 0.1


def split_column(
    system: System,
    stiff_param: str | None = None,
    t: float | None = None,
    x: np.ndarray | None = None,
    **_options: object,
) -> Split:
    """The columns of ``J`` at ``(t0, x0)`` that depend on ``stiff_param`` (or the dominant ones)."""
    J = reduced_jacobian_at(system, t, x)
    scale = float(np.max(np.abs(J), initial=0.0))
    if stiff_param:
        dJ = jacobian_parameter_derivative(system, stiff_param, t, x)
        gname = system.resolve_parameter(stiff_param)
        pval = system.parameters[gname]
        sens = np.abs(dJ) * max(abs(pval), 1e-300)
        cols = np.flatnonzero(np.max(sens, axis=0, initial=0.0) > PARAM_DEPENDENCE_RTOL * max(scale, 1e-300))
        if cols.size == 0:
            raise SplitError(
                f"split 'column': the reduced Jacobian at (t0, x0) does not depend on parameter '{gname}'; "
                "choose another --stiff-param or the 'block'/'structural' split"
            )
        how = f"depend on {gname} (symbolic dJ/d{gname})"
    else:
        if scale == 0.0:
            return Split("column", np.zeros_like(J), "J = 0 at (t0, x0): no dominant column, S = 0")
        cols = np.flatnonzero(np.max(np.abs(J), axis=0) >= DOMINANT_FRACTION * scale)
        how = f"hold entries >= {DOMINANT_FRACTION:g} max|J| = {DOMINANT_FRACTION * scale:.3g}"
    S = np.zeros_like(J)
    S[:, cols] = J[:, cols]
    names = ", ".join(system.x_names[c] for c in cols[:8]) + (", ..." if cols.size > 8 else "")
    return Split("column", S, f"{cols.size} column(s) of J at (t0, x0) that {how}: {names}")


def split_block(system: System, t: float | None = None, x: np.ndarray | None = None, **_options: object) -> Split:
    """The submodel-diagonal blocks of ``J`` at ``(t0, x0)``."""
    J = reduced_jacobian_at(system, t, x)
    S = np.zeros_like(J)
    for blk in system.state_blocks:
        S[blk, blk] = J[blk, blk]
    sizes = "+".join(str(b.stop - b.start) for b in system.state_blocks)
    return Split("block", S, f"submodel-diagonal blocks ({sizes}) of J = dF/dx at (t0, x0)")


def split_full(system: System, t: float | None = None, x: np.ndarray | None = None, **_options: object) -> Split:
    """The whole reduced Jacobian at ``(t0, x0)``."""
    return Split("full", reduced_jacobian_at(system, t, x), "the whole reduced Jacobian J = dF/dx at (t0, x0)")


# ---------------------------------------------------------------------------------- state-following
#: A dominant part of rank r needs |lambda_r| >= DOMINANT_GAP |lambda_{r+1}| (eigenvalues of
#: J by decreasing modulus): the subspace iteration then converges by that factor per step.
DOMINANT_GAP = 4.0
#: Subspace iterations per update of a dominant split (from the previous step's bases).
DOMINANT_ITERATIONS = 2
#: Largest rank of a dominant split (``SD_RANK_MAX`` of sd_stepper.h).
RANK_MAX = 2


def dominant_rank(J: np.ndarray) -> int:
    """Smallest rank ``r <= RANK_MAX`` with a spectral gap ``|lambda_r| >= DOMINANT_GAP |lambda_{r+1}|``
    that keeps conjugate pairs together.

    Raises
    ------
    SplitError
        If no such rank exists (use the ``relinearised`` split then).
    """
    lam = np.linalg.eigvals(J)
    mod = np.sort(np.abs(lam))[::-1]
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


def _orthonormalise(Q: np.ndarray) -> np.ndarray:
    """Modified Gram-Schmidt on the columns (the same operations as sd_stepper.c)."""
    Q = Q.copy()
    for a in range(Q.shape[1]):
        for b in range(a):
            Q[:, a] -= (Q[:, a] @ Q[:, b]) * Q[:, b]
        nrm = np.sqrt(Q[:, a] @ Q[:, a])
        if not (nrm > 0.0 and np.isfinite(nrm)):
            raise SplitError("dominant split: the tracked subspace degenerated (a basis vector vanished)")
        Q[:, a] /= nrm
    return Q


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
    ``Vb <- orth(B Vb)``, ``Wb <- orth(B^T Wb)`` from the previous bases, then
    ``L = Vb^T B Vb`` and ``S = V L Wt^T`` with ``V = D Vb``, ``Wt = D^{-1} Wb (Wb^T Vb)^{-T}``:
    the rank-r part of ``J`` on its dominant invariant subspace (``S V = V L``; ``S = J P``
    with ``P = V Wt^T`` the spectral projector once the iteration has converged).
    Balancing matters: on the rotor at Ks = 3e8 the stiff pair makes ``J`` restricted to
    its subspace 1e8-ill-conditioned, and ``J V`` lost 8 digits to round-off.

    Returns
    -------
    DominantPart
        The new bases and ``S``.
    """
    B = J * d[None, :] / d[:, None]
    for _ in range(iterations):
        Vb = _orthonormalise(B @ Vb)
        Wb = _orthonormalise(B.T @ Wb)
    L = Vb.T @ B @ Vb
    M = Wb.T @ Vb
    if abs(np.linalg.det(M)) <= 1e-12:
        raise SplitError("dominant split: the left and right dominant subspaces became orthogonal")
    return DominantPart(Vb, Wb, L, d[:, None] * Vb, (Wb @ np.linalg.inv(M).T) / d[:, None])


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
    r = dominant_rank(J) if rank is None else _positive_int(rank, "rank")
    if r > RANK_MAX:
        raise SplitError(f"dominant split: rank {r} is above the largest supported rank {RANK_MAX}; use --split relinearised")
    d = balancing(J)
    V, W = dominant_subspace(J * d[None, :] / d[:, None], r)
    S = track_dominant(J, d, V, W, 0).S
    lam = np.sort(np.abs(np.linalg.eigvals(J)))[::-1]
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


def split_auto(system: System, method: str = "heerk4", **options: object) -> Split:
    """The candidate with the largest predicted stable step (see :mod:`symdae.analysis.report`)."""
    from symdae.analysis.report import analyze

    analysis = analyze(system, method=method, **options)
    chosen = analysis.chosen_candidate
    return Split(f"auto:{chosen.name}", chosen.split.S, f"auto chose '{chosen.name}': {analysis.reason}", h_max=chosen.h_max)


#: Split strategies by name.
STRATEGIES: Mapping[str, Callable[..., Split]] = {
    "declared": split_declared,
    "none": split_none,
    "structural": split_structural,
    "column": split_column,
    "block": split_block,
    "full": split_full,
    "relinearised": split_relinearised,
    "dominant": split_dominant,
    "auto": split_auto,
}

#: The strategies ``auto`` compares (every strategy but itself).
CANDIDATES: Sequence[str] = ("none", "declared", "structural", "column", "block", "full")


def make_split(system: System, strategy: str | Split | np.ndarray, **options: object) -> Split:
    """Build a split by strategy name (or pass through a :class:`Split` / a matrix).

    Options (each strategy uses those it needs): ``method`` (``auto``), ``stiff_param``
    (``column``, and ``auto``'s column candidate), ``t``/``x`` (linearisation point of the
    Jacobian-based splits), and the analysis options of
    :func:`symdae.analysis.report.analyze` for ``auto``.

    Raises
    ------
    SplitError
        Unknown strategy, unknown stiffness parameter, or a matrix of the wrong size.
    """
    if isinstance(strategy, Split):
        return strategy
    if isinstance(strategy, np.ndarray):
        return Split("user", strategy, "given by the caller")
    fn = STRATEGIES.get(strategy)
    if fn is None:
        raise SplitError(f"unknown split strategy '{strategy}' (choose from: {', '.join(STRATEGIES)})")
    split = fn(system, **options)
    if split.S.shape != (system.n_x, system.n_x):
        raise SplitError(f"split '{split.name}': S is {split.S.shape}, the system has n_x = {system.n_x}")
    log.info("split %s: %s", split.name, split.reason)
    return split
