"""Shared by the modal-block tests: a compiled coefficient set of a modal block against the dense
phi-function entries of ``Method.coefficients`` (tests/runtime/test_modal.py,
tests/runtime/test_mechanical_modes.py)."""

from __future__ import annotations

import numpy as np

from symdae.codegen.build import build_library
from symdae.methods import get_method
from symdae.model.system import System
from symdae.runtime.compiled import coefficient_set
from symdae.runtime.modal import ModalBlocks, decompose
from symdae.runtime.plan import RunOptions, make_plan
from symdae.splits import Split


def structured_entries(mod: ModalBlocks, coef: np.ndarray, b: int) -> list[np.ndarray]:
    """Every tableau entry of modal block ``b`` as an ``m x m`` matrix: ``P F P^-1`` with ``F``
    block diagonal (``alpha I + gamma B`` on a pair, the scalar on a single mode; sd_modal)."""
    size = mod.size.tolist()
    o, q = sum(size[:b]), sum(m * m for m in size[:b])
    m = size[b]
    P = mod.Q[q:q + m * m].reshape(m, m) * mod.d[o:o + m, None]
    g = int(sum(m2 * m2 for m2, gen in zip(size[:b], mod.general[:b]) if gen))
    Pinv = mod.W[g:g + m * m].reshape(m, m).T if mod.general[b] else np.linalg.inv(P)
    npair = int(mod.npair[b])
    pairs = mod.pair[4 * int(mod.npair[:b].sum()):][: 4 * npair].reshape(npair, 2, 2)
    out = []
    for c in coef:
        F = np.diag(c.copy())
        for j, B in enumerate(pairs):
            F[2 * j:2 * j + 2, 2 * j:2 * j + 2] = c[2 * j] * np.eye(2) + c[2 * j + 1] * B
        out.append(P @ F @ Pinv)
    return out


def worst_entry_error(system: System, S: np.ndarray, h: float) -> tuple[str, float]:
    """The modal block's kind and the largest error of its coefficient set against the dense entries
    of Method.coefficients(h S_b), each relative to the entry's largest element."""
    plan = make_plan(system, Split("given", S), RunOptions("heerk4", h, 10 * h))
    data = coefficient_set(build_library(system), plan, plan.h)
    mod = data.layout.modal
    assert mod is not None and len(data.modal) >= 1
    block = mod.idx[: int(mod.size[0])]
    m = len(block)
    cf = get_method("heerk4").coefficients(h * S[np.ix_(block, block)])
    ns = len(cf.E)
    dense = list(cf.E) + [cf.E_end]
    dense += [cf.A[i][j] if j < i else np.zeros((m, m)) for i in range(ns) for j in range(ns)]
    dense += list(cf.B) + list(cf.D)
    assert data.modal[0].shape == (len(dense), m)
    worst = 0.0
    for structured, M in zip(structured_entries(mod, data.modal[0], 0), dense, strict=True):
        worst = max(worst, float(np.max(np.abs(structured - M))) / max(float(np.max(np.abs(M))), 1e-300))
    return decompose(S, block).kind, worst
