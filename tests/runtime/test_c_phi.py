"""The C phi-function kernel (runtime/c/sd_phi.c) against symdae.methods and exact references.

References (:func:`exact`), each where it is accurate to well below 1e-12:

* :func:`symdae.methods.phi.phi_functions` (augmented-matrix ``expm``) for ``phi_k``, ``k >= 1``,
  and ``scipy.linalg.expm(Z)`` for ``phi_0``: the top-left block of the augmented exponential
  is accurate only relative to the whole augmented exponential, whose norm is dominated by
  ``phi_1`` when ``e^Z`` is small (``Z = V diag(-30 (1 + 0.01 xi)) V^-1``: its ``phi_0`` is off
  by 2.4e-12, the plain ``expm`` and the kernel by < 5e-13);
* ``V phi_k(Lambda) V^-1`` from ``np.linalg.eig`` when ``kappa(V) <= 1e3``: at ``||Z|| = 1e3``
  the augmented ``expm`` is off by up to 8e-12 for well-conditioned oscillatory matrices;
* for triangular ``Z = lambda I + N`` (nilpotent, Jordan-like non-normal) the exact finite
  expansion ``phi_k(Z) = sum_{j<n} phi_k^{(j)}(lambda)/j! N^j``, ``phi_k^{(j)}(lambda)/j! =
  int_0^1 (1-t)^j/j! e^{(1-t) lambda} t^{k-1}/(k-1)! dt`` by quadrature (REFERENCES.md: "test
  your phi against a Taylor series and quadrature"): there the augmented ``expm`` is off by
  up to 8.5e-9 (n = 16, ||Z|| = 1e3), the kernel by < 1e-13;
* 40-digit mpmath for the 2 x 2 closed forms and the low-rank form (nearly coalescing or
  defective eigenvalues, where every double-precision reference is off by up to 1e-11);
  these tests are skipped without mpmath (a test extra in pyproject.toml).

Errors are norm-wise relative, ``max_k ||C_k - R_k||_1 / ||R_k||_1``; the tolerance is 1e-12
unless a test says otherwise.  ``pytest -s`` prints the largest error per regime, and the
augmented ``expm``'s own error against the reference per norm.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad

from symdae.codegen.build import has_compiler
from symdae.runtime.layout import baked_set, block_layout
from symdae.errors import MethodError, SolverError
from symdae.methods.exponential import EXPONENTIAL_METHODS, etd2_c2
from symdae.methods.phi import phi_functions, phi_scalar
from symdae.methods.registry import get_method
from symdae.methods.tableau import Coefficients, Method, phi
from symdae.runtime.coeff_table import method_entries, pack_entries, pack_method, unpack_coefficients
from symdae.runtime.phi_c import PhiKernel, build_phi_kernel, taylor_theta

pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

RTOL = 1e-12
P = 4
NORMS = (1e-8, 1e-4, 1e-2, 0.5, 1.0, 3.0, 10.0, 100.0, 1e3)
SIZES = (1, 2, 3, 4, 7, 8, 14, 16)
#: Largest error per regime, printed at the end of the module (``pytest -s``).
WORST: dict[str, float] = defaultdict(float)


@pytest.fixture(scope="module")
def kernel(tmp_path_factory: pytest.TempPathFactory) -> PhiKernel:
    yield build_phi_kernel(tmp_path_factory.mktemp("sd_phi"))
    print("\nlargest relative error per regime:")
    for regime, err in sorted(WORST.items()):
        print(f"  {regime:40s} {err:.2e}")


def reference(Z: np.ndarray, p: int) -> np.ndarray:
    ref = phi_functions(Z, p)
    ref[0] = sla.expm(Z)
    return ref


def _derivative_integrand(t: float, j: int, k: int, lam: float) -> float:
    """``(1-t)^j e^{(1-t) lam} t^{k-1}``: ``j! (k-1)!`` times the integrand of phi_k^{(j)}(lam)/j!."""
    return (1 - t) ** j * math.exp((1 - t) * lam) * t ** (k - 1)


def triangular_reference(Z: np.ndarray, p: int) -> np.ndarray:
    """Exact ``phi_k(lambda I + N)`` for strictly upper triangular ``N`` (module docstring)."""
    n = Z.shape[0]
    lam = Z[0, 0]
    N = Z - lam * np.eye(n)
    assert np.all(np.diag(Z) == lam) and not np.any(np.tril(N))
    out = np.zeros((p + 1, n, n))
    for k in range(p + 1):
        Nj = np.eye(n)
        for j in range(n):
            if k == 0:
                coef = math.exp(lam) / math.factorial(j)
            else:
                integral = quad(_derivative_integrand, 0.0, 1.0, args=(j, k, lam), epsabs=0.0, epsrel=1e-13, limit=200)[0]
                coef = integral / (math.factorial(j) * math.factorial(k - 1))
            out[k] += coef * Nj
            Nj = Nj @ N
    return out


def eigen_reference(Z: np.ndarray, p: int) -> np.ndarray | None:
    """``V phi_k(Lambda) V^-1`` from ``np.linalg.eig`` (scalar phi of the eigenvalues), or
    None if the eigenvector matrix is too ill-conditioned (``kappa(V) > 1e3``) to be exact."""
    w, V = np.linalg.eig(Z)
    if np.linalg.cond(V) > 1e3:
        return None
    Vi = np.linalg.inv(V)
    return np.array([(V * f) @ Vi for f in phi_scalar(w, p)]).real


def exact(Z: np.ndarray, p: int) -> np.ndarray:
    """The most accurate reference available for ``Z`` (module docstring)."""
    N = Z - Z[0, 0] * np.eye(Z.shape[0])
    if np.all(np.diag(N) == 0) and not np.any(np.tril(N)):
        return triangular_reference(Z, p)
    eig = eigen_reference(Z, p)
    return eig if eig is not None else reference(Z, p)


def rel_error(got: np.ndarray, want: np.ndarray) -> float:
    errs = []
    for g, w in zip(got, want, strict=True):
        scale = np.linalg.norm(w, 1)
        diff = np.linalg.norm(g - w, 1)
        errs.append(diff / scale if scale > 0 else diff)
    return max(errs)


def check(regime: str, got: np.ndarray, want: np.ndarray, tol: float = RTOL) -> None:
    assert np.all(np.isfinite(got)), regime
    err = rel_error(got, want)
    WORST[regime] = max(WORST[regime], err)
    assert err <= tol, f"{regime}: relative error {err:.2e}"


# ----------------------------------------------------------------------------- test matrices
def _similar(rng: np.random.Generator, D: np.ndarray, spread: float) -> np.ndarray:
    """``T D T^-1`` with ``T = I + spread * Gaussian`` (condition grows with ``spread``)."""
    n = D.shape[0]
    T = np.eye(n) + spread * rng.standard_normal((n, n)) / math.sqrt(n)
    return T @ D @ np.linalg.inv(T)


def matrix(kind: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """A test matrix of unit 1-norm (the caller scales it)."""
    if kind == "random":
        G = rng.standard_normal((n, n))
        G -= (np.max(np.linalg.eigvals(G).real) + 0.5) * np.eye(n)  # spectral abscissa -0.5
    elif kind == "nilpotent":
        G = np.triu(rng.standard_normal((n, n)), 1)
    elif kind == "singular":
        G = _similar(rng, np.diag(np.r_[0.0, -rng.uniform(0.1, 1.0, n - 1)]), 0.5)
    elif kind == "non-normal":  # Jordan-like: -I plus a large superdiagonal (triangular)
        G = -np.eye(n) + 10.0 * np.diag(np.ones(n - 1), 1) + np.triu(rng.standard_normal((n, n)), 2)
    elif kind == "oscillatory":  # the rotor: lightly damped pairs -0.4 +- 1000i, relative
        D = np.zeros((n, n))
        for i in range(0, n - 1, 2):
            w = rng.uniform(0.3, 1.0)
            D[i : i + 2, i : i + 2] = [[-0.0004 * w, w], [-w, -0.0004 * w]]
        if n % 2:
            D[-1, -1] = -rng.uniform(0.1, 1.0)
        G = _similar(rng, D, 0.3)
    else:
        raise ValueError(kind)
    return G / np.linalg.norm(G, 1) if np.any(G) else G


KINDS = ("random", "nilpotent", "singular", "non-normal", "oscillatory")


# ----------------------------------------------------------------------------- dense kernel
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", SIZES)
def test_dense_matches_augmented_expm(kernel: PhiKernel, kind: str, n: int) -> None:
    rng = np.random.default_rng(1000 * n + KINDS.index(kind))
    G = matrix(kind, n, rng)
    for norm in NORMS:
        Z = norm * G
        want = exact(Z, P)
        check(f"dense {kind}, ||Z|| = {norm:g}", kernel.dense(Z, P), want)
        WORST[f"(augmented expm itself, ||Z|| = {norm:g})"] = max(WORST[f"(augmented expm itself, ||Z|| = {norm:g})"], rel_error(reference(Z, P), want))


def test_dense_highest_order_and_zero(kernel: PhiKernel) -> None:
    rng = np.random.default_rng(7)
    for norm in (1e-3, 2.0, 50.0):
        Z = norm * matrix("random", 5, rng)
        check("dense p = PMAX", kernel.dense(Z, kernel.pmax), reference(Z, kernel.pmax))
    zero = kernel.dense(np.zeros((4, 4)), P)
    for k in range(P + 1):
        np.testing.assert_array_equal(zero[k], np.eye(4) / math.factorial(k))


@pytest.mark.parametrize("n", (1, 2, 3, 6, 14))
def test_table_of_scalings(kernel: PhiKernel, n: int) -> None:
    """Every c of the registry's tableaux (0, 1/2, 3/4, 1) and others, incl. a duplicate and c < 0."""
    cs = np.array([1.0, 0.5, 0.0, 0.75, 1 / 3, 2 / 3, 0.25, 0.5, 2.0**-12, -0.5])
    rng = np.random.default_rng(n)
    for kind in ("random", "oscillatory", "non-normal") if n > 1 else ("random",):
        for norm in (1e-6, 0.7, 40.0, 1e3):
            Z = norm * matrix(kind, n, rng)
            got = kernel.table(Z, P, cs)
            for ci, g in zip(cs, got, strict=True):
                check(f"table ({'closed form' if n <= 2 else 'dense'})", g, exact(ci * Z, P))


