"""Where the stiffness hides: stiff modes of ``J`` a split leaves explicit, and their variables.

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

Stiff leak
----------
The accuracy of a split along the trajectory (not only its stability) depends on how much
of the stiff dynamics it leaves to the explicit part ``fbar``.  At a sample ``J_k`` with
the spectral projector ``P_k`` onto its stiff modes (as above) and the split's ``S_k``,
the *stiff leak* is ``||D^{-1} (J_k - S_k) P_k D||_2 / rho(J_k)`` (``D`` the balancing of
``J_0``, so that the states' units do not matter): zero when ``S_k`` reproduces ``J_k`` on
its stiff subspace.  A split frozen at ``t0`` (``full``) is exact at ``t0`` and leaks at
the later samples as the stiff subspace moves (the rotor: 0.9-4 % of ``rho(J)`` within one
time unit), which is why its error levels off; the state-following splits leak nothing.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from symdae.model.system import System
from symdae.splits.tracking import balancing
from symdae.structure import newton_outputs, output_sensitivity

#: Stiff-mode thresholds (see module docstring).
STIFF_FRACTION = 0.5
STIFF_RATIO = 10.0
CAPTURE_DISTANCE = 0.5
#: Loadings below this fraction of the largest component are not listed.
LOAD_FRACTION = 0.1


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


def output_sensitivity_at(system: System, t: float, x: np.ndarray) -> np.ndarray:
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


def stiff_projector(J: np.ndarray) -> np.ndarray | None:
    """Spectral projector of ``J`` onto its stiff modes (module docstring), or None if nothing is stiff."""
    if J.size == 0:
        return None
    lam, V = np.linalg.eig(J)
    mod = np.abs(lam)
    rho = float(np.max(mod))
    nonzero = mod[mod > 1e-9 * rho]
    if rho == 0.0 or rho < STIFF_RATIO * float(np.min(nonzero)):
        return None
    keep = mod >= STIFF_FRACTION * rho
    Vi = np.linalg.inv(V)
    return (V[:, keep] @ Vi[keep, :]).real


def stiff_leak(Js: Sequence[np.ndarray], Ss: Sequence[np.ndarray]) -> float:
    """Largest stiff leak ``||D^{-1} (J_k - S_k) P_k D|| / rho(J_k)`` over the samples (module docstring)."""
    d = balancing(Js[0]) if Js[0].size else np.ones(0)
    worst = 0.0
    for J, S in zip(Js, Ss, strict=True):
        P = stiff_projector(J)
        if P is None:
            continue
        R = (J - S) @ P
        rho = float(np.max(np.abs(np.linalg.eigvals(J))))
        worst = max(worst, float(np.linalg.norm(R * d[None, :] / d[:, None], 2)) / rho)
    return worst
