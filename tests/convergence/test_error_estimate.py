"""The local error estimate of every method (``Method.embedded``, FSAL stage).

* Its order: on a smooth, mildly stiff problem the embedded solution ``x_{n+1} - est``
  has local error of order ``embedded_order + 1`` (fitted slope), and the estimate itself
  scales as ``h^estimate_order``.
* On the stiff parabolic problem of :mod:`convergence.test_orders` (``h ||S||`` from 3.6 to
  840), the exponential methods' estimate stays within a bounded factor of the true local
  error of one step: its weights are phi-functions of ``hS``.  The same weights taken at
  ``hS = 0`` (what a classical Runge-Kutta estimate of the stages would use) on the full
  right-hand side ``N_i + S X_i`` give estimates that are orders of magnitude off.
* Fixed-step runs: the estimate is extra output; the solution is bit-identical to a run
  without it, both backends.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest
from convergence.test_orders import fit_slope, parabolic_problem

from symdae import load
from symdae.errors import MethodError
from symdae.methods import Method, all_methods, get_method
from symdae.model.submodel import SubmodelBuilder
from symdae.model.system import System
from symdae.simulate import simulate

T0 = 0.3
#: Declared stiff part of the smooth problem: ||h S|| <= 0.25 on the steps used.
S_SMOOTH = np.array([[-2.0, 1.0], [-1.0, -2.0]])


def smooth_system() -> System:
    """``x' = S x + (sin(x2) + cos t, 0.5 x1^2 - x2^3 / 3)``: nonlinear, non-autonomous, mildly stiff."""
    t = ca.SX.sym("t")
    b = SubmodelBuilder("p", t=t)
    x1, x2 = b.state("x1", 0.4), b.state("x2", -0.3)
    b.der("x1", S_SMOOTH[0, 0] * x1 + S_SMOOTH[0, 1] * x2 + ca.sin(x2) + ca.cos(t))
    b.der("x2", S_SMOOTH[1, 0] * x1 + S_SMOOTH[1, 1] * x2 + 0.5 * x1**2 - x2**3 / 3)
    b.stiff_part(S_SMOOTH)
    return System.couple("smooth", [b.build()], {})


