"""The data of a run in the layout of the C runtime (``sd_method``, ``sd_split`` of sd_stepper.h), as NumPy arrays.

* :func:`method_arrays`: a method's terms (:class:`~symdae.runtime.coeff_table.TableauData`),
  nodes and scalar coefficients at ``S = 0`` (those of the zero-S group);
* :func:`split_layout`: where a split puts each state: the zero-S group, the dense blocks
  of its constant ``S`` (with their ``S``), its modal blocks (:mod:`symdae.runtime.modal`),
  or the settings of a split that follows the solution;
* :func:`baked_set`: a coefficient set (``sd_set_coefficients``) from the dense coefficient
  matrices Python computed, for a deployment's baked coefficients.

The ctypes structs that point into these arrays are :mod:`symdae.runtime.binding`'s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import cached_property, lru_cache

import numpy as np

from symdae.codegen.functions import MODAL_MIN
from symdae.methods import Coefficients, Method
from symdae.model.system import System
from symdae.runtime.coeff_table import TableauData, pack_method
from symdae.runtime.modal import ModalBlocks, modal_blocks, split_blocks
from symdae.splits.types import Split, SplitKind

@dataclass(frozen=True)
class MethodArrays:
    """The fields of ``sd_method``: the packed terms, the nodes ``c``, the scalar
    coefficients ``az`` (``ns x ns``), ``bz``, ``dz`` (``ns + 1``, empty without an embedded
    solution) and the stages the solution needs (:attr:`Method.solution_stages`)."""

    tableau: TableauData
    c: np.ndarray
    az: np.ndarray
    bz: np.ndarray
    dz: np.ndarray
    solution_stages: int


@lru_cache(maxsize=64)
def method_arrays(method: Method) -> MethodArrays:
    """:class:`MethodArrays` of a method (cached): the zero-S group's coefficients are those at ``hS = 0``."""
    ns = method.stage_count
    az, bz, dz = zero_group_coefficients(ns, method.scalar_coefficients(0.0))
    return MethodArrays(pack_method(method), np.asarray(method.c, dtype=float), az, bz, dz, method.solution_stages)


@dataclass(frozen=True)
class BlockLayout:
    """Where a constant ``S`` puts each state.

    States in blocks of ``S`` that are zero form one group with scalar coefficients
    (``zero_state``: one of them, or None); the other blocks are dense, stored block after
    block (``blk_size``, ``blk_idx``) with their ``S`` (``blk_S``, row-major).
    """

    zero_state: int | None
    blk_size: np.ndarray
    blk_idx: np.ndarray
    blk_S: np.ndarray
    dense: tuple[np.ndarray, ...]
    #: Positions in the flattened ``S``: of ``blk_S``, of the first entry of each dense block in
    #: it, and of the zero blocks' entries (for :meth:`with_values`).
    positions: tuple[np.ndarray, np.ndarray, np.ndarray]

    @property
    def sum_mm(self) -> int:
        """``sum_b m_b^2`` over the dense blocks."""
        return int(np.sum(self.blk_size.astype(np.int64) ** 2))

    def with_values(self, S: np.ndarray) -> BlockLayout | None:
        """This layout with the values of another ``S`` of the same blocks, or None when ``S``
        sorts them differently (a dense block of zeros, a zero block that is not)."""
        dense, starts, zero = self.positions
        flat = S.ravel()
        if flat[zero].any():
            return None
        values = flat[dense]
        if values.size and not np.logical_or.reduceat(values != 0, starts).all():
            return None
        return replace(self, blk_S=values)


def block_layout(S: np.ndarray, blocks: Sequence[np.ndarray]) -> BlockLayout:
    """Sort the diagonal blocks of ``S`` into the zero-S group and the dense blocks."""
    zero, dense = [], []
    for b in blocks:
        b = np.asarray(b)
        (zero if not np.any(S[np.ix_(b, b)]) else dense).append(b)
    n = S.shape[0]

    def positions(parts: Sequence[np.ndarray]) -> np.ndarray:
        return _cat([(b[:, None] * n + b[None, :]).ravel() for b in parts]).astype(np.intp)

    starts = np.cumsum([0] + [len(b) ** 2 for b in dense[:-1]]).astype(np.intp) if dense else np.zeros(0, np.intp)
    return BlockLayout(
        zero_state=int(zero[0][0]) if zero else None,
        blk_size=np.array([len(b) for b in dense], dtype=np.int32),
        blk_idx=(np.concatenate(dense) if dense else np.zeros(0)).astype(np.int32),
        blk_S=_cat([S[np.ix_(b, b)].ravel() for b in dense]),
        dense=tuple(dense),
        positions=(positions(dense), starts, positions(zero)),
    )


