"""Stiffness-split analysis: spectra, predicted stable steps, where the stiffness hides.

For every candidate split ``S`` (the strategies of :mod:`symdae.analysis.split`) the
analysis reports the largest eigenvalue moduli of ``S``, of the reduced Jacobian
``J = dF/dx`` and of the remainder ``J - S``, whether ``S`` is block-diagonal (no entry
couples two submodels), and the predicted largest stable step ``h_max`` of the method.

Prediction (issue 5; thesis Appendix D in matrix form)
-------------------------------------------------------
On the frozen linear problem ``x' = S x + (J - S) x`` one step of the method is exactly
``x_{n+1} = R(h) x_n`` with ``R(h) = amplification_matrix(method, hS, h(J - S))``
(:mod:`symdae.methods.stability`).  The rotor's frozen linearisation is not neutral (its
stiff pair has ``Re lambda ~ +0.4`` at ``t0``), so ``R(h)`` is compared with the exact
flow ``e^{hJ}``, not with 1.  A step ``h`` counts as stable for one ``J`` if::

    log rho(R(h)) - max(0, h max Re eig J) <= h ln(GROWTH_ALLOWANCE) / horizon + 1e-10

i.e. the numerical solution may outgrow the exact one by at most a factor
``GROWTH_ALLOWANCE = 1e3`` over the time ``horizon`` (default: 10, the thesis's run length
``T``).  The slack (0.69 per time unit) lies above the ~0.4 per time unit by which frozen
linearisations at different points of the rotor's trajectory disagree (so a split
exact at ``t0`` is not called unstable at other samples for that reason) and far below
the jump of the excess rate where a method becomes unstable (> 8 per time unit for the
rotor), so the predicted boundary hardly depends on it.  ``J`` changes along
the trajectory (the rotor turns), so it is sampled at ``samples`` points of a short
preliminary run (classical RK4 with ``h = min(1e-3, 0.5 / rho(J(t0)))``, default length
1 time unit, compiled backend when available) and a step counts as stable only if it is
stable for every sample.  ``h_max`` is the largest step on a logarithmic grid (10 points
per decade from ``0.05 / rho(J)`` up to ``horizon``) below which every grid step is stable,
refined by bisection to 1 %; ``h_max_capped`` says it reached the top of the grid.

Stability is not accuracy
-------------------------
``h_max`` is a *linear-stability bound*: below it the numerical solution of the frozen
linearisation does not blow up, nothing more.  A split that captures the fast modes
(``block``, ``full``) can be stable for any step and still be useless at ``h = 0.1``
(the two-mass model forced at ``w = 3``: ``h_max >= 10``, error 45 % and 1600 % at ``h = 0.1``).
So each candidate also gets an *accuracy hint* ``h_acc``: the largest step whose one-step
error on the frozen linear problem, accumulated over one period ``P = 2 pi / rho(J)`` of the
fastest mode of ``J``, stays below ``ACCURACY_TARGET = 1e-3`` relative for every sampled ``J``::

    e(h) = ||R(h) - e^{hJ}||_2 / ||e^{hJ}||_2,      e(h) * P / h <= ACCURACY_TARGET

with the method's exact one-step matrix ``R(h)`` for the split (as above).  Modes that
``S`` captures contribute almost nothing to ``e(h)``; for a mode ``lambda`` treated
explicitly ``e(h) ~ C (h |lambda|)^(p+1)`` (``p`` the method's order), which is what
``e(h)`` measures exactly instead of guessing ``C``.  ``h_acc`` is searched on a
logarithmic grid (``GRID_PER_DECADE`` points per decade from ``0.05 / rho(J)`` up to
``h_max``: accuracy beyond the stability bound is moot) and refined by bisection to 5 %;
it equals ``h_max`` (``h_accuracy_capped``) when ``J`` does not limit it (``S = J`` is
integrated exactly).

Explicit time dependence (a forcing ``sin(w t)``) is not visible in ``J``.  It sits in
``fbar`` and is integrated like an explicitly treated oscillatory mode ``lambda = i w``
(the forcing is the output of a linear oscillator), so the same target gives
``h <= kappa / w`` with ``kappa`` the largest ``theta`` such that
``|R(0, i theta) - e^{i theta}| * 2 pi / theta <= ACCURACY_TARGET`` (scalar stability
function :func:`symdae.methods.stability.stability_function` with ``z_S = 0``;
``kappa = 0.37`` for ``herk4``/``heerk4``/``etdrk4``, ``0.16`` for order 3, ``0.031`` for
order 2, ``3.2e-4`` for the Euler methods).  The analysis
reports ``kappa`` (it does not know ``w``); both hints are estimates for choosing a step to
start a convergence check from, not error bounds.

Warning (thesis Section 3.4's lesson)
-------------------------------------
A mode ``J v = lambda v`` is *stiff* if ``|lambda| >= 0.5 rho(J)`` and ``rho(J)`` is at least
10 times the smallest nonzero ``|eig J|`` (separated time scales); ``S`` *captures* it if
``S`` has an eigenvalue ``sigma`` with ``|sigma - lambda| < 0.5 |lambda|`` (so a nilpotent
``S`` such as the column split captures nothing, as in the linear theory; Table 3.4.7
compares exactly these eigenvalues).  ``||(J - S) v|| / |lambda|`` is reported as well.
Stiff modes the declared and the chosen split do not capture are reported with the
global names of the states (eigenvector components) and of the coupled outputs
(output sensitivity ``(I - g_y)^{-1} g_x v``) they load on.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from symdae.analysis.split import CANDIDATES, Split, make_split, reduced_jacobian_at
from symdae.analysis.structure import newton_outputs, output_sensitivity, reduced_jacobian
from symdae.errors import SplitError, SymdaeError
from symdae.methods import Method, get_method
from symdae.methods.stability import (
    DIAG_COND_LIMIT,
    CoefficientCache,
    excess_growth,
    max_stable_step,
    stability_function,
    step_matrix,
)
from symdae.methods.stability import spectral_radius as _rho
from symdae.methods.tableau import Coefficients
from symdae.model.system import System

log = logging.getLogger(__name__)

#: Time over which the numerical solution may outgrow the exact frozen flow by GROWTH_ALLOWANCE.
DEFAULT_HORIZON = 10.0
#: Allowed excess growth over the horizon (far below the runs' 1e8 blow-up threshold).
GROWTH_ALLOWANCE = 1e3
#: Length of the preliminary run that samples J along the trajectory.
DEFAULT_PRELIMINARY = 1.0
#: Number of J samples (including t0).
DEFAULT_SAMPLES = 5
#: Candidates whose h_max is within this factor of the best one count as tied.
TIE_FACTOR = 1.25
#: Trial steps per decade, and relative width of the final bisection.
GRID_PER_DECADE = 5
#: The trial grid starts at ``H_MIN_SCALED / rho(J)`` (every method considered is stable there).
H_MIN_SCALED = 0.05
BISECT_RTOL = 0.01
#: Stiff-mode thresholds (see module docstring).
STIFF_FRACTION = 0.5
STIFF_RATIO = 10.0
CAPTURE_DISTANCE = 0.5
#: Loadings below this fraction of the largest component are not listed.
LOAD_FRACTION = 0.1
#: Relative error allowed over one period of the fastest mode (accuracy hints, see module docstring).
ACCURACY_TARGET = 1e-3
#: Relative width of the bisection for the accuracy hint (a hint, not a bound).
ACCURACY_RTOL = 0.05
#: What ``h_max`` is, for the text and JSON output.
H_MAX_KIND = "linear-stability bound (largest step that does not blow up the frozen linearisation; not an accuracy bound)"


# ---------------------------------------------------------------------------------- results
@dataclass(frozen=True)
class Loading:
    """One global variable a mode loads on, with its relative weight (largest = 1)."""

    name: str
    weight: float


@dataclass(frozen=True)
class StiffMode:
    """A stiff eigenvalue of ``J`` that a split does not capture."""

    split: str
    eigenvalue: complex
    residual: float
    states: tuple[Loading, ...]
    outputs: tuple[Loading, ...]

    def message(self) -> str:
        st = ", ".join(f"{l.name} ({l.weight:.2f})" for l in self.states)
        out = ", ".join(f"{l.name} ({l.weight:.2f})" for l in self.outputs) or "none"
        lam = self.eigenvalue
        return (f"split '{self.split}' does not capture the stiff mode lambda = {lam.real:.4g}{lam.imag:+.4g}i "
                f"(|lambda| = {abs(lam):.4g}, ||(J-S)v||/|lambda| = {self.residual:.2f}); it loads on states {st} "
                f"and coupled outputs {out}")

    def to_dict(self) -> dict[str, object]:
        return {
            "split": self.split,
            "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
            "modulus": float(abs(self.eigenvalue)),
            "residual": self.residual,
            "states": {l.name: l.weight for l in self.states},
            "outputs": {l.name: l.weight for l in self.outputs},
        }


@dataclass(frozen=True)
class Candidate:
    """The analysis of one candidate split (immutable)."""

    name: str
    split: Split
    h_max: float
    h_max_capped: bool
    block_diagonal: bool
    rho_S: float
    rho_J: float
    rho_remainder: float
    cost: int
    block_sizes: tuple[int, ...]
    uncaptured: tuple[StiffMode, ...] = ()
    h_accuracy: float = math.inf
    h_accuracy_capped: bool = True

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "h_max": self.h_max,
            "h_max_capped": self.h_max_capped,
            "h_accuracy": self.h_accuracy,
            "h_accuracy_capped": self.h_accuracy_capped,
            "block_diagonal": self.block_diagonal,
            "rho_S": self.rho_S,
            "rho_J": self.rho_J,
            "rho_remainder": self.rho_remainder,
            "cost": self.cost,
            "block_sizes": list(self.block_sizes),
            "reason": self.split.reason,
            "uncaptured_stiff_modes": len(self.uncaptured),
        }


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze` (immutable); ``to_dict()`` is the ``--json`` output."""

    model: str
    method: str
    parameters: Mapping[str, float]
    stiff_param: str | None
    horizon: float
    sample_times: tuple[float, ...]
    eig_J: np.ndarray
    candidates: tuple[Candidate, ...]
    chosen: str
    reason: str
    warnings: tuple[str, ...]
    stiff_modes: tuple[StiffMode, ...]
    J_samples: tuple[np.ndarray, ...] = field(repr=False, default=())
    wall_s: float = 0.0
    accuracy_period: float = math.inf
    forcing_resolution: float = math.inf

    @property
    def chosen_candidate(self) -> Candidate:
        return next(c for c in self.candidates if c.name == self.chosen)

    def candidate(self, name: str) -> Candidate:
        for c in self.candidates:
            if c.name == name:
                return c
        raise SplitError(f"no candidate '{name}' in the analysis (candidates: {', '.join(c.name for c in self.candidates)})")

    def to_dict(self) -> dict[str, object]:
        return {
            "model": self.model,
            "method": self.method,
            "parameters": dict(self.parameters),
            "stiff_param": self.stiff_param,
            "horizon": self.horizon,
            "sample_times": list(self.sample_times),
            "eigenvalues_J": [[float(z.real), float(z.imag)] for z in self.eig_J],
            "candidates": [c.to_dict() for c in self.candidates],
            "chosen": self.chosen,
            "reason": self.reason,
            "warnings": list(self.warnings),
            "stiff_modes": [m.to_dict() for m in self.stiff_modes],
            "h_max_kind": H_MAX_KIND,
            "accuracy": {
                "h_accuracy": "per candidate: largest step with one-step error on the frozen linearisation, "
                              "accumulated over one period of the fastest mode of J, below the target",
                "target": ACCURACY_TARGET,
                "period": self.accuracy_period,
                "forcing_resolution": self.forcing_resolution,
                "forcing": "explicit forcing frequencies w are not visible in J: resolve them with "
                           "h <= forcing_resolution / w",
            },
            "wall_s": self.wall_s,
        }


