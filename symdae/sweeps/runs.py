"""One run and one chunk of runs of a sweep, as executed on a worker (or in-process).

Everything a worker receives is a small immutable value: a :class:`ModelRef` (the model
file, its SHA-256, the load overrides and parameter values of the base system), the
:class:`RunSettings` and a :class:`ChunkTask` (run indices and their parameter values).
A worker loads the base system once per model (:func:`base_system`, an ``lru_cache``
keyed by the ``ModelRef``) and keeps it across tasks.

:func:`run_one` is the one place where a parameter set becomes a simulation (one run of
the process's :class:`~symdae.batch.Runner`, which holds the library); a failed
run (:class:`~symdae.errors.SolverError`: divergence, Newton failure, a singular loop, or
any other :class:`~symdae.errors.SymdaeError` raised for that parameter set) is a
:class:`RunRecord` with its status, never an exception that stops the sweep.
"""

from __future__ import annotations

import hashlib
import logging
import os
import socket
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from symdae.batch import Runner
from symdae.errors import ModelError, SymdaeError
from symdae.model.loader import load
from symdae.model.system import System
from symdae.runtime.limits import DEFAULT_MAX_STEPS
from symdae.runtime.plan import RunOptions
from symdae.sweeps.reduce import Reduction

log = logging.getLogger(__name__)

#: Run status values (``RunRecord.status``, the ``status`` coordinate and summary column).
OK, FAILED, ERROR = "ok", "failed", "error"


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class ModelRef:
    """How a worker gets the sweep's base system: ``load(path, **load_overrides)`` then
    ``with_parameters(**parameters)``, from a file whose bytes hash to ``sha256``."""

    path: str
    source: str
    sha256: str
    load_overrides: tuple[tuple[str, float], ...]
    parameters: tuple[tuple[str, float], ...]

    @classmethod
    def of(cls, system: System, load_overrides: dict[str, float] | None = None) -> ModelRef:
        """The reference of a system loaded from a model file (with ``load_overrides``, e.g. ``--set``).

        Raises
        ------
        ModelError
            The system was not loaded from a file, or reloading it does not give the same
            states, outputs and parameters (a Python model file whose ``build`` arguments
            change the structure: load it with those arguments as ``load_overrides``).
        """
        path = Path(system.source)
        if not path.is_file():
            raise ModelError(f"{system.source}: a sweep on workers needs a system loaded from a model file (symdae.load)")
        ref = cls(str(path.resolve()), system.source, file_sha256(path), tuple(sorted((load_overrides or {}).items())),
                  tuple(system.parameters.items()))
        again = base_system(ref)
        if (again.x_names, again.y_names, dict(again.parameters)) != (system.x_names, system.y_names, dict(system.parameters)):
            raise ModelError(f"{system.source}: reloading the file does not give this system (different states, outputs "
                             "or parameters); pass the file's build arguments as overrides")
        return ref


@lru_cache(maxsize=8)
def base_system(ref: ModelRef) -> System:
    """The base system of ``ref``, loaded once per process.

    Raises
    ------
    ModelError
        The file is missing or its bytes changed since the sweep started.
    """
    path = Path(ref.path)
    if not path.is_file() or file_sha256(path) != ref.sha256:
        raise ModelError(f"{ref.source}: the model file is missing on {socket.gethostname()} or changed since the sweep "
                         "started (workers need the same file at the same path)")
    return load(path, "the sweep's --set", **dict(ref.load_overrides)).with_parameters(**dict(ref.parameters))


@dataclass(frozen=True)
class RunSettings:
    """The run options shared by every run of a sweep (the ``simulate`` arguments).

    ``step`` is ``None`` for an adaptive run (``rtol``); ``atol`` is a number or one value
    per state (a tuple, so that the settings stay hashable: they key the process's runners).
    """

    method: str
    step: float | None
    until: float
    split: str  # the strategy every run forms for its parameters (the sweep chooses it once)
    every: int
    backend: str
    reduction: Reduction
    rtol: float | None = None
    atol: float | tuple[float, ...] | None = None
    h0: float | None = None
    h_max: float | None = None
    output_step: float | None = None
    max_steps: int = DEFAULT_MAX_STEPS
    newton_tol: float | None = None
    newton_max_iter: int = 20
    force: bool = False
    estimate: bool = True

    #: The options recorded only when they differ from their defaults (``study.json``).
    OPTIONAL = ("rtol", "atol", "h0", "h_max", "output_step", "max_steps", "newton_tol", "newton_max_iter", "force",
                "estimate")

    def run_options(self) -> RunOptions:
        """The validated :class:`~symdae.runtime.plan.RunOptions` of every run."""
        return RunOptions(self.method, self.step, self.until, self.every, newton_tol=self.newton_tol,
                          newton_max_iter=self.newton_max_iter, force=self.force, rtol=self.rtol,
                          atol=None if self.atol is None else np.array(self.atol, dtype=float), h0=self.h0,
                          h_max=self.h_max, output_step=self.output_step, max_steps=self.max_steps,
                          estimate=self.estimate)

    def recorded_options(self) -> dict[str, object]:
        """The options of :data:`OPTIONAL` that differ from their defaults (JSON values)."""
        defaults = RunSettings("", None, 0.0, "", 1, "", self.reduction)
        return {name: list(value) if isinstance(value, tuple) else value for name in self.OPTIONAL
                if (value := getattr(self, name)) != getattr(defaults, name)}


