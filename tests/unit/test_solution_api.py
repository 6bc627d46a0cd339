"""``Solution``: membership, unknown names as ``KeyError``, method names, pandas/xarray export (issue 10)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from symdae.errors import OptionalDependencyError, SymdaeError, UnknownVariableError
from symdae.model.loader import load
from symdae.plotting import scale_groups
from symdae.simulate import simulate
from symdae.solution import Solution, Stats

TANKS = "models/water_tanks.toml"


def _solution() -> Solution:
    t = np.linspace(0.0, 1.0, 3)
    return Solution(t=t, x=np.column_stack([t, 2 * t]), y=np.column_stack([3 * t]), x_names=("mass1.x", "mass1.v"),
                    y_names=("mass1.Fs",), stats=Stats(2, 10, 0, 0, 10, 20, 0.0), method="heerk4", step=0.5,
                    split="declared", backend="python", parameters={"k1": 1e4}, tableau="hochost4")


def test_in_tells_whether_a_name_exists() -> None:
    sol = _solution()
    assert "mass1.x" in sol and "mass1.Fs" in sol and "t" in sol
    assert "mass1.z" not in sol and 0 not in sol and None not in sol


def test_unknown_name_is_a_key_error_with_close_matches() -> None:
    sol = _solution()
    with pytest.raises(KeyError) as exc:
        sol["mass1.xx"]
    assert isinstance(exc.value, UnknownVariableError) and isinstance(exc.value, SymdaeError)
    msg = str(exc.value)
    assert msg.startswith("unknown variable 'mass1.xx' (did you mean mass1.x")
    assert "mass1.Fs" in msg and "\n" not in msg


def test_save_rejects_an_unknown_variable(tmp_path) -> None:
    with pytest.raises(UnknownVariableError, match="mass1.q"):
        _solution().save(tmp_path / "a.csv", ["mass1.q"])
    assert not list(tmp_path.iterdir())


def test_simulate_carries_requested_method_and_tableau() -> None:
    sol = simulate(load(TANKS), method=" HEERK4 ", step=0.1, until=0.5, backend="python", split="declared")
    assert (sol.method, sol.tableau, sol.method_label) == ("heerk4", "hochost4", "heerk4 (hochost4)")
    summary = sol.summary()
    assert summary["method"] == "heerk4" and summary["tableau"] == "hochost4"
    same = simulate(load(TANKS), method="hochost4", step=0.1, until=0.5, backend="python", split="declared")
    assert same.method_label == "hochost4"


def test_to_pandas_columns_index_and_attrs() -> None:
    pytest.importorskip("pandas")
    sol = _solution()
    df = sol.to_pandas()
    assert list(df.columns) == ["mass1.x", "mass1.v", "mass1.Fs"] and df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), sol.t)
    np.testing.assert_array_equal(df["mass1.Fs"].to_numpy(), sol["mass1.Fs"])
    assert df.attrs["method"] == "heerk4" and df.attrs["tableau"] == "hochost4" and df.attrs["parameters"] == {"k1": 1e4}
    assert list(sol.to_pandas(["mass1.Fs"]).columns) == ["mass1.Fs"]


def test_to_xarray_variables_coordinate_and_attrs() -> None:
    pytest.importorskip("xarray")
    sol = _solution()
    ds = sol.to_xarray()
    assert list(ds.data_vars) == ["mass1.x", "mass1.v", "mass1.Fs"] and list(ds.coords) == ["t"]
    np.testing.assert_array_equal(ds["mass1.v"].to_numpy(), sol["mass1.v"])
    np.testing.assert_array_equal(ds["t"].to_numpy(), sol.t)
    assert ds.attrs["method"] == "heerk4" and ds.attrs["tableau"] == "hochost4" and ds.attrs["parameter k1"] == 1e4


@pytest.mark.parametrize(("module", "convert"), [("pandas", Solution.to_pandas), ("xarray", Solution.to_xarray)])
def test_missing_optional_dependency_is_a_typed_error(module: str, convert, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, module, None)  # makes `import <module>` raise ImportError
    with pytest.raises(OptionalDependencyError, match=rf"needs {module}: pip install 'symdae\[{module}\]'"):
        convert(_solution())


def test_scale_groups() -> None:
    cols = {"a": np.array([1e-4, -2e-4]), "b": np.array([1e3]), "c": np.array([-50.0]), "z": np.zeros(2), "d": np.array([3e-3])}
    assert scale_groups(cols) == [["b", "c"], ["a", "z", "d"]]
    assert scale_groups({"z": np.zeros(2)}) == [["z"]]
