"""Which split a method should use at a step: the analysis behind ``auto`` and the default.

:func:`analyze` evaluates every candidate strategy (:data:`symdae.splits.CANDIDATES`) on
reduced Jacobians sampled along a short preliminary run (:mod:`symdae.analysis.sampling`):
its predicted stable step ``h_max`` and accuracy hint ``h_acc``
(:mod:`symdae.analysis.prediction`), and its *stiff leak*, how much of the stiff dynamics
it leaves to the explicit part along the samples (:mod:`symdae.analysis.modes`).

Choice for a step ``h`` (:func:`choose`):

1. the candidates stable at ``h`` (``h_max >= h``);
2. among them those that leave no stiffness explicit along the samples: stiff leak
   ``l`` (the fraction of the stiff dynamics left to ``fbar``) with
   ``l * max(1, h rho(J))^(p+1) <= LEAK_LIMIT`` (``p`` the method's order: the explicit
   part's local error in the stiff modes grows like ``(h rho)^(p+1)`` times the leaked
   fraction, so a leak that is harmless at small steps is not at large ones); the first
   of these in the order of :data:`~symdae.splits.CANDIDATES` (cheaper splits first) is
   chosen;
3. if none qualifies, the stable candidate with the smallest leak; if none is stable at
   ``h``, the one with the largest ``h_max`` (and the reason says the step is too large).

On the rotor this picks ``dominant``: the frozen splits (``full``, ``block``) are stable
but leak 1-4 % of the stiff dynamics at the later samples as the hub turns, which is
where their error levels off (issue 11); ``declared`` and ``column`` do not capture the
coupling-induced stiff pair at all.  On a model without separated time scales nothing
leaks and the cheapest stable split wins.

:func:`recommended_split` caches the choice per model (a fingerprint of its equations,
parameter values and initial values), method and step in ``generated/splits/``, so a
second run pays nothing for it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from symdae.analysis.modes import output_sensitivity_at, stiff_leak, stiff_modes
from symdae.analysis.prediction import DEFAULT_HORIZON, forcing_resolution, predict_split
from symdae.analysis.results import Analysis, Candidate
from symdae.analysis.sampling import DEFAULT_PRELIMINARY, DEFAULT_SAMPLES, sample_jacobians
from symdae.codegen.build import default_root
from symdae.codegen.functions import TRACK_NX_MAX
from symdae.errors import SplitError
from symdae.fileio import atomic_output
from symdae.methods import Method, get_method
from symdae.methods.stability import spectral_radius as _rho
from symdae.model.system import System
from symdae.splits import CANDIDATES, FOLLOWING, Split, SplitKind, jacobian_parameter_derivative, make_split, split_at

log = logging.getLogger(__name__)

#: A candidate whose stiff leak ``l`` along the samples has ``l max(1, h rho)^(p+1)`` at most
#: this "captures" the stiffness (module docstring).
LEAK_LIMIT = 1e-3
#: The step the analysis chooses for when none is given (the default step of ``simulate``).
DEFAULT_STEP = 1e-3
#: How the reason of a recommended split begins (the CLI shows "the analysis's choice").
CHOSEN_BY_ANALYSIS = "chosen by the analysis"
#: Version of the cached choice's format (bumped when the policy changes).
CACHE_VERSION = 2


def _block_diagonal(system: System, S: np.ndarray) -> bool:
    owner = np.empty(system.n_x, dtype=int)
    for i, blk in enumerate(system.state_blocks):
        owner[blk] = i
    r, c = np.nonzero(S)
    return bool(np.all(owner[r] == owner[c]))


def _cost(split: Split) -> tuple[int, tuple[int, ...]]:
    """Cost of ``exp(hS)``: sum of cubed sizes of the nonzero diagonal blocks of a constant
    ``S``; for a state-following split the dense ``n^3`` of recomputing the coefficients
    (``relinearised``) or the ``n^2 r`` of tracking the dominant subspace."""
    if split.kind is SplitKind.RELINEARISED:
        n = split.S.shape[0]
        return n**3, (n,)
    if split.kind is SplitKind.DOMINANT:
        n, r = split.S.shape[0], split.tracking.rank
        return n * n * r, (r,)
    sizes = tuple(len(b) for b in split.blocks() if np.any(split.S[np.ix_(b, b)]))
    return int(sum(s**3 for s in sizes)), sizes


def choose(candidates: Sequence[Candidate], step: float, method: Method) -> tuple[Candidate, str]:
    """The recommended candidate for ``step`` and the reason (policy: module docstring)."""
    order = {n: i for i, n in enumerate(CANDIDATES)}
    stable = [c for c in candidates if c.h_max >= step]
    if not stable:
        best = max(candidates, key=lambda c: c.h_max)
        return best, (f"no candidate is stable at h = {step:g} for {method.name}; '{best.name}' has the largest "
                      f"predicted stable step h_max = {best.h_max:.3g}: use a smaller step")
    weight = max(1.0, step * max(c.rho_J for c in candidates)) ** (method.order + 1)
    captured = [c for c in stable if c.leak * weight <= LEAK_LIMIT]
    if captured:
        chosen = min(captured, key=lambda c: order.get(c.name, 99))
        others = ", ".join(c.name for c in captured if c is not chosen)
        return chosen, (f"stable at h = {step:g} (h_max = {chosen.h_max:.3g}{' or more' if chosen.h_max_capped else ''}) "
                        f"and leaves no stiffness explicit along the sampled trajectory (stiff leak {chosen.leak:.1e}, "
                        f"weighted by (h rho)^(p+1) = {weight:.3g}: {chosen.leak * weight:.1e} <= {LEAK_LIMIT:g}); "
                        "the cheapest such split"
                        + (f" (also qualifying: {others})" if others else ""))
    chosen = min(stable, key=lambda c: (c.leak, order.get(c.name, 99)))
    return chosen, (f"stable at h = {step:g} (h_max = {chosen.h_max:.3g}); no stable split captures the stiffness "
                    f"along the sampled trajectory, '{chosen.name}' leaks least ({chosen.leak:.2g} of rho(J))")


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
        Integration method whose stability is predicted (default ``heerk4``).
    step
        The step the recommendation is for (default :data:`DEFAULT_STEP`).
    stiff_param
        Stiffness parameter for the ``column`` candidate (e.g. ``Ks``); without it the
        column candidate takes the dominant columns.
    candidates
        Strategy names to compare (default: :func:`runnable_candidates` for ``backend``).
    samples, preliminary
        Number of ``J`` samples and length of the preliminary run (``samples=1``: J(t0) only).
    horizon
        Growth slack and upper end of the step grid (:mod:`symdae.analysis.prediction`).
    backend
        Backend of the preliminary run.

    Raises
    ------
    SplitError
        Unknown candidate strategy or unknown stiffness parameter.
    """
    t_start = time.perf_counter()
    m = method if isinstance(method, Method) else get_method(method)
    names = tuple(candidates) if candidates is not None else runnable_candidates(system, backend)
    unknown = [n for n in names if n not in CANDIDATES]
    if unknown:
        raise SplitError(f"unknown candidate split(s) {', '.join(unknown)} (choose from: {', '.join(CANDIDATES)})")
    if stiff_param is not None:
        jacobian_parameter_derivative(system, stiff_param)  # validates the name
    times, Js = sample_jacobians(system, samples, preliminary, backend)
    J0 = Js[0]
    Gx = output_sensitivity_at(system, system.t0, system.x0)
    eig_J = np.linalg.eigvals(J0) if J0.size else np.zeros(0, dtype=complex)
    eig_J = eig_J[np.lexsort((-eig_J.imag, -np.abs(eig_J)))]
    rho_J = max(_rho(J) for J in Js)
    results: list[Candidate] = []
    for name in names:
        try:
            sp = make_split(system, name, stiff_param=stiff_param)
        except SplitError as exc:
            if name in ("column", "dominant"):
                log.info("candidate '%s' skipped: %s", name, exc)
                continue
            raise
        Ss = [split_at(sp, J) for J in Js]
        h_max, capped, h_acc, acc_capped = predict_split(m, sp, Js, horizon)
        cost, sizes = _cost(sp)
        results.append(Candidate(
            name=name, split=sp, h_max=h_max, h_max_capped=capped, h_accuracy=h_acc, h_accuracy_capped=acc_capped,
            block_diagonal=_block_diagonal(system, sp.S),
            rho_S=_rho(sp.S), rho_J=rho_J, rho_remainder=max(_rho(J - S) for J, S in zip(Js, Ss, strict=True)),
            cost=cost, block_sizes=sizes,
            uncaptured=stiff_modes(system, J0, sp.S, name, Gx),
            leak=stiff_leak(Js, Ss),
        ))
    if not results:
        raise SplitError("no candidate split could be built")
    chosen, reason = choose(results, float(step), m)
    wall = time.perf_counter() - t_start
    log.info("analysis of %s for %s at h = %g in %.2f s: chose %s", system.name, m.name, step, wall, chosen.name)
    return Analysis(
        model=system.name, method=method if isinstance(method, str) else m.name, parameters=dict(system.parameters), stiff_param=stiff_param,
        horizon=float(horizon), sample_times=times, eig_J=eig_J, candidates=tuple(results),
        chosen=chosen.name, reason=reason, warnings=_warnings(results, chosen), stiff_modes=_modes(results, chosen),
        J_samples=Js, wall_s=wall,
        accuracy_period=2 * math.pi / rho_J if rho_J > 0 else math.inf, forcing_resolution=forcing_resolution(m),
        step=float(step),
    )


