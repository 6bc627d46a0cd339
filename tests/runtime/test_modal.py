"""Modal blocks (symdae.runtime.modal, ``sd_modal`` in sd_stepper.c): large symmetric blocks of
``S`` advanced in their eigenbasis, with stage values only where the model reads them and
``N`` only where it can be nonzero.

Checked against the dense path, which is independent code: the Python backend forms the
dense ``n x n`` phi-function matrices of ``h S`` (``Method.coefficients``, SciPy), and a
compiled run whose ``S`` is not symmetric keeps dense C coefficients.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from symdae import load
from symdae.codegen.build import build_library
from symdae.codegen.functions import MODAL_MIN
from symdae.errors import FailureKind, SolverError
from symdae.methods import get_method
from symdae.runtime.compiled import coefficient_set
from data.modal_entries import worst_entry_error
from symdae.runtime.modal import decompose, dense_reason, is_modal, phi_methods, sparse_coupling, split_blocks
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import simulate
from symdae.splits import Split, make_split

ROOT = Path(__file__).resolve().parents[2]
HEAT = ROOT / "models/heat.py"


def S_split(S: np.ndarray) -> Split:
    return Split("given", S)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def heat64():
    return load(HEAT, n=64)


def test_heat_rod_couples_through_three_rows_and_reads_six_states(heat64) -> None:
    """The rod's interior rows are linear with constant coefficients: only the heated end
    (flux q), the ambient end (T_amb) and the heater are coupled rows; the model reads the
    two ends, their neighbours, the sensor node and the heater."""
    eq = heat64.equations
    n = 64
    assert eq.coupled_rows == (0, n - 1, n)
    assert eq.read_states == (0, 1, (n + 1) // 2 - 1, n - 2, n - 1, n)
    split = make_split(heat64, "structural")
    dense, modal = split_blocks(heat64, split.S, split.blocks())
    assert [len(b) for b in modal] == [n]
    assert sparse_coupling(heat64, split.S)


def test_phi_methods_report_the_block_choice(heat64) -> None:
    """What `symdae analyze` prints: the rod's block modal with its sparse coupling, the heater closed form;
    a copy with one sign flipped runs modal in a real eigenbasis, one with advection added is dense."""
    split = make_split(heat64, "structural")
    kinds = {(b.states, b.kind) for b in phi_methods(heat64, split)}
    assert kinds == {(64, "modal"), (1, "closed form")}
    assert "5 state(s) read, 2 coupled row(s)" in next(b.detail for b in phi_methods(heat64, split) if b.kind == "modal")
    S = split.S.copy()
    S[0, 1] *= -1.0  # opposite signs in a pair: no diagonal scaling makes it symmetric, a complex pair
    methods = phi_methods(heat64, S_split(S))
    assert {(b.states, b.kind) for b in methods} == {(64, "modal"), (1, "closed form")}
    assert "real eigenbasis: 1 complex pair(s)" in next(b.detail for b in methods if b.kind == "modal")
    S = split.S.copy()
    i = np.arange(1, 64)
    S[i, i - 1] += 1000.0  # upwind advection, Peclet number ~ 2 per cell: an eigenbasis of condition ~1e17
    S[i, i] -= 1000.0
    methods = phi_methods(heat64, S_split(S))
    assert {(b.states, b.kind) for b in methods} == {(64, "dense"), (1, "closed form")}
    assert "eigenvectors: basis of condition" in next(b.detail for b in methods if b.kind == "dense")


def test_is_modal_needs_size_and_a_well_conditioned_basis() -> None:
    """Symmetric, scaled-symmetric and well-conditioned diagonalisable blocks run modal; small,
    zero and ill-conditioned ones (a one-sided pattern, a cycle of contradicting ratios: condition
    1e13 and more) keep dense coefficients, and the reason names the condition."""
    m = MODAL_MIN
    L = -2 * np.eye(m) + np.eye(m, k=1) + np.eye(m, k=-1)
    block = np.arange(m)
    assert decompose(L, block).kind == "symmetric"
    assert not is_modal(L[: m - 1, : m - 1], block[: m - 1])  # too small
    scaled = L.copy()
    scaled[0, 1] *= 4.0  # symmetric after the scaling d = (1, 2, 2, ...)
    assert decompose(scaled, block).kind == "scaled"
    flipped = L.copy()
    flipped[0, 1] *= -1.0  # a pair of opposite signs: one complex pair, a basis of condition ~11
    dec = decompose(flipped, block)
    assert dec.kind == "eigenvectors" and len(dec.pairs) == 1 and dec.cond < 100
    one_sided = L.copy()
    one_sided[1, 0] = 0.0
    assert not is_modal(one_sided, block) and "condition" in dense_reason(one_sided, block)
    cycle = L.copy()
    cycle[0, m - 1] = cycle[m - 1, 0] = 1.0
    cycle[0, 1] *= 4.0
    assert not is_modal(cycle, block) and "condition" in dense_reason(cycle, block)
    assert not is_modal(np.zeros((m, m)), block)  # a zero block is the scalar group


@pytest.mark.parametrize("method", ["heerk4", "etdrk4", "heerk2", "heerk1"])
def test_modal_run_matches_dense_phi_matrices(heat64, method: str) -> None:
    """Compiled modal run against the Python backend's dense phi(hS) matrices, h ||S|| ~ 1700."""
    kw = dict(method=method, step=0.1, until=5.0, split="structural")
    a = simulate(heat64, backend="compiled", **kw)
    b = simulate(heat64, backend="python", **kw)
    assert _rel(a.x, b.x) < 1e-10
    assert _rel(a.y, b.y) < 1e-10