# ---------------------------------------------------------------------------------- prediction
def spectral_radius_curve(method: Method, S: np.ndarray, Js: Sequence[np.ndarray], hs: np.ndarray) -> np.ndarray:
    """``max_k rho(R_k(h)) / max(1, rho(e^{h J_k}))`` for each ``h`` (worst over samples)."""
    return np.exp(excess_growth(method, S, Js, hs))


def predict_h_max(
    method: Method,
    S: np.ndarray,
    Js: Sequence[np.ndarray],
    horizon: float = DEFAULT_HORIZON,
    h_min: float | None = None,
) -> tuple[float, bool]:
    """Largest stable step of ``method`` with linear part ``S`` for every ``J`` in ``Js``.

    :func:`symdae.methods.stability.max_stable_step` on a grid from ``h_min`` (default
    ``H_MIN_SCALED / rho``) to ``horizon``, allowing the solution to outgrow the exact
    frozen flow by ``GROWTH_ALLOWANCE`` over ``horizon`` time units.

    Returns
    -------
    (float, bool)
        ``h_max`` and whether it is the top of the trial grid (``horizon``).
    """
    Js = [np.atleast_2d(J) for J in Js]
    S = np.atleast_2d(np.asarray(S, dtype=float))
    scale = max([_rho(J) for J in Js] + [_rho(S), 1e-12])
    lo = h_min if h_min is not None else H_MIN_SCALED / scale
    hi = float(horizon)
    if lo >= hi:
        lo = hi / 1e3
    n = max(2, int(math.ceil(GRID_PER_DECADE * math.log10(hi / lo))) + 1)
    grid = np.logspace(math.log10(lo), math.log10(hi), n)
    h = max_stable_step(method, S, Js, h_grid=grid, rtol=BISECT_RTOL, growth_slack=math.log(GROWTH_ALLOWANCE) / horizon)
    return float(h), bool(h >= grid[-1])


