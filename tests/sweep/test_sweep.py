"""symdae.sweep in-process: bit-identical runs, failed runs as rows, reductions, the output folder, resume."""

from __future__ import annotations

import json
import os

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import symdae
from symdae import OutputError, load, simulate
from symdae.sweeps.store import CHUNK_DIR, RESULTS, STUDY_FILE

TANKS = "models/water_tanks.toml"
RUN = {"method": "heerk4", "step": 0.01, "until": 1.0, "split": "declared"}


def _single(alpha: float, beta: float) -> np.ndarray:
    sol = simulate(load(TANKS, alpha=alpha, beta=beta), **RUN)
    return np.hstack([sol.x, sol.y])


def test_each_run_equals_its_single_simulate_call_bit_for_bit(tmp_path):
    res = symdae.sweep(load(TANKS), {"alpha": [0.3, 0.6], "beta": [0.2]}, **RUN)
    ds = res.dataset
    assert ds["trajectory"].dims == ("run", "time", "variable")
    assert list(ds["variable"].values) == ["tank1.x", "tank2.x", "tank1.y", "tank2.y"]
    assert ds["alpha"].values.tolist() == [0.3, 0.6] and ds["beta"].values.tolist() == [0.2, 0.2]
    for run, alpha in enumerate([0.3, 0.6]):
        assert np.array_equal(ds["trajectory"].sel(run=run).values, _single(alpha, 0.2))
    assert ds["time"].values[0] == 0.0 and ds["time"].values[-1] == 1.0
    assert res.summary["status"].tolist() == ["ok", "ok"]
    assert res.summary["split"].tolist() == ["declared", "declared"]
    assert (res.summary["wall_s"] > 0).all()
    assert res.builds == sum(res.summary["built"])



def test_a_sweep_without_the_estimate_equals_its_runs(tmp_path):
    """``estimate=False`` as for simulate: the runs of the bare method (no estimate stage), recorded."""
    res = symdae.sweep(load(TANKS), [{"alpha": 0.3}], estimate=False, out=tmp_path / "study", **RUN)
    sol = simulate(load(TANKS, alpha=0.3), estimate=False, **RUN)
    assert np.array_equal(res.dataset["trajectory"].sel(run=0).values, np.hstack([sol.x, sol.y]))
    assert sol.stats.error_estimate == {}
    study = json.loads((tmp_path / "study" / STUDY_FILE).read_text())["study"]["settings"]
    assert study["estimate"] is False


ADAPTIVE = {"method": "heerk4", "rtol": 1e-6, "atol": 1e-9, "until": 1.0, "split": "declared"}


def test_an_adaptive_sweep_takes_simulates_options_and_equals_its_runs(tmp_path):
    """``sweep`` accepts simulate's adaptive options (issue 21, point 5): rtol, atol, h_max, output_step."""
    options = {**ADAPTIVE, "h_max": 0.2, "output_step": 0.1}
    res = symdae.sweep(load(TANKS), [{"alpha": 0.3}, {"alpha": 0.6}], out=tmp_path / "study", **options)
    ds = res.dataset
    for run, alpha in enumerate([0.3, 0.6]):
        sol = simulate(load(TANKS, alpha=alpha), **options)
        assert np.array_equal(ds["time"].values, sol.t)
        assert np.array_equal(ds["trajectory"].sel(run=run).values, np.hstack([sol.x, sol.y]))
    assert ds.attrs["rtol"] == 1e-6 and ds.attrs["output_step"] == 0.1 and "step" not in ds.attrs
    study = json.loads((tmp_path / "study" / STUDY_FILE).read_text())["study"]["settings"]
    assert study["step"] is None and study["rtol"] == 1e-6 and study["atol"] == 1e-9 and study["h_max"] == 0.2
    final = symdae.sweep(load(TANKS), [{"alpha": 0.6}], reduce="final", **ADAPTIVE)  # no common grid needed
    sol = simulate(load(TANKS, alpha=0.6), **ADAPTIVE)
    assert np.array_equal(final.dataset["final"].sel(run=0).values, np.hstack([sol.x[-1], sol.y[-1]]))
    with pytest.raises(symdae.MethodError, match="output_step"):
        symdae.sweep(load(TANKS), [{"alpha": 0.6}], **ADAPTIVE)  # trajectories on different accepted steps
    with pytest.raises(symdae.MethodError, match="not both"):
        symdae.sweep(load(TANKS), [{"alpha": 0.6}], step=0.01, **ADAPTIVE)

