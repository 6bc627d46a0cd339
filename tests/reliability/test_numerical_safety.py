"""Compiled and reference backends agree on every shipped model and every method (issue 7).

Property test (hypothesis) over randomised parameter values inside the documented ranges:

=========================  ==========================================================
model                      parameter ranges drawn (others at their file defaults)
=========================  ==========================================================
models/water_tanks.toml    alpha, beta in (0, 1) (open: [0.01, 0.99]); x1_0, x2_0 in [0, 2]
models/rotor.toml          Ks in [3e4, 3e6] (log-uniform, the thesis's range);
                           Omega in [5, 9] rad/s; phi1_0 in [-0.05, 0.05] rad
models/rotor_monolithic    the same as models/rotor.toml
models/heat.py             n = 10 grid nodes (fixed: a new n is a new system); D in
                           [0.05, 0.2]; G in [0.5, 4]; Pmax in [1, 20]; Tset in [0.5, 2];
                           w in [0.05, 0.5]
models/robertson.toml      k1 in [0.02, 0.08], k3 in [5e3, 2e4] (k2 = 3e7); h = 1e-5, 5e-5
models/elastic_rotor.py    modes = 1 (fixed: the size); Ks in {3e4, 3e5}; Omega in [5, 9]
models/beam_rotor.py       elements = 2 (fixed: the size); Ks in {3e4, 3e5}; Omega in [5, 9]
models/pollution.toml      k1 in [0.3, 0.4], k3 in [1e4, 1.5e4], k15 in [4e6, 5.6e6];
                           h = 1e-12, 2e-12 (explicit methods: O1D's rate 4.4e11)
models/orego.toml          s in [60, 90], w in [0.1, 0.2], q in [6e-6, 1.1e-5]; h = 1e-3, 5e-3
models/hires.toml          k_bind in [200, 360], E0 in [0.003, 0.008]; h = 1e-3, 5e-3
models/vdp.toml            mu in [10, 1e3], x1_0 in [1.5, 2.5]; h = 1e-4, 2e-4
models/drivetrain.toml     ks in [1e4, 1e6] (log-uniform), n in [2, 8]; h = 1e-5, 2e-5
models/chain.py            n = 15 masses (fixed: the size); k in [1e5, 1e6]; h = 1e-4, 2e-4
=========================  ==========================================================

For each draw every registered method (``symdae.methods.all_methods()``) runs 20-40 steps
in both backends with the default split (chosen once per draw, for heerk4); the exponential methods ``FULL_SPLIT_METHODS`` are
repeated with the ``full`` split (a dense S: the other code path of the C stepper).  The trajectories agree to 1e-8 relative to each
column's magnitude (``REL_TOL``), the time grids are identical, and the work counters (Newton
iterations, f and g evaluations) are equal.  If a run fails, both backends must fail
identically.  With a split that follows the solution (the analysis's default choice on
Robertson) the tolerance is 1e-8 (``REL_TOL_TRACKING``).

Parameters are run-time inputs of the generated C, so a draw costs no build, only its runs;
the number of draws is kept small (``DRAWS`` per model, ``DRAWS_OF`` for the expensive
ones).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from symdae.codegen.build import has_compiler
from symdae.errors import SolverError
from symdae.methods import all_methods, get_method
from symdae.model.loader import load
from symdae.simulate import resolve_split, simulate

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
pytestmark = pytest.mark.skipif(not has_compiler(), reason="no C compiler")

#: Parameter draws per model (each compiles once).
DRAWS = 3
#: Fewer draws for the models whose runs are expensive in the reference backend (or that run
#: the split analysis per draw): parameters are run-time inputs, so a draw costs runs, not builds.
DRAWS_OF = {"robertson.toml": 1, "elastic_rotor.py": 1, "beam_rotor.py": 1, "rotor_monolithic.toml": 2, "rotor.toml": 2, "heat.py": 2,
            "hires.toml": 1, "pollution.toml": 1, "orego.toml": 1, "vdp.toml": 1, "drivetrain.toml": 1, "chain.py": 1, "transport.py": 1}
#: Robertson in its first 20 steps: the output y3 = 1 - y1 - y2 is ~1e-8 and computed by
#: cancellation, so its round-off (1e-16 absolute) is ~1e-8 of its magnitude; the backends'
#: independent phi-functions (``full`` split) move y1 in its last digits: measured 1.5e-7 of
#: y3's magnitude (about 1e-15 absolute) and 7.9e-9 of y2's.
REL_TOL_OF = {"robertson.toml": 1e-5}
#: Exponential methods also run with the dense ``full`` split.
FULL_SPLIT_METHODS = ("expeuler", "hochost4")
#: The backends solve the consistent y0 and form the block coefficients independently (the
#: compiled one in C since parameters are run-time inputs: its own Newton iteration, stopped
#: at the Newton tolerance, and its own phi kernel), so they agree to that tolerance, not to
#: round-off: measured up to 1.2e-9 of a column's magnitude (rotor, phi1_0 = 2e-308, Euler).
REL_TOL = 1e-8
#: Splits that follow the solution: the backends track S with their own linear algebra (C
#: subspace iteration and closed-form cores, NumPy QR and SciPy phi-functions), so S differs
#: in its last digits and a fast state (Robertson's y2 ~ 1e-6 in its transient) inherits
#: that: measured up to 3e-9 of the state's magnitude, 1e-14 absolute.
TRACKING = ("dominant", "relinearised")
REL_TOL_TRACKING = 1e-8

unit_open = st.floats(min_value=0.01, max_value=0.99)
level = st.floats(min_value=0.0, max_value=2.0)
rotor_params = st.fixed_dictionaries({
    "Ks": st.floats(min_value=math.log10(3e4), max_value=math.log10(3e6)).map(lambda e: float(10.0**e)),
    "Omega": st.floats(min_value=5.0, max_value=9.0),
    "phi1_0": st.floats(min_value=-0.05, max_value=0.05),
})

#: model file -> (parameter strategy, step sizes to draw from)
CASES = {
    "water_tanks.toml": (st.fixed_dictionaries({"alpha": unit_open, "beta": unit_open, "x1_0": level, "x2_0": level}),
                         [0.01, 0.05, 0.1]),
    "rotor.toml": (rotor_params, [1e-4, 2e-4, 5e-4]),
    "rotor_monolithic.toml": (rotor_params, [1e-4, 2e-4, 5e-4]),
    "msd.toml": (st.fixed_dictionaries({"m": st.floats(0.5, 2.0), "c": st.floats(0.0, 1.0), "k": st.floats(1.0, 10.0),
                                        "x0": st.floats(-0.5, 0.5)}), [0.01, 0.02, 0.05]),
}
CASES["robertson.toml"] = (st.fixed_dictionaries({
    "k1": st.floats(0.02, 0.08), "k3": st.floats(5e3, 2e4)}), [1e-5, 5e-5])
CASES["elastic_rotor.py"] = (st.fixed_dictionaries({
    "modes": st.just(1), "Ks": st.sampled_from([3e4, 3e5]),
    "Omega": st.floats(min_value=5.0, max_value=9.0)}), [1e-4, 2e-4])
CASES["beam_rotor.py"] = (st.fixed_dictionaries({
    "elements": st.just(2), "Ks": st.sampled_from([3e4, 3e5]),
    "Omega": st.floats(min_value=5.0, max_value=9.0)}), [1e-4, 2e-4])
CASES["hires.toml"] = (st.fixed_dictionaries({
    "k_bind": st.floats(200.0, 360.0), "E0": st.floats(0.003, 0.008)}), [1e-3, 5e-3])
# pollution: O1D's rate k18 + k19 = 4.4e11 (linear) bounds the explicit methods' stable step
# (euler: 2 / 4.4e11 = 4.5e-12), so 20-40 steps cover t <~ 8e-11: the first instants of the fast
# O1D and O3P transients
CASES["pollution.toml"] = (st.fixed_dictionaries({
    "k1": st.floats(0.3, 0.4), "k3": st.floats(1e4, 1.5e4), "k15": st.floats(4e6, 5.6e6)}), [1e-12, 2e-12])
CASES["orego.toml"] = (st.fixed_dictionaries({
    "s": st.floats(60.0, 90.0), "w": st.floats(0.1, 0.2), "q": st.floats(6e-6, 1.1e-5)}), [1e-3, 5e-3])
CASES["vdp.toml"] = (st.fixed_dictionaries({"mu": st.floats(10.0, 1e3), "x1_0": st.floats(1.5, 2.5)}), [1e-4, 2e-4])
CASES["drivetrain.toml"] = (st.fixed_dictionaries({
    "ks": st.floats(min_value=4.0, max_value=6.0).map(lambda e: float(10.0**e)), "n": st.floats(2.0, 8.0)}), [1e-5, 2e-5])
CASES["transport.py"] = (st.fixed_dictionaries({
    "n": st.just(12), "v": st.floats(0.5, 2.0), "D": st.floats(0.002, 0.01), "k": st.floats(0.5, 4.0)}), [1e-3, 2e-3])
CASES["chain.py"] = (st.fixed_dictionaries({"n": st.just(15), "k": st.floats(1e5, 1e6)}), [1e-4, 2e-4])
if (MODELS / "heat.py").is_file():
    CASES["heat.py"] = (st.fixed_dictionaries({
        "n": st.just(10), "D": st.floats(0.05, 0.2), "G": st.floats(0.5, 4.0), "Pmax": st.floats(1.0, 20.0),
        "Tset": st.floats(0.5, 2.0), "w": st.floats(0.05, 0.5)}), [1e-3, 5e-3])


#: Magnitudes below this are compared absolutely (see _rel): 1e20 above the smallest normal number.
TINY = 1e-288


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest deviation relative to each column's magnitude, floored at 1e-9 of the largest
    column: the backends compute the phi-function coefficients of dense S blocks with
    independent kernels (C Taylor/closed forms, SciPy expm), which agree to round-off relative
    to the block, not relative to a state that is 1e-20 of its neighbours (the far end of the
    heat rod early in a run). The absolute floor :data:`TINY` keeps subnormal arithmetic out:
    a rotor started at phi1_0 = 1e-300 has products below 2.2e-308 that hold fewer digits
    (the backends then differ by 5 % of 1e-300, i.e. by 5e-302)."""
    if not a.size:
        return 0.0
    col = np.max(np.abs(b), axis=0)
    scale = np.maximum(col, max(1e-9 * float(np.max(col, initial=0.0)), TINY))
    return float(np.max(np.abs(a - b) / scale))


