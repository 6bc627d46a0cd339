"""Splits that follow the solution keep the method's order, and both backends agree.

Each step with a state-following split is an exponential RK step with a constant ``S_n``
and ``fbar = F - S_n x``, so it is consistent of the method's order whatever ``S_n`` is
(Hochbruck, Ostermann & Schweitzer 2009 for ``S_n = J(x_n)``).  Shown here on

* the nonlinear index-1 DAE of :mod:`test_orders` (closed-form solution; ``relinearised``,
  every exponential method) and its coupled linear ODE, whose spectrum has a gap (a fast
  pair -20 +- 10i over a slow one: ``dominant`` of rank 2);
* the rotor at Ks = 3e4 against the committed DOP853 reference (``dominant``, the default
  kind of the analysis, and ``relinearised``), compiled backend.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from convergence.test_orders import H_EXP, dae_problem, fit_slope, linear_problem
from symdae.splits import SplitKind, make_split
from symdae.splits.tracking import dominant_rank
from symdae.errors import SplitError
from symdae.methods import all_methods
from symdae.model.loader import load
from symdae.simulate import simulate

ROOT = Path(__file__).resolve().parents[2]
ROTOR = ROOT / "models" / "rotor.toml"
REFERENCE = ROOT / "tests" / "regression" / "data" / "rotor_reference_ks3e4.csv"
EXPONENTIAL = [m for m in all_methods() if m.exponential]


def _error(problem, split_name: str, method, h: float, backend: str, **options: object) -> float:  # noqa: ANN001
    split = make_split(problem.system, split_name, **options)
    sol = simulate(problem.system, method=method, step=h, until=1.0, split=split, backend=backend)
    ex = problem.exact(sol.t)
    return float(np.max(np.abs(sol.x - ex)) / np.max(np.abs(ex)))


@pytest.mark.parametrize("method", EXPONENTIAL, ids=lambda m: m.name)
def test_relinearised_keeps_the_order_on_the_index1_dae(method) -> None:  # noqa: ANN001
    problem = dae_problem()
    errs = np.array([_error(problem, "relinearised", method, h, "python") for h in H_EXP])
    assert abs(fit_slope(H_EXP, errs) - method.order) <= 0.3, errs


@pytest.mark.parametrize("make,split,options", [(dae_problem, "relinearised", {"update_every": 3}),
                                                (linear_problem, "dominant", {}), (linear_problem, "dominant", {"update_every": 2})])
def test_heerk4_order_compiled(make, split: str, options: dict) -> None:  # noqa: ANN001
    m = next(m for m in EXPONENTIAL if m.name == "hochost4")
    problem = make()
    errs = np.array([_error(problem, split, m, h, "compiled", **options) for h in H_EXP])
    assert abs(fit_slope(H_EXP, errs) - 4.0) <= 0.3, errs


def _rotor_error(split: str, h: float, **options: object) -> float:
    ref = np.loadtxt(REFERENCE, delimiter=",", skiprows=1)
    s = load(ROTOR)
    sp = make_split(s, split, **options)
    sol = simulate(s, method="heerk4", step=h, until=2.0, split=sp, every=max(1, round(0.01 / h)))
    cols = [s.x_index[f"blades.phi{i}"] for i in range(1, 5)]
    ref = ref[: len(sol.t)]
    np.testing.assert_allclose(sol.t, ref[:, 0], atol=1e-12)
    err = sol.x[:, cols] - ref[:, 1:]
    return float(np.sqrt(np.sum(err**2) / np.sum(ref[:, 1:] ** 2)))


@pytest.mark.parametrize("split,options", [("dominant", {}), ("dominant", {"update_every": 4}), ("relinearised", {"update_every": 5})])
def test_rotor_order_with_tracking_splits(split: str, options: dict) -> None:
    hs = np.array([1e-2, 5e-3, 2.5e-3])
    errs = np.array([_rotor_error(split, h, **options) for h in hs])
    slope = fit_slope(hs, errs)
    assert slope > 3.6, (errs, slope)


@pytest.mark.parametrize("split,options", [("dominant", {}), ("dominant", {"update_every": 3}), ("relinearised", {}),
                                           ("relinearised", {"update_every": 4})])
@pytest.mark.parametrize("Ks", [3e4, 3e8])
def test_backends_agree(split: str, options: dict, Ks: float) -> None:
    s = load(ROTOR, Ks=Ks)
    sp = make_split(s, split, **options)
    a = simulate(s, method="heerk4", step=1e-2, until=0.5, split=sp, backend="compiled")
    b = simulate(s, method="heerk4", step=1e-2, until=0.5, split=sp, backend="python")
    scale = np.max(np.abs(b.x), axis=0)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-10 * float(np.max(scale)))
    # The shortened last step continues the tracking (one more update at its start).
    c = simulate(s, method="heerk4", step=1.5e-2, until=0.5, split=sp, backend="compiled")
    d = simulate(s, method="heerk4", step=1.5e-2, until=0.5, split=sp, backend="python")
    assert c.t[-1] == 0.5
    np.testing.assert_allclose(c.x, d.x, rtol=0, atol=1e-10 * float(np.max(scale)))


def test_dominant_split_of_the_rotor() -> None:
    """The rotor's stiffness is one complex pair: rank 2, and S captures it."""
    s = load(ROTOR, Ks=3e6)
    sp = make_split(s, "dominant")
    assert sp.kind is SplitKind.DOMINANT and sp.tracking.rank == 2
    assert np.linalg.matrix_rank(sp.S) == 2
    eig = np.sort(np.abs(np.linalg.eigvals(sp.S)))[::-1]
    assert eig[0] == pytest.approx(1021.24, rel=1e-4) and eig[2] < 1e-8 * eig[0]


def test_dominant_rank_needs_a_gap() -> None:
    with pytest.raises(SplitError, match="no dominant part.*relinearised"):
        dominant_rank(np.diag([-3.0, -2.0, -1.0]))
    assert dominant_rank(np.diag([-300.0, -2.0, -1.0])) == 1
    assert dominant_rank(np.array([[0.0, 100.0, 0.0], [-100.0, 0.0, 0.0], [0.0, 0.0, -1.0]])) == 2


def test_bad_tracking_options() -> None:
    s = load(ROTOR)
    with pytest.raises(SplitError, match="update_every must be a positive integer"):
        make_split(s, "dominant", update_every=0)
    with pytest.raises(SplitError, match="largest supported rank"):
        make_split(s, "dominant", rank=17)  # RANK_MAX = 16


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_split_update_failure_is_reported(backend: str) -> None:
    """``x2`` turns negative at t = 0.5, where d sqrt(x2)/dx2 is not finite: the update of the
    relinearised split at the start of step 5 fails, as a SolverError of kind ``split`` (the
    one-stage exponential Euler never evaluates f there before)."""
    import casadi as ca

    from symdae.errors import SolverError
    from symdae.model.submodel import SubmodelBuilder
    from symdae.model.system import System

    t = ca.SX.sym("t")
    b = SubmodelBuilder("m", t=t)
    x1 = b.state("x1", 1.0)
    x2 = b.state("x2", 0.45)
    b.der("x1", -x1 + 1e-9 * ca.sqrt(x2))
    b.der("x2", -1.0 + 0 * x2)
    system = System.couple("sqrt_edge", [b.build()], {})
    with pytest.raises(SolverError, match="could not be updated") as exc:
        simulate(system, method="heerk1", step=0.125, until=1.0, split=make_split(system, "relinearised"), backend=backend)
    assert exc.value.info.kind == "split" and exc.value.info.step == 5 and exc.value.info.time == 0.5