# ---------------------------------------------------------------------------------- accuracy
class _Flow:
    """``e^{hJ}`` for many ``h``: by one eigen-decomposition when ``J`` is well diagonalisable, else ``expm``."""

    def __init__(self, J: np.ndarray) -> None:
        self.J = J
        lam, V = np.linalg.eig(J)
        with np.errstate(all="ignore"):
            cond = np.linalg.cond(V)
        self.eig = (lam, V, np.linalg.inv(V)) if np.isfinite(cond) and cond < DIAG_COND_LIMIT else None

    def __call__(self, h: float) -> np.ndarray:
        if self.eig is None:
            return expm(h * self.J)
        lam, V, Vi = self.eig
        return ((V * np.exp(h * lam)) @ Vi).real


def one_step_error(method: Method, S: np.ndarray, coef: Coefficients, J: np.ndarray, exact: np.ndarray, h: float) -> float:
    """``||R(h) - e^{hJ}||_2 / ||e^{hJ}||_2``: relative error of one step on the frozen ``x' = J x``.

    ``coef = method.coefficients(h S)`` and ``exact = e^{hJ}``; ``R(h)`` is the one-step
    matrix with ``fbar = (J - S) x`` (all of ``J`` for a classical method), as in the
    stability prediction.
    """
    R = step_matrix(coef, h * (J - S if method.exponential else J))
    return float(np.linalg.norm(R - exact, 2) / np.linalg.norm(exact, 2))