def test_registry_scalings_are_covered() -> None:
    """The c values the tableaux use, so the table test above is about them."""
    used = {c for m in EXPONENTIAL_METHODS for c in m.distinct_c}
    assert used <= {0.0, 0.5, 0.75, 1.0}
    assert max(m.phi_order for m in EXPONENTIAL_METHODS) == 4 <= P


def test_theta_table_is_the_truncation_bound(kernel: PhiKernel) -> None:
    assert kernel.degrees == (6, 9, 12, 16)
    for p in range(kernel.pmax + 1):
        for i, d in enumerate(kernel.degrees):
            assert kernel.theta[p, i] == pytest.approx(taylor_theta(d, p), rel=1e-12)


def test_relative_bound_premise(kernel: PhiKernel) -> None:
    """``min_{|z| = theta} |phi_k(z)| >= e^-theta / k!``, which makes the bound relative."""
    for p in range(kernel.pmax + 1):
        theta = max(taylor_theta(d, p) for d in (6, 9, 12, 16))
        z = theta * np.exp(2j * np.pi * np.linspace(0, 1, 2001))
        vals = np.abs(phi_scalar(z, p))
        for k in range(p + 1):
            assert vals[k].min() >= (1 - 1e-12) * math.exp(-theta) / math.factorial(k)  # = for k = 0


