"""Parameter study benchmark (issue 13): 100 rotor runs, Ks log-spaced 3e4 .. 3e8.

heerk4, h = 1e-3, T = 10, the dominant split (a strategy: no analysis per parameter set), stored every
10 steps (the 0.01 grid of the rotor references).  Measured in one run, on this machine:

* ``symdae.sweep`` with ``workers=2`` (a distributed.LocalCluster): end-to-end wall time
  (cluster start-up included, the model library built before, in a fresh build folder, as
  by a user's first ``symdae compile`` or run) against issue 21's target ``(sum of the runs'
  integration times) / workers + 5 s``; the build count (0: the sweep reuses the library);
  the per-run overhead (a run's whole time in the worker minus its integration time);
* separate ``symdae simulate --set Ks=...`` subprocess calls: ``--subprocess K`` of them
  (default 10, every 10th Ks) on the same build folder (the library is reused, as by a
  user's second and later calls), scaled to all runs (said so in the table), against
  issue 21's target: the sweep at least 10x faster;
* bit identity: each of those K runs of the sweep against an in-process
  ``symdae.simulate`` call on the same library (``np.array_equal``);
* CasADi's batch route: ``integrator("cvodes")`` on the monolithic form with the
  work-precision benchmark's options (JIT), all parameters as ``p``, ``.map(N, "thread", 2)``
  over the same Ks.  Matched accuracy: the loosest rtol of the ladder whose largest rel. RMS
  error (thesis convention) over the committed references (Ks = 3e4 .. 3e8, five levels)
  is at most symdae's largest at the same levels.

Prints a table and writes ``benchmarks/out/sweep.json``.  ``--quick``: 6 runs, 2 subprocess
calls, a 2-rung tolerance ladder.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import casadi as ca
import common
from common import DT_OUT, KS_LEVELS, T_END, log
from work_precision import CASADI_OPTIONS

# All symdae imports of this script (update here when modules move).
from symdae.model.loader import load
from symdae.simulate import simulate
from symdae.sweeps import sweep

#: The dominant split is a strategy (S tracked in the C loop), not an analysis: nothing runs per
#: parameter set before the integration.  The declared split diverges at h = 1e-3 from the
#: stiff end of the range on (Ks = 3e8: at step 2, predicted h_max = 2.85e-4).
H, EVERY, METHOD, SPLIT = 1e-3, 10, "heerk4", "dominant"
RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
ATOL_RATIO = 1e-2


def symdae_errors(levels: tuple[float, ...]) -> dict[float, float]:
    """symdae's rel. RMS error (thesis convention) against the reference at each level."""
    out = {}
    for Ks in levels:
        s = load(common.ROTOR_DAE, Ks=Ks)
        sol = simulate(s, method=METHOD, step=H, until=T_END, split=SPLIT, every=EVERY)
        t_ref, phi_ref = common.reference(Ks)
        out[Ks] = common.errors_on_reference(t_ref, phi_ref, sol.t, sol.x[:, common.phi_columns(s)]).thesis
    return out


class CasadiBatch:
    """CasADi cvodes on the monolithic rotor with every parameter as ``p``, mapped over runs."""

    def __init__(self) -> None:
        s = load(common.ROTOR_MONO)
        self.system = s
        self.names = list(s.parameters)
        self.dae = {"x": s.x_sym, "t": s.t_sym, "p": s.p_sym, "ode": s.f_sym}
        self.cols = common.phi_columns(s)
        self.x0 = s.x0
        self.grid = np.arange(int(round(T_END / DT_OUT)) + 1) * DT_OUT

    def params(self, ks: np.ndarray) -> np.ndarray:
        P = np.tile(np.array([self.system.parameters[n] for n in self.names])[:, None], (1, len(ks)))
        P[self.names.index("Ks"), :] = ks
        return P

    def run(self, ks: np.ndarray, rtol: float) -> tuple[float, float, np.ndarray]:
        """(construction s, call s, phi of shape (runs, grid, 4)) for ``.map(N, "thread", 2)``."""
        t0 = time.perf_counter()
        F = ca.integrator("sweep_cvodes", "cvodes", self.dae, 0.0, self.grid,
                          {"reltol": rtol, "abstol": ATOL_RATIO * rtol, **CASADI_OPTIONS})
        Fm = F.map(len(ks), "thread", 2)
        built = time.perf_counter() - t0
        t1 = time.perf_counter()
        res = Fm(x0=np.tile(self.x0[:, None], (1, len(ks))), p=self.params(ks))
        call = time.perf_counter() - t1
        xf = np.array(res["xf"]).reshape(len(self.x0), len(ks), -1)  # (n_x, runs, grid) -- map concatenates per run
        phi = np.transpose(xf[self.cols], (1, 2, 0))
        if phi.shape[1] == len(self.grid) - 1:
            phi = np.concatenate([np.broadcast_to(self.x0[self.cols], (len(ks), 1, len(self.cols))), phi], axis=1)
        return built, call, phi


