"""``sweep``: many runs of one model over parameter sets, on Dask or in-process, nothing lost.

Order of work (every check before the first run):

1. parameter sets resolved against the model, run settings validated
   (:class:`~symdae.runtime.plan.RunOptions`, the split name, the reduction's times), and
   the split chosen once (:func:`~symdae.simulate.resolve_split`: by default the split
   analysis, :func:`~symdae.analysis.choice.recommended_split`, for the base parameter
   values; every run then forms that strategy's ``S`` for its own parameters);
2. ``--out`` checked against the study it may hold (``--resume`` or a new folder);
3. the engine connected (``--scheduler`` unreachable fails here);
4. the pilot: run 0 in this process, which builds the library and measures a run, from
   which the chunk size follows (:func:`~symdae.sweeps.engine.chunk_size`);
5. the other chunks on the engine, each written to ``--out`` as it completes;
6. the Dataset and the summary assembled (and written).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from symdae.analysis.choice import CHOSEN_BY_ANALYSIS
from symdae.errors import EngineError, MethodError, option
from symdae.methods.registry import requested_name
from symdae.model.system import System
from symdae.runtime import backends
from symdae.runtime.limits import DEFAULT_MAX_STEPS
from symdae.runtime.plan import RunOptions, make_plan
from symdae.simulate import is_analysed, resolve_split, split_step
from symdae.structure import structure_of
from symdae.splits import make_split
from symdae.sweeps.engine import Engine, chunk_size, connect, execute, layout, workers_of
from symdae.sweeps.reduce import make_reduction
from symdae.sweeps.results import dataset, summary_table
from symdae.sweeps.runs import ChunkResult, ModelRef, RunSettings, run_chunk
from symdae.sweeps.spec import ParameterSets, explicit, grid
from symdae.sweeps.store import StudyStore, chunking_record
from symdae.version import __version__

log = logging.getLogger(__name__)

#: What a sweep says about a split chosen by the analysis (the end of :attr:`SweepResult.split_reason`).
ONCE_PER_SWEEP = ("analysed once, for the base parameter values, and used for every run (each run forms this "
                  "strategy's S for its own parameters)")


@dataclass(frozen=True)
class SweepResult:
    """What a sweep returns.

    Attributes
    ----------
    dataset
        The xarray Dataset (:mod:`symdae.sweeps.results`).
    summary
        One row per run (pandas DataFrame indexed by ``run``).
    builds
        Libraries compiled by this call, over all processes (chunks reused by ``resume`` not
        counted; the one the split analysis needed included).
    chunk_size, n_chunks
        The chunking (chunk 0 is the pilot, run 0 alone).
    computed_chunks, reused_chunks
        Chunks computed now, and found finished in ``out`` (``resume``).
    workers
        Workers that ran chunks (1 in-process).
    wall_s
        End-to-end wall time of the call.
    files
        Written files by kind (``zarr``, ``csv``, ``parquet``); empty without ``out``.
    split, split_reason
        The split strategy every run used, and why (for the analysis's choice: its reason
        for the base parameter values, which :data:`ONCE_PER_SWEEP` ends).
    """

    dataset: xr.Dataset
    summary: pd.DataFrame
    builds: int
    chunk_size: int
    n_chunks: int
    computed_chunks: int
    reused_chunks: int
    workers: int
    wall_s: float
    files: Mapping[str, Path]
    split: str
    split_reason: str

    def counts(self) -> dict[str, int]:
        """Runs by status."""
        return {str(k): int(v) for k, v in self.summary["status"].value_counts().items()}


def _parameter_sets(parameters: ParameterSets | Mapping[str, Sequence[float]] | Sequence[Mapping[str, float]]) -> ParameterSets:
    if isinstance(parameters, ParameterSets):
        return parameters
    if isinstance(parameters, Mapping):
        return grid(parameters)
    return explicit(list(parameters))


def _study(system: System, ref: ModelRef | None, sets: ParameterSets, settings: RunSettings) -> dict[str, object]:
    """The identity of a study (``study.json``'s ``study``; ``--resume`` compares it)."""
    return {
        "model": {"name": system.name, "source": system.source, "sha256": ref.sha256 if ref else "",
                  "load_overrides": dict(ref.load_overrides) if ref else {}, "parameters": dict(system.parameters)},
        "settings": {"method": settings.method, "step": settings.step, "until": settings.until, "split": settings.split,
                     "every": settings.every, "backend": settings.backend,
                     "reduce": settings.reduction.kind, "times": list(settings.reduction.times),
                     **settings.recorded_options()},
        "parameter_sets": {"kind": sets.kind, "names": list(sets.names), "n_runs": len(sets), "sha256": sets.digest(),
                           "spec": dict(sets.spec)},
    }


def sweep(
    system: System,
    parameters: ParameterSets | Mapping[str, Sequence[float]] | Sequence[Mapping[str, float]],
    *,
    method: str = "heerk4",
    step: float | None = None,
    until: float = 10.0,
    split: str | None = None,
    reduce: str | None = None,
    times: Sequence[float] | None = None,
    every: int = 1,
    backend: str = "compiled",
    newton_tol: float | None = None,
    newton_max_iter: int = 20,
    force: bool = False,
    rtol: float | None = None,
    atol: float | Sequence[float] | None = None,
    h0: float | None = None,
    h_max: float | None = None,
    output_step: float | None = None,
    max_steps: int = DEFAULT_MAX_STEPS,
    estimate: bool = True,
    workers: int | None = None,
    scheduler: str | None = None,
    out: str | Path | None = None,
    resume: bool = False,
    chunk: int | None = None,
    load_overrides: Mapping[str, float] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run ``system`` for every parameter set (a grid, a list, or Monte-Carlo samples).

    Parameters
    ----------
    system
        The base system (from :func:`symdae.load`); each run is
        ``system.with_parameters(**set)`` integrated by :func:`symdae.simulate` with the
        same arguments, so run ``i`` equals the single ``simulate`` call bit for bit.
    parameters
        ``{"Ks": [...], "Omega": [...]}`` (cartesian grid, last name fastest), a list of
        ``{"Ks": ..., "Omega": ...}`` sets, or a :class:`~symdae.sweeps.spec.ParameterSets`
        (e.g. :func:`~symdae.sweeps.spec.monte_carlo`).
    method, step, until, split, every, backend, newton_tol, newton_max_iter, force, estimate
        As for :func:`symdae.simulate`; ``split`` is a strategy name (``None`` or
        ``"auto"``: the analysis's choice, made once for the base parameter values and
        used for every run, which forms that strategy's ``S`` for its own parameters;
        ``"declared"`` runs no analysis).
    rtol, atol, h0, h_max, output_step, max_steps
        Adaptive runs, as for :func:`symdae.simulate` (``rtol`` instead of ``step``).  The
        whole trajectory (the default ``reduce``) needs ``output_step``, so that every run
        is stored on the same times; ``"final"``, ``"minmax"`` and ``times`` need not.
    reduce, times
        What is kept of each run: the whole trajectory (default), ``"final"`` (values at
        ``until``), ``"minmax"`` (per variable over the stored grid) or the values at
        ``times`` (linear interpolation between stored grid points).
    workers, scheduler
        ``workers=N`` starts a local Dask cluster of N single-threaded worker processes;
        ``scheduler="tcp://host:8786"`` uses a running cluster (needs the model file at
        the same path on every worker); neither: runs in this process.
    out, resume
        Folder for ``study.json``, per-chunk files, ``results.zarr``, ``summary.csv`` and
        ``summary.parquet``.  A folder that holds a study is an error unless ``resume``
        and it is the same study, which then continues without recomputing finished chunks.
    chunk
        Runs per chunk (default: from the pilot run's time, about 1.5 s per task).
    load_overrides
        The overrides ``system`` was loaded with (``--set``), so that workers load it alike.
    progress
        Called as ``progress(runs_done, runs_total)``.

    Returns
    -------
    SweepResult
        The Dataset, the summary table, the build count and the chunking.

    Raises
    ------
    ParameterError, MethodError, SplitError, OutputError, EngineError, ModelError
        Bad input, before any run: an unknown parameter, a bad value or setting, an ``out``
        folder holding another study, an unreachable scheduler.  A failed *run* never
        raises: it is a row with its status.
    """
    started = time.perf_counter()
    sets = _parameter_sets(parameters).resolve(system)
    engine = Engine(workers, scheduler)
    backends.check_backend(backend)
    options = RunOptions(method, step, until, every, newton_tol=newton_tol, newton_max_iter=newton_max_iter,
                         force=force, rtol=rtol, atol=atol, h0=h0, h_max=h_max, output_step=output_step,
                         max_steps=max_steps, estimate=estimate)
    reduction = make_reduction(reduce, times)
    plan = make_plan(system, make_split(system, "none"), options)
    reduction.check_span(plan.t0, plan.t_end)
    if plan.tolerance is None:
        grid_times = plan.times
    elif plan.tolerance.grid is not None:
        grid_times = np.concatenate([[plan.t0], plan.tolerance.grid])
    elif reduction.kind == "trajectory":
        raise MethodError(f"the trajectories of adaptive runs ({option('rtol')}) are stored on the accepted steps, "
                          f"which differ from run to run: give {option('output_step')} (one grid for every run) "
                          f"or {option('reduce')} final, minmax or {option('times')}")
    else:
        grid_times = np.array([plan.t0, plan.t_end])  # not a coordinate of these reductions
    # One split strategy for the whole sweep: the analysis (cached) runs here, once, not per parameter set.  Its
    # preliminary run needs the library: built here first, so that the build is counted among the sweep's.
    built_here = 0
    if is_analysed(options.method, split):
        prepared = backends.prepare(system, structure_of(system), backend, options.force)
        built_here = int(prepared.build is not None and not prepared.build.reused)
    chosen = resolve_split(system, options.method, split, split_step(options), backend=backend)
    split_reason = (f"{chosen.reason}; {ONCE_PER_SWEEP}" if chosen.reason.startswith(CHOSEN_BY_ANALYSIS)
                    else chosen.reason)
    log.info("split %s for every run: %s", chosen.name, split_reason)
    atol_value = None if options.atol is None else (float(options.atol) if np.ndim(options.atol) == 0
                                                     else tuple(float(a) for a in options.atol))
    settings = RunSettings(requested_name(method), None if options.adaptive else options.step, float(until),
                           chosen.name, options.every, backend, reduction, rtol=options.rtol, atol=atol_value,
                           h0=options.h0, h_max=options.h_max, output_step=options.output_step,
                           max_steps=int(options.max_steps), newton_tol=options.newton_tol,
                           newton_max_iter=int(options.newton_max_iter), force=bool(options.force),
                           estimate=bool(options.estimate))
    distributed = workers is not None or scheduler is not None
    ref = ModelRef.of(system, dict(load_overrides or {})) if distributed or Path(system.source).is_file() else None
    study = _study(system, ref, sets, settings)
    store = StudyStore.at(out) if out is not None else None
    recorded = store.open(study, resume) if store else None

    finished: dict[int, ChunkResult] = {}
    total, computed, builds = len(sets), 0, built_here

    def done(result: ChunkResult) -> None:
        nonlocal computed, builds
        if store:
            store.write_chunk(result)
        finished[result.index] = result
        computed += 1
        builds += result.builds
        if progress:
            progress(sum(len(r.records) for r in finished.values()), total)

    with connect(engine) as client:
        if store:
            store.create()
        n_workers = workers_of(client)
        model = ref if ref is not None else system
        if recorded is not None:
            size, pilot_s = int(recorded["chunk_size"]), float(recorded["pilot_run_s"])
            tasks = layout(sets, size)
            for task in tasks:
                old = store.read_chunk(task)
                if old is not None:
                    finished[task.index] = old
            reused = len(finished)
            log.info("resuming %s: %d of %d chunks finished", out, reused, len(tasks))
        else:
            reused = 0
            pilot = run_chunk(model, settings, layout(sets, 1)[0])
            first = pilot.records[0]
            pilot_s = first.run_s - first.build_s
            size = chunk or chunk_size(pilot_s, total - 1, n_workers)
            tasks = layout(sets, size)
            if store:
                store.start(study, chunking_record(size, len(tasks), pilot_s))
            done(pilot)
        log.info("%d runs in %d chunks of %d on %d worker(s) (pilot run %.3f s)", total, len(tasks), size, n_workers, pilot_s)
        execute(client, model, settings, [t for t in tasks if t.index not in finished], done)

    missing = [t.index for t in tasks if t.index not in finished]
    if missing:
        raise EngineError(f"chunks {missing[:5]} produced no result; continue with --resume")
    records = sorted((r for res in finished.values() for r in res.records), key=lambda r: r.run)
    chunk_of = {r.run: res.index for res in finished.values() for r in res.records}
    variables = (*system.x_names, *system.y_names)
    attrs = {"model": system.name, "source": system.source, "method": settings.method,
             **({"step": settings.step} if settings.step is not None else {}),
             "until": settings.until, "split": settings.split, "split_reason": split_reason, "every": settings.every,
             "backend": backend, "reduce": reduction.kind, "symdae_version": __version__,
             "parameter_sets": sets.kind, "study_sha256": sets.digest(),
             **{k: int(v) if isinstance(v, bool) else v for k, v in settings.recorded_options().items()}}
    ds = dataset(sets, records, reduction, grid_times, variables, attrs)
    summary = summary_table(sets, records, chunk_of)
    files = store.write_results(ds, summary) if store else {}
    return SweepResult(ds, summary, builds, size, len(tasks), computed, reused, n_workers,
                       time.perf_counter() - started, files, chosen.name, split_reason)

