"""Structure of the algebraic part: output dependency graph, algebraic loops, index 1.

The outputs depend on each other through ``y = g(t, x, y)``.  Output ``y_k`` depends on
``y_j`` when ``dg_k/dy_j`` is structurally non-zero.  The strongly connected components
of that graph, in topological order, tell how to compute ``y`` for given ``(t, x)``:

* a component of one output that does not depend on itself is computed directly by
  evaluating ``g`` (no Newton iteration): "direct" outputs;
* a larger component (or a self-dependent output) is an algebraic loop; it is solved by
  Newton's method on ``y_L - g_L(t, x, y) = 0`` using the exact ``dg_L/dy_L``.

The index-1 condition (thesis Section 1.1, implicit function theorem) is that
``I - dg/dy`` is regular.  Ordered by blocks, ``I - dg/dy`` is block lower triangular with
identity blocks for the direct outputs, so it is regular exactly when every loop's
``I - dg_L/dy_L`` is: index 1 is judged per loop, on the equilibrated loop matrix (scale
invariant), at the consistent initial point.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, aslinearoperator, splu
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from symdae.errors import FailureInfo, FailureKind, IndexError1, ModelError, SolverError
from symdae.model.buffered import buffered
from symdae.model.system import Equations, System
from symdae.spectra import DENSE_EIG_MAX, largest_eigenvalues

log = logging.getLogger(__name__)

#: An algebraic loop whose equilibrated ``I - dg_L/dy_L`` (:func:`equilibrate`) has a
#: 2-norm condition number above this counts as singular (not index 1).
COND_LIMIT = 1e12


@dataclass(frozen=True)
class Block:
    """A strongly connected component of the output graph.

    Attributes
    ----------
    indices
        Output indices (into ``y``) in this block (several for merged direct outputs).
    loop
        True for an algebraic loop (solved by Newton), False for direct outputs.
    affine
        For a loop: ``g_L`` is affine in ``y_L`` (``dg_L/dy_L`` does not depend on
        ``y_L``), so one Newton step solves it exactly (up to round-off) and no
        convergence check is needed.  Decided symbolically.
    """

    indices: tuple[int, ...]
    loop: bool
    affine: bool = False


@dataclass(frozen=True)
class Structure:
    """How the outputs are computed: blocks in evaluation (topological) order."""

    blocks: tuple[Block, ...]

    @property
    def loops(self) -> tuple[Block, ...]:
        return tuple(b for b in self.blocks if b.loop)

    @property
    def direct(self) -> tuple[int, ...]:
        """Outputs computable by direct substitution (outside every loop)."""
        return tuple(i for b in self.blocks if not b.loop for i in b.indices)

    @property
    def loop_indices(self) -> tuple[int, ...]:
        """Outputs inside some algebraic loop, ascending."""
        return tuple(sorted(i for b in self.loops for i in b.indices))


def output_structure(system: System) -> Structure:
    """Find algebraic loops and the evaluation order of the outputs.

    Linear in the size of ``g`` and ``dg/dy`` (issue 20): no step visits every output per
    component or per block.

    Returns
    -------
    Structure
        Blocks in an order such that each block depends only on itself and earlier blocks.
    """
    m = system.n_y
    if m == 0:
        return Structure(blocks=())
    rows, cols = system.equations.jac_g_y_sym.sparsity().get_triplet()
    dep = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, m))
    n_comp, labels = connected_components(dep, directed=True, connection="strong")
    # Members of each component, ascending: a stable sort of the outputs by label.
    by_label = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[by_label], np.arange(n_comp + 1))
    members = [tuple(int(i) for i in by_label[bounds[c]:bounds[c + 1]]) for c in range(n_comp)]
    self_dep = set(int(r) for r, c in zip(rows, cols, strict=True) if r == c)
    # Condensation graph: component a depends on component b if some y in a reads some y in b.
    needs = [set() for _ in range(n_comp)]
    for r, c in zip(rows, cols, strict=True):
        if labels[r] != labels[c]:
            needs[labels[r]].add(int(labels[c]))

    order, done = [], set()

    def visit(c: int) -> None:
        stack = [(c, iter(sorted(needs[c])))]
        while stack:
            node, it = stack[-1]
            nxt = next((d for d in it if d not in done), None)
            if nxt is None:
                stack.pop()
                if node not in done:
                    done.add(node)
                    order.append(node)
            else:
                stack.append((nxt, iter(sorted(needs[nxt]))))

    for c in sorted(range(n_comp), key=lambda c: members[c][0]):
        if c not in done:
            visit(c)
    g_rows, y_rows = ca.vertsplit(system.g_sym), ca.vertsplit(system.y_sym)
    blocks: list[Block | list[int]] = []  # a loop, or the indices of a direct block being merged
    merged: set[int] = set()  # the components in blocks[-1] while it is a direct block
    for c in order:
        idx = members[c]
        if len(idx) > 1 or idx[0] in self_dep:
            y_loop = ca.vertcat(*[y_rows[i] for i in idx])
            J = ca.jacobian(ca.vertcat(*[g_rows[i] for i in idx]), y_loop)
            blocks.append(Block(indices=idx, loop=True, affine=not ca.depends_on(J, y_loop)))
        elif blocks and isinstance(blocks[-1], list) and not needs[c] & merged:
            # Consecutive direct outputs that do not read each other: one evaluation.
            blocks[-1].extend(idx)
            merged.add(c)
        else:
            blocks.append(list(idx))
            merged = {c}
    return Structure(blocks=tuple(Block(indices=tuple(b), loop=False) if isinstance(b, list) else b for b in blocks))


def _pow2_scale(m: np.ndarray) -> np.ndarray:
    """Powers of two ``2^-e`` with ``m * 2^-e`` in ``[0.5, 1)`` (1 where ``m`` is 0 or not finite)."""
    _, e = np.frexp(np.where(np.isfinite(m) & (m > 0), m, 1.0))
    return np.ldexp(1.0, -e.astype(int))


def equilibrate(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row and column scaling of ``A`` by powers of two (LAPACK ``dgeequb`` style).

    Returns ``(r, c, B)`` with ``B = diag(r) A diag(c)``: first every row is scaled so its
    largest entry lies in ``[0.5, 1)``, then every column of the result.  Powers of two
    make the scaling exact, so ``B`` carries no rounding error.  The scaled matrix is what
    index 1 is judged on: a condition number or pivot of ``B`` does not depend on the
    units of the outputs (a coupling ``ks = 1e9`` between a force and a displacement is
    not a singularity).  The same scaling is done by the C stepper (``sd_stepper.c``).
    """
    r = _pow2_scale(np.max(np.abs(A), axis=1, initial=0.0))
    B = r[:, None] * A
    c = _pow2_scale(np.max(np.abs(B), axis=0, initial=0.0))
    return r, c, B * c[None, :]


