"""The split choice weighs predicted error and cost (issue 20, points 1, 2, 4, 7 and 8).

Each test failed before the redesign: the old policy took the cheapest stable split when no
mode counted as stiff (``none`` on the two-mass model at h = 1e-3), keyed its cache by the
step (a new step ran the preliminary run again), had no fallback when a state-following
split broke down mid-run, and exports baked ``declared`` without checking its stability.
"""

from __future__ import annotations

import importlib
import logging
import math
from pathlib import Path

import numpy as np
import pytest

import symdae.analysis.choice as choice
import symdae.analysis.survey as survey_module
from symdae.analysis.choice import ACCURACY_FACTOR, analyze, recommended_split
from symdae.analysis.trial import CONVERGENCE_RATIO, triple_error
from symdae.errors import MethodError
from symdae.export import export_plan
from symdae.model.loader import load
from symdae.runtime.plan import RunOptions
from symdae.simulate import simulate
from symdae.splits import FOLLOWING, make_split

simulate_module = importlib.import_module("symdae.simulate")  # the module (symdae.simulate is also the function)

ROOT = Path(__file__).resolve().parents[2]
TWO_MASSES = ROOT / "tests" / "data" / "two_masses.toml"
WATER_TANKS = ROOT / "models" / "water_tanks.toml"

VDP = """
[model]
name = "vdp"
description = "stiff Van der Pol oscillator, x1'' - mu (1 - x1^2) x1' + mu x1 = 0 (folds near t = 0.81)"
[parameters]
mu = 1000.0
[submodels.osc]
states = { x1 = 2.0, x2 = 0.0 }
der = { x1 = "x2", x2 = "mu*((1 - x1*x1)*x2 - x1)" }
"""


def test_choice_weighs_the_predicted_error() -> None:
    """Two masses at h = 1e-3: the undamped oscillation (h omega ~ 0.1) run explicitly by
    'none' is 2.6e-4 off where an exponential split is exact; the choice sees it."""
    rep = analyze(load(TWO_MASSES), "heerk4", step=1e-3, samples=2, preliminary=0.5)
    by = {c.name: c for c in rep.candidates}
    chosen = rep.chosen_candidate
    assert rep.chosen != "none"
    assert chosen.trial.error < 1e-4 * by["none"].trial.error
    tried = [c for c in rep.candidates if c.trial is not None and c.trial.failure is None]
    best = min(c.trial.error for c in tried)
    assert chosen.trial.error <= ACCURACY_FACTOR * max(best, choice.ERROR_FLOOR)
    qualifying = [c for c in tried if c.trial.error <= ACCURACY_FACTOR * max(best, choice.ERROR_FLOOR)]
    assert chosen.cost.total == min(c.cost.total for c in qualifying)
    assert "predicted error" in rep.reason and "operations per step" in rep.reason


def test_cheapest_of_the_equally_accurate_wins() -> None:
    """Water tanks (linear, no separated time scales): every split is accurate to round-off
    at h = 0.01, so the cheapest wins and the state-following ones (3-10x the cost) do not."""
    rep = analyze(load(WATER_TANKS), "heerk4", step=1e-2, samples=1)
    assert rep.chosen not in FOLLOWING
    assert rep.chosen_candidate.cost.total == min(c.cost.total for c in rep.candidates)


