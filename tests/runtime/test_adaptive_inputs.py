"""Adaptive runs with driven inputs (issue 24, point 5): tables end the steps at their rows,
other signals are evaluated when the stepper needs them, and the error follows rtol.

``models/msd.toml`` (m x'' + c x' + k x = F) driven by ``F(t)``; the reference is scipy's
DOP853 at ``rtol = 1e-13`` restarted at every kink and jump of ``F`` (an independent solver).
herk4 with ``S = 0``: the embedded estimate sees the forcing (with ``S`` holding the whole
linear part the estimate of the exponential methods does not see a forcing of ``t`` alone,
issue 24 point 1).
"""

from __future__ import annotations

import numpy as np
import pytest

from data.msd_reference import msd_position
from symdae.cli import main
from symdae.errors import InputError
from symdae.model.loader import load
from symdae.runtime.inputs import InputTable, SignalInputs, adaptive_inputs, signals
from symdae.simulate import simulate

MSD = "models/msd.toml"
T_END = 2.0
JUMP = 0.5 + 1.0 / 3.0
#: A ramp, a fall, a jump at JUMP (never on a step lattice) and a fall to zero, held after.
TABLE = ([0.0, 0.5, JUMP, JUMP, 1.5], [0.0, 1.0, -0.5, 2.0, 0.0])
BREAKS = (0.5, JUMP, 1.5)
RTOLS = (1e-5, 1e-7, 1e-9)


@pytest.fixture(scope="module")
def msd():
    return load(MSD)


def _table_force(t: float) -> float:
    if t < JUMP:
        return float(np.interp(t, [0.0, 0.5, JUMP], [0.0, 1.0, -0.5]))
    return float(np.interp(t, [JUMP, 1.5], [2.0, 0.0]))


def _errors(system, signal, force, breaks, backend="compiled", **kw) -> list[float]:
    errs = []
    for rtol in RTOLS:
        sol = simulate(system, method="herk4", until=T_END, rtol=rtol, split="none", backend=backend,
                       inputs={"F": signal}, **kw)
        errs.append(float(np.max(np.abs(sol["mass.x"] - msd_position(force, sol.t, breaks)))))
    return errs


def _proportional(errs: list[float]) -> None:
    """At least 10x less error per 100x less rtol, and within 10x of rtol (x is of order 0.1)."""
    for a, b in zip(errs[:-1], errs[1:], strict=True):
        assert b <= a / 10.0, errs
    for e, rtol in zip(errs, RTOLS, strict=True):
        assert e <= 10.0 * rtol, errs


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_table_with_kinks_and_a_jump_keeps_the_error_proportional(msd, backend):
    _proportional(_errors(msd, TABLE, _table_force, BREAKS, backend))


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_callable_signal_keeps_the_error_proportional(msd, backend):
    _proportional(_errors(msd, lambda t: np.sin(3.0 * t), lambda t: np.sin(3.0 * t), (), backend))


def test_the_steps_end_on_every_row_of_the_table(msd):
    sol = simulate(msd, method="herk4", until=T_END, rtol=1e-6, split="none", inputs={"F": TABLE}, output_step=0.1)
    for b in BREAKS:
        assert np.any(sol.step_t == b), b
    np.testing.assert_allclose(sol.t, np.linspace(0.0, T_END, 21), rtol=0, atol=1e-12)  # the grid only: no row at a stop


@pytest.mark.parametrize("signal", [TABLE, lambda t: np.sin(3.0 * t)], ids=["table", "callable"])
def test_backends_take_the_same_steps_with_inputs(msd, signal):
    kw = dict(method="herk4", until=T_END, rtol=1e-7, split="none", inputs={"F": signal})
    c, p = simulate(msd, backend="compiled", **kw), simulate(msd, backend="python", **kw)
    np.testing.assert_allclose(c.step_h, p.step_h, rtol=1e-12, atol=0)
    np.testing.assert_allclose(c.x, p.x, rtol=0, atol=1e-13)


def test_a_jump_without_its_stop_costs_accuracy(msd):
    """The same jump given by a callable (no rows, so no stop): the controller has to find it
    and the error is far above that of the table at the same rtol."""
    table = _errors(msd, TABLE, _table_force, BREAKS)
    blind = _errors(msd, lambda t: np.array([_table_force(float(s)) for s in np.atleast_1d(t)]), _table_force, BREAKS)
    assert blind[-1] > 10.0 * table[-1], (blind, table)


TWO_INPUTS = """
[model]
name = "two"
[inputs]
F = { default = 0.0 }
G = { default = 7.0 }
[outputs]
"a.pos" = {}
[submodels.a]
states = { x = 0.0 }
inputs = ["F", "G"]
der = { x = "-x + F + G" }
outputs = { pos = "x" }
[connections]
"a.F" = "F"
"a.G" = "G"
"""