def _largest_passing(passes: Callable[[float], bool], grid: np.ndarray, rtol: float = BISECT_RTOL) -> tuple[float, bool]:
    """Largest ``h`` with every grid point up to it passing, refined by bisection to ``rtol``."""
    if not passes(float(grid[0])):
        return 0.0, False
    for lo, hi in zip(grid[:-1], grid[1:]):
        if not passes(float(hi)):
            break
    else:
        return float(grid[-1]), True
    lo, hi = float(lo), float(hi)
    while hi - lo > rtol * lo:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    return lo, False


def predict_h_accuracy(method: Method, S: np.ndarray, Js: Sequence[np.ndarray], h_max: float,
                       target: float = ACCURACY_TARGET) -> tuple[float, bool]:
    """Accuracy hint: largest ``h <= h_max`` with ``one_step_error(h) * P / h <= target`` for every ``J`` in ``Js``.

    ``P = 2 pi / max rho(J)`` is the period of the fastest mode (module docstring).

    Returns
    -------
    (float, bool)
        ``h_acc`` and whether it is ``h_max`` itself (``J`` does not limit the step);
        ``(h_max, True)`` when every ``J`` is zero.
    """
    Js = [np.atleast_2d(J) for J in Js]
    S = np.atleast_2d(np.asarray(S, dtype=float))
    rho = max(_rho(J) for J in Js)
    if rho == 0.0 or not h_max > 0:
        return h_max, True
    period = 2 * math.pi / rho
    lo = min(H_MIN_SCALED / rho, h_max / 10)
    n = max(2, int(math.ceil(GRID_PER_DECADE * math.log10(h_max / lo))) + 1)
    grid = np.logspace(math.log10(lo), math.log10(h_max), n)
    cache = CoefficientCache(method, S)
    flows = [_Flow(J) for J in Js]

    def passes(h: float) -> bool:
        coef = cache(h)
        return all(one_step_error(method, S, coef, f.J, f(h), h) * period / h <= target for f in flows)

    return _largest_passing(passes, grid, ACCURACY_RTOL)


