"""The rotor model in its two forms (thesis Appendix C) against each other and the thesis.

* models/rotor.toml            - coupled index-1 DAE form (blades + mast), Appendix C.3
* models/rotor_monolithic.toml - monolithic ODE, Appendix C.2 with Remark C.2.12
* tests/regression/rotor_numpy.py - independent NumPy implementation of both forms

Checks: (a) the DAE form's reduced rhs S x + f(t, x, G(t, x)) equals the monolithic rhs
(states mapped by name); (b) the TOML forms equal the NumPy forms; (c) the largest
eigenvalue moduli of the monolithic linearisation at (t0, x0) reproduce Table 3.4.7;
(d) the 7th column of -M_mon^-1 K_mon / ws^2 is ~(0, 0, 705, 705, 705, 705, -680).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"

_spec = importlib.util.spec_from_file_location("rotor_numpy", Path(__file__).with_name("rotor_numpy.py"))
rn = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rn)  # type: ignore[union-attr]

loader = pytest.importorskip("symdae.model.loader")
from symdae.structure import reduced_jacobian, reduced_rhs, solve_outputs  # noqa: E402

KS_VALUES = (3.0e4, 3.0e5, 3.0e6)
#: Table 3.4.7 (largest eigenvalue moduli of the monolithic system at t = 0); 3e8 measured.
TABLE_347 = {3.0e4: 114.0, 3.0e5: 326.0, 3.0e6: 1021.0, 3.0e8: 10199.0}
#: Section 3.4: omega_s for the three Ks.
OMEGA_S = {3.0e4: 3.91, 3.0e5: 12.35, 3.0e6: 39.06}


def _load(name: str, **overrides: float):
    return loader.load(MODELS / name, **overrides)


def _local(names) -> list[str]:
    return [n.split(".", 1)[1] for n in names]


def _random_points(n: int = 20, seed: int = 1234):
    rng = np.random.default_rng(seed)
    scale = dict(xF=0.05, yF=0.05, phi1=0.05, phi2=0.05, phi3=0.05, phi4=0.05, phiRH_s=0.5,
                 vxF=0.3, vyF=0.3, omega1=0.5, omega2=0.5, omega3=0.5, omega4=0.5, omegaRH_s=1.0)
    for _ in range(n):
        t = rng.uniform(0.0, 10.0)
        x = {k: s * rng.standard_normal() for k, s in scale.items()}
        yield t, x


#: Newton tolerance for y = g(t, x, y) of the DAE form.  The rotor's loop is physically
#: ill-conditioned (cond(I - dg/dy) ~ 4e3: 1 - 4 rsb (1 + ra^2) = 1.5e-3), so Newton
#: stagnates at ~cond * eps * |y| ~ 1e-12 |y|, above the loader's default tol = 1e-13.
NEWTON_TOL = 1e-11


def _dae_reduced_rhs(system, t: float, x: np.ndarray) -> np.ndarray:
    """S x + f(t, x, G(t, x)) with a Newton tolerance suited to the conditioning."""
    return system.rhs(t, x, solve_outputs(system, t, x, tol=NEWTON_TOL))


def _vec(names, values: dict[str, float]) -> np.ndarray:
    return np.array([values[n] for n in _local(names)])


def _assert_rel(actual: np.ndarray, desired: np.ndarray, rtol: float = 1e-9) -> None:
    scale = max(np.max(np.abs(desired)), 1e-300)
    err = np.max(np.abs(actual - desired)) / scale
    assert err < rtol, f"relative deviation {err:.3e} >= {rtol:g}\n actual={actual}\n desired={desired}"


def test_names_map_between_forms():
    dae, mono = _load("rotor.toml"), _load("rotor_monolithic.toml")
    assert sorted(_local(dae.x_names)) == sorted(_local(mono.x_names))
    assert _local(mono.x_names) == list(rn.MONO_NAMES)
    assert _local(dae.x_names) == list(rn.DAE_NAMES)
    for s in (dae, mono):
        assert s.t0 == 0.0
    x0_dae = dict(zip(_local(dae.x_names), dae.x0))
    x0_mono = dict(zip(_local(mono.x_names), mono.x0))
    assert x0_dae == x0_mono
    assert x0_mono["phi1"] == 0.01 and sum(abs(v) for v in x0_mono.values()) == 0.01


@pytest.mark.parametrize("Ks", KS_VALUES)
def test_dae_reduced_rhs_equals_monolithic_rhs(Ks):
    """(a) S x + f(t, x, G(t, x)) of rotor.toml == f_mon of rotor_monolithic.toml."""
    dae, mono = _load("rotor.toml", Ks=Ks), _load("rotor_monolithic.toml", Ks=Ks)
    for t, xd in _random_points():
        f_dae = dict(zip(_local(dae.x_names), _dae_reduced_rhs(dae, t, _vec(dae.x_names, xd))))
        f_mono = reduced_rhs(mono, t, _vec(mono.x_names, xd))
        _assert_rel(_vec(mono.x_names, f_dae), f_mono)


@pytest.mark.parametrize("Ks", KS_VALUES)
def test_reduced_rhs_default_newton_converges(Ks):
    """sys.reduced_rhs with the loader's default Newton settings at the random points."""
    dae = _load("rotor.toml", Ks=Ks)
    for t, xd in _random_points():
        x = _vec(dae.x_names, xd)
        _assert_rel(reduced_rhs(dae, t, x), _dae_reduced_rhs(dae, t, x))


