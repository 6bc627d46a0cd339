"""The compiled stepper's LU of the algebraic loops (``lu_factor``/``lu_solve``/``lu_solve_t`` in
sd_stepper.c) on a loop that needs row interchanges after the first column.

``lu_factor`` interchanged whole rows (LAPACK's storage) while the solves applied the
interchanges between the elimination steps (LINPACK's), so a loop of three or more outputs
whose pivots moved after the first column was solved wrongly: the Newton iteration of the
outputs converged slowly or not at all, and the partial Jacobians of a state-following split
(dG/dx through the loop) were wrong. It surfaced as a dominant split of rank 4 whose bases
disagreed with the reference backend's. Here a 4-output affine loop ``M y = b(x)`` with such
pivots: the compiled outputs must equal ``numpy.linalg.solve`` at the start and along a run,
and a tracking split's runs must equal the reference backend's.
"""

from __future__ import annotations

import numpy as np
import pytest

from symdae.codegen.build import has_compiler
from symdae.model.builder import ModelBuilder
from symdae.simulate import simulate

pytestmark = pytest.mark.skipif(not has_compiler(), reason="needs a C compiler")

#: I - dg/dy of the loop: after equilibration its pivots move in columns 2 and 3 as well.
M = np.array([[1.0, 2.0, 0.0, 0.0], [3.0, 0.01, 1.0, 0.0], [0.0, 5.0, 0.02, 1.0], [1.0, 0.0, 4.0, 0.03]])


def _loop_model():  # noqa: ANN202
    m = ModelBuilder("pivots", source=__file__, description="a 4-output affine loop needing row interchanges")
    subs = [m.submodel(f"s{i}") for i in range(4)]
    x = [sub.state("x", 0.1 * (i + 1)) for i, sub in enumerate(subs)]
    conn = {}
    for i, sub in enumerate(subs):
        ins = {j: sub.input(f"y{j}") for j in range(4) if j != i}
        # y_i = b_i(x_i) + sum_j (I - M)_ij y_j, i.e. M y = b
        b = 1.0 + x[i] + 0.5 * x[i] ** 2
        y_i = b + sum((-M[i, j]) * ins[j] for j in ins)
        # (I - M)_ii y_i: fold the diagonal into the output as y_i = (b + ...)/M_ii
        sub.output("y", y_i / M[i, i])
        sub.der("x", -x[i] + 0.1 * ins[(i + 1) % 4])
        for j in ins:
            conn[f"s{i}.y{j}"] = f"s{j}.y"
    return m.build(conn)


def _exact_outputs(x: np.ndarray) -> np.ndarray:
    return np.linalg.solve(M, 1.0 + x + 0.5 * x**2)


def test_a_loop_needing_row_interchanges_is_solved_exactly() -> None:
    system = _loop_model()
    sol = simulate(system, method="heerk4", step=1e-2, until=0.5, split="none", backend="compiled")
    for k in (0, len(sol.t) // 2, len(sol.t) - 1):
        np.testing.assert_allclose(sol.y[k], _exact_outputs(sol.x[k]), rtol=1e-9, atol=1e-12)
    ref = simulate(system, method="heerk4", step=1e-2, until=0.5, split="none", backend="python")
    np.testing.assert_allclose(sol.x, ref.x, rtol=1e-12, atol=1e-14)
    assert sol.stats.newton_iterations == ref.stats.newton_iterations


@pytest.mark.parametrize("split", ["relinearised", "full"])
def test_splits_formed_through_the_loop_agree_between_backends(split: str) -> None:
    system = _loop_model()
    a = simulate(system, method="heerk4", step=5e-2, until=1.0, split=split, backend="compiled")
    b = simulate(system, method="heerk4", step=5e-2, until=1.0, split=split, backend="python")
    np.testing.assert_allclose(a.x, b.x, rtol=1e-10, atol=1e-13)
