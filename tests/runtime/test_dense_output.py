"""Dense output of adaptive runs (issue 24, point 4): the output grid does not end the steps.

The rows at grid times inside a step are the cubic Hermite interpolant of x between the step's
ends (x and f = x' there; local error O(h^4)), y solved there; a step with a grid time inside
also meets the tolerance with the interpolation's estimated error, else it ends at the grid
time (``sd_adapt.dense`` in sd_stepper.h).  References: DOP853 at rtol 1e-13 (scipy) for the
driven mass-spring-damper, the closed-form damped oscillation for the undriven one.
"""

from __future__ import annotations

import numpy as np
import pytest

from data.msd_reference import C, K, M, X0, msd_position
from symdae.model.loader import load
from symdae.runtime.limits import CHUNK_ROWS
from symdae.simulate import simulate

ROOT = "models/"


def force(t):
    return np.sin(3.0 * t)


@pytest.fixture(scope="module")
def msd():
    return load(ROOT + "msd.toml")


def _free(t: np.ndarray) -> np.ndarray:
    a, wd = C / (2 * M), np.sqrt(K / M - (C / (2 * M)) ** 2)
    return np.exp(-a * t) * (X0 * np.cos(wd * t) + X0 * a / wd * np.sin(wd * t))


def _driven(msd, rtol, output_step, backend="compiled"):
    return simulate(msd, method="herk4", until=2.0, rtol=rtol, split="none", backend=backend, inputs={"F": force},
                    output_step=output_step)


def test_the_output_grid_does_not_end_the_steps(msd):
    free = _driven(msd, 1e-6, None)
    fine = _driven(msd, 1e-6, 1e-3)
    assert len(fine.t) == 2001
    assert len(fine.step_h) <= 1.05 * len(free.step_h) < 200  # without dense output: at least 2000 steps
    assert np.count_nonzero(np.isin(fine.t, fine.step_t)) < 200


def test_dense_rows_meet_the_tolerance_and_follow_it(msd):
    errs = []
    for rtol in (1e-5, 1e-7, 1e-9):
        sol = _driven(msd, rtol, 1e-3)
        errs.append(float(np.max(np.abs(sol["mass.x"] - msd_position(force, sol.t)))))
        assert errs[-1] <= 10 * rtol, errs
    assert errs[1] <= errs[0] / 10 and errs[2] <= errs[1] / 10, errs


@pytest.mark.parametrize(("method", "split", "order"), [("herk4", "none", 4), ("heerk4", "full", 4), ("herk2", "none", 2)])
def test_interpolated_rows_converge_with_the_step(msd, method, split, order):
    """Steps fixed at H (h0 = h_max = H, a tolerance that accepts them): the error at the rows
    between the step ends falls as H^min(p, 4) (Hermite: local O(h^4)); heerk4 with the whole
    linear part in S is exact at the step ends, so its rows show the interpolation alone."""
    hs, errs = (0.2, 0.1, 0.05, 0.025), []
    for H in hs:
        sol = simulate(msd, method=method, until=4.0, rtol=0.9, atol=1.0, h0=H, h_max=H, split=split, output_step=H / 7)
        inside = ~np.isin(sol.t, sol.step_t)
        assert inside.sum() > len(sol.step_h)
        errs.append(float(np.max(np.abs(sol["mass.x"][inside] - _free(sol.t[inside])))))
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert abs(slope - order) < 0.3, (slope, errs)


def test_an_inaccurate_interpolation_ends_the_steps_on_the_grid(msd):
    """heerk4 with S holding the whole (linear) model: the embedded estimate is zero, the steps
    would grow without bound; the interpolation's own estimate keeps the rows accurate."""
    for rtol in (1e-4, 1e-8):
        sol = simulate(msd, method="heerk4", until=10.0, rtol=rtol, split="full", output_step=0.01)
        assert np.max(np.abs(sol["mass.x"] - _free(sol.t))) <= 10 * rtol * X0


def test_the_rotor_lands_on_its_grid_where_a_cubic_would_miss():
    """On the rotor (blade lag oscillation, Omega h ~ 1 at the estimate's steps) a cubic over the
    estimate's steps would miss the tolerance: the steps end on the grid, as without dense output."""
    rotor = load(ROOT + "rotor.toml", Ks=3e6)
    free = simulate(rotor, method="heerk4", until=2.0, rtol=1e-5, split="dominant")
    grid = simulate(rotor, method="heerk4", until=2.0, rtol=1e-5, split="dominant", output_step=0.01)
    assert len(free.step_h) < 0.7 * len(grid.step_h)
    assert np.count_nonzero(np.isin(grid.t, grid.step_t)) >= 0.98 * len(grid.t[1:])


def test_backends_take_the_same_steps_and_rows_across_chunks(msd):
    """More rows than one sd_evolve call stores: both backends end the chunk at the same row."""
    kw = dict(rtol=1e-8, output_step=2.0 / (2.5 * CHUNK_ROWS))
    c, p = _driven(msd, backend="compiled", **kw), _driven(msd, backend="python", **kw)
    assert len(c.t) > 2 * CHUNK_ROWS
    np.testing.assert_allclose(c.step_h, p.step_h, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(c.t, p.t)
    np.testing.assert_allclose(c.x, p.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(c.y, p.y, rtol=0, atol=1e-12)