@dataclass(frozen=True)
class RunRecord:
    """The outcome of one run.

    ``values`` is the reduction (:class:`~symdae.sweeps.reduce.Reduction`) of the run's
    states and outputs, ``None`` unless ``status`` is ``ok``.  ``wall_s`` is the
    integration's own time, ``run_s`` the whole run (parameters, set-up, build, reduction),
    ``built`` whether this run compiled a library (``build_s`` its time).
    """

    run: int
    status: str
    values: np.ndarray | None
    split: str
    wall_s: float
    run_s: float
    built: bool
    build_s: float
    failure_kind: str = ""
    failure_step: int = -1
    failure_time: float = float("nan")
    failure_variable: str = ""
    message: str = ""


#: One :class:`~symdae.batch.Runner` per base system and settings in this process (the
#: library is built or loaded once, at the runner's creation); the system is kept alive
#: with it so that its ``id`` stays unique.
_RUNNERS: dict[tuple[int, RunSettings], tuple[System, Runner]] = {}


def runner_for(system: System, settings: RunSettings) -> tuple[Runner, bool, float]:
    """The process's runner for ``system`` and ``settings``: ``(runner, built, build_s)``,
    ``built`` telling whether creating it compiled a library (only the first time)."""
    key = (id(system), settings)
    if key in _RUNNERS:
        return _RUNNERS[key][1], False, 0.0
    options = settings.run_options()
    start = time.perf_counter()
    runner = Runner(system, options, settings.split, settings.backend)
    build = runner.backend.build
    built = build is not None and not build.reused
    _RUNNERS[key] = (system, runner)
    return runner, built, time.perf_counter() - start if built else 0.0


def run_one(system: System, run: int, params: dict[str, float], settings: RunSettings) -> RunRecord:
    """Run the base ``system`` with ``params`` (the sweep's single path from parameters to a
    result): one :meth:`symdae.batch.Runner.run` through the library the process loaded once
    (the parameters are run-time inputs of the generated C), bit-identical to
    ``simulate(system.with_parameters(**params), ...)``.
    """
    start = time.perf_counter()
    split = settings.split
    try:
        runner, built, build_s = runner_for(system, settings)
        out = runner.run(params)
    except SymdaeError as exc:
        log.info("run %d %s: error: %s", run, params, exc)
        return RunRecord(run, ERROR, None, split, 0.0, time.perf_counter() - start, False, 0.0,
                         failure_kind=type(exc).__name__, message=str(exc))
    if not out.ok:
        info = out.failure
        log.info("run %d %s failed: %s", run, params, out.message)
        return RunRecord(run, FAILED, None, out.split or split, 0.0, time.perf_counter() - start, built, build_s,
                         str(info.kind) if info else "", info.step if info else -1,
                         info.time if info else float("nan"), info.variable if info else "", out.message)
    raw = out.result
    values = settings.reduction.apply(raw.t, np.hstack([raw.x, raw.y]))
    return RunRecord(run, OK, values, out.split, raw.wall_s, time.perf_counter() - start, built, build_s)


@dataclass(frozen=True)
class ChunkTask:
    """Runs ``runs`` of a sweep with parameter ``rows`` (one tuple of values per run, in ``names`` order)."""

    index: int
    runs: tuple[int, ...]
    names: tuple[str, ...]
    rows: tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class ChunkResult:
    """The records of one chunk, where it ran (``host:pid``) and how long it took."""

    index: int
    records: tuple[RunRecord, ...]
    worker: str
    elapsed_s: float

    @property
    def builds(self) -> int:
        """Libraries compiled while running this chunk."""
        return sum(r.built for r in self.records)


def run_chunk(model: ModelRef | System, settings: RunSettings, task: ChunkTask) -> ChunkResult:
    """Run every run of ``task`` (the function a Dask task calls; also used in-process).

    ``model`` is a :class:`ModelRef` (loaded once per process, :func:`base_system`) or,
    in-process, the base :class:`~symdae.model.system.System` itself.
    """
    start = time.perf_counter()
    system = base_system(model) if isinstance(model, ModelRef) else model
    records = tuple(run_one(system, i, dict(zip(task.names, row, strict=True)), settings)
                    for i, row in zip(task.runs, task.rows, strict=True))
    return ChunkResult(task.index, records, f"{socket.gethostname()}:{os.getpid()}", time.perf_counter() - start)
