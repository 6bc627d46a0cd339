"""Driven inputs keep the convergence order when they are smooth, and lose it at a jump.

``models/msd.toml`` (m x'' + c x' + k x = F) driven by ``F(t)``; the reference solution
is scipy's DOP853 at ``rtol = 1e-13`` (an independent solver).  Errors are the maximum
over the grid of ``|x_n - x(t_n)|``; orders are fitted log-log slopes.
"""

from __future__ import annotations

import numpy as np
import pytest

from data.msd_reference import msd_position
from symdae.model.loader import load
from symdae.simulate import simulate

T_END = 2.0
STEPS = (0.04, 0.02, 0.01, 0.005)


def _order(method: str, split: str, signal, force, breaks=(), backend="python") -> tuple[float, list[float]]:
    system = load("models/msd.toml")
    errs = []
    for h in STEPS:
        sol = simulate(system, method=method, step=h, until=T_END, split=split, backend=backend, inputs={"F": signal})
        errs.append(float(np.max(np.abs(sol["mass.x"] - msd_position(force, sol.t, breaks)))))
    slope = np.polyfit(np.log(STEPS), np.log(errs), 1)[0]
    return float(slope), errs


@pytest.mark.parametrize(("method", "split", "order"), [("herk2", "none", 2), ("herk4", "none", 4), ("heerk4", "full", 4)])
def test_smooth_input_keeps_the_order(method, split, order):
    slope, errs = _order(method, split, lambda t: np.sin(3.0 * t), lambda t: np.sin(3.0 * t))
    assert abs(slope - order) < 0.3, (slope, errs)


def test_smooth_input_order_in_the_compiled_backend():
    slope, errs = _order("heerk4", "full", lambda t: np.cos(2.0 * t) + t, lambda t: np.cos(2.0 * t) + t, backend="compiled")
    assert abs(slope - 4) < 0.3, (slope, errs)


def test_a_jump_between_grid_points_drops_the_order_to_one():
    """A step in F at t = 1/3 (never a grid point of these steps): first order, as the README says."""
    jump = 1.0 / 3.0
    slope, errs = _order("herk4", "none", lambda t: np.where(t >= jump, 1.0, 0.0), lambda t: 1.0 if t >= jump else 0.0,
                         breaks=(jump,))
    assert 0.6 < slope < 1.5, (slope, errs)
