"""Splits that follow the solution in the deployed artefacts, and no stale S (issue 22, point 4).

The C bundle and the FMU run the same splits as :func:`symdae.simulate`, the analysis's
choice by default (on the rotor at h = 1e-2: ``dominant``). What the artefact does with a
parameter set at initialisation is :func:`symdae.export.bundle.recomputed_parameters`'s:
tracking splits form ``S`` at the parameters in use (a dominant split refines its exported
bases for them), the declared ``S(p)`` is recomputed, and any other constant split refuses
the parameters its ``J(t0, x0)`` depends on, naming the parameter.

References: ``benchmarks/data/rotor_reference_ks3e6.csv`` (the four lag angles of the
monolithic rotor by an independent solver, ``benchmarks/make_rotor_reference.py``).
"""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from symdae.export import export_bundle, write_bundle, write_fmu
from symdae.export.bundle import export_plan, recomputed_parameters
from symdae.metrics import rms_errors
from symdae.model.loader import load
from symdae.runtime.plan import RunOptions
from symdae.simulate import simulate

fmpy = pytest.importorskip("fmpy")
pytestmark = pytest.mark.skipif(shutil.which("cc") is None or shutil.which("make") is None, reason="needs cc and make")

ROOT = Path(__file__).resolve().parents[2]
H, T_END = 1e-2, 10.0
LAGS = ("blades.phi1", "blades.phi2", "blades.phi3", "blades.phi4")


class _Log:
    """An fmpy logger callback that keeps the messages."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def __call__(self, env, instance, status, category, message) -> None:  # noqa: ANN001
        self.messages.append(message.decode())


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def _reference(level: str) -> np.ndarray:
    return np.loadtxt(ROOT / "benchmarks" / "data" / f"rotor_reference_{level}.csv", delimiter=",", skiprows=1)


@pytest.fixture(scope="module")
def default_fmu(tmp_path_factory):
    """``symdae export models/rotor.toml --fmu --step 1e-2`` with the default split."""
    plan = export_plan(load("models/rotor.toml"), RunOptions("heerk4", H, T_END))
    return plan, write_fmu(plan, tmp_path_factory.mktemp("fmu") / "rotor.fmu", stop_time=T_END)


def test_the_default_export_runs_the_default_split_of_simulate(default_fmu):
    """The FMU's default split is the analysis's (a split that follows the solution here), and
    fmpy's run to t = 10 equals ``symdae simulate`` with its default split to 1e-10."""
    plan, fmu = default_fmu
    system = load("models/rotor.toml")
    sol = simulate(system, method="heerk4", step=H, until=T_END)
    assert plan.split.name == sol.split
    assert plan.split.tracking is not None
    names = [*system.x_names, *system.y_names]
    res = fmpy.simulate_fmu(str(fmu), stop_time=T_END, output_interval=H, output=names)
    assert len(res) == len(sol.t)
    assert max(_max_rel(res[n], sol[n]) for n in names) < 1e-10


def test_a_start_value_of_the_stiffness_needs_no_new_export(default_fmu):
    """Ks = 3e6 as a start value of the same FMU: the tracking split follows the new stiffness
    (the declared split diverges there at h = 1e-2), and the lag angles reach RMS <= 1e-5
    (thesis convention) against the independent reference."""
    _, fmu = default_fmu
    res = fmpy.simulate_fmu(str(fmu), stop_time=T_END, output_interval=H, output=list(LAGS), start_values={"Ks": 3e6})
    ref = _reference("ks3e6")
    approx = np.column_stack([res[n] for n in LAGS])
    assert len(approx) == len(ref)
    err = rms_errors(approx, ref[:, 1:])
    assert err.thesis <= 1e-5, err
    default = fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=H, output=["blades.phi2"])
    assert _max_rel(default["blades.phi2"], res["blades.phi2"][: len(default)]) > 1e-3  # Ks does change the run


