"""The two backends behind one call: the compiled C stepper and the NumPy reference.

:func:`run` takes a :class:`~symdae.runtime.plan.Plan`, builds (or reuses) the model
library for the compiled backend, falls back to the reference backend with a warning when
no C compiler exists, and returns the backend's :class:`~symdae.runtime.plan.RawResult`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

from symdae.codegen.build import build_library, has_compiler
from symdae.errors import SymdaeError
from symdae.runtime import compiled, reference
from symdae.runtime.plan import Plan, RawResult

log = logging.getLogger(__name__)

BACKENDS = ("compiled", "python")


@dataclass(frozen=True)
class BackendRun:
    """A finished run: the raw result, the backend that ran it, and its preparation time
    (building or loading the library; 0 for the reference backend)."""

    raw: RawResult
    backend: str
    prepare_s: float


def check_backend(backend: str) -> str:
    """``backend`` if known, else a :class:`~symdae.errors.SymdaeError` listing the choices."""
    if backend not in BACKENDS:
        raise SymdaeError(f"unknown backend '{backend}' (choose from: {', '.join(BACKENDS)})")
    return backend


def run(plan: Plan, backend: str = "compiled", progress: Callable[[int, int], None] | None = None) -> BackendRun:
    """Integrate ``plan`` with ``backend`` (``"compiled"`` or ``"python"``).

    Raises
    ------
    SolverError
        The run failed (see :mod:`symdae.runtime.plan`).
    BuildError
        The generated C did not compile.
    """
    check_backend(backend)
    if backend == "compiled" and not has_compiler():
        log.warning("no C compiler found (set CC or install gcc): using the python reference backend")
        backend = "python"
    start = time.perf_counter()
    if backend == "compiled":
        build = build_library(plan.system, plan.structure)
        prepare = time.perf_counter() - start
        return BackendRun(compiled.run(plan, progress, build), backend, prepare)
    return BackendRun(reference.run(plan, progress), backend, 0.0)
