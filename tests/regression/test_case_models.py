"""The case models of the split-choice benchmark (issue 20; benchmarks/default_choice.py).

Models written from the README by someone who did not write symdae: models/hires.toml,
models/vdp.toml, models/drivetrain.toml, models/chain.py and variants of
tests/data/two_masses.toml, and the IVP test set's models/pollution.toml and models/orego.toml
(benchmarks/cases.py lists them with their spans).  For each:

* it loads and ``symdae check`` reports index 1 and exactly the expected algebraic loops
  (the drivetrain's ``[gearbox.Tout, load.acc]``, the two-mass model's
  ``[mass1.Fs, mass2.acc]``, none elsewhere);
* its committed reference (benchmarks/data/cases, benchmarks/references.py: SciPy DOP853 at
  rtol 1e-13 on the reduced ODE; SciPy Radau for pollution and OREGO) is the one for the
  current model file and settings, and its
  recorded checks hold: its estimated own error (from a 100x looser run and the agreement
  with CasADi IDAS on the DAE form) and its difference to IDAS are below the limits here;
* what is known exactly agrees with the reference: the published HIRES, Pollution and OREGO
  end values (IVP test set, RADAU5 in quadruple precision) and the matrix exponential of the
  linear two-mass model (``exact_states`` of test_stiff_coupling.py);
* a symdae run at a small step agrees with the reference: relative RMS error (thesis
  Definition A.3.5, all compared states stacked) below a stated tolerance, about 10x what
  was measured (in the table's comments).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from regression.test_stiff_coupling import exact_states
from symdae.cli import main
from symdae.model.loader import load
from symdae.simulate import simulate

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))  # the benchmarks import each other as top-level modules
import cases  # noqa: E402
import common  # noqa: E402
import references  # noqa: E402

TWO_MASSES = ("two_masses", "two_masses_soft", "two_masses_stiff")
#: problem -> (n_x, n_y, algebraic loops by global names)
STRUCTURE = {
    "hires": (8, 0, []),
    "vdp": (2, 0, []),
    "drivetrain": (4, 9, [["gearbox.Tout", "load.acc"]]),
    **{name: (4, 4, [["mass1.Fs", "mass2.acc"]]) for name in TWO_MASSES},
    "pollution": (20, 0, []),
    "orego": (3, 0, []),
    "chain500": (1033, 66, []),
    "chain2000": (4133, 266, []),
}
#: problem -> (method, split, h, tolerance of the relative RMS error against the reference)
RUNS = {
    "hires": ("herk4", "none", 1e-2, 1e-9),  # measured 1.3e-10
    "vdp": ("herk4", "none", 2.5e-5, 1e-4),  # measured 9.9e-6 (1.5e-4 at h = 5e-5: fourth order)
    "drivetrain": ("heerk4", "full", 1e-3, 5e-8),  # measured 5.5e-9
    **{name: ("heerk4", "full", 1e-3, 5e-10) for name in TWO_MASSES},  # measured 5.7e-13, 7.9e-13, 4.4e-11
    # pollution: no split both stable and accurate at a large step.  The state-independent
    # entries (`structural`: the linear rates, O1D's 4.4e11 and O3P's 4.8e6 among them) leave
    # the radicals (-4.1e3) explicit: stable up to h = 6.8e-4.  The error does not fall with h
    # (structural: 3.2e-7 at h = 1e-4, 2.3e-6 at 5e-4; relative error of y13 at t = 5 7.9e-6 at
    # h = 1e-4, 1.5e-5 at 1e-5; `full`, `relinearised` likewise): it is the round-off of the
    # phi-functions of h S, about eps |h S| per step, so T eps |S| over the run whatever h (k18
    # and k19 scaled by 1e-3 or 1e-5 shrink it as much; reported in issue 24)
    "pollution": ("heerk4", "structural", 1e-4, 3e-6),  # measured 3.2e-7
    # OREGO: `full` and the default (`column`) diverge at h = 1e-3 on the first front (t = 23);
    # relinearised: 2.0e-7 at h = 2e-3, 1.9e-8 at 1e-3, 7.4e-9 at 5e-4 (dominant: 1.5e-5, 2.8e-8, 9.2e-8, 1.5e-10 at 2.5e-4)
    "orego": ("heerk4", "relinearised", 1e-3, 2e-7),  # measured 1.9e-8
    "chain500": ("herk4", "none", 2.5e-4, 2e-9),  # measured 1.7e-10
}
#: The largest estimated own error of a reference (``references.floor``) and rms difference to
#: IDAS on the DAE form (BDF at rtol 1e-12: its own error, up to 7e-7 on the rotor) the tests accept.
FLOOR_LIMIT, IDAS_LIMIT = 1e-9, 1e-5
#: The published HIRES solution at t = 321.8122 (IVP test set, hires.f, subroutine solut).
HIRES_END = np.array([0.7371312573325668e-3, 0.1442485726316185e-3, 0.5888729740967575e-4, 0.1175651343283149e-2,
                      0.2386356198831331e-2, 0.6238968252742796e-2, 0.2849998395185769e-2, 0.2850001604814231e-2])
#: The published Pollution solution at t = 60 (IVP test set, pollu.f, subroutine solut).
POLLUTION_END = np.array([0.5646255480022769e-01, 0.1342484130422339e+00, 0.4139734331099427e-08, 0.5523140207484359e-02,
                          0.2018977262302196e-06, 0.1464541863493966e-06, 0.7784249118997964e-01, 0.3245075353396018e+00,
                          0.7494013383880406e-02, 0.1622293157301561e-07, 0.1135863833257075e-07, 0.2230505975721359e-02,
                          0.2087162882798630e-03, 0.1396921016840158e-04, 0.8964884856898295e-02, 0.4352846369330103e-17,
                          0.6899219696263405e-02, 0.1007803037365946e-03, 0.1772146513969984e-05, 0.5682943292316392e-04])
#: The published OREGO solution at t = 360 (IVP test set, orego.f, subroutine solut).
OREGO_END = np.array([0.1000814870318523e+01, 0.1228178521549917e+04, 0.1320554942846706e+03])
#: problem -> (published end values, rtol of the reference against them, the symdae run's
#: method, split and h, its rtol against them); largest relative error per component measured:
IVP_END = {
    # reference 4.3e-14 (y14); symdae 5.5e-4 (y13, PAN: the phi-functions' round-off, see RUNS; the others <= 9.4e-5)
    "pollution": (POLLUTION_END, 5e-13, ("heerk4", "structural", 1e-4), 5e-3),
    # reference 4.0e-13 (y3); symdae 7.9e-10 (y3)
    "orego": (OREGO_END, 4e-12, ("heerk4", "relinearised", 1e-3), 1e-8),
}
SLOW = {"chain2000"}


def _param(name: str) -> object:
    return pytest.param(name, marks=pytest.mark.slow) if name in SLOW else name


def _system(name: str):  # noqa: ANN202 - a System
    problem = cases.PROBLEMS[name]
    return problem, load(problem.model, **problem.parameters)


@pytest.mark.parametrize("name", [_param(n) for n in STRUCTURE])
def test_check_reports_index1_and_the_loops(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    problem = cases.PROBLEMS[name]
    sets = [a for k, v in problem.parameters.items() for a in ("--set", f"{k}={v:g}")]
    assert main(["check", str(problem.model), *sets, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    n_x, n_y, loops = STRUCTURE[name]
    assert (out["n_x"], out["n_y"]) == (n_x, n_y)
    assert out["index1"] is True
    assert out["algebraic_loops"] == loops


def test_drivetrain_check_prints_the_loop(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(cases.PROBLEMS["drivetrain"].model)]) == 0
    out = capsys.readouterr().out
    assert "algebraic loops: 1" in out
    assert "[gearbox.Tout, load.acc]" in out
    assert "index 1 (every loop regular)" in out


@pytest.mark.parametrize("name", [_param(n) for n in cases.PROBLEMS])
def test_reference_is_current_and_checked(name: str) -> None:
    """The committed reference matches the model file and settings (else ReferenceError says
    how to make it), lies on the problem's grid and passed its own checks."""
    problem, system = _system(name)
    ref = references.reference(problem, system)
    np.testing.assert_allclose(ref.t, problem.grid(system.t0), rtol=0, atol=1e-12)
    assert ref.names == (problem.stored or system.x_names)
    assert np.all(np.isfinite(ref.x))
    checks = ref.info["checks"]
    assert references.floor(ref) <= FLOOR_LIMIT
    assert checks["idas"]["rms"] <= IDAS_LIMIT
    if "rotor_committed" in checks:  # the committed DOP853 rotor references (monolithic form)
        assert checks["rotor_committed"]["rms"] <= 1e-10
    assert ref.info["outputs_G_residual"] <= references.G_TOLERANCE