def forcing_resolution(method: Method, target: float = ACCURACY_TARGET) -> float:
    """``kappa``: the largest ``theta = h w`` with ``|R(0, i theta) - e^{i theta}| 2 pi / theta <= target``.

    A forcing of angular frequency ``w`` (invisible in ``J``) is resolved to ``target`` per
    period with ``h <= kappa / w`` (module docstring).
    """
    def passes(theta: float) -> bool:
        err = abs(stability_function(method, 0.0, 1j * theta) - complex(math.cos(theta), math.sin(theta)))
        return err * 2 * math.pi / theta <= target

    return _largest_passing(passes, np.logspace(-4, 1, 5 * GRID_PER_DECADE + 1))[0]


# ---------------------------------------------------------------------------------- sampling
def sample_jacobians(
    system: System,
    samples: int = DEFAULT_SAMPLES,
    preliminary: float = DEFAULT_PRELIMINARY,
    backend: str = "compiled",
) -> tuple[tuple[float, ...], tuple[np.ndarray, ...]]:
    """``J`` at ``t0`` and at ``samples - 1`` further points of a short preliminary run.

    The run uses classical RK4 (``herk4``) with ``h = min(1e-3, 0.5 / rho(J(t0)))`` for at
    most 20000 steps.  If it fails, only ``J(t0, x0)`` is used (with a log warning).
    """
    J0 = reduced_jacobian_at(system)
    if samples <= 1 or preliminary <= 0:
        return (system.t0,), (J0,)
    from symdae.simulate import simulate

    h = min(1e-3, 0.5 / max(_rho(J0), 1e-12))
    length = min(preliminary, 20000 * h)
    n_steps = max(samples - 1, int(math.ceil(length / h)))
    h = length / n_steps
    try:
        sol = simulate(system, "herk4", step=h, until=system.t0 + length, backend=backend)
    except SymdaeError as exc:  # divergence, Newton failure, missing compiler ...
        log.warning("preliminary run for J samples failed (%s): using J(t0, x0) only", str(exc).split(";")[0])
        return (system.t0,), (J0,)
    idx = np.unique(np.linspace(0, len(sol.t) - 1, samples).round().astype(int))
    times, Js = [], []
    for i in idx:
        t, x, y = float(sol.t[i]), sol.x[i], sol.y[i]
        times.append(t)
        Js.append(J0 if i == 0 else reduced_jacobian(system, t, x, y))
    return tuple(times), tuple(Js)


# ---------------------------------------------------------------------------------- stiff modes
def _output_sensitivity(system: System, t: float, x: np.ndarray) -> np.ndarray:
    """``(I - g_y)^{-1} g_x`` at ``(t, x, G(t, x))``."""
    if system.n_y == 0:
        return np.zeros((0, system.n_x))
    return output_sensitivity(system, t, x, newton_outputs(system, t, x, tol=1e-11))


def _loadings(names: Sequence[str], v: np.ndarray, limit: int = 8) -> tuple[Loading, ...]:
    a = np.abs(v)
    top = float(np.max(a, initial=0.0))
    if top == 0.0:
        return ()
    order = [i for i in np.argsort(-a) if a[i] >= LOAD_FRACTION * top][:limit]
    return tuple(Loading(names[i], float(a[i] / top)) for i in order)


