"""Tests of the method tableaux, their coefficients and the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from symdae.errors import MethodError
from symdae.methods import (
    Method,
    Term,
    all_methods,
    get_method,
    phi_blockwise,
    phi_functions,
    phi_scalar,
)
from symdae.methods.exponential import etd2_c2
from symdae.methods.registry import method_table
from symdae.methods.tableau import Coefficients, lincomb, phi

METHODS = all_methods()
EXPONENTIAL = [m for m in METHODS if m.exponential]
Z_SAMPLES = [-3.0, -0.25, 2.0 + 1.0j, 5.0j, -40.0 + 7.0j]


# --------------------------------------------------------------------------- registry
@pytest.mark.parametrize(
    ("name", "canonical"),
    [
        ("herk1", "euler"), ("herk2", "heun"), ("herk3", "rk3"), ("herk4", "rk4"),
        ("heerk1", "expeuler"), ("heerk2", "etd2rk"), ("heerk3", "etd3rk"), ("heerk4", "hochost4"),
        ("EERK4", "hochost4"), ("HochOst4", "hochost4"), ("  RK4 ", "rk4"), ("etdrk4", "etdrk4"),
        ("exp_trapezoidal", "etd2rk"), ("ETDRK3", "etd3rk"),
    ],
)
def test_get_method_resolves_names_case_insensitively(name: str, canonical: str) -> None:
    assert get_method(name).name == canonical


def test_unknown_method_lists_valid_names() -> None:
    with pytest.raises(MethodError, match="heerk4") as info:
        get_method("rk5")
    assert "herk1" in str(info.value)


def test_c2_family_by_name() -> None:
    method = get_method("ETD2_C2(0.5)")
    assert method.c == (0.0, 0.5) and method.order == 2
    with pytest.raises(MethodError):
        get_method("etd2_c2(abc)")
    with pytest.raises(MethodError):
        etd2_c2(0.0)


def test_method_table_rows() -> None:
    rows = method_table()
    assert [r.user_name for r in rows[:8]] == [f"herk{k}" for k in range(1, 5)] + [f"heerk{k}" for k in range(1, 5)]
    for row in rows:
        method = get_method(row.user_name)
        assert (row.canonical, row.order, row.exponential, row.source) == (
            method.name, method.order, method.exponential, method.source)
        assert row.source


def test_names_are_unique() -> None:
    names = [n for m in METHODS for n in (m.name, *m.aliases)]
    assert len(names) == len(set(names))


# --------------------------------------------------------------------------- structure
@pytest.mark.parametrize("method", METHODS, ids=lambda m: m.name)
def test_structure(method: Method) -> None:
    s = method.stage_count
    assert len(method.c) == len(method.b) == len(method.a) == s
    assert method.c[0] == 0.0
    assert set(method.c) | {1.0} <= set(method.distinct_c)
    assert method.phi_order == max([t.k for row in method.a for e in row for t in e] + [t.k for e in method.b for t in e]
                                   + [t.k for e in method.embedded for t in e])
    assert get_method(method.name) is method


def random_block_S() -> np.ndarray:
    rng = np.random.default_rng(11)
    return sla.block_diag(np.array([[0.0, 1.0], [-900.0, 0.0]]), rng.standard_normal((2, 2)), np.zeros((1, 1)))


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
def test_matrix_coefficients_satisfy_row_sums(method: Method) -> None:
    hS = 0.05 * random_block_S()
    coef = method.coefficients(hS)
    phis = phi_blockwise(hS, method.distinct_c, 1.0, method.phi_order)
    for i, ci in enumerate(method.c):
        np.testing.assert_allclose(coef.E[i], sla.expm(ci * hS), rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(sum(coef.A[i], np.zeros_like(hS)), ci * phis[ci][1], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(coef.E_end, sla.expm(hS), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(sum(coef.B), phis[1.0][1], rtol=1e-12, atol=1e-13)
    again = method.coefficients(hS, phis=phis)
    for B1, B2 in zip(coef.B, again.B):
        np.testing.assert_array_equal(B1, B2)


@pytest.mark.parametrize("method", [m for m in METHODS if not m.exponential], ids=lambda m: m.name)
def test_classical_coefficients_are_scalar_multiples_of_identity(method: Method) -> None:
    coef = method.coefficients(np.zeros((3, 3)))
    for E in (*coef.E, coef.E_end):
        np.testing.assert_array_equal(E, np.eye(3))
    for entry, matrix in zip(method.b, coef.B):
        np.testing.assert_array_equal(matrix, sum(t.weight for t in entry) * np.eye(3))
    with pytest.raises(MethodError, match="classical"):
        method.coefficients(np.eye(3))


def test_missing_phis_rejected() -> None:
    method = get_method("hochost4")
    with pytest.raises(MethodError, match="phi table"):
        method.coefficients(np.eye(2), phis=phi_blockwise(np.eye(2), [0.0, 1.0], 1.0, 3))


# --------------------------------------------------------------------------- low-rank coefficients
def lowrank_factors(n: int, r: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``V`` (n x r) and ``Wt`` with ``Wt^T V = I_r`` (a left inverse plus a part orthogonal to V)."""
    V = rng.standard_normal((n, r))
    Vp = np.linalg.pinv(V)
    return V, (Vp + rng.standard_normal((r, n)) @ (np.eye(n) - V @ Vp)).T


