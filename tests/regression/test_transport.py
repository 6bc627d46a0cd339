"""``models/transport.py``: the advection-diffusion-reaction pipe with its recirculation tank.

* its declared ``S`` is the advection-diffusion block of the pipe: banded (lower bandwidth 2,
  upper 1), constant, with a pattern that is not symmetric (so no diagonal scaling makes it
  symmetric: the modal path cannot take it), Peclet number ``v L / D = 200`` by default;
* symdae's run (heerk4, declared split, both backends) against SciPy's Radau at rtol 1e-11 on
  a NumPy form written here from the model's equations (the docstring of the file), not from
  its CasADi expressions: relative RMS (thesis Definition A.3.5) below 1e-7 at h = 1e-3.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.sparse import diags

from symdae.metrics import rms_errors
from symdae.model.loader import load
from symdae.simulate import simulate

MODEL = Path(__file__).resolve().parents[2] / "models" / "transport.py"
N = 40


def _numpy_rhs(n: int, p: dict[str, float]):  # noqa: ANN202
    """``[c, ct]' `` of the pipe and the tank, from the equations of the model's docstring."""
    dx = p["L"] / n
    a, d = p["v"] / dx, p["D"] / dx**2

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        c, ct = z[:n], z[n]
        c_in = (1 - p["beta"]) * ct + p["beta"] * c[-1]
        ext = np.concatenate([[c_in], c, [c[-1]]])  # ghost c_0 = c_in, zero gradient at the outlet
        cx = np.empty(n)
        cx[0] = (ext[1] - ext[0]) / dx
        cx[1:] = (3 * ext[2:n + 1] - 4 * ext[1:n] + ext[0:n - 1]) / (2 * dx)
        cxx = (ext[0:n] - 2 * ext[1:n + 1] + ext[2:n + 2]) / dx**2
        dc = -p["v"] * cx + p["D"] * cxx - p["k"] * c**2
        dct = (p["Q"] * (c[-1] - ct) + p["F"] * (p["c_feed"] - ct)) / p["V"]
        return np.append(dc, dct)

    return rhs, a, d


def test_the_declared_s_is_the_non_symmetric_advection_diffusion_block() -> None:
    system = load(MODEL, n=N)
    p = system.parameters
    assert p["v"] * p["L"] / p["D"] >= 10  # the Peclet number of issue 23's target
    S = np.asarray(system.S_declared, dtype=float)
    _, a, d = _numpy_rhs(N, p)
    want = diags([[-0.5 * a] * (N - 2), [2 * a + d] * (N - 1), [-1.5 * a - 2 * d] * N, [d] * (N - 1)],
                 [-2, -1, 0, 1]).toarray()
    want[0, 0] = -a - 2 * d
    want[N - 1, N - 1] += d
    pipe = [system.x_names.index(f"pipe.c{i}") for i in range(1, N + 1)]
    np.testing.assert_allclose(S[np.ix_(pipe, pipe)], want, rtol=1e-14, atol=1e-12)
    tank = system.x_names.index("tank.ct")
    assert not np.any(S[tank]) and not np.any(S[:, tank])
    # a pattern that is not symmetric: S[i, i-2] != 0 while S[i-2, i] == 0
    block = S[np.ix_(pipe, pipe)]
    assert np.any((block != 0) & (block.T == 0))


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_symdae_matches_radau_on_an_independent_numpy_form(backend: str) -> None:
    system = load(MODEL, n=N)
    rhs, _, _ = _numpy_rhs(N, system.parameters)
    until = 1.0
    sol = simulate(system, method="heerk4", step=1e-3, until=until, split="declared", backend=backend, every=10)
    order = [system.x_names.index(f"pipe.c{i}") for i in range(1, N + 1)] + [system.x_names.index("tank.ct")]
    ref = solve_ivp(rhs, (0.0, until), sol.x[0, order], method="Radau", t_eval=sol.t, rtol=1e-11, atol=1e-13)
    assert ref.success
    err = rms_errors(sol.x[:, order], ref.y.T)
    assert err.thesis < 1e-7, err
    assert err.stacked < 1e-7, err