@pytest.mark.parametrize("Ks", KS_VALUES)
def test_toml_forms_equal_numpy(Ks):
    """(b) Both TOML forms against the independent NumPy implementation."""
    dae, mono = _load("rotor.toml", Ks=Ks), _load("rotor_monolithic.toml", Ks=Ks)
    for t, xd in _random_points(seed=99):
        xm = _vec(mono.x_names, xd)
        _assert_rel(reduced_rhs(mono, t, xm), rn.monolithic_rhs(t, xm, Ks=Ks))
        xdae = _vec(dae.x_names, xd)
        _assert_rel(_dae_reduced_rhs(dae, t, xdae), rn.dae_reduced_rhs(t, xdae, Ks=Ks))
        # consistent outputs G(t, x) (domega1..4, phiRH, omegaRH, alphaRH)
        y = dict(zip(_local(dae.y_names), solve_outputs(dae, t, xdae, tol=NEWTON_TOL)))
        y_np = rn.dae_outputs(t, xdae, Ks=Ks)
        names = ["domega1", "domega2", "domega3", "domega4", "phiRH", "omegaRH", "alphaRH"]
        _assert_rel(np.array([y[n] for n in names]), y_np)


def test_numpy_forms_agree_and_explicit_g1():
    """The NumPy DAE form equals the NumPy monolithic form; (C.3.5) reproduces solve()."""
    for Ks in (3.0e4, 3.0e8):
        for t, xd in _random_points(seed=7):
            xm = np.array([xd[n] for n in rn.MONO_NAMES])
            f_dae = rn.dae_reduced_rhs(t, rn.mono_to_dae(xm), Ks=Ks)
            _assert_rel(rn.dae_to_mono(f_dae), rn.monolithic_rhs(t, xm, Ks=Ks), rtol=1e-10)
            xdae = rn.mono_to_dae(xm)
            y = rn.dae_outputs(t, xdae, Ks=Ks)
            _assert_rel(rn.blades_g_explicit(t, xdae[:12], y[4:], Ks=Ks), y[:4], rtol=1e-12)


@pytest.mark.parametrize("Ks", KS_VALUES)
def test_omega_s(Ks):
    assert rn.constants(Ks)["ws"] == pytest.approx(OMEGA_S[Ks], abs=0.006)