def _run(system, method: str, h: float, n: int, split: str | None, backend: str):  # noqa: ANN001, ANN202
    try:
        return simulate(system, method=method, step=h, until=system.t0 + n * h, split=split, backend=backend)
    except SolverError as exc:
        return exc


def _agree(system, method: str, h: float, n: int, split: str | None, outcomes: Counter) -> None:  # noqa: ANN001
    ref = _run(system, method, h, n, split, "python")
    cmp = _run(system, method, h, n, split, "compiled")
    where = f"{system.name} {method} split={getattr(split, 'name', split)} h={h} n={n} params={dict(system.parameters)}"
    if isinstance(ref, SolverError) or isinstance(cmp, SolverError):
        assert isinstance(ref, SolverError) and isinstance(cmp, SolverError), f"only one backend failed: {where}: {ref} / {cmp}"
        a, b = ref.info, cmp.info
        assert (a.kind, a.step, a.variable) == (b.kind, b.step, b.variable), where
        outcomes["failed identically"] += 1
        return
    assert np.array_equal(ref.t, cmp.t), where
    tol = max(REL_TOL_TRACKING if ref.split in TRACKING else REL_TOL, REL_TOL_OF.get(Path(system.source).name, 0.0))
    assert _rel(cmp.x, ref.x) < tol, f"x differs by {_rel(cmp.x, ref.x):.3g}: {where}"
    assert _rel(cmp.y, ref.y) < tol, f"y differs by {_rel(cmp.y, ref.y):.3g}: {where}"
    assert (ref.stats.newton_iterations, ref.stats.f_evaluations, ref.stats.g_evaluations) == (
        cmp.stats.newton_iterations, cmp.stats.f_evaluations, cmp.stats.g_evaluations), where
    outcomes["agreed"] += 1