def lowrank_cores(r: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Random, oscillatory (the rotor's stiff pair: eigenvalues near +-326i), singular and zero r x r cores."""
    cores = [rng.standard_normal((r, r)), np.zeros((r, r)), np.diag(np.arange(r, dtype=float))]
    if r == 2:
        cores += [np.array([[0.78, -111.5], [117.4, 0.02]]), np.array([[0.0, 1.0], [0.0, 0.0]])]
    return cores


def term_scale(entry: tuple[Term, ...], phis: dict) -> float:
    """``sum_t |w_t| ||phi_{k_t}(c_t hS)||_1``: the size of the terms of a coefficient, which sets
    its round-off (``phi_2 - 2 phi_3`` is O(||hS||), a difference of O(1) terms)."""
    return sum(abs(t.weight) * np.linalg.norm(phis[t.c][t.k], 1) for t in entry)


def coefficient_entries(method: Method) -> list[tuple[Term, ...]]:
    """The tableau entry of every coefficient, in the order of :meth:`Coefficients.matrices`."""
    exp = [phi(0, c) for c in (*method.c, 1.0)]
    return [*exp, *(e for row in method.a for e in row), *method.b, *method.error_entries]


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
def test_lowrank_coefficients_equal_dense_coefficients(method: Method) -> None:
    """``C(V hL Wt^T) = C(0) I + V (C(hL) - C(0) I) Wt^T`` against the dense augmented-matrix
    coefficients of ``hS = V hL Wt^T``, for every coefficient, ranks 1-3, two sizes and steps
    from 1e-8 to 5 (||hL|| up to about 600): error <= 1e-12 times the size of its terms."""
    rng = np.random.default_rng(20)
    entries = coefficient_entries(method)
    worst = 0.0
    for r in (1, 2, 3):
        for n in (4, 14):
            V, Wt = lowrank_factors(n, r, rng)
            for L in lowrank_cores(r, rng):
                for h in (1e-8, 1e-3, 0.1, 1.0, 5.0):
                    hS = V @ (h * L) @ Wt.T
                    if np.linalg.norm(hS, 1) > 1e3:
                        continue  # the dense reference's own error grows beyond 1e-12 (tests/runtime/test_c_phi.py)
                    phis = phi_blockwise(hS, method.distinct_c, 1.0, method.phi_order)
                    low = method.lowrank_coefficients(V, h * L, Wt).matrices()
                    dense = method.coefficients(hS, phis=phis).matrices()
                    assert len(low) == len(dense) == len(entries)
                    for got, want, entry in zip(low, dense, entries, strict=True):
                        assert got.shape == (n, n)
                        err = np.linalg.norm(got - want, 1) / max(term_scale(entry, phis), 1e-300)
                        worst = max(worst, err)
    print(f"{method.name}: largest error {worst:.2e} of the terms' size")
    assert worst <= 1e-12


def test_lowrank_identity_for_single_phi_functions() -> None:
    """The identity itself, ``phi_k(c V hL Wt^T) = I/k! + V (phi_k(c hL) - I/k!) Wt^T``, k <= 4,
    relative to ``||phi_k||`` (Higham, Functions of Matrices, Thm 1.35)."""
    rng = np.random.default_rng(21)
    for r in (1, 2):
        V, Wt = lowrank_factors(7, r, rng)
        for L in lowrank_cores(r, rng):
            for h, c in ((1e-3, 0.5), (0.1, 1.0), (1.0, 1 / 3)):
                dense = phi_functions(c * V @ (h * L) @ Wt.T, 4)
                core = phi_functions(c * h * L, 4)
                for k in range(5):
                    unit = 1.0 / math.factorial(k)
                    low = unit * np.eye(7) + V @ (core[k] - unit * np.eye(r)) @ Wt.T
                    assert np.linalg.norm(low - dense[k], 1) <= 1e-12 * np.linalg.norm(dense[k], 1)


def test_lowrank_coefficients_of_a_zero_core_are_the_values_at_zero() -> None:
    method = get_method("hochost4")
    V, Wt = lowrank_factors(5, 2, np.random.default_rng(22))
    low = method.lowrank_coefficients(V, np.zeros((2, 2)), Wt).matrices()
    for got, value in zip(low, method.values_at_zero, strict=True):
        np.testing.assert_allclose(got, value * np.eye(5), rtol=0, atol=1e-15)
    zero = method.coefficients(np.zeros((5, 5))).matrices()
    for got, want in zip(low, zero, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_lowrank_coefficients_reject_bad_input() -> None:
    V, Wt = lowrank_factors(5, 2, np.random.default_rng(23))
    with pytest.raises(MethodError, match="do not fit"):
        get_method("hochost4").lowrank_coefficients(V, np.zeros((3, 3)), Wt)
    with pytest.raises(MethodError, match="do not fit"):
        get_method("hochost4").lowrank_coefficients(V, np.zeros((2, 2)), Wt[:4])
    with pytest.raises(MethodError, match="classical"):
        get_method("rk4").lowrank_coefficients(V, np.eye(2), Wt)
    rk4 = get_method("rk4").lowrank_coefficients(V, np.zeros((2, 2)), Wt)
    np.testing.assert_allclose(rk4.B[0], np.eye(5) / 6, rtol=0, atol=1e-15)


def test_coefficient_matrices_round_trip() -> None:
    coef = get_method("hochost4").coefficients(0.05 * random_block_S())
    flat = coef.matrices()
    assert len(flat) == len(coef.E) + 1 + sum(len(row) for row in coef.A) + len(coef.B) + len(coef.D)
    again = coef.with_matrices([2.0 * m for m in flat])
    np.testing.assert_array_equal(again.A[3][1], 2.0 * coef.A[3][1])
    np.testing.assert_array_equal(again.D[-1], 2.0 * coef.D[-1])
    assert [m.shape for m in again.matrices()] == [m.shape for m in flat]
    with pytest.raises(MethodError, match="coefficient values"):
        coef.with_matrices(flat[:-1])


# --------------------------------------------------------------------------- cross-checks
def reference_coefficients(name: str, z: complex) -> tuple[dict[tuple[int, int], complex], list[complex]]:
    """Independent transcription of OrdinaryDiffEq.jl expRK_operators (cached branch) / [HO10]."""
    p1, p2, p3 = (phi_scalar(z, 3)[k] for k in (1, 2, 3))
    h1, h2, h3 = (phi_scalar(z / 2, 3)[k] for k in (1, 2, 3))
    if name == "expeuler":
        return {}, [p1]
    if name == "etd2rk":
        return {(1, 0): p1}, [p1 - p2, p2]
    if name == "etd3rk":
        return {(1, 0): h1 / 2, (2, 0): -p1, (2, 1): 2 * p1}, [4 * p3 - 3 * p2 + p1, -8 * p3 + 4 * p2, 4 * p3 - p2]
    if name == "etdrk4":
        a = {(1, 0): h1 / 2, (2, 1): h1 / 2, (3, 0): z / 4 * h1**2, (3, 2): h1}
        return a, [p1 - 3 * p2 + 4 * p3, 2 * p2 - 4 * p3, 2 * p2 - 4 * p3, -p2 + 4 * p3]
    a52 = 0.5 * h2 - p3 + 0.25 * p2 - 0.5 * h3
    a54 = 0.25 * h2 - a52
    a = {(1, 0): h1 / 2, (2, 0): h1 / 2 - h2, (2, 1): h2, (3, 0): p1 - 2 * p2, (3, 1): p2, (3, 2): p2,
         (4, 0): 0.5 * h1 - 2 * a52 - a54, (4, 1): a52, (4, 2): a52, (4, 3): a54}
    return a, [p1 - 3 * p2 + 4 * p3, 0.0, 0.0, -p2 + 4 * p3, 4 * p2 - 8 * p3]


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
@pytest.mark.parametrize("z", Z_SAMPLES)
def test_coefficients_match_published_implementation(method: Method, z: complex) -> None:
    """The published stages and weights (symdae's own estimate stages after them, b_i = 0, are
    checked by test_the_estimate_stage_is_exact_for_cubics)."""
    a_ref, b_ref = reference_coefficients(method.name, z)
    coef = method.scalar_coefficients(np.asarray(z))
    published = len(b_ref)
    assert method.solution_stages == published
    for i, row in enumerate(coef.A[:published]):
        for j, value in enumerate(row):
            assert value == pytest.approx(a_ref.get((i, j), 0.0), rel=1e-12, abs=1e-14)
    assert [complex(v) for v in coef.B[:published]] == pytest.approx(b_ref, rel=1e-12, abs=1e-14)
    assert all(complex(v) == 0 for v in coef.B[published:])


@pytest.mark.parametrize("name", ["hochost4", "etdrk4"])
@pytest.mark.parametrize("z", Z_SAMPLES)
def test_the_estimate_stage_is_exact_for_cubics(name: str, z: complex) -> None:
    """HochOst4's and ETDRK4's estimate (issue 24): the stage at c = 3/4 is exact for N quadratic in time
    (stage order 3: sum_j a_6j c_j^k / k! = c^(k+1) phi_(k+1)(c z), k = 0, 1, 2), and its embedded
    weights on c = 0, 1/2, 3/4 and the FSAL stage (c = 1) for N cubic in time
    (sum_i bhat_i c_i^k / k! = phi_(k+1)(z), k = 0 .. 3), where the method's own weights are exact only
    to quadratics (so the estimate sees a forcing's error)."""
    m = get_method(name)
    coef = m.scalar_coefficients(np.asarray(z))
    c = (*m.c, 1.0)
    ce = m.c[-1]
    phis, phis_e = phi_scalar(z, 4), phi_scalar(ce * z, 4)
    for k in range(3):
        got = sum(coef.A[-1][j] * m.c[j] ** k / math.factorial(k) for j in range(len(coef.A[-1])))
        assert complex(got) == pytest.approx(ce ** (k + 1) * phis_e[k + 1], rel=1e-12, abs=1e-14)
    bhat = [coef.B[i] - coef.D[i] if i < m.stage_count else -coef.D[i] for i in range(m.stage_count + 1)]
    for k in range(4):
        got = sum(bhat[i] * c[i] ** k / math.factorial(k) for i in range(len(bhat)))
        assert complex(got) == pytest.approx(phis[k + 1], rel=1e-11, abs=1e-13)
    main = sum(coef.B[i] * c[i] ** 3 / 6 for i in range(m.stage_count))
    assert abs(complex(main) - phis[4]) > 1e-3 * abs(phis[4]) or z == 0  # the method's own weights miss the cubic


def test_etd2_family_at_c2_one_is_etd2rk() -> None:
    family, etd2 = etd2_c2(1.0), get_method("etd2rk")
    assert (family.c, family.a, family.b) == (etd2.c, etd2.a, etd2.b)


# --------------------------------------------------------------------------- order conditions
def stiff_conditions(method: Method, z: complex) -> dict[int, complex]:
    """Residuals of thesis Table 2.3.10 ([HO10] Table 2.2) for scalar (commuting) arguments.

    Besides the nine conditions, ``"6w"`` and ``"7w"`` are the weakened forms
    ``psi_4(0)`` and ``sum_i b_i(0) psi_{3,i}(z)`` of [HO05b].
    """
    c = np.asarray(method.c)
    s = method.stage_count
    coef = method.scalar_coefficients(np.asarray(z))
    b0 = method.scalar_coefficients(np.asarray(0.0)).B

    def phik(k: int, x: complex) -> complex:
        return complex(phi_scalar(x, k)[k])

    def psi(k: int, at: complex = z, b: tuple = coef.B) -> complex:  # (2.3.9c)
        return phik(k, at) - sum(b[i] * c[i] ** (k - 1) / math.factorial(k - 1) for i in range(s))

    def psi_l(k: int, l: int) -> complex:  # (2.3.9d)
        return phik(k, c[l] * z) * c[l] ** k - sum(coef.A[l][j] * c[j] ** (k - 1) / math.factorial(k - 1) for j in range(l))

    B = coef.B
    return {
        1: psi(1), 2: psi(2), 3: max(abs(psi_l(1, l)) for l in range(s)), 4: psi(3),
        5: sum(B[i] * psi_l(2, i) for i in range(s)),
        6: psi(4),
        7: sum(B[i] * psi_l(3, i) for i in range(s)),
        8: sum(B[i] * sum(coef.A[i][j] * psi_l(2, j) for j in range(i)) for i in range(s)),
        9: sum(B[i] * c[i] * psi_l(2, i) for i in range(s)),
        "6w": psi(4, at=0.0, b=b0),
        "7w": sum(b0[i] * psi_l(3, i) for i in range(s)),
    }


#: Conditions that hold / fail per method (Hochbruck & Ostermann 2005a/b, 2010).
STIFF_ORDER = {
    "expeuler": ({1}, {2}),
    "etd2rk": ({1, 2, 3}, {4}),
    "etd3rk": ({1, 2, 3, 4}, {5}),  # Cox-Matthews: stiff order 2, classical order 3
    "hochost4": ({1, 2, 3, 4, 5, 8, 9, "6w", "7w"}, {6, 7}),  # [HO05b]: 6, 7 only weakly
    "etdrk4": ({1, 2, 3, 4}, {5, 6, 7, 8, 9}),  # Cox-Matthews: order reduction
}


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
@pytest.mark.parametrize("z", Z_SAMPLES)
def test_stiff_order_conditions(method: Method, z: complex) -> None:
    holds, fails = STIFF_ORDER[method.name]
    residuals = stiff_conditions(method, z)
    for number in holds:
        assert abs(residuals[number]) < 1e-12, f"condition {number}"
    for number in fails:
        assert abs(residuals[number]) > 1e-9, f"condition {number} unexpectedly holds"


@pytest.mark.parametrize("c2", [0.25, 0.5, 2 / 3, 1.0])
@pytest.mark.parametrize("z", Z_SAMPLES)
def test_c2_family_is_second_order(c2: float, z: complex) -> None:
    residuals = stiff_conditions(etd2_c2(c2), z)
    for number in (1, 2, 3):
        assert abs(residuals[number]) < 1e-12


# --------------------------------------------------------------------------- validation
def _replace(method: Method, **changes: object) -> Method:
    fields = {f: getattr(method, f) for f in ("name", "aliases", "order", "exponential", "c", "a", "b", "source")}
    fields.update(changes)
    return Method(**fields)


def test_expint_etd2rk_bug_is_rejected() -> None:
    etd2 = get_method("etd2rk")
    buggy_b1 = lincomb((1.0, phi(1)), (-2.0, phi(2)))
    with pytest.raises(MethodError, match="sum of b"):
        _replace(etd2, b=(buggy_b1, etd2.b[1]))


def test_thesis_etd3rk_typo_is_rejected() -> None:
    etd3 = get_method("etd3rk")
    printed_b1 = lincomb((1.0, phi(1)), (-2.0, phi(2)), (4.0, phi(3)))
    with pytest.raises(MethodError, match="sum of b"):
        _replace(etd3, b=(printed_b1, *etd3.b[1:]))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"c": (0.5, 1.0)}, "c\\[0\\]"),
        ({"a": ((), ())}, "lower triangular"),
        ({"b": (phi(1),)}, "b must have"),
        ({"a": ((), (phi(1, 1.0, 0.5),))}, "row sum"),
        ({"order": 3}, "order condition"),
        ({"name": "Heun"}, "lower-case"),
    ],
)
def test_validation_rejects_malformed_tableaux(changes: dict, message: str) -> None:
    with pytest.raises(MethodError, match=message):
        _replace(get_method("heun") if "order" in changes or "name" in changes else get_method("etd2rk"), **changes)