def test_hires_reference_and_symdae_match_the_published_end_values() -> None:
    problem, system = _system("hires")
    ref = references.reference(problem, system)
    assert ref.t[-1] == pytest.approx(321.8122, abs=1e-12)
    np.testing.assert_allclose(ref.x[-1], HIRES_END, rtol=1e-12)  # measured 3.8e-14
    sol = simulate(system, method="herk4", step=1e-2, until=problem.until, split="none", every=1000)
    assert sol.t[-1] == pytest.approx(321.8122, abs=1e-12)
    np.testing.assert_allclose(sol.x[-1], HIRES_END, rtol=1e-9)  # measured 1.1e-10


@pytest.mark.parametrize("name", sorted(IVP_END))
def test_ivp_reference_and_symdae_match_the_published_end_values(name: str) -> None:
    """Pollution and OREGO: the Radau reference and a symdae run against the test set's end values."""
    problem, system = _system(name)
    published, ref_rtol, (method, split, h), run_rtol = IVP_END[name]
    ref = references.reference(problem, system)
    assert ref.t[-1] == pytest.approx(problem.until, abs=1e-12)
    np.testing.assert_allclose(ref.x[-1], published, rtol=ref_rtol)
    sol = simulate(system, method=method, step=h, until=problem.until, split=split, every=100_000)
    assert sol.t[-1] == pytest.approx(problem.until, abs=1e-12)
    np.testing.assert_allclose(sol.x[-1], published, rtol=run_rtol)


