"""Group the generated model functions into translation units (C files), by size.

Every unit is its own CasADi code generator and C file, so the units compile in parallel
and the compile time of a large model is bounded by its largest unit rather than the sum
of all (:mod:`symdae.codegen.compile`).  Small functions share a unit, so a small model is
one file, exactly as before: the functions of :meth:`~symdae.codegen.functions.ModelFunctions.all`
are taken in order and a new unit starts when the next function would take the current one
past :data:`UNIT_INSTRUCTIONS`; a function larger than that is a unit of its own.

File names: the first unit is ``<model>_model.c``, the others ``<model>_model_<k>.c``
(``k = 1, 2, ...``).  CasADi derives the prefix of a file's own symbols (its helpers such
as ``casadi_sq``, ``casadi_copy`` and the ``<file>_casadi_version`` queries) from the file
name, so those never collide between units; the exported function names (``<model>_f``,
``<model>_jac<k>``, the names the stepper's table refers to) are unique because every
function is in exactly one unit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

#: Instructions (CasADi ``n_instructions``) above which functions no longer share a unit.
#: A unit costs a compiler process: 0.04-0.1 s for a unit of a tiny function (CasADi's
#: boilerplate; ``benchmarks/compile_time.py --levels``), against 1-7 s for units of 5000-10000
#: instructions, so packing up to 10000 keeps that overhead to a few per cent, and the
#: shipped small models (the rotor: 7100 instructions) stay one file as before the split.
UNIT_INSTRUCTIONS = 10_000


@dataclass(frozen=True)
class Unit:
    """One translation unit: its C file name and the functions generated into it."""

    file: str
    functions: tuple[ca.Function, ...]

    @property
    def instructions(self) -> int:
        """The CasADi instruction count of the unit (the sum over its functions)."""
        return sum(int(fn.n_instructions()) for fn in self.functions)


def unit_file(model: str, k: int) -> str:
    """The C file of unit ``k`` of a model (see the module docstring)."""
    return f"{model}_model.c" if k == 0 else f"{model}_model_{k}.c"


def model_units(model: str, functions: Sequence[ca.Function], limit: int = UNIT_INSTRUCTIONS) -> tuple[Unit, ...]:
    """Pack ``functions`` in order into units of at most ``limit`` instructions.

    A function of more than ``limit`` instructions is a unit of its own; ``limit = 0``
    gives one unit per function, a huge ``limit`` one unit for all."""
    groups: list[list[ca.Function]] = []
    size = 0
    for fn in functions:
        n = int(fn.n_instructions())
        if not groups or size + n > limit:
            groups.append([])
            size = 0
        groups[-1].append(fn)
        size += n
    return tuple(Unit(unit_file(model, k), tuple(group)) for k, group in enumerate(groups))