def _linearised_moduli(system) -> np.ndarray:
    try:
        from symdae.structure import linearised_eigenvalues
    except ImportError:  # pragma: no cover - fall back to finite differences
        J = rn.jacobian_fd(lambda x: reduced_rhs(system, system.t0, x), system.x0)
        return np.sort(np.abs(np.linalg.eigvals(J)))[::-1]
    return np.sort(np.abs(linearised_eigenvalues(system)))[::-1]


@pytest.mark.parametrize("Ks", sorted(TABLE_347))
def test_table_347_largest_eigenvalues(Ks):
    """(c) Largest eigenvalue moduli of the monolithic linearisation at (t0, x0)."""
    expected = TABLE_347[Ks]
    mono = _load("rotor_monolithic.toml", Ks=Ks)
    lam = _linearised_moduli(mono)
    assert lam[0] == pytest.approx(expected, rel=0.01)
    assert lam[1] == pytest.approx(expected, rel=0.01)  # complex pair +-i*expected
    # the DAE form's reduced linearisation has the same spectrum
    dae = _load("rotor.toml", Ks=Ks)
    assert _linearised_moduli(dae)[0] == pytest.approx(lam[0], rel=1e-6)
    # and so has the NumPy monolithic rhs (finite differences)
    J = rn.jacobian_fd(lambda x: rn.monolithic_rhs(0.0, x, Ks=Ks), rn.initial_state_mono())
    assert np.max(np.abs(np.linalg.eigvals(J))) == pytest.approx(lam[0], rel=1e-5)


def test_frequencies_in_hz_times_2pi_do_not_reproduce_table_347():
    """The units decision: omega_b = 1.5 verbatim gives 114; 2*pi*1.5 would give ~268."""
    mono = _load("rotor_monolithic.toml", Ks=3.0e4, wb=2 * np.pi * 1.5, wx=2 * np.pi * 3, wy=2 * np.pi * 3)
    assert _linearised_moduli(mono)[0] > 1.5 * TABLE_347[3.0e4]


@pytest.mark.parametrize("Ks", KS_VALUES)
def test_column_trick_348(Ks):
    """(d) 7th column of -M_mon^-1 K_mon at (t0, x0), divided by ws^2."""
    M, G, K, F = rn.monolithic_matrices(0.0, rn.initial_state_mono(), Ks=Ks)
    col = -np.linalg.solve(M, K)[:, 6] / rn.constants(Ks)["ws"] ** 2
    np.testing.assert_allclose(col, [0, 0, 705, 705, 705, 705, -680], rtol=0.005, atol=0.25)
    # The same column from the TOML model's Jacobian (d acc / d phiRH_s); the extra terms
    # from the angle dependence of M_mon, F_mon are O(1) and vanish after dividing by ws^2
    # for a stiff mast.
    if Ks >= 3.0e6:
        mono = _load("rotor_monolithic.toml", Ks=Ks)
        J = reduced_jacobian(mono, mono.t0, mono.x0)
        i = list(mono.x_names).index("rotor.phiRH_s")
        np.testing.assert_allclose(J[7:, i] / rn.constants(Ks)["ws"] ** 2, col, rtol=0.01, atol=0.5)


def test_water_tanks_against_analytic_solution():
    """models/water_tanks.toml: (B.4) reduced to (B.2); derivative of (B.3)."""
    s = _load("water_tanks.toml")
    alpha, beta = 0.5, 0.3
    assert list(s.x_names) == ["tank1.x", "tank2.x"]
    np.testing.assert_allclose(s.x0, [1.0, 0.5])
    for x1, x2 in [(1.0, 0.5), (0.3, 2.0), (-1.0, 0.0)]:
        f = reduced_rhs(s, 0.0, np.array([x1, x2]))
        np.testing.assert_allclose(f, [(beta * alpha - alpha) * x1, (alpha - beta * alpha) * x1], rtol=1e-12)
    s2 = _load("water_tanks.toml", alpha=0.2, beta=0.9)
    np.testing.assert_allclose(reduced_rhs(s2, 0.0, s2.x0), [(0.18 - 0.2) * 1.0, (0.2 - 0.18) * 1.0], rtol=1e-12)