def scaled_condition(A: np.ndarray) -> float:
    """2-norm condition number of the equilibrated ``A`` (:func:`equilibrate`), ``inf`` if singular."""
    if A.size == 0:
        return 1.0
    if not np.all(np.isfinite(A)):
        return float("inf")
    # np.linalg.cond's 2-norm, without its error-state context (a third of the cost on a small loop).
    s = np.linalg.svd(equilibrate(A)[2], compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def _solve_scaled(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^{-1} b`` through the equilibrated matrix (``b`` a vector or a matrix)."""
    r, c, B = equilibrate(A)
    z = np.linalg.solve(B, r[:, None] * b if b.ndim == 2 else r * b)
    return c[:, None] * z if b.ndim == 2 else c * z


_STRUCTURES: weakref.WeakKeyDictionary[Equations, Structure] = weakref.WeakKeyDictionary()


def structure_of(system: System) -> Structure:
    """:func:`output_structure`, computed once per :class:`~symdae.model.system.Equations`.

    The structure depends on the equations only, never on parameter values (it is found
    from the symbolic sparsity of ``dg/dy``), so every :meth:`System.with_parameters`
    variant of a system shares it.
    """
    st = _STRUCTURES.get(system.equations)
    if st is None:
        st = output_structure(system)
        _STRUCTURES[system.equations] = st
    return st


@dataclass(frozen=True, eq=False)
class BlockFunctions:
    """The outputs block by block: each block's ``g_B`` (and, for a loop, its dense
    ``dg_B/dy_B``) as a CasADi Function of only the symbols the block reads.

    Evaluating a block costs time in proportion to its own expressions, so solving
    ``y = g(t, x, y)`` block by block is linear in the model's size (evaluating all of
    ``g`` and the dense ``dg/dy`` for every block was quadratic, issue 20).  The values
    are bit for bit those of :meth:`System.outputs` and :meth:`System.output_jacobian`:
    the Functions evaluate the same expression nodes (``g`` and the nonzeros of
    :attr:`Equations.jac_g_y_sym <symdae.model.system.Equations.jac_g_y_sym>`).

    Attributes
    ----------
    functions
        One per block of :func:`structure_of`, in order: ``(v) -> g_B`` for a direct
        block, ``(v) -> (g_B, dg_B/dy_B)`` for a loop.
    reads
        Per block, the positions in the point vector ``z = [t, x, y, p, u]``
        (:meth:`point`) of its Function's argument ``v``.
    y_offset
        The position of ``y[0]`` in ``z``.
    """

    functions: tuple[ca.Function, ...]
    reads: tuple[np.ndarray, ...]
    y_offset: int

    def point(self, system: System, t: float, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The vector ``z = [t, x, y, p, u]`` the blocks read (parameters and inputs at their current values).

        Raises
        ------
        ModelError
            If ``x`` or ``y`` does not have the system's length.
        """
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if x.shape != (system.n_x,) or y.shape != (system.n_y,):
            raise ModelError(f"{system.source}: a point with x of shape {x.shape} and y of shape {y.shape}; the system has "
                             f"n_x = {system.n_x}, n_y = {system.n_y}")
        return np.concatenate(([float(t)], x, y, system.p_values, system.u_defaults))