def matched_rtol(batch: CasadiBatch, target: float, rtols: tuple[float, ...]) -> tuple[float | None, list[dict[str, Any]]]:
    """The loosest rtol whose largest error over the reference levels is <= ``target``."""
    levels = np.array(KS_LEVELS)
    refs = [common.reference(Ks) for Ks in KS_LEVELS]
    ladder = []
    for rtol in rtols:
        _, call, phi = batch.run(levels, rtol)
        errs = [common.errors_on_reference(t, p, batch.grid, phi[k]).thesis for k, (t, p) in enumerate(refs)]
        ladder.append({"rtol": rtol, "atol": ATOL_RATIO * rtol, "max_error": max(errs), "errors": errs, "call_s": call})
        log(f"  casadi rtol {rtol:g}: max rel RMS {max(errs):.3g}")
        if max(errs) <= target:
            return rtol, ladder
    return None, ladder


def subprocess_calls(ks: np.ndarray, root: Path) -> list[float]:
    """Wall time of one ``symdae simulate --set Ks=..`` process per value, in the build folder ``root``."""
    env = {**os.environ, "SYMDAE_GENERATED": str(root), "PYTHONPATH": str(common.ROOT)}
    times = []
    for Ks in ks:
        cmd = [sys.executable, "-m", "symdae.cli", "simulate", str(common.ROTOR_DAE), "--set", f"Ks={float(Ks)!r}", "--method", METHOD,
               "--step", str(H), "--until", str(T_END), "--split", SPLIT, "--every", str(EVERY), "--json"]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, check=False, capture_output=True, env=env, cwd=common.ROOT)
        times.append(time.perf_counter() - t0)
        if proc.returncode:
            log(f"  simulate --set Ks={Ks:g} exited {proc.returncode}: {proc.stderr.decode().strip()[:160]}")
    return times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--subprocess", type=int, default=10, help="separate simulate calls to time (scaled to --runs)")
    ap.add_argument("--quick", action="store_true", help="6 runs, 2 subprocess calls, 2 tolerances")
    ap.add_argument("--no-casadi", action="store_true", help="leave out CasADi's batch route (its tolerance ladder takes minutes)")
    ap.add_argument("--out", type=Path, default=common.OUT, help="output folder (default benchmarks/out)")
    args = ap.parse_args(argv)
    runs, n_sub, rtols = (6, 2, RTOLS[:2]) if args.quick else (args.runs, args.subprocess, RTOLS)
    ks = np.geomspace(3e4, 3e8, runs)
    load_before = common.load_average()
    root = Path(tempfile.mkdtemp(prefix="sweep-bench-generated-"))
    os.environ["SYMDAE_GENERATED"] = str(root)  # a fresh build folder, the library built once here
    t_build = time.perf_counter()
    simulate(load(common.ROTOR_DAE), method=METHOD, step=H, until=10 * H, split=SPLIT)
    build_s = time.perf_counter() - t_build
    log(f"sweep: {runs} runs on {args.workers} workers (build folder {root}, library built in {build_s:.1f} s)")
    t0 = time.perf_counter()
    res = sweep(load(common.ROTOR_DAE), {"Ks": ks}, method=METHOD, step=H, until=T_END, split=SPLIT, every=EVERY,
                workers=args.workers)
    end_to_end = time.perf_counter() - t0
    s = res.summary
    integration = float(s["wall_s"].sum())
    target = integration / args.workers + 5.0
    # The median is the per-run cost; the mean also carries each worker's one-off set-up
    # (loading the model and the library in its first run).
    overhead = float((s["run_s"] - s["wall_s"]).median())
    overhead_mean = float((s["run_s"] - s["wall_s"]).mean())
    reused = ~s["built"].astype(bool)
    overhead_nobuild = float((s["run_s"] - s["wall_s"])[reused].mean()) if reused.any() else None

    pick = np.unique(np.linspace(0, runs - 1, n_sub).round().astype(int))
    log(f"subprocess: {len(pick)} separate simulate calls")
    sub_times = subprocess_calls(ks[pick], root)
    sub_scaled = float(np.mean(sub_times)) * runs

    identical = []
    for i in pick:
        sol = simulate(load(common.ROTOR_DAE, Ks=float(ks[i])), method=METHOD, step=H, until=T_END, split=SPLIT, every=EVERY)
        identical.append(bool(np.array_equal(res.dataset["trajectory"].sel(run=int(i)).values, np.hstack([sol.x, sol.y]))))

    log("accuracy: symdae at the reference levels")
    sym_err = symdae_errors(KS_LEVELS)
    casadi: dict[str, Any] = {"matched_rtol": None, "ladder": [], "skipped": bool(args.no_casadi)}
    rtol = None
    if not args.no_casadi:
        batch = CasadiBatch()
        rtol, ladder = matched_rtol(batch, max(sym_err.values()), rtols)
        casadi.update({"matched_rtol": rtol, "ladder": ladder})
    if rtol is not None:
        built, call, _ = batch.run(ks, rtol)
        casadi.update({"construction_s": built, "call_s": call, "total_s": built + call})
    load_after = common.load_average()

    rows = [
        ["symdae sweep, end to end (LocalCluster start included)", common.fmt(end_to_end), ""],
        ["  target sum(integration) / workers + 5 s", common.fmt(target), "met" if end_to_end <= target else "not met"],
        ["  sum of the runs' integration times", common.fmt(integration), f"{runs} runs"],
        ["  builds (the library was built before, in " + f"{build_s:.1f} s)", str(res.builds), "target 0"],
        ["  per-run overhead (run time - integration), median", common.fmt(overhead), "target < 1e-3 s"],
        ["  the same, mean (with each worker's one-off set-up)", common.fmt(overhead_mean), ""],
        ["  chunks x size, workers", f"{res.n_chunks} x {res.chunk_size}, {res.workers}", ""],
        [f"{runs} x symdae simulate --set (subprocess)", common.fmt(sub_scaled),
         f"{len(pick)} timed (mean {np.mean(sub_times):.3g} s), scaled x{runs}"],
        ["  speed-up of the sweep", f"{sub_scaled / end_to_end:.2f}x",
         "target >= 10x: " + ("met" if sub_scaled >= 10 * end_to_end else "not met")],
        ["bit-identical to single simulate calls", f"{sum(identical)}/{len(identical)}", ""],
        ["symdae max rel RMS at the 5 reference Ks", common.fmt(max(sym_err.values())), ""],
    ]
    if rtol is not None:
        rows += [[f"casadi cvodes map({runs}, thread, 2), rtol {rtol:g}: call", common.fmt(casadi["call_s"]), "JIT"],
                 ["  construction + JIT", common.fmt(casadi["construction_s"]), ""]]
    elif args.no_casadi:
        rows.append(["casadi cvodes map", "-", "left out (--no-casadi)"])
    else:
        rows.append(["casadi cvodes map", "-", f"no rtol in {rtols} matched {max(sym_err.values()):.3g}"])
    print(common.markdown_table(["quantity", "value [s]", "note"], rows))
    print(f"load average before {load_before}, after {load_after}; {common.machine_line()}")
    out = common.write_json(args.out / "sweep.json", {
        "runs": runs, "workers": args.workers, "ks": ks, "method": METHOD, "step": H, "until": T_END, "split": SPLIT,
        "every": EVERY, "library_build_s": build_s, "end_to_end_s": end_to_end, "integration_sum_s": integration, "target_s": target,
        "builds": res.builds, "per_run_overhead_s": overhead, "per_run_overhead_mean_s": overhead_mean, "per_run_overhead_without_build_s": overhead_nobuild,
        "chunk_size": res.chunk_size, "n_chunks": res.n_chunks, "status": res.counts(),
        "subprocess_timed": len(pick), "subprocess_times_s": sub_times, "subprocess_scaled_s": sub_scaled,
        "bit_identical": identical, "symdae_errors": {str(k): v for k, v in sym_err.items()}, "casadi": casadi,
        "load_average_before": load_before, "load_average_after": load_after, "machine": common.machine(),
    })
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
