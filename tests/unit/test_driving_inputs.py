"""Driving the external inputs in a run (issue 14, part 2): the Python API, the CLI options,
the table lookup shared by both backends, and the bad-input errors."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from symdae.cli import main
from symdae.errors import InputError
from symdae.model.loader import load
from symdae.runtime import compiled, reference
from symdae.codegen.build import build_library
from symdae.runtime.inputs import InputTable, read_inputs_csv, signals
from symdae.runtime.plan import RunOptions, make_plan, stage_times
from symdae.simulate import simulate
from symdae.splits import make_split

MSD = "models/msd.toml"


@pytest.fixture(scope="module")
def msd():
    return load(MSD)


def test_table_lookup_is_exact_at_knots_linear_between_and_held_outside():
    tab = InputTable(("F",), np.array([0.0, 1.0, 1.0, 3.0]), np.array([[0.0], [2.0], [5.0], [1.0]]))
    assert tab.at(-1.0)[0] == 0.0 and tab.at(0.0)[0] == 0.0
    assert tab.at(0.25)[0] == 0.5
    assert tab.at(1.0)[0] == 5.0           # a jump: the later of two rows at the same time holds
    assert tab.at(2.0)[0] == 3.0
    assert tab.at(3.0)[0] == 1.0 and tab.at(10.0)[0] == 1.0


def test_stage_times_hold_every_stage_of_both_segments(msd):
    plan = make_plan(msd, make_split(msd, "none"), RunOptions("herk4", 0.3, 1.0))
    times = stage_times(plan.t0, plan.segments, plan.method.c)
    # 3 steps of 0.3 (c = 0, 1/2, 1) and a last one of 0.1: 0, .15, .3, ..., .9, .95, 1.
    np.testing.assert_allclose(times, [0, .15, .3, .45, .6, .75, .9, .95, 1.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("signal", [lambda t: np.sin(3 * t), lambda t: float(np.sin(3 * t)), ([0.0, 1.0, 5.0], [0.0, 1.0, -2.0]), 0.7])
def test_backends_agree_on_every_form_of_signal(msd, signal):
    sols = [simulate(msd, method="heerk4", step=0.01, until=2.0, split="full", backend=b, inputs={"F": signal}) for b in ("compiled", "python")]
    scale = np.max(np.abs(sols[1].x))
    assert np.max(np.abs(sols[0].x - sols[1].x)) / scale < 1e-12
    assert np.max(np.abs(sols[0].y - sols[1].y)) / np.max(np.abs(sols[1].y)) < 1e-12


def test_the_input_changes_the_run_and_y0_is_consistent_with_it(msd):
    free = simulate(msd, method="herk4", step=0.01, until=1.0)
    driven = simulate(msd, method="herk4", step=0.01, until=1.0, inputs={"F": lambda t: 1.0 + t})
    assert abs(driven["mass.x"][-1] - free["mass.x"][-1]) > 1e-2
    np.testing.assert_array_equal(driven.y[0], free.y[0])  # F does not enter g


def test_c_interpolates_between_knots_like_python(msd):
    """A coarse table (knots between the stage times): the C lookup against InputTable.at."""
    plan = make_plan(msd, make_split(msd, "full"), RunOptions("heerk4", 0.01, 1.5))
    coarse = InputTable(("F",), np.array([0.0, 0.333, 0.7, 0.7, 1.2]), np.array([[0.0], [1.0], [-1.0], [2.0], [0.5]]))
    plan = replace(plan, inputs=coarse)
    a = compiled.run(plan, None, build_library(plan.system, plan.structure))
    b = reference.run(plan)
    assert np.max(np.abs(a.x - b.x)) / np.max(np.abs(b.x)) < 1e-12


def _csv(tmp_path, text):
    p = tmp_path / "in.csv"
    p.write_text(text)
    return p


@pytest.mark.parametrize(("text", "message"), [
    ("t,G\n0,1\n", r"unknown column 'G'; the inputs of msd \(models/msd.toml\) are: F"),
    ("time,F\n0,1\n1,nan\n", r"line 3, column 'F': value nan is not finite"),
    ("t,F\n0,1\n2,1\n1,0\n", r"times of input 'F' are not non-decreasing: t = 2.0 is followed by t = 1.0"),
    ("t,F\n0,1\n1\n", r"line 3: 1 values, the header has 2 columns"),
    ("t,F\n0,x\n", r"line 2, column 'F': 'x' is not a number"),
    ("F,t\n0,1\n", r"the first column must be the time"),
    ("t,F,F\n0,1,2\n", r"column 'F' appears twice"),
    ("t\n0\n", r"no input columns"),
])
def test_csv_errors(tmp_path, msd, text, message):
    with pytest.raises(InputError, match=message):
        read_inputs_csv(_csv(tmp_path, text), msd)


def test_api_errors(msd):
    with pytest.raises(InputError, match=r"unknown input 'G'"):
        signals(msd, {"G": 1.0})
    with pytest.raises(InputError, match=r"expected a finite number, a callable"):
        signals(msd, {"F": "sin(t)"})
    with pytest.raises(InputError, match=r"input 'F' is not finite \(nan\) at t = 0.5"):
        simulate(msd, method="herk4", step=0.25, until=1.0, inputs={"F": lambda t: np.where(t == 0.5, np.nan, 0.0)})


def test_adaptive_runs_take_driven_inputs(msd):
    """(tests/runtime/test_adaptive_inputs.py checks their accuracy.)"""
    driven = simulate(msd, method="heerk4", until=1.0, rtol=1e-6, inputs={"F": 1.0})
    free = simulate(msd, method="heerk4", until=1.0, rtol=1e-6)  # undriven: the defaults
    assert driven.t[-1] == free.t[-1] == 1.0
    assert abs(driven["mass.x"][-1] - free["mass.x"][-1]) > 1e-2


def test_cli_input_options(tmp_path, capsys):
    csv = _csv(tmp_path, "t,F\n0,0\n1,1\n2,-1\n")
    out = tmp_path / "run.csv"
    assert main(["simulate", MSD, "--method", "herk4", "--step", "0.01", "--until", "2", "--inputs", str(csv), "--out", str(out)]) == 0
    from_csv = np.loadtxt(out, delimiter=",", skiprows=1)
    sol = simulate(load(MSD), method="herk4", step=0.01, until=2.0, inputs={"F": ([0, 1, 2], [0, 1, -1])})
    np.testing.assert_allclose(from_csv[:, 1:3], sol.x, rtol=0, atol=1e-15)
    assert main(["simulate", MSD, "--method", "herk4", "--step", "0.01", "--until", "2", "--input", "F=sin(3*t)"]) == 0
    capsys.readouterr()
    assert main(["simulate", MSD, "--input", "F=sin(3*t", "--until", "1"]) == 2
    assert "--input, field 'F': syntax error" in capsys.readouterr().err
    assert main(["simulate", MSD, "--inputs", str(csv), "--input", "F=1", "--until", "1"]) == 2
    assert "input 'F' is also a column of --inputs" in capsys.readouterr().err
    assert main(["simulate", MSD, "--inputs", str(_csv(tmp_path, "t\n0\n")), "--until", "1"]) == 2


def test_sample_is_at_for_every_time():
    rng = np.random.default_rng(3)
    t = np.sort(rng.uniform(0, 10, 40))
    t[7] = t[6]  # a jump
    tab = InputTable(("a", "b"), t, rng.normal(size=(40, 2)))
    times = np.concatenate([rng.uniform(-1, 11, 200), t])
    np.testing.assert_array_equal(tab.sample(times), np.array([tab.at(q) for q in times]))