def _block_functions(system: System) -> BlockFunctions:
    """:class:`BlockFunctions` of ``system``'s structure (see :func:`block_functions`)."""
    eq = system.equations
    blocks = structure_of(system).blocks
    z_syms = [e for arg in eq.arguments for e in arg.nonzeros()]
    position = {e.element_hash(): k for k, e in enumerate(z_syms)}
    # The nonzeros of dg/dy inside each loop, with their rows and columns local to the loop.
    loop_of = np.full(system.n_y, -1)
    local = np.zeros(system.n_y, dtype=int)
    for b, block in enumerate(blocks):
        if block.loop:
            loop_of[list(block.indices)] = b
            local[list(block.indices)] = np.arange(len(block.indices))
    J = eq.jac_g_y_sym
    entries: dict[int, list[tuple[int, int, ca.SX]]] = {}
    for r, c, e in zip(*J.sparsity().get_triplet(), J.nonzeros(), strict=True):
        if loop_of[r] >= 0 and loop_of[r] == loop_of[c]:
            entries.setdefault(int(loop_of[r]), []).append((int(local[r]), int(local[c]), e))
    g_rows = ca.vertsplit(eq.coupled[1])
    functions, reads = [], []
    for b, block in enumerate(blocks):
        n = len(block.indices)
        outs = [ca.vertcat(*[g_rows[i] for i in block.indices])]
        if block.loop:
            nz = sorted(entries.get(b, []), key=lambda rce: (rce[1], rce[0]))  # column-major, as a Sparsity stores them
            sp = ca.Sparsity.triplet(n, n, [r for r, _, _ in nz], [c for _, c, _ in nz])
            outs.append(ca.densify(ca.SX(sp, ca.vertcat(*[e for _, _, e in nz])) if nz else ca.SX(n, n)))
        syms = ca.symvar(ca.vertcat(*[ca.vec(o) for o in outs]))
        functions.append(ca.Function(f"{system.name}_g_block{b}", [ca.vertcat(*syms) if syms else ca.SX(0, 1)], outs))
        reads.append(np.array([position[v.element_hash()] for v in syms], dtype=int))
    return BlockFunctions(functions=tuple(functions), reads=tuple(reads), y_offset=1 + system.n_x)


_BLOCK_FUNCTIONS: weakref.WeakKeyDictionary[Equations, BlockFunctions] = weakref.WeakKeyDictionary()


def block_functions(system: System) -> BlockFunctions:
    """:class:`BlockFunctions` of ``system``, built once per :class:`~symdae.model.system.Equations`
    (their argument holds the parameters, so every :meth:`System.with_parameters` variant shares them)."""
    fns = _BLOCK_FUNCTIONS.get(system.equations)
    if fns is None:
        fns = _block_functions(system)
        _BLOCK_FUNCTIONS[system.equations] = fns
    return fns


