"""Reactive transport in a pipe with a recirculation tank: a 1-D advection-diffusion-reaction
equation coupled algebraically to a lumped mixing tank (Python-form model file;
``symdae.load("models/transport.py", n=400)``).  The non-normal operator of issue 23: its
stiff linear part is a banded, non-symmetric block that no diagonal scaling makes symmetric.

Physics (dimensionless units)
-----------------------------
``pipe`` (submodel 1, ``n`` states): a species of concentration ``c(x, t)`` carried with the
velocity ``v`` along ``0 <= x <= L``, diffusing with ``D`` and consumed by a second-order
reaction::

    c_t + v c_x = D c_xx - k c^2

on the cell centres ``x_i = (i - 1/2) dx``, ``i = 1..n``, ``dx = L / n``:

* advection by the second-order upwind (backward, three-point) difference
  ``c_x ~ (3 c_i - 4 c_{i-1} + c_{i-2}) / (2 dx)`` (first-order upwind in the first cell);
* diffusion by central differences ``D (c_{i-1} - 2 c_i + c_{i+1}) / dx^2``;
* inlet ``x = 0``: the ghost value ``c_0 = c_in`` (an input: the tank's outlet);
* outlet ``x = L``: zero gradient, ``c_{n+1} = c_n``.

  Output: the outlet concentration ``c_out = c_n``.

``tank`` (submodel 2, 1 state ``ct``): a mixing tank of volume ``V`` fed by the pipe's
outflow and a fresh feed ``c_feed`` at the rate ``F``, drained at the same rates::

    V ct' = Q (c_ret - ct) + F (c_feed - ct)

  where the returned concentration ``c_ret`` is the pipe outlet. Output: the concentration
  ``c_in`` sent into the pipe, the tank's contents mixed with a bypass fraction ``beta`` of
  the returned stream: ``c_in = (1 - beta) ct + beta c_ret`` (direct feed-through).

Coupling: ``pipe.c_in = tank.c_in`` and ``tank.c_ret = pipe.c_out``; ``c_in`` depends on
``c_out`` and ``c_out`` on states only, so there is no algebraic loop; the system is index 1
for every ``n``.

The stiff linear part ``S`` (declared, :meth:`stiff_part`): the pipe's advection-diffusion
matrix with the inlet term left out (it holds the tank's output) — lower bandwidth 2, upper
bandwidth 1, constant entries.  Its pattern is not symmetric (the second subdiagonal has no
transposed partner), so no diagonal scaling makes it symmetric: the modal phi-functions do
not apply.  The cell Peclet number is ``v dx / D`` and the pipe's ``Pe = v L / D`` (default
``v = 1``, ``D = 0.005``: ``Pe = 200``; ``n = 400``: ``v dx / D = 0.5``).  Its eigenvalues
reach ``|lambda| ~ 4 D / dx^2 + 2 v / dx`` (``~ 4.8e3`` for the defaults), so classical RK4
needs ``h <~ 6e-4``.

The reaction ``-k c^2`` and the coupling through ``c_in`` stay in ``f - S x``.

Parameters (defaults): ``n = 400`` (cells, an integer >= 3), ``L = 1``, ``v = 1``,
``D = 0.005``, ``k = 2``, ``V = 0.5``, ``Q = 1``, ``F = 0.2``, ``c_feed = 1``, ``beta = 0.1``,
``ct0 = 1`` (the tank starts full of the species, the pipe empty).
"""

from __future__ import annotations

import casadi as ca

from symdae.errors import ModelError
from symdae.model.builder import ModelBuilder
from symdae.model.system import System


def advection_diffusion(n: int, dx: ca.SX, v: ca.SX, D: ca.SX) -> ca.SX:
    """The ``n x n`` matrix ``A`` of the pipe's discretisation without the inlet term:
    ``c' = A c + b c_in`` (module docstring), entries as expressions of the parameters."""
    A = ca.SX.zeros(n, n)
    a = v / dx
    d = D / dx**2
    for i in range(n):
        if i == 0:  # first-order upwind, ghost c_0 = c_in (in b)
            A[i, i] += -a
        else:  # second-order upwind; the ghost c_0 of cell 2 is in b
            A[i, i] += -1.5 * a
            A[i, i - 1] += 2.0 * a
            if i >= 2:
                A[i, i - 2] += -0.5 * a
        A[i, i] += -2.0 * d
        if i >= 1:
            A[i, i - 1] += d
        if i + 1 < n:
            A[i, i + 1] += d
        else:  # zero gradient at the outlet: c_{n+1} = c_n
            A[i, i] += d
    return A


def build(
    n: int = 400,
    L: float = 1.0,
    v: float = 1.0,
    D: float = 0.005,
    k: float = 2.0,
    V: float = 0.5,
    Q: float = 1.0,
    F: float = 0.2,
    c_feed: float = 1.0,
    beta: float = 0.1,
    ct0: float = 1.0,
) -> System:
    """The pipe (``n`` cells) coupled to the recirculation tank."""
    if float(n) != int(n) or int(n) < 3:
        raise ModelError(f"{__file__}: parameter 'n' (cells) must be an integer >= 3, got {n!r}")
    n = int(n)
    m = ModelBuilder("transport", source=__file__,
                     description=f"1-D advection-diffusion-reaction on {n} cells (second-order upwind) coupled "
                     "to a recirculation tank")
    values = {"L": L, "v": v, "D": D, "k": k, "V": V, "Q": Q, "F": F, "c_feed": c_feed, "beta": beta, "ct0": ct0}
    p = {name: m.parameter(name, value) for name, value in values.items()}

    pipe = m.submodel("pipe")
    c = ca.vertcat(*[pipe.state(f"c{i}", 0.0) for i in range(1, n + 1)])
    c_in = pipe.input("c_in")
    dx = p["L"] / n
    A = advection_diffusion(n, dx, p["v"], p["D"])
    a, d = p["v"] / dx, p["D"] / dx**2
    inlet = ca.SX.zeros(n)
    inlet[0] = a + d          # cell 1: upwind and diffusion from the ghost c_0 = c_in
    inlet[1] = -0.5 * a       # cell 2: the second-order upwind's c_{i-2} = c_0
    rhs = A @ c + inlet * c_in - p["k"] * c**2
    for i in range(n):
        pipe.der(f"c{i + 1}", rhs[i])
    pipe.stiff_part(A)
    pipe.output("c_out", c[n - 1])

    tank = m.submodel("tank")
    ct = tank.state("ct", p["ct0"])
    c_ret = tank.input("c_ret")
    tank.der("ct", (p["Q"] * (c_ret - ct) + p["F"] * (p["c_feed"] - ct)) / p["V"])
    tank.output("c_in", (1 - p["beta"]) * ct + p["beta"] * c_ret)

    return m.build({"pipe.c_in": "tank.c_in", "tank.c_ret": "pipe.c_out"})
