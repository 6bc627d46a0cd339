"""Adaptive steps (``simulate(..., rtol=)``, ``sd_evolve``): tolerance proportionality,
the two backends taking the same steps, the output grid, step-size underflow and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symdae import load
from symdae.cli import main
from symdae.errors import FailureKind, MethodError, SolverError
from symdae.model.submodel import SubmodelBuilder
from symdae.model.system import System
from symdae.runtime.plan import RunOptions
from symdae.simulate import simulate

ROOT = Path(__file__).resolve().parents[2]
RTOLS = (1e-3, 1e-5, 1e-7, 1e-9)


def _rel_max_error(x: np.ndarray, exact: np.ndarray) -> float:
    """Largest error of each state over the grid, relative to the state's largest magnitude; max over states."""
    return max(float(np.max(np.abs(x[:, i] - exact[:, i])) / np.max(np.abs(exact[:, i]))) for i in range(exact.shape[1]))


def _proportional(errors: list[float]) -> None:
    """The error falls by at least 10x for every 100x tighter tolerance."""
    for a, b in zip(errors, errors[1:], strict=False):
        assert a / b >= 10.0, f"errors {errors}: {a:.2e} -> {b:.2e} is less than a factor 10"


def test_tolerance_proportionality_water_tanks() -> None:
    system = load(ROOT / "models/water_tanks.toml")
    errors = []
    for rtol in RTOLS:
        sol = simulate(system, method="heerk4", rtol=rtol, until=10.0, split="declared")
        exact = np.column_stack([np.exp(-0.35 * sol.t), 1.5 - np.exp(-0.35 * sol.t)])
        errors.append(_rel_max_error(sol.x, exact))
    _proportional(errors)


@pytest.mark.parametrize("split", ["relinearised", "dominant"])
def test_tolerance_proportionality_robertson(split: str) -> None:
    """Robertson at t = 40 against the reference of tests/data/robertson_reference.json."""
    ref = json.loads((ROOT / "tests/data/robertson_reference.json").read_text())
    system = load(ROOT / "models/robertson.toml")
    errors = []
    for rtol in RTOLS:
        sol = simulate(system, method="heerk4", rtol=rtol, atol=1e-6 * rtol, until=40.0, split=split)
        got = (sol["kinetics.y1"][-1], sol["kinetics.y2"][-1], sol["balance.y3"][-1])
        errors.append(max(abs(g - ref[k]) / ref[k] for g, k in zip(got, ("y1", "y2", "y3"), strict=True)))
    _proportional(errors)
    assert errors[-1] < 1e-7


def test_tolerance_proportionality_rotor_and_heat() -> None:
    """Rotor (T = 1) and heat rod (n = 20, T = 2) against fine fixed-step runs on the same grid."""
    cases = [(load(ROOT / "models/rotor.toml"), 1.0, 2.5e-5), (load(ROOT / "models/heat.py", n=20), 2.0, 1e-4)]
    for system, T, h_ref in cases:
        errors = []
        for rtol in RTOLS:
            sol = simulate(system, method="heerk4", rtol=rtol, until=T, split="declared", output_step=0.05)
            ref = simulate(system, method="heerk4", step=h_ref, until=T, split="declared", every=round(0.05 / h_ref))
            assert np.allclose(ref.t, sol.t, rtol=0, atol=1e-12)
            errors.append(_rel_max_error(sol.x, ref.x))
        _proportional(errors[:-1] if system.name == "rotor" else errors)  # rotor at 1e-9 meets its reference's error


