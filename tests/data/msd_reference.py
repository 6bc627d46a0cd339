"""Shared by the driven-input tests: the independent reference for ``models/msd.toml``
(m x'' + c x' + k x = F(t)), scipy's DOP853 at rtol 1e-13 restarted at every break of F
(tests/convergence/test_input_orders.py, tests/runtime/test_adaptive_inputs.py,
tests/runtime/test_dense_output.py)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

#: The parameters and initial position of models/msd.toml.
M, C, K, X0 = 1.0, 0.4, 4.0, 0.1


def msd_position(force: Callable[[float], float], t_eval: np.ndarray, breaks: Sequence[float] = ()) -> np.ndarray:
    """``x(t_eval)`` of the mass, from ``x(0) = X0``, ``x'(0) = 0`` to ``t_eval[-1]``, the
    integration restarted at each time of ``breaks`` (a kink or jump of ``force``)."""
    t_end = float(t_eval[-1])
    edges = (0.0, *breaks, t_end)
    z, out = np.array([X0, 0.0]), []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = t_eval[(t_eval >= a) & ((t_eval < b) | (b == t_end))]
        r = solve_ivp(lambda t, s: [s[1], (-K * s[0] - C * s[1] + force(t)) / M], (a, b), z,
                      method="DOP853", rtol=1e-13, atol=1e-15, t_eval=sel, dense_output=True)
        out.append(r.y[0])
        z = r.sol(b)
    return np.concatenate(out)