def stiff_modes(system: System, J: np.ndarray, S: np.ndarray, split_name: str, Gx: np.ndarray | None = None,
                limit: int = 3) -> tuple[StiffMode, ...]:
    """Stiff eigenmodes of ``J`` that ``S`` does not capture (one per conjugate pair, at most ``limit``)."""
    if J.size == 0:
        return ()
    lam, V = np.linalg.eig(J)
    mod = np.abs(lam)
    rho = float(np.max(mod))
    if rho == 0.0:
        return ()
    nonzero = mod[mod > 1e-9 * rho]
    if rho < STIFF_RATIO * float(np.min(nonzero)):
        return ()  # no separation of time scales: nothing is stiff
    sigma = np.linalg.eigvals(S) if np.any(S) else np.zeros(1, dtype=complex)
    coupled = set(system.connections.values())
    out_idx = [i for i, n in enumerate(system.y_names) if n in coupled]
    out: list[StiffMode] = []
    for k in np.argsort(-mod):
        if mod[k] < STIFF_FRACTION * rho or len(out) >= limit:
            break
        if lam[k].imag < 0:  # report each conjugate pair once
            continue
        if float(np.min(np.abs(sigma - lam[k]))) < CAPTURE_DISTANCE * mod[k]:
            continue
        v = V[:, k]
        residual = float(np.linalg.norm((J - S) @ v) / (mod[k] * np.linalg.norm(v)))
        states = _loadings(system.x_names, v)
        outputs: tuple[Loading, ...] = ()
        if Gx is not None and out_idx:
            outputs = _loadings([system.y_names[i] for i in out_idx], (Gx @ v)[out_idx])
        out.append(StiffMode(split_name, complex(lam[k]), residual, states, outputs))
    return tuple(out)


# ---------------------------------------------------------------------------------- analysis
def _block_diagonal(system: System, S: np.ndarray) -> bool:
    owner = np.empty(system.n_x, dtype=int)
    for i, blk in enumerate(system.state_blocks):
        owner[blk] = i
    r, c = np.nonzero(S)
    return bool(np.all(owner[r] == owner[c]))


def _cost(split: Split) -> tuple[int, tuple[int, ...]]:
    """Cost of ``exp(hS)``: sum of cubed sizes of the nonzero diagonal blocks of ``S``."""
    sizes = tuple(len(b) for b in split.blocks() if np.any(split.S[np.ix_(b, b)]))
    return int(sum(s**3 for s in sizes)), sizes


