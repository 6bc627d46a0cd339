"""Non-symmetric modal blocks (symdae.runtime.modal.decompose, the pairs of ``sd_modal``): the
finite-element blades of ``models/beam_rotor.py`` (a second-order block with Rayleigh damping,
decoupled into 2 x 2 blocks by its modes) and general blocks in a real eigenbasis.

Checked against independent code: the dense phi-function matrices of ``h S`` that the Python
backend forms (``Method.coefficients``, SciPy's expm), and the matrix exponential in 40-digit
arithmetic (mpmath) for the accuracy of each.
"""

from __future__ import annotations

from pathlib import Path

import mpmath
import numpy as np
import pytest
from scipy.linalg import block_diag, expm

from data.modal_entries import worst_entry_error
from symdae import load
from symdae.runtime.modal import COND_MAX, decompose, dense_reason, phi_methods
from symdae.simulate import simulate
from symdae.splits import Split, make_split


ROOT = Path(__file__).resolve().parents[2]
BEAM = ROOT / "models/beam_rotor.py"


@pytest.fixture(scope="module")
def beam8():
    """Four blades of 8 elements: 34 states per blade, each block modal (MODAL_MIN = 32)."""
    return load(BEAM, elements=8)


def _blade(system) -> np.ndarray:  # noqa: ANN001
    return np.array([k for k, name in enumerate(system.x_names) if name.startswith("blade1.")])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_a_blade_decouples_into_its_modes(beam8) -> None:
    """The blade's FE block [[0, I], [-M^-1 K, -M^-1 C]] (C = beta K) is found second-order with
    proportional damping: 17 pairs B_k = [[0, 1], [-w_k^2, -beta w_k^2]] on P = diag(Phi, Phi),
    one of them the rigid lag rotation (w = 0); `symdae analyze` reports it."""
    S = make_split(beam8, "declared").S
    b = _blade(beam8)
    dec = decompose(S, b)
    assert dec.kind == "mechanical" and len(dec.pairs) == len(b) // 2 and dec.cond < COND_MAX
    w2 = -dec.pairs[:, 1, 0]
    assert np.min(np.abs(w2)) < 1e-6 * np.max(w2)  # the rigid rotation
    beta = dec.pairs[:, 1, 1] / dec.pairs[:, 1, 0]
    elastic = w2 > 1e-6 * np.max(w2)
    assert np.allclose(beta[elastic], beta[elastic][0], rtol=1e-8)  # stiffness-proportional: c_k = -beta w_k^2
    methods = [m for m in phi_methods(beam8, make_split(beam8, "declared")) if m.kind == "modal"]
    assert len(methods) == 4 and all("second-order block (proportional damping): 17 2 x 2 blocks" in m.detail
                                     for m in methods)


def test_mechanical_exponential_is_accurate_to_rounding(beam8) -> None:
    """exp(h S_b) from the modes (P exp(h B) P^-1) against 40-digit arithmetic: 1e-13 of its
    largest entry at h = 1e-3 and 1e-2 (h ||S_b|| ~ 40 and 400); SciPy's dense expm of the same
    block is within 1e-11 (the dense path's accuracy, the yardstick of the other tests)."""
    S = make_split(beam8, "declared").S
    b = _blade(beam8)
    Sb = S[np.ix_(b, b)]
    dec = decompose(S, b)
    P = dec.Q * dec.d[:, None]
    mpmath.mp.dps = 40
    for h in (1e-3, 1e-2):
        exact = np.array(mpmath.expm(mpmath.matrix((h * Sb).tolist())).tolist(), dtype=float)
        modal = P @ block_diag(*[expm(h * B) for B in dec.pairs]) @ dec.W
        assert _rel(modal, exact) < 1e-13
        assert _rel(expm(h * Sb), exact) < 1e-11


@pytest.mark.parametrize("h", [1e-3, 1e-2])
def test_mechanical_coefficients_equal_dense_phi_functions(beam8, h: float) -> None:
    """alpha I + gamma B per pair, through the modes, equals every dense tableau entry of the
    blade block (E_i, E_end, A_ij, B_i, D_i) to the dense path's own accuracy."""
    kind, worst = worst_entry_error(beam8, make_split(beam8, "declared").S, h)
    assert kind == "mechanical" and worst < 1e-10


@pytest.mark.parametrize("method", ["heerk4", "etdrk4", "heerk1"])
def test_mechanical_modal_run_matches_dense_phi_matrices(beam8, method: str) -> None:
    """The rotor with FE blades, declared split: the compiled modal run against the Python
    backend's dense phi(hS). The two differ by the dense coefficients' error (1e-12 of entries
    up to 1e5, on states whose rigid rotation cancels in K q): measured 1e-9 .. 1e-8, bound 1e-7."""
    kw = dict(method=method, step=1e-3, until=0.3, split="declared")
    a = simulate(beam8, backend="compiled", **kw)
    b = simulate(beam8, backend="python", **kw)
    assert _rel(a.x, b.x) < 1e-7
    assert _rel(a.y, b.y) < 1e-7


def test_adaptive_mechanical_run_matches_reference(beam8) -> None:
    """Tolerance-driven steps through the modal blades take the reference backend's steps."""
    kw = dict(method="heerk4", until=0.3, split="declared", rtol=1e-6, atol=1e-9)
    a = simulate(beam8, backend="compiled", **kw)
    b = simulate(beam8, backend="python", **kw)
    assert a.stats.steps == b.stats.steps and a.stats.rejected_steps == b.stats.rejected_steps
    assert _rel(a.x, b.x) < 1e-7


def test_non_proportional_damping_runs_in_a_real_eigenbasis(beam8) -> None:
    """A dashpot at one node (C = beta K + c e_j e_j^T) couples the modes: the block runs in its
    real eigenbasis (complex pairs as 2 x 2 blocks) when that is well conditioned, equal to
    the dense phi(hS) run, and its coefficients to the dense entries."""
    S = make_split(beam8, "declared").S.copy()
    b = _blade(beam8)
    vel = b[len(b) // 2:]
    S[vel[-2], vel[-2]] -= 50.0  # the tip's lateral rate
    dec = decompose(S, b)
    assert dec.kind == "eigenvectors" and dec.cond < COND_MAX and len(dec.pairs) > 0
    kind, worst = worst_entry_error(beam8, S, 1e-3)
    assert kind == "eigenvectors" and worst < 1e-10
    kw = dict(method="heerk4", step=1e-3, until=0.3, split=Split("given", S))
    a = simulate(beam8, backend="compiled", **kw)
    bb = simulate(beam8, backend="python", **kw)
    assert _rel(a.x, bb.x) < 1e-7


def test_an_advection_block_keeps_dense_coefficients_and_says_why() -> None:
    """The transport pipe (Peclet 200): its eigenbasis has a condition far above COND_MAX, so the
    block stays dense, and the reason names it."""
    tr = load(ROOT / "models/transport.py")
    methods = phi_methods(tr, make_split(tr, "declared"))
    dense = [m for m in methods if m.kind == "dense"]
    assert len(dense) == 1 and "eigenvectors: basis of condition" in dense[0].detail
