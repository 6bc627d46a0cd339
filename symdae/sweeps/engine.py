"""Where the chunks of a sweep run: in-process, on a ``distributed.LocalCluster``, or on an
existing Dask cluster.

* ``workers=N`` starts a ``LocalCluster`` of N worker processes with one thread each (a
  run is single-threaded C; processes keep the GIL out of the way and let a killed
  worker be restarted by its nanny);
* ``scheduler=ADDRESS`` connects a ``Client`` to a running scheduler (``dask scheduler``
  plus ``dask worker ADDRESS``, dask-jobqueue, dask-kubernetes), with a short time-out;
* neither: every chunk runs in this process, one after the other.

Chunks are submitted as independent tasks (``pure=False``).  When a worker dies, the
scheduler reschedules its tasks on the others; every chunk's result reaches the caller
exactly once, through :func:`execute`'s callback, in completion order.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from distributed import Client, KilledWorker, LocalCluster, as_completed

from symdae.errors import EngineError
from symdae.model.system import System
from symdae.sweeps.runs import ChunkResult, ChunkTask, ModelRef, RunSettings, run_chunk
from symdae.sweeps.spec import ParameterSets

log = logging.getLogger(__name__)

#: Wall time one task (chunk) should take, so that scheduling costs little and a lost
#: worker loses little work.
TARGET_TASK_S = 1.5
#: At least this many chunks per worker (load balance across workers at the end of a sweep).
MIN_CHUNKS_PER_WORKER = 4


@dataclass(frozen=True)
class Engine:
    """Where chunks run: ``workers`` local processes, a ``scheduler`` address, or in-process."""

    workers: int | None = None
    scheduler: str | None = None
    connect_timeout_s: float = 5.0

    def __post_init__(self) -> None:
        if self.workers is not None and self.scheduler is not None:
            raise EngineError("--workers and --scheduler exclude each other: --workers starts a local cluster, "
                              "--scheduler uses an existing one")
        if self.workers is not None and (int(self.workers) != self.workers or self.workers < 1):
            raise EngineError(f"--workers must be a positive integer, got {self.workers}")


def chunk_size(run_s: float, remaining: int, workers: int, target_s: float = TARGET_TASK_S) -> int:
    """Runs per chunk: about ``target_s`` of work per task, but at least
    :data:`MIN_CHUNKS_PER_WORKER` chunks per worker, and at least one run.

    ``run_s`` is the measured time of one run (the pilot, without its build).
    """
    by_time = max(1, round(target_s / max(run_s, 1e-9)))
    balanced = max(1, math.ceil(remaining / (MIN_CHUNKS_PER_WORKER * max(workers, 1))))
    return int(min(by_time, balanced))


def layout(sets: ParameterSets, size: int) -> list[ChunkTask]:
    """The chunks of a sweep: chunk 0 is run 0 alone (the pilot, run first in-process),
    then runs ``1..`` in chunks of ``size``; a function of ``(sets, size)`` only, so that a
    resumed sweep finds the same chunks."""
    n = len(sets)
    bounds = [(0, 1), *((a, min(a + size, n)) for a in range(1, n, size))]
    return [ChunkTask(k, tuple(range(a, b)), sets.names, tuple(tuple(r) for r in sets.values[a:b].tolist()))
            for k, (a, b) in enumerate(bounds)]


@contextmanager
def connect(engine: Engine) -> Iterator[Client | None]:
    """A Dask client for ``engine`` (``None`` in-process); a started cluster is closed on exit.

    Raises
    ------
    EngineError
        The scheduler cannot be reached within ``connect_timeout_s`` (naming ``--scheduler``).
    """
    if engine.scheduler is not None:
        try:
            client = Client(engine.scheduler, timeout=engine.connect_timeout_s, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise EngineError(f"--scheduler {engine.scheduler}: cannot connect within {engine.connect_timeout_s:g} s "
                              f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no answer'})") from None
        with client:
            yield client
        return
    if engine.workers is not None:
        # silence_logs: the embedded cluster's own log lines stay out of the user's terminal, including a worker's
        # "Failed to communicate with scheduler during heartbeat" when a loaded machine closes the scheduler first;
        # failures reach the sweep as exceptions (KilledWorker, a chunk's error), not as log lines.
        with LocalCluster(n_workers=int(engine.workers), threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=logging.CRITICAL) as cluster, \
                Client(cluster, set_as_default=False) as client:
            log.info("started a LocalCluster of %d workers at %s", engine.workers, cluster.scheduler_address)
            yield client
        return
    yield None


def workers_of(client: Client | None) -> int:
    """Worker count of a client's cluster (1 in-process)."""
    return 1 if client is None else max(1, len(client.scheduler_info(n_workers=-1)["workers"]))


def execute(client: Client | None, model: ModelRef | System, settings: RunSettings, tasks: Sequence[ChunkTask],
            on_result: Callable[[ChunkResult], None]) -> None:
    """Run ``tasks`` and hand each :class:`ChunkResult` to ``on_result`` as it completes.

    Raises
    ------
    EngineError
        A chunk's workers died more often than the scheduler allows
        (``distributed.scheduler.allowed-failures``); finished chunks have been handed over.
    """
    if client is None:
        for task in tasks:
            on_result(run_chunk(model, settings, task))
        return
    if not isinstance(model, ModelRef):
        raise EngineError(f"{model.source}: a sweep on Dask workers needs a system loaded from a model file")
    futures = client.map(run_chunk, [model] * len(tasks), [settings] * len(tasks), list(tasks), pure=False)
    try:
        for fut in as_completed(futures, loop=client.loop):
            on_result(fut.result())
    except KilledWorker as exc:
        raise EngineError(f"a chunk was lost with its workers too often ({exc}); finished chunks are kept, "
                          "continue with --resume") from None
    finally:
        client.cancel(futures)