def test_invalid_arguments_are_reported(kernel: PhiKernel) -> None:
    Z = np.eye(3)
    Z[1, 2] = np.nan
    with pytest.raises(SolverError, match="code 2"):
        kernel.dense(Z, P)
    with pytest.raises(SolverError, match="code 1"):
        kernel.dense(np.eye(3), kernel.pmax + 1)
    with pytest.raises(SolverError, match="code 2"):
        kernel.pair(np.array([[np.inf, 0.0], [0.0, 1.0]]), P)


# ----------------------------------------------------------------------------- closed forms
def test_scalar_closed_form(kernel: PhiKernel) -> None:
    zs = np.concatenate([[0.0], np.logspace(-10, np.log10(700), 60), -np.logspace(-10, 3, 60), [1.999, 2.0, 2.001, -2.0]])
    for z in zs:
        want = phi_scalar(z, kernel.pmax)
        got = kernel.scalar(z, kernel.pmax)
        check("scalar", got[:, None, None], want[:, None, None])


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def pair_cases() -> list[tuple[str, np.ndarray]]:
    """2 x 2 matrices over the regimes of the closed form (sd_phi.c)."""
    rng = np.random.default_rng(3)
    T = np.array([[1.0, 0.7], [-0.2, 1.3]])
    Ti = np.linalg.inv(T)
    cases: list[tuple[str, np.ndarray]] = [("2x2 zero", np.zeros((2, 2)))]
    for mu in (0.0, 1e-8, -0.5, 1.9, -30.0, -300.0, -1000.0):
        for gap in (1e-14, 1e-10, 1e-6, 1e-2, 0.3, 3.0, 100.0):
            tag = "coalescing" if gap <= 1e-2 else "distinct"
            cases.append((f"2x2 real {tag}", T @ np.diag([mu + gap / 2, mu - gap / 2]) @ Ti))
            cases.append((f"2x2 complex {tag}", T @ np.array([[mu, gap / 2], [-gap / 2, mu]]) @ Ti))
            # Nearly defective: N = [[0, s], [+-g^2/(4 s), 0]] with ||N|| = s >> g for small g
            # (s grows with g so that distinct eigenvalues stay well conditioned).
            s = 1.0 + abs(mu) + gap
            for sign in (1.0, -1.0):
                J = np.array([[mu, s], [sign * (gap / 2) ** 2 / s, mu]])
                R = _rot(rng.uniform(0, np.pi))
                cases.append((f"2x2 near-Jordan {tag}", R @ J @ R.T))
        cases.append(("2x2 scalar multiple of I", mu * np.eye(2)))
        cases.append(("2x2 Jordan block", np.array([[mu, 1.0 + abs(mu)], [0.0, mu]])))
    for h_rho in (1e-2, 1.0, 10.0, 100.0, 1e3):  # the rotor pair -0.4 +- 1000i, scaled
        w = h_rho
        cases.append(("2x2 rotor pair", T @ np.array([[-0.4e-3 * w, w], [-w, -0.4e-3 * w]]) @ Ti))
    return cases