def test_a_diverging_run_is_a_row_with_its_failure_not_an_exception():
    # alpha = 500 makes tank1 stiff (lambda = -500); with S = 0 heerk4 is explicit, |h lambda| = 5 diverges.
    res = symdae.sweep(load(TANKS), [{"alpha": 0.5}, {"alpha": 500.0}, {"alpha": 0.4}], **RUN)
    s = res.summary
    assert s["status"].tolist() == ["ok", "failed", "ok"]
    bad = s.loc[1]
    assert bad["failure_kind"] == "divergence" and bad["failure_step"] > 0 and bad["failure_variable"].startswith("tank")
    assert "diverged" in bad["message"]
    # Issue 20, point 12: the advice fits the run (heerk4 with S = 0), not "use an exponential method".
    assert "exponential method" not in bad["message"]
    assert "or a split that holds the stiffness (split 'declared' has S = 0: everything is explicit)" in bad["message"]
    with pytest.raises(symdae.SolverError) as exc:
        simulate(load(TANKS, alpha=500.0), **RUN)
    assert exc.value.info.step == bad["failure_step"] and exc.value.info.variable == bad["failure_variable"]
    assert np.isnan(res.dataset["trajectory"].sel(run=1).values).all()
    assert res.dataset["status"].values.tolist() == ["ok", "failed", "ok"]
    assert np.array_equal(res.dataset["trajectory"].sel(run=2).values, _single(0.4, 0.3))


def test_reductions_agree_with_the_trajectory():
    system, sets = load(TANKS), {"alpha": [0.3, 0.6]}
    full = symdae.sweep(system, sets, **RUN).dataset["trajectory"]
    final = symdae.sweep(system, sets, reduce="final", **RUN).dataset["final"]
    assert final.dims == ("run", "variable")
    assert np.array_equal(final.values, full.isel(time=-1).values)
    mm = symdae.sweep(system, sets, reduce="minmax", **RUN).dataset["minmax"]
    assert mm.dims == ("run", "stat", "variable")
    assert np.array_equal(mm.sel(stat="min").values, full.min("time").values)
    assert np.array_equal(mm.sel(stat="max").values, full.max("time").values)
    at = symdae.sweep(system, sets, times=[0.5, 0.505], **RUN).dataset["at_times"]
    assert at["time"].values.tolist() == [0.5, 0.505]
    assert np.array_equal(at.sel(time=0.5).values, full.sel(time=0.5).values)
    assert np.allclose(at.sel(time=0.505).values, (full.sel(time=0.5).values + full.sel(time=0.51).values) / 2, rtol=1e-14)


def test_the_output_folder_is_self_describing(tmp_path):
    out = tmp_path / "study"
    res = symdae.sweep(load(TANKS), {"alpha": [0.3, 0.6]}, out=out, **RUN)
    study = json.loads((out / STUDY_FILE).read_text())
    assert study["study"]["settings"]["step"] == 0.01 and study["study"]["parameter_sets"]["names"] == ["alpha"]
    ds = xr.open_zarr(out / RESULTS)
    xr.testing.assert_identical(ds.load(), res.dataset)
    csv = pd.read_csv(out / "summary.csv", index_col="run")
    pq = pd.read_parquet(out / "summary.parquet")
    assert csv["alpha"].tolist() == pq["alpha"].tolist() == [0.3, 0.6]
    assert pq["status"].tolist() == ["ok", "ok"]
    assert sorted(p.name for p in (out / CHUNK_DIR).iterdir()) == [f"chunk-{k:06d}.npz" for k in range(res.n_chunks)]