def _modes(results: Sequence[Candidate], chosen: Candidate) -> tuple:
    return tuple(mode for c in results if c.name in ("declared", chosen.name) for mode in c.uncaptured)


def _warnings(results: Sequence[Candidate], chosen: Candidate) -> tuple[str, ...]:
    """The stiff modes the declared and the chosen split leave explicit, and where the stiffness comes from."""
    warnings = [mode.message() for mode in _modes(results, chosen)]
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


# ---------------------------------------------------------------------------------- cached choice
def _fingerprint(system: System, method: Method, step: float) -> str:
    """What the choice depends on: the equations, parameter values, initial point, method and step."""
    h = hashlib.sha256()
    for part in (system.name, str(system.f_sym), str(system.g_sym), repr(sorted(system.parameters.items())), system.u_defaults.tobytes().hex(),
                 repr(system.t0), system.x0.tobytes().hex(), system.S_declared.tobytes().hex(), method.name,
                 repr(float(step)), str(CACHE_VERSION)):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()[:20]


def runnable_candidates(system: System, backend: str) -> tuple[str, ...]:
    """The candidate splits ``backend`` can run for ``system``: all of :data:`CANDIDATES`, but
    the compiled stepper runs the splits that follow the solution only up to ``n_x = TRACK_NX_MAX``."""
    if backend == "compiled" and system.n_x > TRACK_NX_MAX:
        return tuple(name for name in CANDIDATES if name not in FOLLOWING)
    return tuple(CANDIDATES)


