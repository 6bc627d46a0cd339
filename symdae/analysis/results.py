"""Results of the split analysis (immutable values); ``to_dict()`` gives the ``--json`` output."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from symdae.analysis.modes import StiffMode
from symdae.analysis.prediction import ACCURACY_TARGET, H_MAX_KIND
from symdae.errors import SplitError
from symdae.splits import Split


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
    leak: float = 0.0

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
            "kind": self.split.kind.name.lower(),
            "stiff_leak": self.leak,
            "reason": self.split.reason,
            "uncaptured_stiff_modes": len(self.uncaptured),
        }


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`symdae.analysis.choice.analyze` (immutable); ``to_dict()`` is the ``--json`` output.

    ``chosen`` is the recommended split for ``method`` at ``step`` (the policy of
    :func:`symdae.analysis.choice.choose`), ``reason`` says why.
    """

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
    step: float | None = None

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
            "step": self.step,
            "chosen": {"name": self.chosen, "reason": self.reason},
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