METHODS = [m.name for m in all_methods()]


@pytest.mark.parametrize("model", sorted(CASES))
def test_backends_agree_over_random_parameters(model: str) -> None:
    params, steps = CASES[model]
    draws = DRAWS_OF.get(model, DRAWS)
    outcomes: Counter[str] = Counter()

    @settings(max_examples=draws, deadline=None, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
    @given(values=params, h=st.sampled_from(steps), n=st.integers(20, 40))
    def prop(values: dict, h: float, n: int) -> None:
        system = load(MODELS / model, **values)
        # the default split, chosen once per draw (for heerk4), given to every exponential
        # method: the analysis's choice, without an analysis per method
        default = resolve_split(system, get_method("heerk4"), None, h)
        for method in all_methods():
            _agree(system, method.name, h, n, default if method.exponential else None, outcomes)
            if method.name in FULL_SPLIT_METHODS:
                _agree(system, method.name, h, n, "full", outcomes)

    prop()
    # The ranges and steps are chosen so that the runs complete (agreement of failures alone proves little).
    assert outcomes["agreed"] >= draws * len(METHODS) * 0.9, outcomes


def test_every_shipped_model_is_covered() -> None:
    shipped = {p.name for p in MODELS.iterdir() if p.suffix in (".toml", ".py")}
    assert shipped <= set(CASES), shipped - set(CASES)
    assert len(METHODS) >= 8


def test_backends_agree_at_tiny_amplitudes() -> None:
    """A draw hypothesis found: the rotor started at phi1_0 = 6e-81 (a linear regime, so the run is
    1e-70 times the one at 6e-11). The reference backend's consistent outputs once stopped at the
    guess y = 0, whose residual (1e-151) passed the absolute part of the Newton test before any
    iteration: 11 % off at the end, where the compiled backend, which always iterates once, scaled exactly."""
    params = {"Ks": 1e5, "Omega": 5.0}
    tiny = load(MODELS / "rotor.toml", phi1_0=6.019131831871562e-81, **params)
    _agree(tiny, "euler", 1e-4, 20, None, Counter())
    moderate = load(MODELS / "rotor.toml", phi1_0=6.019131831871562e-11, **params)
    for backend in ("python", "compiled"):
        a = simulate(tiny, method="euler", step=1e-4, until=2e-3, backend=backend)
        b = simulate(moderate, method="euler", step=1e-4, until=2e-3, backend=backend)
        col = np.max(np.abs(b.x), axis=0)
        linear = col >= 1e-3 * col.max()  # the other states are of second order in phi1_0 (1e-70 x 1e-11 smaller here)
        assert linear.sum() >= 4
        np.testing.assert_allclose(a.x[:, linear], 1e-70 * b.x[:, linear], rtol=1e-8, atol=0)