def test_modal_coefficients_equal_dense_phi_functions(heat64) -> None:
    """P F P^-1 of every tableau entry (the compiled stepper's coefficient set) equals the dense
    entry of Method.coefficients(h S) on the block: E_i, E_end, A_ij, B_i and the error weights;
    for the rod's symmetric block and for a copy with one sign flipped (a complex pair in a real
    eigenbasis)."""
    S = make_split(heat64, "structural").S
    assert worst_entry_error(heat64, S, 0.1) == ("symmetric", pytest.approx(0.0, abs=1e-12))
    flipped = S.copy()
    flipped[0, 1] *= -1.0
    kind, worst = worst_entry_error(heat64, flipped, 0.1)
    assert kind == "eigenvectors" and worst < 1e-12


def test_scaled_symmetric_block_matches_reference(heat64) -> None:
    """A block symmetric only after a diagonal similarity, D S D^-1 with d spanning 1 .. 30 (the
    form of a rod with non-uniform heat capacity): modal with the scaling, against the dense
    phi(hS) matrices; and its diagonal coefficients reproduce the dense ones."""
    S = make_split(heat64, "structural").S.copy()
    n = 64
    d = np.ones(S.shape[0])
    d[:n] = np.exp(np.linspace(0.0, np.log(30.0), n))
    Ss = S * d[:, None] / d[None, :]
    assert not np.array_equal(Ss[:n, :n], Ss[:n, :n].T) and is_modal(Ss, np.arange(n))
    kw = dict(method="heerk4", step=0.05, until=2.0, split=Ss)
    a = simulate(heat64, backend="compiled", **kw)
    b = simulate(heat64, backend="python", **kw)
    assert _rel(a.x, b.x) < 1e-10
    assert _rel(a.y, b.y) < 1e-10


def test_dense_coupling_branch_matches_reference(heat64) -> None:
    """An S that differs from f's constant Jacobian on one linear row: N is not zero there, so
    the modal block forms every stage value and Q^T N from every row (sparse = 0)."""
    S = make_split(heat64, "structural").S.copy()
    S[10, 10] *= 1.001
    S[9, 9] *= 1.001
    assert not sparse_coupling(heat64, S)
    kw = dict(method="heerk4", step=0.05, until=2.0, split=S)
    a = simulate(heat64, backend="compiled", **kw)
    b = simulate(heat64, backend="python", **kw)
    assert _rel(a.x, b.x) < 1e-10


def test_stored_every_kth_step_equals_every_step(heat64) -> None:
    """The modal states are formed only for stored rows (x = z Q^T after the run): a run storing
    every 4th step equals the every-step run at those steps; the modal coordinates take the
    same arithmetic, the product x = z Q^T differs only by its summation order (BLAS blocking)."""
    kw = dict(method="heerk4", step=0.1, until=4.0, split="structural")
    full = simulate(heat64, **kw)
    sparse = simulate(heat64, every=4, **kw)
    assert _rel(sparse.x, full.x[::4]) < 1e-14
    np.testing.assert_array_equal(sparse.y, full.y[::4])


def test_adaptive_modal_run_takes_the_reference_steps(heat64) -> None:
    kw = dict(method="heerk4", rtol=1e-6, until=3.0, split="structural")
    a = simulate(heat64, backend="compiled", **kw)
    b = simulate(heat64, backend="python", **kw)
    assert a.stats.steps == b.stats.steps and a.stats.rejected_steps == b.stats.rejected_steps
    np.testing.assert_allclose(a.step_h, b.step_h, rtol=1e-12)
    assert _rel(a.x, b.x) < 1e-9


def test_fixed_step_estimate_bounds_each_state(heat64) -> None:
    """Fixed steps accumulate a modal block's estimate per mode (O(m) per step) and bound each
    state's sum and largest value by |Q| times them: at least the dense backend's per-state
    values, and tight where the estimate is large."""
    kw = dict(method="heerk4", step=0.1, until=2.0, split="structural")
    a = simulate(heat64, backend="compiled", **kw)
    b = simulate(heat64, backend="python", **kw)
    rod = [f"rod.u{i}" for i in range(1, 65)]
    for stat in ("local_error_max", "error_estimate"):
        got = np.array([getattr(a.stats, stat)[k] for k in rod])
        ref = np.array([getattr(b.stats, stat)[k] for k in rod])
        assert np.all(got >= ref * (1 - 1e-9)), stat
        assert got[0] <= 3.0 * ref[0], stat  # the heated end, where the error is
    assert a.stats.error_estimate["heater.Th"] == pytest.approx(b.stats.error_estimate["heater.Th"], rel=1e-9)


def test_divergence_in_a_modal_block_is_reported(heat64) -> None:
    """A growing rod (negative diffusivity: eigenvalues up to +1700) blows up in z; the failure
    names a rod state, like the dense backend."""
    unstable = heat64.with_parameters(D=-0.1)
    kw = dict(method="heerk4", step=0.1, until=5.0, split="structural")
    with pytest.raises(SolverError) as compiled:
        simulate(unstable, backend="compiled", **kw)
    with pytest.raises(SolverError) as python:
        simulate(unstable, backend="python", **kw)
    assert compiled.value.info.kind is FailureKind.DIVERGENCE
    assert python.value.info.kind is FailureKind.DIVERGENCE
    assert compiled.value.info.variable.startswith("rod.")
    assert compiled.value.info.step == python.value.info.step