def _cat(parts: Sequence[np.ndarray]) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0)


def zero_group_coefficients(ns: int, cf: Coefficients, q: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(az, bz, dz)``: the scalar coefficients (and error weights) of the zero-S group, read
    at its state ``q`` of :class:`Coefficients` of matrices, or (``q = None``) of scalars."""
    az, bz = np.zeros((ns, ns)), np.zeros(ns)
    at = (lambda m: m[q, q]) if q is not None else (lambda m: m)  # noqa: E731
    for i in range(ns):
        for j in range(i):
            az[i, j] = at(cf.A[i][j])
        bz[i] = at(cf.B[i])
    return az, bz, np.array([at(d) for d in cf.D], dtype=float)


@dataclass(frozen=True)
class SplitLayout:
    """The fields of ``sd_split`` for a run's split.

    Attributes
    ----------
    kind
        :class:`~symdae.splits.types.SplitKind`.
    blocks
        The dense blocks of the constant ``S`` (empty for a split that follows the solution).
    modal
        Its modal blocks, or None.
    update_every, rank, iterations, scale, V0, W0
        A split that follows the solution (:class:`~symdae.splits.types.Tracking`).
    """

    kind: SplitKind
    blocks: BlockLayout
    modal: ModalBlocks | None
    pattern: tuple[np.ndarray, ...] = ()
    update_every: int = 0
    rank: int = 0
    iterations: int = 0
    scale: np.ndarray | None = None
    V0: np.ndarray | None = None
    W0: np.ndarray | None = None

    @cached_property
    def structure(self) -> tuple:
        """What the integrator's memory depends on (equal for parameter sets that only change
        the values of ``S``): the kind, the rank, the block and modal index sets."""
        mod = self.modal
        modal = () if mod is None else tuple(a.tobytes() for a in (mod.size, mod.idx, mod.npair, mod.general, mod.nread,
                                                                     mod.read, mod.nrow, mod.row, mod.state_blk,
                                                                     mod.state_pos, mod.other))
        return (int(self.kind), self.rank, self.blocks.blk_size.tobytes(), self.blocks.blk_idx.tobytes(),
                mod is not None and mod.sparse, modal)


def split_layout(system: System, split: Split, like: SplitLayout | None = None) -> SplitLayout:
    """The :class:`SplitLayout` of ``split`` for ``system``: the blocks of its constant ``S``
    (dense and modal, :func:`~symdae.runtime.modal.split_blocks`), or its tracking settings.

    ``like``: a layout of the same model whose blocks ``split`` may share (a split of other
    parameter values, :class:`~symdae.batch.Runner`): then only the values of ``S`` are read
    (:meth:`BlockLayout.with_values`), where no block can be modal (all below
    :data:`~symdae.codegen.functions.MODAL_MIN` states) and the blocks sort as before; the
    result is the same."""
    S = split.constant_S
    pattern = split.blocks()
    lay = None
    if like is not None and like.pattern is pattern and like.modal is None and all(len(b) < MODAL_MIN for b in pattern):
        lay = like.blocks.with_values(S)
    mod = None
    if lay is None:
        dense, modal = split_blocks(system, S, pattern)
        lay = block_layout(S, dense)
        mod = modal_blocks(system, S, dense, modal) if modal else None
    tr = split.tracking
    if tr is None:
        return SplitLayout(SplitKind.CONSTANT, lay, mod, pattern)
    return SplitLayout(tr.kind, lay, mod, pattern, tr.update_every, tr.rank, tr.iterations,
                       *(None if a is None else np.ascontiguousarray(a, dtype=float) for a in (tr.scale, tr.V0, tr.W0)))


def baked_set(ns: int, lay: BlockLayout, cf: Coefficients) -> np.ndarray:
    """A coefficient set in the layout of ``sd_set_coefficients`` from dense coefficient matrices:
    per dense block its entries (``E_0..E_{s-1}, E_end``, every ``A_ij`` (zero for ``j >= i``),
    ``B_i``, ``D_i``) as row-major ``m x m`` matrices of the block."""
    mats = []
    for b in lay.dense:
        ix = np.ix_(b, b)
        m = len(b)
        mats += [np.asarray(cf.E[i])[ix].ravel() for i in range(ns)] + [np.asarray(cf.E_end)[ix].ravel()]
        mats += [np.asarray(cf.A[i][j])[ix].ravel() if j < i else np.zeros(m * m) for i in range(ns) for j in range(ns)]
        mats += [np.asarray(cf.B[i])[ix].ravel() for i in range(ns)]
        mats += [np.asarray(d)[ix].ravel() for d in cf.D]
    return _cat(mats)