@pytest.mark.parametrize("name", TWO_MASSES)
def test_two_masses_reference_matches_the_matrix_exponential(name: str) -> None:
    """The reference's true error (5.5e-13, 7.8e-13, 4.3e-11 measured) is small, and the
    benchmark's estimate of it (``references.floor``: 5.8e-13, 8.7e-13, 6.1e-11) is not below it."""
    problem, system = _system(name)
    ref = references.reference(problem, system)
    error = common.rel_rms(ref.x, exact_states(dict(system.parameters), ref.t))
    assert error <= 1e-10
    assert error <= references.floor(ref)


@pytest.mark.parametrize("name", [_param(n) for n in RUNS])
def test_symdae_agrees_with_the_reference(name: str) -> None:
    problem, system = _system(name)
    ref = references.reference(problem, system)
    method, split, h, tol = RUNS[name]
    sol = simulate(system, method=method, until=problem.until, split=split, **common.symdae_options({"h": h}, problem.dt))
    names = problem.compare or system.x_names
    err = common.errors_on_reference(ref.t, ref.columns(problem.compare), sol.t, np.column_stack([sol[n] for n in names]))
    assert err.stacked <= tol


@pytest.mark.xfail(strict=True, reason="issue 24: the phi-functions of h J at |h J| ~ 1e10 (scaling and squaring of the "
                   "augmented matrix, both backends) are accurate normwise only, so Pollution's small species keep an "
                   "error of about 8e-4 that does not fall with h; a balanced eigendecomposition in Python gives "
                   "1.95e-4 / 1.4e-5 at h = 0.1 / 0.05 (fourth order). Passing means the phi-functions were fixed.")
def test_pollution_converges_with_the_step_under_relinearised() -> None:
    """heerk4 with S = J(t_n, x_n), fixed steps: the error of y13 (up to 2e-4 ppm) falls as h^4."""
    problem, system = _system("pollution")
    ref = references.reference(problem, system)
    k = system.x_names.index("pollution.y13")
    errors = []
    for h in (0.1, 0.05):
        sol = simulate(system, method="heerk4", step=h, until=problem.until, split="relinearised",
                       every=round(problem.dt / h), estimate=False)
        rows = common.on_grid(ref.t, sol.t)
        errors.append(float(np.max(np.abs(sol.x[rows, k] - ref.x[:, ref.names.index("pollution.y13")]))
                            / np.max(np.abs(ref.x[:, ref.names.index("pollution.y13")]))))
    assert errors[1] <= errors[0] / 8 and errors[1] <= 5e-5, errors