def test_tables_of_different_rows_and_jumps_merge_into_one_exact_table(tmp_path):
    """One table over the union of the signals' rows, with two rows where either jumps, equals
    each signal at any time; an undriven input holds its default."""
    path = tmp_path / "two.toml"
    path.write_text(TWO_INPUTS)
    system = one = load(path)
    sigs = signals(system, {"F": ([0.0, 0.4, 0.4, 1.0], [1.0, 2.0, -3.0, 0.5])})
    table, stops = adaptive_inputs(system, sigs, 0.0, 2.0)
    assert isinstance(table, InputTable)
    np.testing.assert_array_equal(stops, [0.4, 1.0])
    times = np.concatenate([np.linspace(-0.5, 2.5, 301), [0.4, 1.0]])
    np.testing.assert_allclose(table.sample(times)[:, 0], sigs["F"](times), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(table.sample(times)[:, 1], 7.0)
    assert table.at(0.4)[0] == -3.0 and table.at(0.4, piece=0.3)[0] == 2.0  # after the jump; on the interval before it
    assert table.sample_before(np.array([0.4]))[0, 0] == 2.0
    both = signals(one, {"F": ([0.0, 1.0, 1.0, 2.0], [0.0, 1.0, 3.0, 0.0]), "G": ([0.5, 1.5, 1.5], [2.0, -2.0, 4.0])})
    table, stops = adaptive_inputs(one, both, 0.0, 3.0)
    np.testing.assert_array_equal(table.t, [0.0, 0.5, 1.0, 1.0, 1.5, 1.5, 2.0])
    np.testing.assert_array_equal(stops, [0.5, 1.0, 1.5, 2.0])
    for name, k in (("F", 0), ("G", 1)):
        np.testing.assert_allclose(table.sample(times)[:, k], both[name](times), rtol=0, atol=1e-15)
        np.testing.assert_allclose(table.sample_before(times)[:, k],
                                   InputTable((name,), both[name].table.t, both[name].table.v).sample_before(times)[:, 0],
                                   rtol=0, atol=1e-15)


def test_signals_that_are_not_tables_are_evaluated_when_needed(msd):
    sigs = signals(msd, {"F": lambda t: np.cos(t)})
    inputs, stops = adaptive_inputs(msd, sigs, 0.0, 1.0)
    assert isinstance(inputs, SignalInputs) and stops is None
    assert inputs.at(0.3)[0] == np.cos(0.3)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_a_signal_that_fails_in_an_adaptive_run_raises_its_error(msd, backend):
    with pytest.raises(InputError, match=r"input 'F' is not finite \(nan\) at t = "):
        simulate(msd, method="herk4", until=1.0, rtol=1e-6, split="none", backend=backend,
                 inputs={"F": lambda t: np.where(np.asarray(t) > 0.5, np.nan, 0.0)})


def test_cli_adaptive_runs_with_input_expressions_and_tables(tmp_path, capsys):
    csv = tmp_path / "in.csv"
    csv.write_text("t,F\n0,0\n0.5,1\n0.8333333333333334,-0.5\n0.8333333333333334,2\n1.5,0\n")
    out = tmp_path / "run.csv"
    assert main(["simulate", MSD, "--method", "herk4", "--split", "none", "--rtol", "1e-8", "--until", "2",
                 "--output-step", "0.1", "--inputs", str(csv), "--out", str(out)]) == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    breaks = (0.5, 0.8333333333333334, 1.5)
    force = lambda t: float(np.interp(t, [0, 0.5, breaks[1]], [0, 1, -0.5])) if t < breaks[1] else float(  # noqa: E731
        np.interp(t, [breaks[1], 1.5], [2, 0]))
    assert np.max(np.abs(data[:, 1] - msd_position(force, data[:, 0], breaks))) < 1e-7
    assert main(["simulate", MSD, "--method", "herk4", "--split", "none", "--rtol", "1e-8", "--until", "2",
                 "--output-step", "0.1", "--input", "F=sin(3*t)", "--out", str(out)]) == 0
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.max(np.abs(data[:, 1] - msd_position(lambda t: np.sin(3 * t), data[:, 0], ()))) < 1e-7
    capsys.readouterr()


JUMPING = """
[model]
name = "jumping"
[inputs]
F = { default = 0.0 }
[outputs]
"a.pos" = {}
"a.force" = {}
[submodels.a]
states = { x = 0.0 }
inputs = ["F"]
der = { x = "-x + F" }
outputs = { pos = "x", force = "2*F" }
[connections]
"a.F" = "F"
"""


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_an_output_time_at_a_jump_is_stored_once_with_the_values_after_it(tmp_path, backend):
    """A table row that is also an output time: the step ends there, the row is stored once, and
    its outputs are those of the inputs from there on (the later of the two rows)."""
    path = tmp_path / "jumping.toml"
    path.write_text(JUMPING)
    sol = simulate(load(path), method="herk4", until=1.0, rtol=1e-8, split="none", backend=backend, output_step=0.25,
                   inputs={"F": ([0.0, 0.5, 0.5, 1.0], [1.0, 1.0, 3.0, 3.0])})
    np.testing.assert_allclose(sol.t, [0.0, 0.25, 0.5, 0.75, 1.0], rtol=0, atol=1e-15)
    assert 0.5 in sol.step_t
    np.testing.assert_array_equal(sol["a.force"], [2.0, 2.0, 6.0, 6.0, 6.0])
    x_half = 1.0 - np.exp(-0.5)  # x' = -x + 1 from x = 0, then x' = -x + 3
    exact = np.where(sol.t <= 0.5, 1.0 - np.exp(-sol.t), 3.0 + (x_half - 3.0) * np.exp(-(sol.t - 0.5)))
    np.testing.assert_allclose(sol["a.pos"], exact, rtol=0, atol=1e-8)
