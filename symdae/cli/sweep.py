"""``symdae sweep``: a parameter study (grid or Monte Carlo) on Dask distributed or in-process."""

from __future__ import annotations

import argparse
import json
import sys

from symdae.cli.common import load_model, parse_set
from symdae.errors import MethodError
from symdae.fileio import check_output_dir
from symdae.sweeps import spec
from symdae.sweeps.study import sweep


def _times(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise MethodError(f"--times expects comma-separated numbers, got '{text}'") from None


class _Progress:
    """A tqdm bar over runs on a TTY (not with --quiet or --json)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="run", leave=False, file=sys.stderr)
        self.bar.update(done - self.bar.n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    """``symdae sweep``: check every option, then run the study and print (or ``--json``) its summary."""
    if args.out:
        check_output_dir(args.out, "--out")
    sets = spec.from_options(args.grid, args.dist, args.samples, args.seed)
    system = load_model(args)
    progress = _Progress(not (args.quiet or args.json))
    try:
        res = sweep(system, sets, method=args.method, step=args.step, until=args.until, split=args.split,
                    reduce=args.reduce, times=_times(args.times), every=args.every, backend=args.backend,
                    rtol=args.rtol, atol=args.atol, h0=args.h0, h_max=args.h_max, output_step=args.output_step,
                    max_steps=args.max_steps, estimate=args.estimate,
                    workers=args.workers, scheduler=args.scheduler, out=args.out, resume=args.resume,
                    chunk=args.chunk_size, load_overrides=parse_set(args.set), progress=progress)
    finally:
        progress.close()
    counts = res.counts()
    info = {"model": system.name, "runs": len(res.summary), "status": counts, "builds": res.builds,
            "workers": res.workers, "chunk_size": res.chunk_size, "chunks": res.n_chunks,
            "computed_chunks": res.computed_chunks, "reused_chunks": res.reused_chunks, "wall_s": res.wall_s,
            "split": res.split, "split_reason": res.split_reason,
            "integration_s": float(res.summary["wall_s"].sum()), "files": {k: str(v) for k, v in res.files.items()}}
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{system.name}: {info['runs']} runs ({', '.join(f'{v} {k}' for k, v in counts.items())}) "
          f"on {res.workers} worker(s), {res.n_chunks} chunks of {res.chunk_size}, {res.builds} build(s)")
    print(f"  split {res.split}: {res.split_reason}")
    print(f"  wall time {res.wall_s:.2f} s, integration {info['integration_s']:.3f} s in total")
    if res.reused_chunks:
        print(f"  resumed: {res.reused_chunks} chunks found finished, {res.computed_chunks} computed")
    bad = res.summary[res.summary["status"] != "ok"]
    for run_id, row in bad.head(5).iterrows():
        print(f"  run {run_id} {row['status']}: {row['message']}")
    for kind, path in res.files.items():
        print(f"  wrote {path}" + (" (xarray Dataset)" if kind == "zarr" else ""))
    return 0