#: Stopping rule of :func:`newton_outputs` (consistent initial outputs), by default.
INIT_NEWTON_TOL = 1e-13
INIT_NEWTON_MAX_ITER = 50


def newton_outputs(
    system: System,
    t: float,
    x: np.ndarray,
    y_guess: np.ndarray | None = None,
    tol: float = INIT_NEWTON_TOL,
    max_iter: int = INIT_NEWTON_MAX_ITER,
) -> np.ndarray:
    """Solve ``y = g(t, x, y)`` block by block (thesis (1.1.3): ``y = G(t, x)``).

    The blocks of :func:`output_structure` are visited in topological order: direct
    outputs are evaluated, each algebraic loop ``y_L = g_L(t, x, y)`` is solved by full
    Newton iteration with the exact ``dg_L/dy_L`` on the equilibrated matrix
    ``I - dg_L/dy_L`` (:func:`equilibrate`).  Only loops can make the system singular;
    direct outputs are substituted.  A loop converges when every component satisfies
    ``|dy_k| <= tol (1 + |y_k|)`` (or, after the first iteration, the residual is a hundred
    times below that); there is no least-squares or otherwise unconverged fallback.  The
    first iteration is always taken, as in the C stepper (``newton`` in sd_stepper.c): the
    test is absolute for outputs far below 1, so a guess of zero for outputs of 1e-150 would
    otherwise pass it unchanged.

    Used for consistent initial values and analysis; the integrators use their own
    simplified Newton iteration with the same scaling.

    Raises
    ------
    IndexError1
        If ``I - dg_L/dy_L`` of a loop is singular (equilibrated condition number above
        :data:`COND_LIMIT`) at an iterate.
    SolverError
        If a loop's Newton iteration does not meet its tolerance in ``max_iter``
        iterations (kind ``newton``, step 0).
    """
    m = system.n_y
    y = np.zeros(m) if y_guess is None else np.array(y_guess, dtype=float)
    if m == 0:
        return y
    fns = block_functions(system)
    z = fns.point(system, t, x, y)
    for block, fn, reads in zip(structure_of(system).blocks, fns.functions, fns.reads, strict=True):
        idx = np.array(block.indices)
        at = fns.y_offset + idx
        if not block.loop:
            z[at] = buffered(fn)(z[reads]).ravel()
            _require_finite(system, "output", [system.y_names[i] for i in idx], z[at])
        else:
            _newton_loop(system, fn, z, reads, at, idx, t, tol, max_iter)
    return z[fns.y_offset:fns.y_offset + m].copy()


def _newton_loop(system: System, fn: ca.Function, z: np.ndarray, reads: np.ndarray, at: np.ndarray, idx: np.ndarray,
                 t: float, tol: float, max_iter: int) -> None:
    """Full Newton on one loop ``y_L = g_L(t, x, y)``, in place in the point ``z`` (see :func:`newton_outputs`).

    ``fn`` is the loop's Function of :class:`BlockFunctions` (``reads`` its argument's
    positions in ``z``), ``at`` the positions of the loop's outputs ``idx`` in ``z``.
    """
    names = [system.y_names[i] for i in idx]
    eye = np.eye(len(idx))
    for k in range(max_iter):
        g_loop, jac_loop = buffered(fn)(z[reads])
        r = z[at] - g_loop.ravel()
        _require_finite(system, "output", names, r)
        scale = tol * (1.0 + np.abs(z[at]))
        # An ill-conditioned loop (the rotor's cond ~ 4e3) stalls at round-off in dy while
        # the residual is already at one ulp: accept a tiny residual as well, once iterated.
        if k > 0 and np.all(np.abs(r) <= 0.01 * scale):
            return
        A = eye - jac_loop
        cond = scaled_condition(A)
        if not cond < COND_LIMIT:
            raise IndexError1(_singular_message(system, np.nan_to_num(A), idx, t, cond))
        dy = _solve_scaled(A, r)
        z[at] -= dy
        if np.all(np.abs(dy) <= scale):
            return
    worst = int(np.argmax(np.abs(r) / scale))
    info = FailureInfo(kind=FailureKind.NEWTON, step=0, time=float(t), variable=names[worst], value=float(z[at[worst]]))
    raise SolverError(
        f"{system.source}: Newton iteration for the consistent outputs of loop [{', '.join(names)}] at t={t:g} did not "
        f"converge in {max_iter} iterations (largest residual in '{names[worst]}'); check the output equations for a "
        "missing or wrong coupling",
        info,
    )


