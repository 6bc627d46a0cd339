"""Python-form model file equivalent to models/water_tanks.toml (thesis Appendix B).

symdae loads it with ``symdae.model.loader.load("tests/data/two_tanks.py", alpha=0.2)``:
the loader imports this file and calls ``build(**overrides)``, which must return a
:class:`symdae.model.system.System`.  Parameter overrides are plain keyword arguments.

    tank1:  x' = u - alpha*x,  y = alpha*x      (u <- tank2.y)
    tank2:  x' = u - beta*u,   y = beta*u       (u <- tank1.y)
"""

from __future__ import annotations

from symdae.model.builder import ModelBuilder
from symdae.model.system import System


def build(alpha: float = 0.5, beta: float = 0.3, x1_0: float = 1.0, x2_0: float = 0.5) -> System:
    """The two coupled water tanks; parameters as in models/water_tanks.toml."""
    m = ModelBuilder("water_tanks", source=__file__,
                     description="Appendix B water tanks, Python form (tests/data/two_tanks.py)")
    # Model-level parameters: bare global names, visible in every submodel (TOML [parameters]).
    a, b = m.parameter("alpha", alpha), m.parameter("beta", beta)
    level0 = {"tank1": m.parameter("x1_0", x1_0), "tank2": m.parameter("x2_0", x2_0)}

    t1 = m.submodel("tank1")
    x1, u1 = t1.state("x", level0["tank1"]), t1.input("u")  # initial value: an expression of parameters
    t1.der("x", u1 - a * x1)
    t1.output("y", a * x1)

    t2 = m.submodel("tank2")
    t2.state("x", level0["tank2"])
    u2 = t2.input("u")
    t2.der("x", u2 - b * u2)
    t2.output("y", b * u2)

    return m.build({"tank2.u": "tank1.y", "tank1.u": "tank2.y"})
