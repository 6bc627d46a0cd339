"""Which split a method should use at a step: the analysis behind ``auto`` and the default.

Two parts, so that a new step size is cheap:

*Survey* (:func:`symdae.analysis.survey.survey`, independent of the step): every candidate strategy
(:data:`symdae.splits.CANDIDATES`) on reduced Jacobians sampled along a short preliminary
run (:mod:`symdae.analysis.sampling`): its predicted stable step ``h_max`` and accuracy
hint ``h_acc`` (:mod:`symdae.analysis.prediction`), its *stiff leak* along the samples
(:mod:`symdae.analysis.modes`) and its predicted cost per step in the compiled stepper
(:mod:`symdae.analysis.cost`, operation counts).

*Choice at a step* ``h`` (:func:`choose`), from the survey and a *trial* of each candidate
stable at ``h``: the steps ``h``, ``h/2``, ``h/4`` over the trial window
(:mod:`symdae.analysis.trial`), which predicts the candidate's error at ``h`` (thesis
Definition A.3.5, the mean over the states):

1. the candidates stable at ``h`` (``h_max >= h``, or ``h_max`` at the top of its grid) whose trial ran (no divergence, no
   Newton failure; a trial predicted to cost more than :data:`TRIAL_BUDGET` operations is
   not run, and its candidate not chosen);
2. among them those whose predicted error is within :data:`ACCURACY_FACTOR` of the best
   (errors below :data:`ERROR_FLOOR` count as equal: round-off);
3. of these the one with the lowest predicted cost per step (ties: the order of
   :data:`~symdae.splits.CANDIDATES`, cheaper kinds first);
4. if no candidate is stable at ``h``, the one with the largest ``h_max``, and the reason
   says the step is too large; if none of the stable ones ran its trial, the stable one
   with the largest ``h_max``.

So accuracy at the user's step comes first and cost decides among the accurate: on a
model without separated time scales ``none`` (classical RK) is as accurate as any split
and cheapest; on an undamped oscillation with ``h omega ~ 0.1`` an exponential split that
holds it is orders of magnitude more accurate at the same cost; on the rotor the frozen
splits lose accuracy as the hub turns, which the trial window (one revolution) shows.

:func:`recommended_split` caches both parts per model (a fingerprint of its equations,
parameter values and initial values), method and backend in ``generated/splits/``: the
survey once, and the choice per step, so a second run pays nothing and a new step pays
only the trials.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from symdae.analysis.cost import step_cost
from symdae.analysis.prediction import DEFAULT_HORIZON
from symdae.analysis.results import Analysis, Candidate, Survey
from symdae.analysis.sampling import DEFAULT_PRELIMINARY, DEFAULT_SAMPLES, MAX_PRELIMINARY_STEPS
from symdae.analysis.survey import runnable_candidates, survey
from symdae.analysis.trial import TRIAL_MIN_STEPS, Trial, run_trial, trial_steps
from symdae.codegen.build import default_root
from symdae.errors import SplitError
from symdae.fileio import atomic_output
from symdae.methods import Method, get_method
from symdae.model.system import System
from symdae.runtime import backends
from symdae.runtime.blas import single_threaded
from symdae.splits import CANDIDATES, FOLLOWING, Split, make_split

log = logging.getLogger(__name__)

#: A candidate qualifies when its predicted error is at most this factor above the best.
ACCURACY_FACTOR = 3.0
#: Predicted errors below this count as equal (round-off of the trial runs).
ERROR_FLOOR = 1e-12
#: The candidate whose trial's finest run is the common reference of the others (:func:`trials`).
REFERENCE_SPLIT = "relinearised"
#: A trial predicted to cost more operations than this (its three runs) is not run.
TRIAL_BUDGET = 2e10
#: A step of the reference backend, counted in operations of the compiled one: this factor
#: (NumPy's dense matrices and SciPy's expm for the coefficients) and the Python overhead (~0.2 ms).
PYTHON_FACTOR = 30.0
PYTHON_STEP_OPS = 2e5
#: A chosen split whose predicted error exceeds this means the step does not resolve the dynamics.
RESOLUTION_LIMIT = 1e-2
#: The step the analysis chooses for when none is given (the default step of ``simulate``).
DEFAULT_STEP = 1e-3
#: How the reason of a recommended split begins (the CLI shows "the analysis's choice").
CHOSEN_BY_ANALYSIS = "chosen by the analysis"
#: Version of the cached analysis's format (bumped when the policy changes).
CACHE_VERSION = 8


def _trial_key(split: Split) -> tuple:
    """Splits with the same key run identically (``declared`` and ``structural`` often do)."""
    tr = split.tracking
    return (split.kind, split.S.tobytes(), None if tr is None else (tr.update_every, tr.rank, tr.iterations))


def trials(system: System, method: Method, candidates: Sequence[Candidate], step: float,
           preliminary: float) -> dict[str, Trial]:
    """The :class:`~symdae.analysis.trial.Trial` of every candidate stable at ``step`` (by name).

    Trials run on the compiled backend wherever it can run the candidate (the backends agree
    to 1e-10, so the prediction does not depend on which runs it), else on the reference
    backend, counted at :data:`PYTHON_FACTOR` times the compiled cost plus :data:`PYTHON_STEP_OPS`.  Candidates whose three runs
    are predicted to cost more than :data:`TRIAL_BUDGET` operations get a trial marked "not
    tried" (the window shrinks, down to ``TRIAL_MIN_STEPS``, until the cheapest candidate that
    holds a stiff part fits); splits that would run identically share one.  ``relinearised`` runs first where
    it is stable and affordable: its run at ``h/4`` (if its triple converges) is the common
    reference of the others (:mod:`symdae.analysis.trial`: a frozen split's own finer runs can
    share its error).
    """
    compiled = backends.resolved("compiled") == "compiled"
    stable = [c for c in candidates if _stable(c, step)]
    where = {c.name: "compiled" if compiled and c.name in runnable_candidates(system, "compiled") else "python" for c in stable}
    per_step = {c.name: c.cost.total if where[c.name] == "compiled" else PYTHON_FACTOR * c.cost.total + PYTHON_STEP_OPS
                for c in stable}
    # one window for all (their errors are compared), as long as the costliest affordable trial allows;
    # shorter where no split that holds a stiff part fits the budget over the full window (a large
    # model: the finite-element rotor at n = 4014 costs 4e7 operations per step)
    affordable = [ops for ops in per_step.values() if 7 * trial_steps(step, preliminary) * ops <= TRIAL_BUDGET]
    steps = trial_steps(step, preliminary, max(affordable, default=math.inf))
    holding = [per_step[c.name] for c in stable if c.split.tracking is not None or np.any(c.split.S)]
    if holding and 7 * steps * min(holding) > TRIAL_BUDGET:
        steps = max(TRIAL_MIN_STEPS, int(TRIAL_BUDGET / (7 * min(holding))))
        log.info("trial window shortened to %d steps of h = %g: the cheapest split that holds a stiff part costs %.3g "
                 "operations per step", steps, step, min(holding))
    out: dict[str, Trial] = {}
    done: dict[tuple, Trial] = {}
    reference = None
    for c in sorted(stable, key=lambda c: c.name != REFERENCE_SPLIT):
        key = _trial_key(c.split)
        if key in done:
            out[c.name] = done[key]
            continue
        ops = 7 * steps * per_step[c.name]
        if ops > TRIAL_BUDGET:
            out[c.name] = Trial(step, steps, math.inf, math.inf,
                                failure=f"not tried: its trial would cost about {ops:.2g} operations on the {where[c.name]} "
                                        f"backend ({c.cost.total:.3g} per step), above the analysis's budget {TRIAL_BUDGET:.2g}")
            continue
        trial = run_trial(system, method, c.split, step, steps, where[c.name], reference)
        if c.name == REFERENCE_SPLIT and trial.failure is None and math.isfinite(trial.error):
            reference = trial.fine
        done[key] = out[c.name] = trial
    return out


def _stable(c: Candidate, step: float) -> bool:
    """Stable at ``step`` by the linear prediction: ``h_max >= step``, or ``h_max`` at the top of
    its grid (stable up to the horizon; a longer step is left to the trial), or not computed
    (a large model: the trial decides, :mod:`symdae.analysis.survey`)."""
    return c.h_max >= step or c.h_max_capped or math.isnan(c.h_max)


def _h_max_text(c: Candidate) -> str:
    if math.isnan(c.h_max):
        return "h_max not computed for a large model: stability shown by the trial"
    return f"h_max = {c.h_max:.3g}{' or more' if c.h_max_capped else ''}"


def _with_trials(survey_: Survey, found: Mapping[str, Trial], system: System, method: Method) -> tuple[Candidate, ...]:
    """The survey's candidates with their trials and the cost at the trials' Newton iterations."""
    out = []
    for c in survey_.candidates:
        t = found.get(c.name)
        cost = step_cost(system, method, c.split, t.newton_per_stage) if t is not None and t.failure is None else c.cost
        out.append(c.with_trial(t, cost))
    return tuple(out)


def choose(candidates: Sequence[Candidate], step: float, method: Method) -> tuple[Candidate, str]:
    """The recommended candidate for ``step`` and the reason (policy: module docstring)."""
    order = {n: i for i, n in enumerate(CANDIDATES)}
    stable = [c for c in candidates if _stable(c, step)]
    if not stable:
        best = max(candidates, key=lambda c: c.h_max)
        return best, (f"no candidate is stable at h = {step:g} for {method.name}; '{best.name}' has the largest "
                      f"predicted stable step h_max = {best.h_max:.3g}: use a smaller step")
    tried = [c for c in stable if c.trial is not None and c.trial.failure is None and math.isfinite(c.trial.error)]
    if not tried:
        best = max(stable, key=lambda c: (np.nan_to_num(c.h_max, nan=-1.0), -order.get(c.name, 99)))
        return best, (f"stable at h = {step:g} ({_h_max_text(best)}), but no stable candidate completed its trial "
                      f"run at this step (e.g. {_first_failure(stable)}): '{best.name}' has the largest predicted stable step")
    best = min(tried, key=lambda c: c.trial.error)
    bound = ACCURACY_FACTOR * max(best.trial.error, ERROR_FLOOR)
    qualifying = [c for c in tried if c.trial.error <= bound]
    chosen = min(qualifying, key=lambda c: (c.cost.total, order.get(c.name, 99)))
    cheapest = min(c.cost.total for c in tried)
    tr = chosen.trial
    others = ", ".join(c.name for c in qualifying if c is not chosen)
    return chosen, (f"stable at h = {step:g} ({_h_max_text(chosen)}); "
                    f"predicted error {tr.error:.2g} (steps h, h/2, h/4 over t0 .. t0 + {tr.window:.3g}), within "
                    f"{ACCURACY_FACTOR:g}x of the best ({best.name}: {best.trial.error:.2g}); the cheapest such split, "
                    f"{chosen.cost.total:.3g} operations per step ({chosen.cost.total / cheapest:.2g}x the cheapest candidate)"
                    + (f" (also qualifying: {others})" if others else ""))


def _first_failure(candidates: Sequence[Candidate]) -> str:
    for c in candidates:
        if c.trial is not None and c.trial.failure:
            return f"{c.name}: {c.trial.failure}"
    return "no trial ran"


def analyze(
    system: System,
    method: str | Method = "heerk4",
    step: float = DEFAULT_STEP,
    stiff_param: str | None = None,
    candidates: Sequence[str] | None = None,
    samples: int = DEFAULT_SAMPLES,
    preliminary: float = DEFAULT_PRELIMINARY,
    horizon: float = DEFAULT_HORIZON,
    backend: str = "compiled",
) -> Analysis:
    """Analyse every candidate split and recommend one for ``method`` at ``step``.

    Parameters
    ----------
    system
        The coupled system.
    method
        Integration method (default ``heerk4``).
    step
        The step the recommendation is for (default :data:`DEFAULT_STEP`).
    stiff_param
        Stiffness parameter for the ``column`` candidate (e.g. ``Ks``); without it the
        column candidate takes the dominant columns.
    candidates
        Strategy names to compare (default: :func:`runnable_candidates` for ``backend``).
    samples, preliminary
        Number of ``J`` samples and length of the preliminary run (``samples=1``: J(t0)
        only), which is also the length of the trial window.
    horizon
        Growth slack and upper end of the step grid (:mod:`symdae.analysis.prediction`).
    backend
        The backend the split is for (its runnable candidates); the preliminary run and the
        trials run compiled wherever a compiler exists (:func:`trials`).

    Raises
    ------
    SplitError
        Unknown candidate strategy or unknown stiffness parameter.
    """
    m = method if isinstance(method, Method) else get_method(method)
    with single_threaded():
        sv = survey(system, m, stiff_param, candidates, samples, preliminary, horizon, backend)
    return _decide(system, m, sv, float(step))


def _decide(system: System, m: Method, sv: Survey, step: float) -> Analysis:
    """The survey completed with the trials at ``step`` and the choice."""
    t_start = time.perf_counter()
    found = trials(system, m, sv.candidates, step, sv.preliminary)
    cands = _with_trials(sv, found, system, m)
    chosen, reason = choose(cands, step, m)
    wall = time.perf_counter() - t_start
    log.info("analysis of %s for %s at h = %g: trials in %.2f s, chose %s", system.name, m.name, step, wall, chosen.name)
    return Analysis(survey=sv, candidates=cands, chosen=chosen.name, reason=reason,
                    warnings=_sampling_warnings(sv) + _warnings(cands, chosen, step), stiff_modes=_modes(cands, chosen),
                    step=step, wall_s=sv.wall_s + wall)


def _sampling_warnings(sv: Survey) -> tuple[str, ...]:
    """That the preliminary run stopped before the requested length (:func:`sample_jacobians`)."""
    t = sv.sample_times
    if len(t) > 1 and t[-1] - t[0] < sv.preliminary * (1 - 1e-9):
        return (f"J was sampled only up to t = {t[-1]:.6g}, not over the requested preliminary run of {sv.preliminary:g} "
                f"time units: the explicit RK4 run needs h <= 0.5 / rho(J) and stops after {MAX_PRELIMINARY_STEPS} steps; "
                "the run that holds the linear part shortens its span after a failure (symdae.analysis.sampling)",)
    return ()


def _modes(results: Sequence[Candidate], chosen: Candidate) -> tuple:
    return tuple(mode for c in results if c.name in ("declared", chosen.name) for mode in c.uncaptured)


def _warnings(results: Sequence[Candidate], chosen: Candidate, step: float) -> tuple[str, ...]:
    """Whether the step resolves the dynamics, the stiff modes the declared and the chosen
    split leave explicit, and where the stiffness comes from."""
    warnings = [w for w in (step_warning(chosen, step),) if w]
    warnings += [mode.message() for mode in _modes(results, chosen)]
    declared = next((c for c in results if c.name == "declared"), None)
    structural = next((c for c in results if c.name == "structural"), None)
    if declared is not None and declared.uncaptured:
        if structural is not None and not structural.uncaptured:
            warnings.append("the stiff modes are in the constant linear part of the submodels' f_i: the 'structural' "
                            "split captures them")
        elif any(mode.outputs for mode in declared.uncaptured):
            warnings.append("the stiffness is not in any submodel's constant linear part: it is created by the algebraic "
                            "coupling through the outputs above (thesis Section 3.4, Table 3.4.7); a split that follows "
                            "the reduced Jacobian (dominant, relinearised) captures it along the run")
        else:
            warnings.append("the stiffness is not in any constant linear part of f: it comes from state-dependent "
                            "terms of the reduced Jacobian (thesis Section 3.4); a split that follows the reduced "
                            "Jacobian (dominant, relinearised) captures it")
    return tuple(warnings)


def step_warning(chosen: Candidate, step: float) -> str | None:
    """What is wrong with the step for the chosen split, or None: its trial failed (the step is
    unstable or does not resolve the dynamics) or its predicted error exceeds :data:`RESOLUTION_LIMIT`."""
    t = chosen.trial
    if t is None:
        return (f"no candidate split is predicted stable at h = {step:g}; the largest predicted stable step is "
                f"h_max = {chosen.h_max:.3g} ({chosen.name}): use a smaller step")
    if t.failure:
        return (f"the step h = {step:g} is not usable: the trial of split '{chosen.name}' over t0 .. t0 + {t.window:.3g} "
                f"found that {t.failure}; use a smaller step")
    if t.error > RESOLUTION_LIMIT:
        return (f"the step h = {step:g} does not resolve the dynamics: the predicted error of split '{chosen.name}' over "
                f"t0 .. t0 + {t.window:.3g} is {t.error:.2g} (relative RMS, steps h, h/2, h/4); use a smaller step")
    return None


# ---------------------------------------------------------------------------------- cached choice
def _fingerprint(system: System, method: Method, candidates: Sequence[str]) -> str:
    """What the analysis depends on: the equations, parameter values, initial point, method
    and candidate set (not the step: the cache holds one choice per step)."""
    h = hashlib.sha256()
    for part in (system.name, str(system.f_sym), str(system.g_sym), repr(sorted(system.parameters.items())), system.u_defaults.tobytes().hex(),
                 repr(system.t0), system.x0.tobytes().hex(), system.S_declared.tobytes().hex(), method.name,
                 ",".join(candidates), str(CACHE_VERSION)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def _split_of(c: Candidate, reason: str) -> Split:
    err = c.trial.error if c.trial is not None and c.trial.failure is None else None
    h_max = None if math.isnan(c.h_max) else c.h_max
    return Split(c.split.name, c.split.S, reason, h_max, c.split.tracking, predicted_error=err)


def recommended_split(system: System, method: str | Method, step: float, root: Path | None = None,
                      backend: str = "compiled", exclude: Sequence[str] = ()) -> Split:
    """The split :func:`analyze` recommends for ``method`` at ``step``, cached on disk.

    The cache file ``<root>/splits/<model>-<fingerprint>.json`` (root: the build folder,
    ``$SYMDAE_GENERATED`` or ``./generated``) holds the survey (numbers only: the splits
    are rebuilt from their names, which is cheap) and one choice per step; a step not seen
    before pays only the trials.  An unreadable cache is ignored.  Only splits the backend
    can run are candidates (:func:`runnable_candidates`), without those in ``exclude``
    (the choice after a candidate broke down in a run).  What :func:`step_warning` finds
    wrong with the step is logged as a warning.
    """
    m = method if isinstance(method, Method) else get_method(method)
    names = runnable_candidates(system, backend)
    folder = (root or default_root()) / "splits"
    path = folder / f"{system.name}-{_fingerprint(system, m, names)}.json"
    key = repr(float(step)) + "".join(f" -{n}" for n in sorted(exclude))
    data = _read_cache(path)
    choice = data.get("choices", {}).get(key)
    if choice is not None:
        try:
            split = make_split(system, choice["name"])
            log.info("cached split choice %s for %s at h = %g", choice["name"], m.name, step)
            if choice.get("warning"):
                log.warning("%s: %s", system.name, choice["warning"])
            return Split(split.name, split.S, choice["reason"], choice.get("h_max"), split.tracking,
                         predicted_error=choice.get("predicted_error"))
        except (SplitError, KeyError, TypeError):
            pass
    sv = None
    if "survey" in data:
        try:
            sv = Survey.from_dict(data["survey"], {n: make_split(system, n) for n in data["survey"]["names"]})
        except (SplitError, KeyError, TypeError, ValueError):
            sv = None
    if sv is None:
        with single_threaded():
            sv = survey(system, m, candidates=names, backend=backend, detail=False)
    if exclude:
        sv = replace(sv, candidates=tuple(c for c in sv.candidates if c.name not in exclude))
        if not sv.candidates:
            raise SplitError(f"no candidate split is left for {system.name} without {', '.join(exclude)}")
    analysis = _decide(system, m, sv, float(step))
    c = analysis.chosen_candidate
    split = _split_of(c, f"{CHOSEN_BY_ANALYSIS}: {analysis.reason}")
    warning = step_warning(c, step)
    if warning:
        log.warning("%s: %s", system.name, warning)
    data = {"survey": sv.to_dict(), "choices": {**data.get("choices", {}), key: {
        "name": c.name, "reason": split.reason, "h_max": split.h_max, "predicted_error": split.predicted_error,
        "warning": warning,
        "trials": {cd.name: cd.trial.to_dict() for cd in analysis.candidates if cd.trial is not None}}},
        "method": m.name, "model": system.name, "parameters": dict(system.parameters)}
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_output(path) as tmp:
            tmp.write_text(json.dumps(data, indent=2), encoding="utf-8")
    except OSError as exc:  # a read-only build folder: the choice is just not cached
        log.warning("could not cache the split choice in %s: %s", folder, exc)
    return split


def _read_cache(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}