def test_the_survey_is_shared_across_steps(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A new step pays only the trials: the preliminary run and the stability grids are cached
    with the model (the old cache was keyed by the step and ran everything again)."""
    calls = []
    real = survey_module.sample_jacobians
    monkeypatch.setattr(survey_module, "sample_jacobians", lambda *a, **k: calls.append(a) or real(*a, **k))
    system = load(TWO_MASSES)
    first = recommended_split(system, "heerk4", 1e-3, root=tmp_path)
    second = recommended_split(system, "heerk4", 2e-3, root=tmp_path)
    again = recommended_split(system, "heerk4", 1e-3, root=tmp_path)
    assert len(calls) == 1
    assert again.name == first.name and again.reason == first.reason and again.predicted_error == first.predicted_error
    assert second.predicted_error is not None and "h = 0.002" in second.reason


def test_triple_error_is_richardson_and_detects_non_convergence() -> None:
    t = np.linspace(0.0, 1.0, 11)
    exact = np.column_stack([np.cos(t) + 2.0, np.sin(t) + 1.0])
    C = np.column_stack([t, t**2]) * 1e-3
    runs = tuple(exact + C * (0.5**k) ** 4 for k in range(3))  # error C h^4 at h, h/2, h/4
    err, stacked, why = triple_error(runs, order=4)
    true = np.mean([np.sqrt(np.sum(C[:, j] ** 2) / np.sum(exact[:, j] ** 2)) for j in range(2)])
    assert why is None and err == pytest.approx(true, rel=1e-3) and stacked > 0
    # all three runs off alike (HIRES at h = 100): they agree, but do not converge
    wrong = exact * 1.8
    stuck = (wrong, wrong * (1 + 1e-3), wrong * (1 + 2e-3))
    err, _, why = triple_error(stuck, order=4)
    assert math.isinf(err) and "do not converge" in why
    assert CONVERGENCE_RATIO > 1


def test_a_broken_down_tracking_split_is_replaced(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  caplog: pytest.LogCaptureFixture) -> None:
    """The stiff Van der Pol oscillator folds near t = 0.81, where the dominant eigenvalue of J
    moves from -175 to +239 and the rank-1 tracking loses its subspace: a default run that
    had chosen 'dominant' (forced here: a shorter trial window than the fold would choose it)
    reports the breakdown and runs again with the analysis's choice without it."""
    model = tmp_path / "vdp.toml"
    model.write_text(VDP, encoding="utf-8")
    system = load(model)
    real = simulate_module.recommended_split

    def first_dominant(system, method, step, root=None, backend="compiled", exclude=()):  # noqa: ANN001, ANN202
        if not exclude:
            sp = make_split(system, "dominant")
            return type(sp)(sp.name, sp.S, f"{choice.CHOSEN_BY_ANALYSIS}: forced", None, sp.tracking)
        return real(system, method, step, root=root, backend=backend, exclude=exclude)

    monkeypatch.setattr(simulate_module, "recommended_split", first_dominant)
    with pytest.raises(Exception, match="diverged"):
        simulate(system, method="heerk4", step=1e-3, until=1.0, split="dominant")
    with caplog.at_level(logging.WARNING, logger="symdae.simulate"):
        sol = simulate(system, method="heerk4", step=1e-3, until=1.0)
    assert sol.split != "dominant" and np.all(np.isfinite(sol.x))
    assert "replaces 'dominant'" in sol.split_reason and "broke down" in sol.split_reason
    assert any("broke down" in r.getMessage() for r in caplog.records)


def test_export_refuses_an_unstable_baked_step() -> None:
    """An exported artefact runs without anyone watching: a baked step above the predicted
    stable step of its split is refused (the drivetrain FMU of the issue diverged silently)."""
    system = load(TWO_MASSES)
    with pytest.raises(MethodError, match=r"above the predicted stable step h_max = 0\.02.*would diverge"):
        export_plan(system, RunOptions("heerk4", 0.05, 1.0, force=True), "none")
    # the default is the analysis's choice, the split simulate runs by default (issue 22, point 4)
    default = export_plan(system, RunOptions("heerk4", 1e-3, 1.0, force=True))
    assert default.split.name == recommended_split(system, "heerk4", 1e-3).name
    assert export_plan(system, RunOptions("heerk4", 1e-3, 1.0, force=True), "auto").split.name == default.split.name
    plan = export_plan(system, RunOptions("heerk4", 0.2, 1.0, force=True))  # declared is unstable there, the choice is not
    assert plan.split.name not in ("declared", "none")
    assert plan.h_max_hint is not None and plan.h_max_hint >= 0.2


def test_a_step_that_cannot_resolve_hires_says_so(caplog: pytest.LogCaptureFixture) -> None:
    """HIRES at h = 100 (issue 20, point 6): every run jumps to the slow manifold and ends 80 %
    off the published values while the local indicator is 1.9e-2.  The run must say that the
    step is not usable (the trials fail or do not converge) and that it does not resolve the
    dynamics, not just print a small number."""
    system = load(ROOT / "models" / "hires.toml")
    with caplog.at_level(logging.WARNING):
        sol = simulate(system, method="heerk4", step=100.0, until=321.8122)
    text = " ".join(r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING)
    assert "the step h = 100 is not usable" in text and "use a smaller step" in text
    assert "does not resolve the dynamics" in text
    assert sol.predicted_error is None or not sol.predicted_error < 1e-2



def test_a_frozen_split_that_drifts_is_measured_against_the_common_reference() -> None:
    """The rotor at Ks = 3e8, h = 1e-2 (issue 20's note, criterion (a) missed by 350x): full's own
    runs at h, h/2, h/4 agree (Richardson: 2.7e-6 over all states) while its error against a
    fine run is 2.8e-2, and 4.8e-4 on the lag angles over 10 s where dominant has 1.4e-6.
    Against relinearised's run at h/4, the common reference, the analysis sees it and picks a
    split that follows the solution."""
    system = load(ROOT / "models" / "rotor.toml", Ks=3e8)
    rep = analyze(system, "heerk4", step=1e-2)
    by = {c.name: c for c in rep.candidates}
    assert by["full"].trial.error > 1e-2
    assert rep.chosen_candidate.split.tracking is not None
    assert rep.chosen_candidate.trial.error < 1e-3