def one_step(system: System, method: Method, h: float, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(x_1, estimate)`` of one step of size h from ``(T0, x0)`` (reference backend)."""
    sol = simulate(system, method=method, step=h, until=T0 + h, t0=T0, x0=x0, backend="python", split="declared")
    return sol.x[-1], np.array([sol.stats.local_error_max[n] for n in system.x_names])


def exact_smooth(system: System, h: float, x0: np.ndarray) -> np.ndarray:
    return simulate(system, method="heerk4", step=h / 64, until=T0 + h, t0=T0, x0=x0, backend="python", split="declared").x[-1]


@pytest.mark.parametrize("method", all_methods(), ids=lambda m: m.name)
def test_embedded_solution_and_estimate_orders(method: Method) -> None:
    """The estimate of one step scales as h^estimate_order (and the method's own local error as
    h^(order + 1), a check that the problem is in the asymptotic range)."""
    system = smooth_system()
    x0 = system.x0
    hs = 2.0 ** -np.arange(3, 7)
    err, est = [], []
    for h in hs:
        x1, e = one_step(system, method, h, x0)
        err.append(np.max(np.abs(x1 - exact_smooth(system, h, x0))))
        est.append(np.max(e))
    assert abs(fit_slope(hs, np.array(err)) - (method.order + 1)) < 0.35
    slope_est = fit_slope(hs, np.array(est))
    assert abs(slope_est - method.estimate_order) < 0.35, f"{method.name}: estimate slope {slope_est:.2f}, expected {method.estimate_order}"


def test_embedded_order_is_exact() -> None:
    """Each embedded solution satisfies the order conditions up to ``embedded_order`` (checked
    when the method is built) and violates one of the next order: the classical rooted-tree
    conditions at hS = 0, evaluated here independently of the library's own check."""
    trees = {
        1: [lambda A, b, c: b.sum() - 1],
        2: [lambda A, b, c: b @ c - 1 / 2],
        3: [lambda A, b, c: b @ c**2 - 1 / 3, lambda A, b, c: b @ A @ c - 1 / 6],
        4: [lambda A, b, c: b @ c**3 - 1 / 4, lambda A, b, c: (b * c) @ A @ c - 1 / 8,
            lambda A, b, c: b @ A @ c**2 - 1 / 12, lambda A, b, c: b @ A @ A @ c - 1 / 24],
    }
    for method in all_methods():
        fm = method.fsal_method()
        coef = fm.scalar_coefficients(np.zeros(()))
        s = fm.stage_count
        A = np.zeros((s, s))
        for i, row in enumerate(coef.A):
            A[i, :i] = [float(np.real(v)) for v in row]
        b = np.array([float(np.real(v)) for v in coef.B])
        c = np.array(fm.c)
        for order in range(1, method.embedded_order + 1):
            assert all(abs(cond(A, b, c)) < 1e-12 for cond in trees[order]), f"{method.name}: order {order} fails"
        nxt = method.embedded_order + 1
        assert any(abs(cond(A, b, c)) > 1e-6 for cond in trees[nxt]), f"{method.name}: the embedded solution is of order {nxt}"


EXPONENTIAL = [m for m in all_methods() if m.exponential]


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
def test_exponential_estimate_tracks_the_stiff_local_error(method: Method) -> None:
    """Parabolic problem, N = 40 (||S|| = 6724): for h = 2^-3 .. 2^-8 (h ||S|| = 840 .. 26) the
    estimate of one step from the exact solution is within [0.3, 1000] of the true local error
    and falls with the true error's slope to within 0.6 (measured ratios: heerk1 1.0,
    heerk2 0.6, heerk3 11-17, heerk4 1.4-5.6, etdrk4 2.8-5)."""
    P = parabolic_problem(40)
    x0 = P.exact(np.array([T0]))[0]
    hs = 2.0 ** -np.arange(3, 9)
    true, est = [], []
    for h in hs:
        x1, e = one_step(P.system, method, h, x0)
        true.append(np.max(np.abs(x1 - P.exact(np.array([T0 + h]))[0])))
        est.append(np.max(e))
    ratio = np.array(est) / np.array(true)
    assert np.all(ratio > 0.3) and np.all(ratio < 1000), f"{method.name}: estimate / true = {ratio}"
    assert abs(fit_slope(hs, np.array(est)) - fit_slope(hs, np.array(true))) < 0.6


def test_classical_weights_fail_on_the_stiff_problem() -> None:
    """The contrast: the same stages, but the error weights taken at hS = 0 and applied to the
    full right-hand side ``F_i = N_i + S X_i`` (a classical estimate of these stages), over-
    estimate the true local error of heerk4 by two orders of magnitude at h ||S|| = 420."""
    P = parabolic_problem(40)
    m = get_method("heerk4")
    x0 = P.exact(np.array([T0]))[0]
    h = 2.0**-4
    # Stages of one step, by the scheme of symdae.methods.tableau (no algebraic part here).
    L = P.system.S_declared
    cf = m.coefficients(h * L)
    f = lambda t, x: np.asarray(P.system.f(t, x, np.zeros(0))).ravel()  # noqa: E731
    N, X = [], []
    for i, ci in enumerate(m.c):
        Xi = cf.E[i] @ x0 + h * sum((cf.A[i][j] @ N[j] for j in range(i)), np.zeros_like(x0))
        X.append(Xi)
        N.append(f(T0 + ci * h, Xi) - L @ Xi)
    x1 = cf.E_end @ x0 + h * sum(cf.B[i] @ N[i] for i in range(m.stage_count))
    X.append(x1)
    N.append(f(T0 + h, x1) - L @ x1)
    true = np.max(np.abs(x1 - P.exact(np.array([T0 + h]))[0]))
    exp_est = np.max(np.abs(h * sum(cf.D[i] @ N[i] for i in range(m.stage_count + 1))))
    d0 = m.scalar_coefficients(np.zeros(())).D
    classical = np.max(np.abs(h * sum(float(np.real(d0[i])) * (N[i] + L @ X[i]) for i in range(m.stage_count + 1))))
    assert 0.3 < exp_est / true < 30
    assert classical / true > 100  # measured: 280 (the exponential estimate: within 30, measured 3.3)


@pytest.mark.parametrize("backend", ["compiled", "python"])
@pytest.mark.parametrize("name", ["heerk4", "herk2", "heerk1"])
def test_fixed_step_estimate_is_extra_output_only(backend: str, name: str) -> None:
    """The solution with the estimate equals the run without one (a copy of the method with no
    embedded solution): bit for bit where the estimate needs no higher phi-function than the
    method, else to round-off (heerk4's estimate needs phi_4, which changes the rounding of the
    coefficients); it costs the estimate's own stages per step and one more f evaluation (the
    last FSAL stage)."""
    system = load("models/rotor.toml")
    m = get_method(name)
    bare = dataclasses.replace(m, embedded=(), embedded_order=0)
    T = 0.3 if backend == "compiled" else 0.02
    a = simulate(system, method=m, step=1e-3, until=T, split="declared", backend=backend)
    b = simulate(system, method=bare, step=1e-3, until=T, split="declared", backend=backend)
    if bare.phi_order == m.phi_order:
        assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    else:
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12 * np.max(np.abs(b.x)))
    extra = (m.stage_count - m.solution_stages) * a.stats.steps
    assert a.stats.f_evaluations == b.stats.f_evaluations + 1 + extra
    assert b.stats.error_estimate == {} and all(v > 0 for v in a.stats.error_estimate.values())


def test_a_fixed_step_run_without_the_estimate_runs_the_bare_method() -> None:
    """``estimate=False``: the method without its embedded solution (heerk4: its estimate stage
    skipped, five f evaluations per step), no indicator; adaptive runs need the estimate."""
    system = load("models/rotor.toml")
    m = get_method("heerk4")
    a = simulate(system, method=m, step=1e-3, until=0.05, split="declared", estimate=False)
    b = simulate(system, method=m.without_estimate, step=1e-3, until=0.05, split="declared")
    assert np.array_equal(a.x, b.x) and np.array_equal(a.y, b.y)
    assert a.stats.f_evaluations == m.solution_stages * a.stats.steps and a.stats.error_estimate == {}
    with pytest.raises(MethodError, match="driven by the error estimate"):
        simulate(system, method=m, rtol=1e-6, until=0.05, estimate=False)