def test_an_occupied_output_folder_needs_resume_and_the_same_study(tmp_path):
    out = tmp_path / "study"
    symdae.sweep(load(TANKS), {"alpha": [0.3]}, out=out, **RUN)
    with pytest.raises(OutputError, match=r"^--out .*: already holds this study; continue it with --resume"):
        symdae.sweep(load(TANKS), {"alpha": [0.3]}, out=out, **RUN)
    with pytest.raises(OutputError, match=r"^--out .*: holds a different study \(differs in settings.step\)"):
        symdae.sweep(load(TANKS), {"alpha": [0.3]}, out=out, resume=True, **{**RUN, "step": 0.02})
    with pytest.raises(OutputError, match=r"differs in parameter_sets.n_runs, parameter_sets.sha256, parameter_sets.spec.axes.alpha"):
        symdae.sweep(load(TANKS), {"alpha": [0.3, 0.4]}, out=out, resume=True, **RUN)


def test_resume_recomputes_only_the_missing_chunks(tmp_path):
    out = tmp_path / "study"
    sets = {"alpha": [0.3, 0.4, 0.5, 0.6, 0.7]}
    first = symdae.sweep(load(TANKS), sets, out=out, chunk=2, **RUN)
    assert (first.chunk_size, first.n_chunks, first.computed_chunks) == (2, 3, 3)  # [0], [1, 2], [3, 4]
    chunks = sorted((out / CHUNK_DIR).iterdir())
    before = {p.name: p.stat().st_mtime_ns for p in chunks}
    chunks[1].unlink()  # an interrupted study: chunk 1 never finished
    again = symdae.sweep(load(TANKS), sets, out=out, resume=True, **RUN)
    assert (again.computed_chunks, again.reused_chunks) == (1, 2)
    after = {p.name: p.stat().st_mtime_ns for p in (out / CHUNK_DIR).iterdir()}
    assert after.keys() == before.keys()
    assert after[chunks[0].name] == before[chunks[0].name] and after[chunks[2].name] == before[chunks[2].name]
    xr.testing.assert_identical(again.dataset.drop_attrs(), first.dataset.drop_attrs())
    assert again.summary.drop(columns=["wall_s", "run_s", "built"]).equals(first.summary.drop(columns=["wall_s", "run_s", "built"]))
    done = symdae.sweep(load(TANKS), sets, out=out, resume=True, **RUN)
    assert (done.computed_chunks, done.reused_chunks, done.builds) == (0, 3, 0)


def test_bad_settings_fail_before_any_run(tmp_path):
    system = load(TANKS)
    with pytest.raises(symdae.SplitError, match="unknown split strategy 'bogus'"):
        symdae.sweep(system, {"alpha": [0.3]}, **{**RUN, "split": "bogus"}, out=tmp_path / "a")
    with pytest.raises(symdae.MethodError, match=r"^--times: 2 is outside the run's span \[0, 1\]"):
        symdae.sweep(system, {"alpha": [0.3]}, times=[2.0], **RUN, out=tmp_path / "b")
    with pytest.raises(symdae.ParameterError, match=r"^the parameters of sweep\(\) gamma: .*unknown parameter 'gamma'"):
        symdae.sweep(system, {"gamma": [0.3]}, **RUN, out=tmp_path / "c")
    with pytest.raises(symdae.EngineError, match="^--workers and --scheduler exclude each other"):
        symdae.sweep(system, {"alpha": [0.3]}, workers=2, scheduler="tcp://127.0.0.1:1", **RUN)
    assert not any(os.scandir(tmp_path))  # nothing was created, not even the --out folders