def loop_conditions(system: System, t: float, x: np.ndarray, y: np.ndarray) -> tuple[float, ...]:
    """Equilibrated condition number of ``I - dg_L/dy_L`` at ``(t, x, y)`` for each algebraic
    loop, in the order of ``structure_of(system).loops`` (:func:`scaled_condition`).

    Raises
    ------
    IndexError1
        If a loop's condition number is above :data:`COND_LIMIT` (not index 1 there).
    """
    fns = block_functions(system)
    z = fns.point(system, t, x, y)
    conds = []
    for block, fn, reads in zip(structure_of(system).blocks, fns.functions, fns.reads, strict=True):
        if block.loop:
            idx = np.array(block.indices)
            conds.append(judge_loop(system, np.eye(len(idx)) - buffered(fn)(z[reads])[1], idx, t))
    return tuple(conds)


def judge_loop(system: System, A: np.ndarray, idx: np.ndarray, t: float) -> float:
    """The equilibrated condition number of a loop's ``A = I - dg_L/dy_L`` (outputs ``idx``) at
    time ``t`` (:func:`scaled_condition`).

    Raises
    ------
    IndexError1
        If it is above :data:`COND_LIMIT` (not index 1 there), naming the loop and the file.
    """
    cond = scaled_condition(A)
    if not cond < COND_LIMIT:
        raise IndexError1(_singular_message(system, np.nan_to_num(A), idx, t, cond))
    return cond


