"""Cost of one step on the rotor: compiled vs reference backend (issue 4's speed targets).

Prints, for the rotor at Ks = 3e4 (omega_s = 3.91) with heerk4 and herk4: microseconds per
step of the compiled backend (median of repeated runs), Newton iterations per stage, the
reference backend's cost per step and the speed-up; writes the same to
benchmarks/out/step_cost.json.  ``--profile`` adds a callgrind instruction count per step
and per function (repeatable, unlike wall time).  Times are the integration's own wall
time (``Solution.stats.wall_s``), set-up excluded.

    .venv/bin/python benchmarks/step_cost.py [--quick] [--profile]
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

from symdae.codegen.export import export_bundle, write_bundle
from symdae.model.loader import load
from symdae.simulate import make_plan, simulate

OUT = Path(__file__).parent / "out"


def measure(method: str, h: float, until: float, ref_until: float, repeats: int, ks: float) -> dict:
    system = load("models/rotor.toml", Ks=ks)
    simulate(system, method, h, 10 * h)  # build (or reuse) the library outside the timing
    runs = [simulate(system, method, h, until, every=max(1, round(until / h)))for _ in range(repeats)]
    us = [1e6 * r.stats.wall_s / r.stats.steps for r in runs]
    ref = [simulate(system, method, h, ref_until, backend="python", every=max(1, round(ref_until / h))) for _ in range(max(1, repeats // 3))]
    ref_us = [1e6 * r.stats.wall_s / r.stats.steps for r in ref]
    st = runs[0].stats
    return {
        "method": method,
        "canonical": runs[0].tableau,
        "Ks": ks,
        "h": h,
        "steps": st.steps,
        "us_per_step_median": statistics.median(us),
        "us_per_step_min": min(us),
        "us_per_step_all": us,
        "newton_per_stage": st.newton_iterations / st.stages,
        "f_evals_per_step": st.f_evaluations / st.steps,
        "g_evals_per_step": st.g_evaluations / st.steps,
        "reference_us_per_step_median": statistics.median(ref_us),
        "speedup": statistics.median(ref_us) / statistics.median(us),
    }


def profile(method: str, h: float, ks: float) -> dict | None:
    """Instructions per step and by function, from callgrind on the exported bundle."""
    if not (shutil.which("valgrind") and shutil.which("callgrind_annotate")):
        return None
    plan = make_plan(load("models/rotor.toml", Ks=ks), method, h, 1.0)
    with tempfile.TemporaryDirectory() as tmp:
        d = write_bundle(export_bundle(plan, t_end=1.0), Path(tmp) / "b")
        exe = d / "sim"
        # No -march=native: valgrind must understand every instruction.
        subprocess.run(["cc", "-O3", "-g", "-std=gnu99", "-o", str(exe), *sorted(str(p) for p in d.glob("*.c")), "-lm"], check=True)
        counts = {}
        for steps in (1000, 2000):
            out = Path(tmp) / f"cg{steps}"
            subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), repr(steps * h), str(10**9)],
                           check=True, capture_output=True)
            ann = subprocess.run(["callgrind_annotate", "--auto=no", str(out)], capture_output=True, text=True, check=True).stdout
            counts[steps] = ann
    a, b = _callgrind_table(counts[1000]), _callgrind_table(counts[2000])
    # The difference of a 2000-step and a 1000-step run removes start-up and set-up.
    per_step = {k: (b[k] - a.get(k, 0)) / 1000 for k in b if (b[k] - a.get(k, 0)) > 0}
    total = per_step.pop("PROGRAM TOTALS")
    top = dict(sorted(per_step.items(), key=lambda kv: -kv[1])[:8])
    return {"instructions_per_step": total, "by_function": top}


def _callgrind_table(text: str) -> dict[str, int]:
    """``callgrind_annotate`` rows: function name -> inclusive-free instruction count."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^\s*([\d,]+)\s+\(\s*[\d.]+%\)\s+(.+)$", line)
        if not m or "events annotated" in line or line.lstrip().startswith("=>"):
            continue
        name = m.group(2).strip()
        name = "PROGRAM TOTALS" if name.startswith("PROGRAM TOTALS") else name.split(":", 1)[-1].split(" ")[0]
        rows[name] = rows.get(name, 0) + int(m.group(1).replace(",", ""))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    ap.add_argument("--profile", action="store_true", help="add a callgrind instruction count")
    ap.add_argument("--ks", type=float, default=3e4)
    args = ap.parse_args()
    until, ref_until, repeats = (1.0, 0.05, 3) if args.quick else (10.0, 0.5, 9)
    rows = [measure(m, 1e-3, until, ref_until, repeats, args.ks) for m in ("heerk4", "herk4")]
    print(f"rotor, Ks = {args.ks:g}, h = 1e-3, T = {until:g} (compiled) / {ref_until:g} (reference); {platform.processor() or platform.machine()}")
    print(f"{'method':8} {'us/step (median)':>17} {'min':>7} {'Newton/stage':>13} {'ref us/step':>12} {'speed-up':>9}")
    for r in rows:
        print(f"{r['method']:8} {r['us_per_step_median']:17.2f} {r['us_per_step_min']:7.2f} {r['newton_per_stage']:13.2f} "
              f"{r['reference_us_per_step_median']:12.0f} {r['speedup']:8.0f}x")
    result = {"rows": rows, "machine": platform.platform(), "quick": args.quick}
    if args.profile:
        for r in rows:
            prof = profile(r["method"], 1e-3, args.ks)
            r["profile"] = prof
            if prof:
                print(f"\n{r['method']}: {prof['instructions_per_step']:.0f} instructions per step (callgrind)")
                for fn, n in prof["by_function"].items():
                    print(f"  {fn:40} {n:8.0f}")
    OUT.mkdir(exist_ok=True)
    (OUT / "step_cost.json").write_text(json.dumps(result, indent=2))
    print(f"\nwrote {OUT / 'step_cost.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