#: mp_reference's results by (Z's bytes and shape, p, minus_unit): the pair cases are shared by
#: two tests, and a 40-digit exponential costs seconds.
_MP_CACHE: dict[tuple, np.ndarray] = {}


def mp_reference(Z: np.ndarray, p: int, minus_unit: bool = False) -> np.ndarray:
    """The augmented-matrix exponential in 40-digit arithmetic (mpmath), rounded to double;
    with ``minus_unit``, ``phi_k(Z) - I/k!`` (subtracted before rounding)."""
    key = (np.ascontiguousarray(Z, dtype=float).tobytes(), Z.shape, p, minus_unit)
    if key not in _MP_CACHE:
        _MP_CACHE[key] = _mp_reference(Z, p, minus_unit)
    return _MP_CACHE[key].copy()


def _mp_reference(Z: np.ndarray, p: int, minus_unit: bool) -> np.ndarray:
    mp = pytest.importorskip("mpmath")
    n = Z.shape[0]
    with mp.workdps(40):
        M = mp.zeros((p + 1) * n)
        for i in range(n):
            for j in range(n):
                M[i, j] = mp.mpf(float(Z[i, j]))
        for k in range(p):
            for i in range(n):
                M[k * n + i, (k + 1) * n + i] = 1
        E = mp.expm(M)
        unit = [mp.mpf(1) / mp.factorial(k) if minus_unit else 0 for k in range(p + 1)]
        return np.array([[[float(E[i, k * n + j] - (unit[k] if i == j else 0)) for j in range(n)] for i in range(n)] for k in range(p + 1)])


