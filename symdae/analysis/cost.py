"""Predicted cost of one step of a method with a split in the compiled stepper (operation counts).

The split analysis weighs cost against accuracy (:mod:`symdae.analysis.choice`), so it
needs the cost of a step *before* running it, the same on every machine and under any
load: a count of floating-point operations ("ops") of what ``sd_stepper.c`` does per
step, not a timing.  The counts follow the stepper's loops:

model
    ``s`` evaluations of ``f`` and of the outputs per step (FSAL: the last stage is the next
    step's first), each a CasADi instruction count of the generated functions, and
    :data:`STAGE_FIXED_OPS` per stage; each Newton
    iteration of a loop block adds its residual and a dense LU of ``n_L`` unknowns
    (``2/3 n_L^3``).  Newton iterations per stage come from the trial run
    (:mod:`symdae.analysis.trial`), 1 where none was run.
split
    Applying the coefficients: every stage value ``E_i x + h sum_j A_ij N_j``, the step's end,
    the error estimate and every ``S X_i`` is one coefficient-times-vector product per
    block: ``2 m^2`` for a dense block of ``m`` states (closed forms for ``m <= 2`` cost the
    same order), ``2`` per state of the ``S = 0`` group, ``2 m`` per entry plus the
    stage's projections for a modal block (sd_modal), and ``2 n + 4 n r`` for a rank-``r``
    dominant split (scalars plus its rank-``r`` correction).
tracking
    A state-following split, every ``update_every`` steps: the partial Jacobians (the
    instruction count of the generated ``jacobians``) and the loops' LU; then either the
    reduced Jacobian ``J`` (``2 n_x n_y (n_x + n_y)``) and dense phi-functions of ``h J``
    (:data:`PHI_DENSE_OPS` ``n_c n^3``: scaling and squaring of a table of ``p + 1``
    matrices per distinct node ``c``), or ``2 iterations`` products of ``J`` with ``r``
    vectors (``2 r (n_x^2 + 2 n_x n_y + n_y^2)`` each) for the dominant split; and a fixed
    :data:`TRACK_FIXED_OPS` per update.

The constants are calibrated against measured steps (``benchmarks/choice_cost.py`` prints
predicted against measured cost per step for every candidate of the shipped models); the
prediction is meant to rank candidates to within a factor of about 2, not to time them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from symdae.methods import Method
from symdae.model.system import Equations, System
from symdae.runtime.modal import split_blocks
from symdae.splits import Split, SplitKind
from symdae.structure import structure_of

#: Ops of the dense phi-function table per distinct node ``c`` and per ``n^3`` (calibrated,
#: module docstring): Taylor terms and squarings of ``p + 1`` matrices.
PHI_DENSE_OPS = 10.0
#: Fixed ops of one update of a state-following split (the calls, the scaling choice and the
#: small phi tables; calibrated on 2-state models, where it is all there is).
TRACK_FIXED_OPS = 3000.0
#: Fixed ops of one stage (calls and loops; calibrated on 2-state models).
STAGE_FIXED_OPS = 100.0


@dataclass(frozen=True)
class StepCost:
    """Predicted operations of one step (module docstring), by where they are spent."""

    model: float
    split: float
    tracking: float

    @property
    def total(self) -> float:
        """Ops per step."""
        return self.model + self.split + self.tracking

    def to_dict(self) -> dict[str, float]:
        return {"total": self.total, "model": self.model, "split": self.split, "tracking": self.tracking}


@lru_cache(maxsize=32)
def _instructions(equations: Equations, which: str) -> int:
    """CasADi instruction count of one of the system's functions (cached per equations)."""
    return int(getattr(equations, which).n_instructions())


def products_per_step(method: Method) -> int:
    """Coefficient-times-vector products per step: the stage values ``i = 1 .. s-1`` (``E_i``
    and ``i`` weights), the step's end (``E_end`` and ``s``), the error estimate (``s + 1``
    weights, with an embedded solution) and ``S X_i`` at every stage."""
    s = method.stage_count
    rows = sum(1 + i for i in range(1, s)) + (1 + s) + ((s + 1) if method.embedded else 0)
    return rows + s


def model_ops(system: System, method: Method, newton_per_stage: float = 1.0) -> float:
    """Ops of the model functions per step (module docstring)."""
    eq = system.equations
    f = _instructions(eq, "f_fn")
    g = _instructions(eq, "g_fn") if system.n_y else 0
    loops = structure_of(system).loops
    lu = sum(2.0 / 3.0 * len(b.indices) ** 3 for b in loops)
    per_stage = STAGE_FIXED_OPS + f + g + newton_per_stage * (g + lu) * (1 if loops else 0)
    return float(method.stage_count * per_stage)


def _constant_split_ops(system: System, method: Method, split: Split) -> float:
    """Ops of applying the coefficients of a constant split in one step (module docstring)."""
    S = split.constant_S
    dense, modal = split_blocks(system, S, split.blocks())
    per_product = 0.0
    for b in dense:
        m = len(b)
        per_product += 2.0 * m * m if np.any(S[np.ix_(b, b)]) else 2.0 * m
    per_stage = 0.0
    if modal:
        touched = len(system.equations.read_states) + len(system.equations.coupled_rows)
        for b in modal:
            per_product += len(b)
            per_stage += 2.0 * len(b) * min(len(b), touched)
    return products_per_step(method) * per_product + method.stage_count * per_stage


def step_cost(system: System, method: Method, split: Split, newton_per_stage: float = 1.0) -> StepCost:
    """The predicted :class:`StepCost` of ``method`` with ``split`` on ``system`` (module docstring).

    Parameters
    ----------
    system, method, split
        What is run.
    newton_per_stage
        Newton iterations per stage of the loop blocks (from a trial run; 1 by default).
    """
    n, ny = system.n_x, system.n_y
    products = products_per_step(method)
    model = model_ops(system, method, newton_per_stage)
    kind = split.kind
    if kind is SplitKind.CONSTANT or not method.exponential:
        return StepCost(model, _constant_split_ops(system, method, split), 0.0)
    tr = split.tracking
    loops = structure_of(system).loops
    partials = (_instructions(system.equations, "jacobians_fn") + sum(2.0 / 3.0 * len(b.indices) ** 3 for b in loops)
                + TRACK_FIXED_OPS)
    if kind is SplitKind.RELINEARISED:
        jac = 2.0 * n * ny * (n + ny)
        phi = PHI_DENSE_OPS * len(method.distinct_c) * n**3
        return StepCost(model, products * 2.0 * n * n, (partials + jac + phi) / tr.update_every)
    r = tr.rank
    track = 2 * tr.iterations * 2.0 * r * (n * n + 2 * n * ny + ny * ny) + 8.0 * n * r * r
    return StepCost(model, products * (2.0 * n + 4.0 * n * r), (partials + track) / tr.update_every)
