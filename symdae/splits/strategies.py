"""Split strategies by name: ``f(t, x, y) = S x + fbar(t, x, y)`` (thesis (1.1.5)).

A :class:`~symdae.splits.types.Split` holds ``S`` with a name and the reason it was
chosen; both backends compute ``fbar = f - S x`` themselves, so every split reproduces the
model exactly by construction.  Strategies are looked up by name in :data:`STRATEGIES`;
each is a function ``(system, **options) -> Split`` (options a strategy does not use are
ignored, so one option set can be passed to every strategy).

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
``relinearised``
    ``S_n = J(t_n, x_n)``, recomputed in the time loop every ``update_every`` steps
    (:mod:`symdae.splits.tracking`).
``dominant``
    ``S_n`` = the rank-r part of ``J(t_n, x_n)`` on its dominant invariant subspace (r from
    the spectral gap, at most 2), tracked in the time loop every ``update_every`` steps.

The choice among them for a model, method and step (``auto``, and the default of
``symdae simulate``) is the analysis's: :mod:`symdae.analysis.choice`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping, Sequence

import casadi as ca
import numpy as np

from symdae.errors import ParameterError, SplitError
from symdae.model.system import System
from symdae.splits.tracking import split_dominant, split_relinearised
from symdae.splits.types import Split
from symdae.structure import consistent_point, reduced_jacobian_at

log = logging.getLogger(__name__)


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
    ``y`` (the coupled inputs) and ``u`` (the external inputs)
    (:attr:`~symdae.model.system.Equations.structural_entries`).
    """
    n = system.n_x
    S = np.zeros((n, n))
    rows, cols, owner, values_fn = system.equations.structural_entries
    values = np.asarray(values_fn(system.p_values), dtype=float).ravel() if len(rows) else np.zeros(0)
    keep = values != 0.0
    S[rows[keep], cols[keep]] = values[keep]
    found = np.bincount(owner[keep], minlength=len(system.submodels))
    per_sub = [f"{sub.name}: {found[k]} of {sub.n_x * sub.n_x} entries" for k, sub in enumerate(system.submodels) if sub.n_x]
    reason = "constant-coefficient linear part of each f_i in x_i, found symbolically (" + "; ".join(per_sub) + ")"
    return Split("structural", S, reason)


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
    t0, x0, y0 = consistent_point(system, t, x)
    p = system.equations.param_syms[gname]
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
    fn = ca.Function("dJdp", [system.t_sym, xs, ys, system.p_sym], [ca.densify(dJ)])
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
}

#: The strategies whose ``S`` follows the solution (:mod:`symdae.splits.tracking`).
FOLLOWING: Sequence[str] = ("relinearised", "dominant")

#: The strategies the analysis compares, in order of preference among equals (cheaper first).
CANDIDATES: Sequence[str] = ("none", "declared", "structural", "column", "block", "full", "dominant", "relinearised")


def user_split(system: System, S: object) -> Split:
    """A caller's matrix as the split ``user``, checked against the system: an ``n_x x n_x``
    matrix of finite numbers (rows and columns in the order of ``system.x_names``).

    Raises
    ------
    SplitError
        Naming the model and the shape or the first non-finite entry, and what to give instead.
    """
    where = f"{system.source}: the S given for model '{system.name}'"
    try:
        M = np.array(S, dtype=float)
    except (TypeError, ValueError):
        raise SplitError(f"{where} is not a matrix of numbers: give an n_x x n_x array or a split name "
                         f"({', '.join(STRATEGIES)})") from None
    n = system.n_x
    if M.shape != (n, n):
        raise SplitError(f"{where} has shape {M.shape}, but the model has n_x = {n} states: give a {n} x {n} matrix "
                         "(rows and columns in the order of the states) or a split name")
    bad = np.argwhere(~np.isfinite(M))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise SplitError(f"{where} has the non-finite entry S[{i}, {j}] = {M[i, j]} (row {system.x_names[i]}, column "
                         f"{system.x_names[j]}): give finite entries")
    return Split("user", M, "given by the caller")


def _fits(system: System, split: Split) -> Split:
    """``split`` if its ``S`` is ``n_x x n_x`` for the system, else a :class:`SplitError` naming the model."""
    if split.S.shape != (system.n_x, system.n_x):
        raise SplitError(f"{system.source}: split '{split.name}' has S of shape {split.S.shape}, but model "
                         f"'{system.name}' has n_x = {system.n_x} states: build the split for this model")
    return split


def make_split(system: System, strategy: str | Split | np.ndarray, **options: object) -> Split:
    """Build a split by strategy name (or pass through a :class:`Split` / a matrix, checked
    against the system: :func:`user_split`).

    Options (each strategy uses those it needs): ``stiff_param`` (``column``), ``t``/``x``
    (linearisation point of the Jacobian-based splits), ``update_every`` and ``rank``
    (state-following splits).

    Raises
    ------
    SplitError
        Unknown strategy, unknown stiffness parameter, or a matrix of the wrong size or
        with non-finite entries.
    """
    if isinstance(strategy, Split):
        return _fits(system, strategy)
    if not isinstance(strategy, str):
        return user_split(system, strategy)
    fn = STRATEGIES.get(strategy)
    if fn is None:
        raise SplitError(f"unknown split strategy '{strategy}' (choose from: {', '.join(STRATEGIES)})")
    split = _fits(system, fn(system, **options))
    log.info("split %s: %s", split.name, split.reason)
    return split