def output_sensitivity(system: System, t: float, x: np.ndarray, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
    """``dG/dx = (I - g_y)^{-1} g_x`` at ``(t, x, y = G(t, x))`` (:func:`sensitivity_from_partials`).

    ``u``: the external inputs (default: their defaults).
    """
    _, _, gx, gy = system.jacobians(t, x, y, u)
    return sensitivity_from_partials(system, gx, gy, t)


def sensitivity_from_partials(system: System, gx: np.ndarray, gy: np.ndarray, t: float = math.nan) -> np.ndarray:
    """``dG/dx = (I - g_y)^{-1} g_x`` from the partial Jacobians ``g_x``, ``g_y``, block by block.

    Forward substitution over the blocks of :func:`output_structure`: a direct block is
    ``dY_B/dx = g_Bx + g_By dY/dx`` (earlier rows only), a loop solves
    ``(I - g_BB) dY_B/dx = g_Bx + g_B,other dY/dx`` with the equilibrated matrix, so a
    badly scaled coupling outside the loops costs no accuracy.  ``t`` only names the point in
    an error message.

    Raises
    ------
    IndexError1
        If a loop's ``I - dg_L/dy_L`` is exactly singular there (naming the loop and the file).
    """
    D = np.zeros((system.n_y, system.n_x))
    for block in structure_of(system).blocks:
        idx = np.array(block.indices)
        rhs = gx[idx] + gy[idx] @ D
        if block.loop:
            A = np.eye(len(idx)) - gy[np.ix_(idx, idx)]
            try:
                rhs = _solve_scaled(A, rhs)
            except np.linalg.LinAlgError:
                raise IndexError1(_singular_message(system, np.nan_to_num(A), idx, t, scaled_condition(A))) from None
        D[idx] = rhs
    return D


def solve_outputs(system: System, t: float, x: np.ndarray, y_guess: np.ndarray | None = None, tol: float = 1e-13,
                  max_iter: int = 50) -> np.ndarray:
    """``y = G(t, x)`` of thesis (1.1.3) (:func:`newton_outputs` with ``x`` as an array)."""
    return newton_outputs(system, t, np.asarray(x, dtype=float), y_guess, tol=tol, max_iter=max_iter)


def reduced_rhs(system: System, t: float, x: np.ndarray, y_guess: np.ndarray | None = None) -> np.ndarray:
    """State-space form ``F(t, x) = f(t, x, G(t, x))`` of thesis (1.1.4)."""
    return system.rhs(t, x, solve_outputs(system, t, x, y_guess))


def reduced_jacobian(system: System, t: float, x: np.ndarray, y: np.ndarray | None = None,
                     u: np.ndarray | None = None) -> np.ndarray:
    """``dF/dx = f_x + f_y (I - g_y)^{-1} g_x`` at ``(t, x, G(t, x))`` (:func:`jacobian_from_partials`).

    ``u``: the external inputs (default: their defaults; ``y``, if not given, is solved there).
    """
    x = np.asarray(x, dtype=float)
    if y is None:
        y = solve_outputs(system if u is None else system.with_inputs(u), t, x)
    return jacobian_from_partials(system, *system.jacobians(t, x, y, u))


def jacobian_from_partials(system: System, fx: np.ndarray, fy: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """``dF/dx = f_x + f_y dG/dx`` from the four partial Jacobians (:func:`sensitivity_from_partials`)."""
    if system.n_y == 0:
        return fx
    return fx + fy @ sensitivity_from_partials(system, gx, gy)


def reduced_jacobian_operator(system: System, t: float, x: np.ndarray, y: np.ndarray,
                              u: np.ndarray | None = None) -> LinearOperator:
    """``J = dF/dx = f_x + f_y (I - g_y)^{-1} g_x`` at ``(t, x, y = G(t, x))`` as an operator
    (products ``J v`` and ``J^T w``), for models too large for the dense :func:`reduced_jacobian`.

    Built from the sparse partial Jacobians (:meth:`System.sparse_jacobians`) and one sparse
    LU of ``I - g_y`` (SuperLU), so a product costs their nonzeros plus two triangular
    solves: ``J v = f_x v + f_y (I - g_y)^{-1} (g_x v)``,
    ``J^T w = f_x^T w + g_x^T (I - g_y)^{-T} (f_y^T w)``.

    Raises
    ------
    IndexError1
        If ``I - g_y`` is singular there.
    """
    fx, fy, gx, gy = system.sparse_jacobians(t, x, y, u)
    n = system.n_x
    if system.n_y == 0:
        return aslinearoperator(fx)
    try:
        lu = splu((sp.identity(system.n_y, format="csc") - gy).tocsc())
    except RuntimeError:
        raise IndexError1(f"{system.source}: I - dg/dy is singular at t={t:g}; the system is not index 1 there") from None
    return LinearOperator((n, n), dtype=float,
                          matvec=lambda v: fx @ v + fy @ lu.solve(np.asarray(gx @ v).ravel()),
                          rmatvec=lambda w: fx.T @ w + gx.T @ lu.solve(np.asarray(fy.T @ w).ravel(), trans="T"))


def consistent_point(system: System, t: float | None, x: np.ndarray | None) -> tuple[float, np.ndarray, np.ndarray]:
    """``(t, x, G(t, x))`` for a linearisation point (default ``(t0, x0)``), where the system is index 1.

    Raises
    ------
    IndexError1
        If a loop's ``I - dg_L/dy_L`` is singular at the point (:func:`loop_conditions`).
    """
    t0 = system.t0 if t is None else float(t)
    x0 = system.x0 if x is None else np.asarray(x, dtype=float)
    if x0.shape != (system.n_x,):
        raise ModelError(f"{system.source}: the linearisation point x has shape {x0.shape}, the system has n_x = {system.n_x}")
    # The rotor's loop is ill-conditioned (cond ~ 4e3): a slightly looser tolerance than
    # the default avoids Newton stagnating at round-off (cf. tests/regression/test_rotor_forms.py).
    y0 = newton_outputs(system, t0, x0, tol=1e-11)
    # newton_outputs judges the loop matrix at its iterates; a loop already solved by the
    # first guess (y = 0) has had none: judge it at the solution.
    loop_conditions(system, t0, x0, y0)
    return t0, x0, y0


def reduced_jacobian_at(system: System, t: float | None = None, x: np.ndarray | None = None) -> np.ndarray:
    """``J = dF/dx`` of the reduced system at ``(t, x)`` (default ``(t0, x0)``)."""
    t0, x0, y0 = consistent_point(system, t, x)
    return reduced_jacobian(system, t0, x0, y0)


def _require_finite(system: System, what: str, names: Sequence[str], values: np.ndarray) -> None:
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        name = names[bad[0]]
        sub, var = name.split(".", 1)
        raise ModelError(
            f"{system.source}, submodel '{sub}': {what} '{var}' is not finite ({values[bad[0]]}) at the initial point; "
            "check the expressions and parameter values (an overflowing exp, a division by zero, a huge coefficient)"
        )


def _singular_message(system: System, A: np.ndarray, idx: np.ndarray, t: float, cond: float) -> str:
    # The outputs that carry the (near) null vector of the scaled loop matrix are the ones to look at.
    _, _, vh = np.linalg.svd(equilibrate(A)[2])
    null = np.abs(vh[-1])
    names = [system.y_names[idx[i]] for i in np.argsort(-null)[:4] if null[i] > 1e-3]
    loop = ", ".join(system.y_names[i] for i in idx)
    return (
        f"{system.source}: I - dg/dy of the algebraic loop [{loop}] is singular at t={t:g} (equilibrated condition "
        f"number {cond:.3g}); the system is not index 1. The algebraic equations do not determine the outputs "
        f"{', '.join(names)}: an output must not be defined, through the couplings, as itself plus something that cancels it"
    )


@dataclass(frozen=True)
class CheckReport:
    """What ``symdae check`` reports (immutable).

    Attributes
    ----------
    structure
        Blocks of the output graph.
    y0
        Consistent initial outputs, ``y0 = g(t0, x0, y0)``.
    loop_conditions
        Equilibrated condition number of ``I - dg_L/dy_L`` at ``(t0, x0, y0)`` for each
        algebraic loop, in the order of ``structure.loops`` (:func:`scaled_condition`).
    cond_I_minus_gy
        The largest of ``loop_conditions`` (1 when there are no loops): the number that
        decides index 1.  Direct outputs are substituted and cannot make ``I - dg/dy``
        singular, so they do not enter.
    index1
        True if every loop's ``I - dg_L/dy_L`` is regular there.
    eigenvalues
        Eigenvalues of ``dF/dx`` at ``(t0, x0)`` (reduced system (1.1.4)), largest modulus first:
        all of them up to :data:`~symdae.spectra.DENSE_EIG_MAX` states, above it the
        :data:`CHECK_LARGEST` of largest modulus (ARPACK on the sparse operator: no dense ``J``).
    """

    structure: Structure
    y0: np.ndarray
    loop_conditions: tuple[float, ...]
    cond_I_minus_gy: float
    index1: bool
    eigenvalues: np.ndarray


#: How many eigenvalues of largest modulus :func:`check` reports above ``DENSE_EIG_MAX`` states.
CHECK_LARGEST = 20


def check(system: System) -> CheckReport:
    """Run the structure checks: loops, index 1 at the initial point, y0, eigenvalues.

    Index 1 is judged per algebraic loop on the equilibrated ``I - dg_L/dy_L``
    (condition number below :data:`COND_LIMIT`).

    Raises
    ------
    IndexError1
        If ``I - dg_L/dy_L`` of a loop is singular at the initial point.
    """
    structure = structure_of(system)
    t0, x0 = system.t0, system.x0
    y0 = newton_outputs(system, t0, x0)
    _require_finite(system, "outputs y0", system.y_names, y0)
    _require_finite(system, "right-hand side f(t0, x0, y0) of", system.x_names, system.rhs(t0, x0, y0))
    conds = loop_conditions(system, t0, x0, y0)
    cond = max(conds, default=1.0)
    if system.n_x > DENSE_EIG_MAX:
        eig = largest_eigenvalues(reduced_jacobian_operator(system, t0, x0, y0), CHECK_LARGEST)
    else:
        J = reduced_jacobian(system, t0, x0, y0)
        eig = np.linalg.eigvals(J) if J.size else np.zeros(0, dtype=complex)
        eig = eig[np.lexsort((-eig.imag, -np.abs(eig)))]
    log.info("checked %s: %d loop(s), largest equilibrated cond(I - dg_L/dy_L) = %.3g", system.name, len(structure.loops), cond)
    return CheckReport(structure=structure, y0=y0, loop_conditions=conds, cond_I_minus_gy=cond, index1=True, eigenvalues=eig)


def linearised_eigenvalues(system: System) -> np.ndarray:
    """Eigenvalues of the reduced system's Jacobian at ``(t0, x0)``, largest modulus first."""
    return check(system).eigenvalues
