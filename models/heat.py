"""Heated rod with a thermostat-controlled heater: a discretised 1-D heat equation coupled
algebraically to a lumped heater (Python-form model file; ``symdae.load("models/heat.py", n=100)``).

Physics (dimensionless units)
-----------------------------
``rod`` (submodel 1, ``n`` states): the heat equation ``u_t = D u_xx`` on ``0 <= x <= L``,
discretised by second-order central differences on the nodes ``x_i = i dx``,
``i = 1..n``, ``dx = L / (n + 1)``::

    u_i' = D / dx^2 (u_{i-1} - 2 u_i + u_{i+1}),     i = 1..n

* right end ``x = L``: held at the ambient temperature, ``u_{n+1} = T_amb`` (Dirichlet);
* left end ``x = 0``: heated with the flux ``q`` (an input) through the boundary,
  ``-k u_x(0) = q``, discretised ``k (u_0 - u_1) / dx = q``, i.e. the ghost value
  ``u_0 = u_1 + q dx / k``; so ``u_1' = D/dx^2 (u_2 - u_1) + D q / (k dx)``.

  Outputs: the boundary temperature ``Tb = u_1 + q dx / k`` (depends on the input ``q``:
  direct feed-through) and the sensor temperature ``Tsense = u_m`` at the middle node
  ``m = (n + 1) // 2``.

``heater`` (submodel 2, 1 state ``Th``): a lumped heater of heat capacity ``Ch``, powered by
a smooth thermostat and losing heat into the rod through a contact conductance ``G``::

    Ch Th' = P - q,   P = Pmax (1 + tanh((Tset - Tsense) / w)) / 2,   q = G (Th - Tb)

  Output: the flux ``q`` (depends on the input ``Tb``: direct feed-through).

Algebraic coupling: ``q`` needs ``Tb`` and ``Tb`` needs ``q`` (a genuine algebraic loop,
affine in ``(q, Tb)``; ``I - dg/dy`` has determinant ``1 + G dx / k``, so the system is
index 1 for every ``n``).

Stiffness: the discrete operator ``D/dx^2 tridiag(1, -2, 1)`` (first row ``-1, 1`` from the
flux boundary) has eigenvalues down to about ``-4 D / dx^2`` (``~ -1.0e3`` for the defaults
``n = 50``, ``D = 0.1``): classical RK4 needs ``h <~ 2.8 dx^2 / (4 D) ~ 2.7e-3``.  All its
entries are constant, so the ``structural`` split finds exactly this operator
(a block of ``S``, plus the heater's ``-G / Ch``); what stays in ``fbar`` is the boundary
flux (``~ D G / (k dx)``), the ambient term, the coupling through ``Tb`` and the thermostat.

Parameters (defaults): ``n = 50`` (grid size, an integer), ``L = 1``, ``D = 0.1``, ``k = 1``,
``T_amb = 0``, ``Ch = 1``, ``G = 2``, ``Pmax = 10``, ``Tset = 1``, ``w = 0.1``, ``Th0 = 0``
(initial heater temperature; the rod starts at ``T_amb``).
"""

from __future__ import annotations

import casadi as ca

from symdae.errors import ModelError
from symdae.model.builder import ModelBuilder
from symdae.model.system import System


def build(
    n: int = 50,
    L: float = 1.0,
    D: float = 0.1,
    k: float = 1.0,
    T_amb: float = 0.0,
    Ch: float = 1.0,
    G: float = 2.0,
    Pmax: float = 10.0,
    Tset: float = 1.0,
    w: float = 0.1,
    Th0: float = 0.0,
) -> System:
    """The heated rod (``n`` grid nodes) coupled to the thermostat-controlled heater."""
    if float(n) != int(n) or int(n) < 2:
        raise ModelError(f"{__file__}: parameter 'n' (grid size) must be an integer >= 2, got {n!r}")
    n = int(n)
    m = ModelBuilder("heat", source=__file__,
                     description=f"1-D heat equation on {n} nodes (flux-heated left end, ambient right end) "
                     "coupled algebraically to a thermostat-controlled heater")
    values = {"L": L, "D": D, "k": k, "T_amb": T_amb, "Ch": Ch, "G": G, "Pmax": Pmax, "Tset": Tset, "w": w, "Th0": Th0}
    p = {name: m.parameter(name, value) for name, value in values.items()}

    rod = m.submodel("rod")
    u = [rod.state(f"u{i}", p["T_amb"]) for i in range(1, n + 1)]
    q = rod.input("q")
    dx = p["L"] / (n + 1)
    c = p["D"] / dx**2
    ghost_left = u[0] + q * dx / p["k"]
    ext = [ghost_left, *u, p["T_amb"]]
    for i in range(1, n + 1):
        rod.der(f"u{i}", c * (ext[i - 1] - 2 * ext[i] + ext[i + 1]))
    rod.output("Tb", ghost_left)
    rod.output("Tsense", u[(n + 1) // 2 - 1])

    heater = m.submodel("heater")
    Th = heater.state("Th", p["Th0"])
    Tb = heater.input("Tb")
    Tsense = heater.input("Tsense")
    flux = p["G"] * (Th - Tb)
    power = p["Pmax"] * (1 + ca.tanh((p["Tset"] - Tsense) / p["w"])) / 2
    heater.der("Th", (power - flux) / p["Ch"])
    heater.output("q", flux)

    return m.build({"rod.q": "heater.q", "heater.Tb": "rod.Tb", "heater.Tsense": "rod.Tsense"})
