"""Python-form model files: tests/data/two_tanks.py (ModelBuilder)
loads into the same system as models/water_tanks.toml."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from symdae.structure import check, reduced_rhs
from symdae.errors import ModelError, ParameterError
from symdae.model.builder import ModelBuilder
from symdae.model.loader import load
from symdae.model.system import System

ROOT = Path(__file__).resolve().parents[2]
PY = ROOT / "tests" / "data" / "two_tanks.py"
TOML = ROOT / "models" / "water_tanks.toml"


def _points(n: int = 10, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(0, 10), rng.normal(size=2), rng.normal(size=2)


@pytest.mark.parametrize("overrides", [{}, {"alpha": 0.2}, {"alpha": 1.5, "beta": 0.75, "x1_0": 2.0, "x2_0": -1.0}])
def test_python_form_equals_toml(overrides: dict[str, float]) -> None:
    py, toml = load(PY, **overrides), load(TOML, **overrides)
    assert isinstance(py, System)
    assert py.name == toml.name == "water_tanks"
    assert py.x_names == toml.x_names == ("tank1.x", "tank2.x")
    assert py.y_names == toml.y_names == ("tank1.y", "tank2.y")
    assert dict(py.connections) == dict(toml.connections)
    assert dict(py.parameters) == dict(toml.parameters)
    assert py.source == str(PY)
    np.testing.assert_array_equal(py.x0, toml.x0)
    for t, x, y in _points():
        np.testing.assert_allclose(py.rhs(t, x, y), toml.rhs(t, x, y), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(py.outputs(t, x, y), toml.outputs(t, x, y), rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(reduced_rhs(py, t, x), reduced_rhs(toml, t, x), rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(np.array(py.jac_g_y(t, x, y)), np.array(toml.jac_g_y(t, x, y)))


def test_overrides_reach_build() -> None:
    s = load(PY, alpha=0.2, x1_0=4.0)
    assert s.parameters["alpha"] == 0.2 and s.parameters["beta"] == 0.3
    np.testing.assert_array_equal(s.x0, [4.0, 0.5])
    # x1' = (beta*alpha - alpha) x1 at y = G(x).
    np.testing.assert_allclose(reduced_rhs(s, 0.0, np.array([1.0, 0.0])), [0.3 * 0.2 - 0.2, 0.2 - 0.3 * 0.2], rtol=1e-15)


def test_with_parameters_on_python_form() -> None:
    s = load(PY).with_parameters(beta=0.5)
    rep = check(s)
    np.testing.assert_allclose(rep.eigenvalues, [0.5 * 0.5 - 0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(rep.y0, [0.5, 0.25], rtol=1e-15)


def test_check_report_matches_toml() -> None:
    a, b = check(load(PY)), check(load(TOML))
    assert a.structure == b.structure and a.index1 and b.index1
    np.testing.assert_allclose(a.y0, b.y0, rtol=1e-15)
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, atol=1e-15)
    assert a.cond_I_minus_gy == pytest.approx(b.cond_I_minus_gy, rel=1e-14)


def test_unknown_override_names_file() -> None:
    with pytest.raises(ParameterError) as exc:
        load(PY, gamma=1.0)
    msg = str(exc.value)
    assert str(PY) in msg and "unknown parameter 'gamma'" in msg and "alpha" in msg


def test_loading_twice_is_independent() -> None:
    # Each load imports the file afresh and leaves no module behind in sys.modules.
    import sys

    before = set(sys.modules)
    a, b = load(PY, alpha=0.1), load(PY, alpha=0.9)
    assert a.parameters["alpha"] == 0.1 and b.parameters["alpha"] == 0.9
    assert not {m for m in set(sys.modules) - before if m.startswith("symdae_model_")}


# The README's minimal example ("Python model files") and its TOML form.
DECAY_PY = '''
from symdae.model.builder import ModelBuilder
from symdae.model.system import System

def build(k: float = 1.0, x0: float = 1.0) -> System:
    m = ModelBuilder("decay", source=__file__)
    kk = m.parameter("k", k)
    b = m.submodel("decay")
    c = b.parameter("c", 2.0)
    x = b.state("x", m.parameter("x0", x0))
    b.der("x", -kk * x)
    b.output("y", c * kk * x)
    return m.build({})
'''
DECAY_TOML = '''
[model]
name = "decay"
[parameters]
k = 1.0
x0 = 1.0
[submodels.decay]
parameters = { c = 2.0 }
states  = { x = "x0" }
der     = { x = "-k*x" }
outputs = { y = "c*k*x" }
'''


def test_readme_python_example_has_the_toml_global_names(tmp_path: Path) -> None:
    """Model-level parameters declared the simple way get bare global names, as in TOML."""
    (tmp_path / "decay.py").write_text(DECAY_PY, encoding="utf-8")
    (tmp_path / "decay.toml").write_text(DECAY_TOML, encoding="utf-8")
    for overrides in ({}, {"k": 3.0, "x0": 2.0}):
        py, toml = load(tmp_path / "decay.py", **overrides), load(tmp_path / "decay.toml", **overrides)
        assert dict(py.parameters) == dict(toml.parameters) == {"decay.c": 2.0, "k": overrides.get("k", 1.0),
                                                               "x0": overrides.get("x0", 1.0)}
        assert [str(s) for s in ca.symvar(py.p_sym)] == [str(s) for s in ca.symvar(toml.p_sym)]
        np.testing.assert_array_equal(py.x0, toml.x0)
        x, y = np.array([0.7]), np.zeros(1)
        np.testing.assert_allclose(py.rhs(0.0, x, y), toml.rhs(0.0, x, y), rtol=1e-15)
        np.testing.assert_allclose(py.outputs(0.0, x, y), toml.outputs(0.0, x, y), rtol=1e-15)
    assert load(tmp_path / "decay.py").with_parameters(k=5.0).parameters["k"] == 5.0


def test_model_parameters_are_shared_by_every_submodel() -> None:
    m = ModelBuilder("pair")
    a = m.submodel("a")
    k = m.parameter("k", 2.0)  # declared after submodel 'a' was started: still visible there
    b = m.submodel("b")
    xa, xb = a.state("x", 1.0), b.state("x", 1.0)
    a.der("x", -k * xa)
    b.der("x", -k * xb)
    a.output("y", k * xa)
    system = m.build({})
    assert dict(system.parameters) == {"k": 2.0}
    np.testing.assert_allclose(system.with_parameters(k=3.0).rhs(0.0, np.ones(2), np.zeros(1)), [-3.0, -3.0])


@pytest.mark.parametrize("order", ["model first", "submodel first"])
def test_model_parameter_clashing_with_a_submodel_name(order: str) -> None:
    m = ModelBuilder("clash", source="clash.py")
    if order == "model first":
        m.parameter("k", 1.0)
        with pytest.raises(ModelError, match=r"clash.py, submodel 'a'.*duplicate name 'k'"):
            m.submodel("a").parameter("k", 2.0)
    else:
        m.submodel("a").state("k", 1.0)
        with pytest.raises(ModelError, match=r"clash.py, submodel 'a'.*duplicate name 'k'"):
            m.parameter("k", 1.0)


def test_model_builder_rejects_duplicates() -> None:
    m = ModelBuilder("dup", source="dup.py")
    m.parameter("k", 1.0)
    with pytest.raises(ModelError, match="dup.py, field 'parameters': duplicate parameter 'k'"):
        m.parameter("k", 2.0)
    m.submodel("a")
    with pytest.raises(ModelError, match="dup.py: duplicate submodel name 'a'"):
        m.submodel("a")