def test_a_split_holding_the_exported_jacobian_refuses_a_parameter_it_depends_on(tmp_path):
    """``full`` holds J(t0, x0) at the exported Ks: another start value of Ks is an FMI error
    naming the parameter, not a run with a stale S."""
    system = load("models/rotor.toml")
    plan = export_plan(system, RunOptions("heerk4", 1e-3, 1.0), "full")
    fixed, _ = recomputed_parameters(plan)
    assert list(system.parameters).index("Ks") in fixed
    fmu = write_fmu(plan, tmp_path / "full.fmu", stop_time=1.0)
    log = _Log()
    with pytest.raises(Exception):
        fmpy.simulate_fmu(str(fmu), stop_time=0.1, output_interval=1e-3, start_values={"Ks": 3e6}, logger=log)
    assert any("parameter 'Ks' = 3000000: the split baked into this FMU holds S for Ks = 30000" in m
               for m in log.messages), log.messages
    res = fmpy.simulate_fmu(str(fmu), stop_time=0.1, output_interval=1e-3, output=["blades.phi1"])
    sol = simulate(system, method="heerk4", step=1e-3, until=0.1, split="full")
    assert _max_rel(res["blades.phi1"], sol["blades.phi1"]) < 1e-10


@pytest.mark.parametrize("split", ["declared", "relinearised", "none"])
def test_splits_that_recompute_s_fix_no_parameter(split: str):
    plan = export_plan(load("models/rotor.toml"), RunOptions("heerk4", 1e-4, 0.1), split)
    assert recomputed_parameters(plan)[0] == ()


def test_the_bundle_runs_a_relinearised_split_at_new_parameters(tmp_path):
    """The C bundle with ``relinearised`` and ``-p Ks=3e6`` equals ``simulate`` at Ks = 3e6 to 1e-10
    (S is the reduced Jacobian at the current state, formed in C from these parameters)."""
    plan = export_plan(load("models/rotor.toml"), RunOptions("heerk4", H, 2.0), "relinearised")
    folder = write_bundle(export_bundle(plan, t_end=2.0), tmp_path / "bundle")
    subprocess.run(["make", "-s", "-C", str(folder)], check=True, capture_output=True, text=True)
    out = subprocess.run([str(folder / "rotor_sim"), "-p", "Ks=3e6", "2.0"], check=True, capture_output=True, text=True)
    data = np.loadtxt(io.StringIO(out.stdout), delimiter=",", skiprows=1)
    system = load("models/rotor.toml", Ks=3e6)
    sol = simulate(system, method="heerk4", step=H, until=2.0, split="relinearised")
    assert data.shape == (len(sol.t), 1 + system.n_x + system.n_y)
    assert _max_rel(data[:, 1:1 + system.n_x], sol.x) < 1e-10


def test_reading_the_fmu_after_a_refused_parameter_does_not_crash(tmp_path):
    """After initialisation refuses a fixed parameter, the instance is in the error state; reading a
    variable there must not touch an integrator that was never set (it read through NULL before:
    a segmentation fault). Run in its own process, so that a crash fails this test only."""
    system = load("models/rotor.toml")
    fmu = write_fmu(export_plan(system, RunOptions("heerk4", 1e-3, 1.0), "full"), tmp_path / "full.fmu", stop_time=1.0)
    script = f"""
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
md = read_model_description({str(fmu)!r})
vr = {{v.name: v.valueReference for v in md.modelVariables}}
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract({str(fmu)!r}), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="full")
slave.instantiate()
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
slave.setReal([vr["Ks"]], [3e6])
try:
    slave.exitInitializationMode()
    raise SystemExit("initialisation accepted a parameter the split depends on")
except Exception as exc:
    if isinstance(exc, SystemExit):
        raise
print("read", len(slave.getReal([vr["blades.phi1"]])))
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    assert "read 1" in proc.stdout


def test_a_start_state_refines_the_dominant_bases(tmp_path):
    """The exported dominant bases belong to the exported initial state: another start value of a
    state refines them (sd_sim_refine), and the run stays accurate."""
    plan = export_plan(load("models/rotor.toml"), RunOptions("heerk4", H, 2.0))
    fmu = write_fmu(plan, tmp_path / "rotor.fmu", stop_time=2.0)
    start = {"blades.phi1": 0.02}
    res = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=H, output=list(LAGS), start_values=start)
    system = load("models/rotor.toml")
    x0 = system.x0.copy()
    x0[system.x_names.index("blades.phi1")] = 0.02
    fine = simulate(system, method="heerk4", step=1e-3, until=2.0, split="relinearised", x0=x0, every=10)
    err = rms_errors(np.column_stack([res[n] for n in LAGS]), np.column_stack([fine[n] for n in LAGS]))
    assert err.thesis < 1e-4, err