def test_pair_closed_form(kernel: PhiKernel) -> None:
    """Against 40-digit arithmetic: near coalescing or defective eigenvalues the double
    precision references are off by up to 1e-11 (the closed form by < 1e-13)."""
    for regime, Z in pair_cases():
        check(regime, kernel.pair(Z, kernel.pmax), mp_reference(Z, kernel.pmax))


def test_dense_on_pairs(kernel: PhiKernel) -> None:
    """The dense kernel on the same 2 x 2 matrices. The nearly defective ones at
    ||Z|| ~ 600 (eigenvalues near -300, ||N|| = 301) cost the squaring phase accuracy:
    up to 6.6e-12 measured where the closed form has 3e-13, hence 1e-11 for them
    (sd_phi_table uses the closed form for n = 2)."""
    for regime, Z in pair_cases():
        tol = 1e-11 if "Jordan" in regime else RTOL
        check(f"dense on {regime}", kernel.dense(Z, kernel.pmax), mp_reference(Z, kernel.pmax), tol=tol)


# ----------------------------------------------------------------------------- coefficients
def _methods() -> list[Method]:
    return [*EXPONENTIAL_METHODS, etd2_c2(0.5), etd2_c2(1 / 3)]


def check_coefficients(regime: str, method: Method, hS: np.ndarray, got: np.ndarray, table: dict | None = None) -> None:
    """Entry-ordered ``got`` against ``method.coefficients(hS)``, entry by entry, with the
    phi table from :func:`exact` (``phi_functions`` where it is accurate enough).

    The error is relative to the entry's term scale ``sum_t |w_t| ||phi_{k_t}(c_t hS)||``:
    both sides sum the terms in double precision, and some entries cancel to O(||hS||)
    (e.g. HochOst4's a_54 and etd2_c2(1/2)'s b_1 vanish at hS = 0), where relative to the
    entry itself neither side is accurate to 1e-12 for small hS.
    """
    table = table or {c: exact(c * hS, method.phi_order) for c in method.distinct_c}
    want = pack_like(method, method.coefficients(hS, phis=table))
    for e, entry in enumerate(method_entries(method)):
        scale = sum(abs(t.weight) * np.linalg.norm(table[t.c][t.k], 1) for t in entry)
        err = np.linalg.norm(got[e] - want[e], 1) / scale if scale else np.linalg.norm(got[e] - want[e], 1)
        WORST[regime] = max(WORST[regime], err)
        assert err <= RTOL, f"{regime}: entry {e}: error {err:.2e} of the term scale"


def pack_like(method: Method, cf: Coefficients) -> np.ndarray:
    """:class:`Coefficients` in entry order (the inverse of ``unpack_coefficients``)."""
    ns = method.stage_count
    zero = np.zeros_like(cf.E_end)
    A = [cf.A[i][j] if j < i else zero for i in range(ns) for j in range(ns)]
    return np.array([*cf.E, cf.E_end, *A, *cf.B, *cf.D])


@pytest.mark.parametrize("method", _methods(), ids=lambda m: m.name)
def test_dense_coefficients_equal_method_coefficients(kernel: PhiKernel, method: Method) -> None:
    tab = pack_method(method)
    rng = np.random.default_rng(11)
    for n in (1, 2, 3, 5, 14):
        for kind in ("random", "oscillatory") if n > 1 else ("random",):
            for norm in (1e-6, 0.1, 5.0, 100.0):
                hS = norm * matrix(kind, n, rng)
                check_coefficients(f"coefficients dense ({method.name})", method, hS, kernel.coeffs_dense(tab, hS))


