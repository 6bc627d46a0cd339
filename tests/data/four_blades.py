"""A hub with four stiffly attached blades whose stiffness moves with the hub angle: a cluster of
eight near-equal eigenvalue moduli (four oscillator pairs) far above the slow ones, for the
dominant split at rank 8 (issue 22: whole clusters, ranks above 2).

    hub:    theta' = omega,  omega' = -a sin(theta) + sum_i F_i / I      (F_i <- blade i)
    blade i: q_i' = v_i,  v_i' = -k (1 + b sin(theta)^2) (q_i - e_i) - c v_i,
             F_i = k (1 + b sin(theta)^2) (q_i - e_i) eps                 (e_i: the blade's rest offset)

The blades see theta through the hub's output; their stiffness k (1 + b sin^2 theta) is the
part of J that moves along the run (the four pairs at |lambda| ~ sqrt(k (1 + b sin^2 theta))).
"""

from __future__ import annotations

import casadi as ca

from symdae.model.builder import ModelBuilder
from symdae.model.system import System


def build(k: float = 1e6, b: float = 0.5, c: float = 2.0, a: float = 4.0, I: float = 1.0, eps: float = 1e-3,
          theta0: float = 0.8) -> System:
    m = ModelBuilder("four_blades", source=__file__, description="hub with four stiff blades (tests/data/four_blades.py)")
    p = {n: m.parameter(n, v) for n, v in {"k": k, "b": b, "c": c, "a": a, "I": I, "eps": eps, "theta0": theta0}.items()}
    hub = m.submodel("hub")
    theta, omega = hub.state("theta", p["theta0"]), hub.state("omega", 0.0)
    forces = [hub.input(f"F{i}") for i in range(1, 5)]
    hub.der("theta", omega)
    hub.der("omega", -p["a"] * ca.sin(theta) + sum(forces) / p["I"])
    hub.output("angle", theta)
    connections = {}
    for i in range(1, 5):
        bl = m.submodel(f"blade{i}")
        q, v = bl.state("q", 0.01 * i), bl.state("v", 0.0)
        th = bl.input("theta")
        stiff = p["k"] * (1 + p["b"] * ca.sin(th) ** 2)
        offset = 0.002 * (i - 2.5)
        bl.der("q", v)
        bl.der("v", -stiff * (q - offset) - p["c"] * v)
        bl.output("F", stiff * (q - offset) * p["eps"])
        connections[f"blade{i}.theta"] = "hub.angle"
        connections[f"hub.F{i}"] = f"blade{i}.F"
    return m.build(connections)