def test_classical_method_with_phi2_term_is_rejected() -> None:
    with pytest.raises(MethodError, match="classical"):
        _replace(get_method("heun"), b=((Term(0.5, 1, 0.0),), (Term(1.0, 2, 0.0),)))


def test_term_validation() -> None:
    with pytest.raises(MethodError):
        Term(1.0, -1, 0.0)
    with pytest.raises(MethodError):
        Term(float("nan"), 1, 0.0)


# --------------------------------------------------------------------------- convergence
S_TEST = np.array([[-1.0, 3.0], [-3.0, -1.0]])


def fbar_test(t: float, x: np.ndarray) -> np.ndarray:
    return np.array([np.sin(x[1]) + np.cos(t), -0.5 * x[0] ** 2])


def integrate(method: Method, n_steps: int, T: float = 1.0) -> np.ndarray:
    """The scheme documented in symdae.methods.tableau, with S folded into fbar for classical methods."""
    h = T / n_steps
    S, f = (S_TEST, fbar_test) if method.exponential else (np.zeros((2, 2)), lambda t, x: S_TEST @ x + fbar_test(t, x))
    coef: Coefficients = method.coefficients(h * S)
    x = np.array([1.0, 0.5])
    for n in range(n_steps):
        t = n * h
        N: list[np.ndarray] = []
        for i, ci in enumerate(method.c):
            X = coef.E[i] @ x + h * sum((A @ Nj for A, Nj in zip(coef.A[i], N)), np.zeros(2))
            N.append(f(t + ci * h, X))
        x = coef.E_end @ x + h * sum(B @ Ni for B, Ni in zip(coef.B, N))
    return x


@pytest.fixture(scope="module")
def reference_solution() -> np.ndarray:
    sol = solve_ivp(lambda t, x: S_TEST @ x + fbar_test(t, x), (0.0, 1.0), [1.0, 0.5], method="DOP853", rtol=1e-13, atol=1e-14)
    return sol.y[:, -1]


@pytest.mark.parametrize("method", [*METHODS, etd2_c2(0.5)], ids=lambda m: m.name)
def test_observed_order_matches(method: Method, reference_solution: np.ndarray) -> None:
    errors = [np.linalg.norm(integrate(method, n) - reference_solution) for n in (10, 20, 40)]
    observed = math.log2(errors[-2] / errors[-1])
    assert observed == pytest.approx(method.order, abs=0.3), errors