def test_classical_tableau_packs_to_constants(kernel: PhiKernel) -> None:
    rk4 = get_method("rk4")
    got = unpack_coefficients(rk4.stage_count, kernel.coeffs_dense(pack_method(rk4), np.zeros((3, 3))))
    want = rk4.coefficients(np.zeros((3, 3)))
    for g, w in zip(got.B, want.B, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-15, atol=0)
    for rg, rw in zip(got.A, want.A, strict=True):
        for g, w in zip(rg, rw, strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-15, atol=0)


def _lowrank_factors(n: int, r: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``V`` (n x r) and ``W`` with ``W^T V = I_r``."""
    V = rng.standard_normal((n, r))
    Vp = np.linalg.pinv(V)
    Wt = Vp + rng.standard_normal((r, n)) @ (np.eye(n) - V @ Vp)
    return V, Wt.T


def lowrank_cores() -> list[tuple[str, np.ndarray]]:
    cores = [(f"low rank r=1 ({z:g})", np.array([[z]])) for z in (0.0, 1e-9, -1e-3, 0.4, -7.0, -1e3)]
    # Well-conditioned 2 x 2 cores: the dense n x n references are not exact enough for
    # the nearly defective ones (those are covered by test_pair_closed_form).
    cores += [(f"low rank r=2 ({regime})", Z) for regime, Z in pair_cases()[::5] if "Jordan" not in regime]
    return cores


def test_lowrank_phi_equals_dense_phi(kernel: PhiKernel) -> None:
    """I/k! + V (c hL) phi_{k+1}(c hL) W^T = phi_k(c V hL W^T) for k <= 4 and odd c."""
    terms = [(0, 1.0), (1, 0.5), (3, 1 / 3), (4, 2 / 3)]  # (k, c) for the 4 entries of ns = 1
    tab = pack_entries(1, [phi(k, c) for k, c in terms])
    rng = np.random.default_rng(5)
    for regime, hL in lowrank_cores():
        V, W = _lowrank_factors(4, hL.shape[0], rng)
        hS = V @ hL @ W.T
        sigma, D = kernel.coeffs_lowrank(tab, hL)
        for e, (k, c) in enumerate(terms):
            got = sigma[e] * np.eye(4) + V @ D[e] @ W.T
            check(regime, got[None], mp_reference(c * hS, k)[k][None])


def _oscillator_core(r: int, scale: float, rng: np.random.Generator) -> np.ndarray:
    """An ``r x r`` core like a cluster of damped stiff modes: pairs ``-zeta w +- i w`` (and a
    real mode for odd ``r``) of moduli up to ``scale``, in a well-conditioned basis."""
    D = np.zeros((r, r))
    for k in range(0, r - 1, 2):
        w = scale * (0.7 + 0.3 * rng.random())
        D[k:k + 2, k:k + 2] = [[-0.05 * w, w], [-w, -0.05 * w]]
    if r % 2:
        D[-1, -1] = -scale * rng.random()
    return _similar(rng, D, 0.3)


@pytest.mark.parametrize("r", [3, 4, 8, 16])
def test_lowrank_phi_of_a_cluster_equals_dense_phi(kernel: PhiKernel, r: int) -> None:
    """Ranks above 2 (whole clusters of near-equal moduli, issue 22): ``sd_phi_coeffs_lowrank``
    lifted by ``V``, ``W`` equals the dense phi-functions of ``hS = V hL W^T``, to 1e-10 over
    ``||hL||`` from 0.1 to 300: against 40-digit references for r = 3 and 4, against the dense
    kernel (itself checked against them above) for r = 8 and 16."""
    terms = [(0, 1.0), (1, 0.5), (3, 1 / 3), (4, 2 / 3)]
    tab = pack_entries(1, [phi(k, c) for k, c in terms])
    rng = np.random.default_rng(40 + r)
    n = r + 3
    for scale in (0.1, 5.0, 300.0):
        hL = _oscillator_core(r, scale, rng)
        V, W = _lowrank_factors(n, r, rng)
        hS = V @ hL @ W.T
        sigma, D = kernel.coeffs_lowrank(tab, hL)
        dense = kernel.coeffs_dense(tab, hS) if r > 4 else None
        for e, (k, c) in enumerate(terms):
            got = sigma[e] * np.eye(n) + V @ D[e] @ W.T
            want = mp_reference(c * hS, k)[k] if dense is None else dense[e]
            check(f"low rank r={r} (||hL|| ~ {scale:g})", got[None], want[None], tol=1e-10)


@pytest.mark.parametrize("method", _methods(), ids=lambda m: m.name)
def test_lowrank_coefficients_equal_method_coefficients(kernel: PhiKernel, method: Method) -> None:
    tab = pack_method(method)
    rng = np.random.default_rng(6)
    for regime, hL in lowrank_cores():
        V, W = _lowrank_factors(7, hL.shape[0], rng)
        sigma, D = kernel.coeffs_lowrank(tab, hL)
        dense = np.array([s * np.eye(7) + V @ d @ W.T for s, d in zip(sigma, D, strict=True)])
        check_coefficients(f"coefficients low rank ({method.name})", method, V @ hL @ W.T, dense, lowrank_table(method, V, W, hL))


def lowrank_table(method: Method, V: np.ndarray, W: np.ndarray, hL: np.ndarray) -> dict:
    """``phi_k(c V hL W^T)`` from the 40-digit ``phi_k(c hL) - I/k!`` (the identity is checked
    against the dense phi by the test above; double-precision n x n references miss 1e-12)."""
    n, p = V.shape[0], method.phi_order
    table = {}
    for c in method.distinct_c:
        core = mp_reference(c * hL, p, minus_unit=True)
        table[c] = np.array([np.eye(n) / math.factorial(k) + V @ core[k] @ W.T for k in range(p + 1)])
    return table


# ----------------------------------------------------------------------------- packing
def test_packing_layout() -> None:
    m = get_method("hochost4")
    tab = pack_method(m)
    ns = m.stage_count
    assert tab.n_entry == (ns + 1) + ns * ns + ns + (ns + 1) == len(method_entries(m))
    assert tab.nerr == ns + 1
    # The last error weight (the FSAL stage) is -bhat_s = -3 phi_2 + 20 phi_3 - 48 phi_4 (SD_TAB_D).
    last = slice(tab.start[-2], tab.start[-1])
    assert sorted(zip(tab.k[last], tab.w[last])) == [(2, -3.0), (3, 20.0), (4, -48.0)]
    assert tab.pmax == 4 and list(tab.c) == [0.0, 0.5, 0.75, 1.0]
    # E_1 = phi_0(c_1 hS) is the single term (1, 0, 0.5).
    e1 = slice(tab.start[1], tab.start[2])
    assert list(tab.w[e1]) == [1.0] and list(tab.k[e1]) == [0] and tab.c[tab.ic[e1][0]] == 0.5
    # Entries above the diagonal of A are empty.
    a01 = ns + 1 + 0 * ns + 1
    assert tab.start[a01] == tab.start[a01 + 1]
    with pytest.raises(MethodError, match="entries"):
        pack_entries(2, [phi(1)])


def test_dense_coefficients_in_the_stepper_layout(kernel: PhiKernel) -> None:
    """The entries E, A, B, D of one block, in the order of a coefficient set (layout.baked_set:
    what sd_set_coefficients takes, and what the stepper computes for a block), equal the kernel's."""
    method = get_method("hochost4")
    rng = np.random.default_rng(8)
    S = 30.0 * matrix("oscillatory", 5, rng)
    h = 0.1
    baked = baked_set(method.stage_count, block_layout(S, [np.arange(5)]), method.coefficients(h * S))
    got = kernel.coeffs_dense(pack_method(method), h * S)
    assert baked.shape == (got.size,)
    np.testing.assert_allclose(got.ravel(), baked, rtol=0, atol=1e-12)