def analyze(
    system: System,
    method: str | Method = "heerk4",
    stiff_param: str | None = None,
    candidates: Sequence[str] | None = None,
    samples: int = DEFAULT_SAMPLES,
    preliminary: float = DEFAULT_PRELIMINARY,
    horizon: float = DEFAULT_HORIZON,
    backend: str = "compiled",
    **_options: object,
) -> Analysis:
    """Analyse every candidate split and choose the one with the largest predicted ``h_max``.

    Parameters
    ----------
    system
        The coupled system.
    method
        Integration method whose stability is predicted (default ``heerk4``).
    stiff_param
        Stiffness parameter for the ``column`` candidate (e.g. ``Ks``); without it the
        column candidate takes the dominant columns.
    candidates
        Strategy names to compare (default :data:`symdae.analysis.split.CANDIDATES`).
    samples, preliminary
        Number of ``J`` samples and length of the preliminary run (``samples=1``: J(t0) only).
    horizon
        Growth slack and upper end of the step grid (see module docstring).
    backend
        Backend of the preliminary run.

    Raises
    ------
    SplitError
        Unknown candidate strategy or unknown stiffness parameter.
    """
    t_start = time.perf_counter()
    m = method if isinstance(method, Method) else get_method(method)
    names = tuple(candidates) if candidates is not None else tuple(CANDIDATES)
    unknown = [n for n in names if n not in CANDIDATES]
    if unknown:
        raise SplitError(f"unknown candidate split(s) {', '.join(unknown)} (choose from: {', '.join(CANDIDATES)})")
    if stiff_param is not None:
        from symdae.analysis.split import jacobian_parameter_derivative  # validates the name

        jacobian_parameter_derivative(system, stiff_param)
    times, Js = sample_jacobians(system, samples, preliminary, backend)
    J0 = Js[0]
    Gx = _output_sensitivity(system, system.t0, system.x0)
    eig_J = np.linalg.eigvals(J0) if J0.size else np.zeros(0, dtype=complex)
    eig_J = eig_J[np.lexsort((-eig_J.imag, -np.abs(eig_J)))]
    rho_J = max(_rho(J) for J in Js)
    results: list[Candidate] = []
    for name in names:
        try:
            sp = make_split(system, name, stiff_param=stiff_param)
        except SplitError as exc:
            if name == "column":
                log.warning("candidate 'column' skipped: %s", exc)
                continue
            raise
        h_max, capped = predict_h_max(m, sp.S, Js, horizon)
        h_acc, acc_capped = predict_h_accuracy(m, sp.S, Js, h_max)
        cost, sizes = _cost(sp)
        results.append(Candidate(
            name=name, split=sp, h_max=h_max, h_max_capped=capped, h_accuracy=h_acc, h_accuracy_capped=acc_capped,
            block_diagonal=_block_diagonal(system, sp.S),
            rho_S=_rho(sp.S), rho_J=rho_J, rho_remainder=max(_rho(J - sp.S) for J in Js),
            cost=cost, block_sizes=sizes,
            uncaptured=stiff_modes(system, J0, sp.S, name, Gx),
        ))
    if not results:
        raise SplitError("no candidate split could be built")
    best = max(c.h_max for c in results)
    tied = [c for c in results if c.h_max >= best / TIE_FACTOR]
    order = {n: i for i, n in enumerate(CANDIDATES)}
    chosen = min(tied, key=lambda c: (not c.block_diagonal, c.cost, order.get(c.name, 99)))
    others = sorted((c for c in results if c is not chosen), key=lambda c: -c.h_max)
    runner = f"; next best '{others[0].name}' h_max = {others[0].h_max:.3g}" if others else ""
    tie_note = (f" (ties within a factor {TIE_FACTOR:g}: {', '.join(c.name for c in tied)}; "
                "preferred block-diagonal, then lower cost)") if len(tied) > 1 else ""
    reason = (f"largest predicted stable step for {m.name}: h_max = {chosen.h_max:.3g}"
              f"{' (top of the grid)' if chosen.h_max_capped else ''}{tie_note}{runner}")
    warnings: list[str] = []
    modes: list[StiffMode] = []
    for c in results:
        if c.name in ("declared", chosen.name) and c.uncaptured:
            modes.extend(c.uncaptured)
            warnings.extend(mode.message() for mode in c.uncaptured)
    declared = next((c for c in results if c.name == "declared"), None)
    structural = next((c for c in results if c.name == "structural"), None)
    if declared is not None and declared.uncaptured:
        if structural is not None and not structural.uncaptured:
            warnings.append("the stiff modes are in the constant linear part of the submodels' f_i: the 'structural' "
                            "split captures them")
        elif any(mode.outputs for mode in declared.uncaptured):
            warnings.append("the stiffness is not in any submodel's constant linear part: it is created by the algebraic "
                            "coupling through the outputs above (thesis Section 3.4, Table 3.4.7); avoid oscillatory "
                            "in-/output variables or use a split built from the reduced Jacobian (block/full)")
        else:
            warnings.append("the stiffness is not in any constant linear part of f: it comes from state-dependent "
                            "terms of the reduced Jacobian (thesis Section 3.4); use a split built from the reduced "
                            "Jacobian (block/full)")
    wall = time.perf_counter() - t_start
    log.info("analysis of %s for %s in %.2f s: chose %s", system.name, m.name, wall, chosen.name)
    return Analysis(
        model=system.name, method=method if isinstance(method, str) else m.name, parameters=dict(system.parameters), stiff_param=stiff_param,
        horizon=float(horizon), sample_times=times, eig_J=eig_J, candidates=tuple(results),
        chosen=chosen.name, reason=reason, warnings=tuple(warnings), stiff_modes=tuple(modes),
        J_samples=Js, wall_s=wall,
        accuracy_period=2 * math.pi / rho_J if rho_J > 0 else math.inf, forcing_resolution=forcing_resolution(m),
    )
