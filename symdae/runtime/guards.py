"""What the backends cannot run, refused before the build and the run.

Two requests fail late or crash when nothing checks them first:

* :func:`check_memory`: the coefficients of the dense blocks of ``S`` take
  ``n_entry sum_b m_b^2`` doubles in the compiled backend (the blocks of the split's ``S``)
  and ``n_entry n_x^2`` in the reference backend (dense ``n_x x n_x`` matrices for the whole
  ``S``), per segment; a run that would not fit into the available memory is refused
  (``force`` lifts it: the estimate may be pessimistic where swap exists).
* :func:`check_split`: splits that follow the solution need the generated partial
  Jacobians, which exist only up to ``n_x = TRACK_NX_MAX``; above it the compiled run would
  fail only when it starts, after the build.

The compiled stepper keeps nothing of the model's size on the C stack (its integrator's
memory is a NumPy buffer, :mod:`symdae.runtime.compiled`), so no model is refused for its
stack.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from symdae.codegen.functions import TRACK_NX_MAX
from symdae.errors import LimitError, SplitError, force_hint, option
from symdae.model.system import System
from symdae.runtime.coeff_table import phi_coeffs_work
from symdae.runtime.layout import SplitLayout, block_layout, method_arrays
from symdae.runtime.limits import format_bytes
from symdae.runtime.modal import decompose, split_blocks, state_owners
from symdae.runtime.plan import Plan


#: Seconds a reading of the available memory is reused (a run's check need not read /proc each time).
MEMORY_READING_S = 1.0
_MEMORY: list[float] = [-math.inf, 0.0]  # time of the last reading, its value


def available_memory() -> float:
    """Bytes of memory available to a new allocation: ``MemAvailable`` of ``/proc/meminfo``,
    else the physical memory (``inf`` where neither is known); read at most every
    :data:`MEMORY_READING_S` seconds."""
    now = time.monotonic()
    if now - _MEMORY[0] < MEMORY_READING_S:
        return _MEMORY[1]
    _MEMORY[:] = [now, _read_memory()]
    return _MEMORY[1]


def _read_memory() -> float:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError):
        return float("inf")


def dense_blocks(plan: Plan, backend: str) -> tuple[np.ndarray, ...]:
    """The state index sets whose dense coefficient matrices a run forms: the dense blocks of the
    constant ``S`` (compiled backend; its modal blocks keep ``n_entry m`` coefficients,
    :mod:`symdae.runtime.modal`), or all states at once (reference backend)."""
    if backend == "python":
        return (np.arange(plan.system.n_x),)
    S = plan.split.constant_S
    return block_layout(S, split_blocks(plan.system, S, plan.split.blocks())[0]).dense


def coefficient_bytes(plan: Plan, backend: str, layout: SplitLayout | None = None) -> int:
    """Bytes of the coefficient arrays a run holds (``layout``: the compiled backend's layout of
    the split, if known; else found here).

    ``n_entry sum_b m_b^2`` doubles per segment for the :func:`dense_blocks` (an adaptive run
    also caches at least one set); the compiled backend adds the phi-function workspace of
    the largest block (``h S_b`` and ``SD_PHI_COEFFS_WORK``), and per modal block of ``m``
    states its basis (``m^2``, and ``m^2`` more for the inverse of a general one) and
    ``n_entry m`` coefficients per segment.
    """
    tab = method_arrays(plan.method).tableau
    sets = len(plan.segments) + (plan.tolerance is not None)
    none = np.zeros(0, dtype=np.int64)
    if backend == "python":
        sizes, modal, general = np.array([plan.system.n_x], dtype=np.int64), none, none
    elif layout is not None:
        sizes = layout.blocks.blk_size.astype(np.int64)
        mod = layout.modal
        modal = mod.size.astype(np.int64) if mod is not None else none
        general = mod.general.astype(np.int64) if mod is not None else none
    else:
        S = plan.split.constant_S
        dense, mod = split_blocks(plan.system, S, plan.split.blocks())
        sizes = np.array([len(b) for b in block_layout(S, dense).dense], dtype=np.int64)
        modal = np.array([len(b) for b in mod], dtype=np.int64)
        owners = state_owners(plan.system)
        general = np.array([decompose(S, b, owners).general for b in mod], dtype=np.int64)
    doubles = tab.n_entry * int(np.sum(sizes**2)) * sets
    if backend != "python":
        m = int(sizes.max(initial=1))
        doubles += m * m + phi_coeffs_work(tab, m) if sizes.size else 0
        doubles += int(np.sum((1 + general) * modal**2)) + tab.n_entry * int(np.sum(modal)) * sets
    return 8 * doubles


def _submodels(system: System, states: np.ndarray) -> str:
    """The submodels that own ``states`` (for a message)."""
    owners = [sub.name for sub, blk in zip(system.submodels, system.state_blocks, strict=True)
              if np.any((states >= blk.start) & (states < blk.stop))]
    return ", ".join(owners[:4]) + (", ..." if len(owners) > 4 else "")


def check_memory(plan: Plan, backend: str, force: bool = False, layout: SplitLayout | None = None) -> None:
    """Refuse a run whose split's coefficients would not fit into the available memory.

    Parameters
    ----------
    plan
        The run.
    backend
        The backend that will run it (``"compiled"`` or ``"python"``).
    force
        Skip the check.
    layout
        The compiled backend's layout of the split, if known.

    Raises
    ------
    LimitError
        Naming the model, the size of the largest dense block, the memory and what to change.
    """
    if force:
        return
    need, have = coefficient_bytes(plan, backend, layout), available_memory()
    if need <= have:
        return
    system = plan.system
    largest = max(dense_blocks(plan, backend), key=len)
    m = len(largest)
    if backend == "python":
        how = (f"the reference backend forms dense {m} x {m} coefficient matrices of the whole S: use the compiled "
               "backend (it forms them only for the blocks of S)")
    else:
        how = (f"its S couples {m} states into one dense block (submodels {_submodels(system, largest)}): choose a split "
               f"with smaller blocks ({option('split')}: declared or structural) or split those submodels")
    raise LimitError(f"{system.source}: the coefficients of split '{plan.split.name}' of model '{system.name}' for "
                     f"{plan.method.name} need {format_bytes(need)}, more than the {format_bytes(have)} of memory "
                     f"available; {how}, {force_hint()}")


def check_split(plan: Plan, backend: str) -> None:
    """Refuse a split the compiled stepper cannot run: one that follows the solution above
    ``n_x = TRACK_NX_MAX`` (no generated partial Jacobians: ``sd_integrator_init`` would refuse
    it only when the run starts).

    Raises
    ------
    SplitError
        Naming the model, the split and what to choose instead.
    """
    system = plan.system
    if backend == "compiled" and plan.split.tracking is not None and system.n_x > TRACK_NX_MAX:
        raise SplitError(f"{system.source}: split '{plan.split.name}' follows the solution, which the compiled stepper "
                         f"supports up to n_x = {TRACK_NX_MAX} states; model '{system.name}' has {system.n_x}: choose a "
                         f"constant split ({option('split')}: declared, structural, block or full) or {option('backend', 'python')}")


def check_plan(plan: Plan, backend: str, force: bool = False, layout: SplitLayout | None = None) -> None:
    """:func:`check_split` and :func:`check_memory`: the checks of a plan before it is built or run
    (``layout``: the compiled backend's layout of its split, if known)."""
    check_split(plan, backend)
    check_memory(plan, backend, force, layout)