def recommended_split(system: System, method: str | Method, step: float, root: Path | None = None,
                      backend: str = "compiled") -> Split:
    """The split :func:`analyze` recommends for ``method`` at ``step``, cached on disk.

    The cache file ``<root>/splits/<model>-<fingerprint>.json`` (root: the build folder,
    ``$SYMDAE_GENERATED`` or ``./generated``) holds the chosen strategy, its options and the
    reason; the split itself is rebuilt from them (cheap).  An unreadable cache is ignored.
    Only splits the backend can run are candidates (:func:`runnable_candidates`).
    """
    m = method if isinstance(method, Method) else get_method(method)
    folder = (root or default_root()) / "splits"
    path = folder / f"{system.name}-{_fingerprint(system, m, step)}.json"
    candidates = runnable_candidates(system, backend)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data["name"] not in candidates:
            raise KeyError(data["name"])  # chosen for a backend that can run it: choose again
        split = make_split(system, data["name"])
        log.info("cached split choice %s for %s at h = %g", data["name"], m.name, step)
        return Split(split.name, split.S, data["reason"], data.get("h_max"), split.tracking)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    analysis = analyze(system, m, step, candidates=candidates, backend=backend)
    c = analysis.chosen_candidate
    split = Split(c.split.name, c.split.S, f"{CHOSEN_BY_ANALYSIS}: {analysis.reason}", c.h_max, c.split.tracking)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_output(path) as tmp:
            tmp.write_text(json.dumps({"name": c.name, "reason": split.reason, "h_max": c.h_max, "method": m.name,
                                       "step": step, "model": system.name, "parameters": dict(system.parameters)}, indent=2),
                           encoding="utf-8")
    except OSError as exc:  # a read-only build folder: the choice is just not cached
        log.warning("could not cache the split choice in %s: %s", folder, exc)
    return split