@pytest.mark.parametrize("split", ["declared", "dominant", "relinearised"])
def test_backends_take_the_same_steps(split: str) -> None:
    """Same controller, same lattice, same output grid: the accepted steps are identical and the
    solutions agree to round-off (the backends' phi-functions differ in the last digits)."""
    system = load(ROOT / "models/rotor.toml")
    kw = dict(rtol=1e-6, until=0.1, split=split, output_step=0.01)
    c = simulate(system, method="heerk4", backend="compiled", **kw)
    p = simulate(system, method="heerk4", backend="python", **kw)
    assert c.stats.steps == p.stats.steps and c.stats.rejected_steps == p.stats.rejected_steps
    np.testing.assert_allclose(c.step_h, p.step_h, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(c.t, p.t)
    np.testing.assert_allclose(c.x, p.x, rtol=1e-9, atol=1e-12)


def test_backends_take_the_same_steps_with_dense_blocks() -> None:
    """The heat rod's declared S is one dense block: the C stepper computes its coefficients for
    every new step with its own phi kernel (and caches them), the reference with SciPy."""
    system = load(ROOT / "models/heat.py", n=12)
    kw = dict(rtol=1e-7, until=1.0, split="declared")
    c = simulate(system, method="heerk3", backend="compiled", **kw)
    p = simulate(system, method="heerk3", backend="python", **kw)
    assert c.stats.steps == p.stats.steps > 10
    np.testing.assert_allclose(c.step_h, p.step_h, rtol=1e-12, atol=0)
    np.testing.assert_allclose(c.x, p.x, rtol=1e-9, atol=1e-12)


def test_output_grid_is_hit_exactly() -> None:
    system = load(ROOT / "models/water_tanks.toml")
    sol = simulate(system, method="heerk4", rtol=1e-6, until=1.05, split="declared", output_step=0.1)
    want = np.append(0.1 * np.arange(0, 11), 1.05)
    assert sol.t.shape == want.shape and sol.t[-1] == 1.05
    np.testing.assert_allclose(sol.t, want, rtol=0, atol=1e-15)
    assert set(np.round(sol.t[1:-1] / 0.1, 9)) <= set(np.arange(1, 11).astype(float))
    # Dense output: the grid does not end the steps (tests/runtime/test_dense_output.py); the run's end does.
    assert sol.step_t[-1] == 1.05


def test_every_accepted_step_is_stored_without_a_grid() -> None:
    system = load(ROOT / "models/water_tanks.toml")
    sol = simulate(system, method="herk4", rtol=1e-5, until=3.0)
    np.testing.assert_array_equal(sol.t[1:], sol.step_t)
    assert sol.t[-1] == 3.0 and sol.stats.steps == len(sol.step_h)
    np.testing.assert_allclose(np.cumsum(sol.step_h), sol.step_t, rtol=0, atol=1e-12)
    assert sol.stats.h_min == sol.step_h.min() and sol.stats.h_max_used == sol.step_h.max()


def blowup_system() -> System:
    """``x' = x^2``, ``x(0) = 1``: the solution 1 / (1 - t) blows up at t = 1."""
    t = ca.SX.sym("t")
    b = SubmodelBuilder("b", t=t)
    x = b.state("x", 1.0)
    b.der("x", x**2)
    return System.couple("blowup", [b.build()], {})


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_step_size_underflow_is_a_solver_error(backend: str) -> None:
    with pytest.raises(SolverError, match="step size underflowed") as info:
        simulate(blowup_system(), method="herk4", rtol=1e-6, until=2.0, backend=backend)
    assert info.value.info.kind == FailureKind.STEP_SIZE
    assert info.value.info.variable == "b.x"
    assert abs(info.value.info.time - 1.0) < 1e-3  # the blow-up time


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_max_steps(backend: str) -> None:
    with pytest.raises(SolverError, match="attempted steps") as info:
        simulate(load(ROOT / "models/water_tanks.toml"), method="herk4", rtol=1e-9, until=10.0, max_steps=20, backend=backend)
    assert info.value.info.kind == FailureKind.MAX_STEPS


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(rtol=0.0), "rtol must be positive"),
        (dict(rtol=-1e-3), "rtol must be positive"),
        (dict(rtol=float("nan")), "rtol must be positive"),
        (dict(rtol=float("inf")), "rtol must be positive"),
        (dict(rtol=1e-6, atol=-1.0), "atol must be a non-negative"),
        (dict(rtol=1e-6, h0=1e-2, h_max=1e-3), "^h0=0.01 is larger than h_max=0.001$"),
        (dict(rtol=1e-6, step=1e-3), "^give either step .* or rtol "),
        (dict(atol=1e-6), "^atol needs rtol"),
        (dict(output_step=0.1), "^output_step needs rtol"),
        (dict(rtol=1.0), r"^rtol=1 must be below 1 \(e.g. 1e-6"),
        (dict(rtol=2.0), r"^rtol=2 must be below 1 "),
        (dict(rtol=1e-6, h0=0.0), "h0 must be positive"),
    ],
)
def test_bad_tolerance_options(kwargs: dict, message: str) -> None:
    with pytest.raises(MethodError, match=message):
        RunOptions(method="heerk4", step=kwargs.pop("step", None), until=1.0, **kwargs)


def test_atol_per_state_has_the_right_length() -> None:
    with pytest.raises(MethodError, match="atol has 3 values; the model water_tanks has 2 states"):
        simulate(load(ROOT / "models/water_tanks.toml"), rtol=1e-6, atol=[1e-8, 1e-8, 1e-8], until=1.0, split="declared")


def test_rtol_of_one_or_more_is_refused_on_the_command_line(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 20, point 10: ``--rtol 2`` ran and was 17 % off; the CLI names its flags (the API its keywords, above)."""
    assert main(["simulate", str(ROOT / "models/water_tanks.toml"), "--rtol", "2", "--until", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("symdae: error: --rtol 2 must be below 1 (e.g. 1e-6") and err.count("\n") == 1
    assert main(["simulate", str(ROOT / "models/water_tanks.toml"), "--rtol", "1e-3", "--h0", "1", "--h-max", "0.1"]) == 2
    assert capsys.readouterr().err == "symdae: error: --h0 1 is larger than --h-max 0.1\n"
