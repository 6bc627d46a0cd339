"""Compile time of the generated C against the size of its largest function (issue 15).

The measurement behind :data:`symdae.codegen.limits.MAX_INSTRUCTIONS`: for models of
increasing size, the CPU time of ``cc`` compiling the translation unit that holds the
largest generated function, with the build's flags for that unit
(:data:`symdae.codegen.cc.CFLAGS` and :func:`symdae.codegen.cc.optimisation`).

Models: ``sines`` (4 states whose right-hand side is a sum of ``K`` sines, no common
subexpressions: the partial Jacobians are the largest function), ``wide`` (2 states and
``n`` direct outputs: the dense partial Jacobians of ``(n + 2)^2`` mostly constant entries,
the slowest kind per instruction measured), the heat rod and the elastic-blade rotor.

    python benchmarks/compile_limit.py                       # the default ladder
    python benchmarks/compile_limit.py wide:n=200 sines:K=2000 models/heat.py:n=1000

Prints a Markdown table and writes ``benchmarks/data/compile_limit.json``.
"""

from __future__ import annotations

import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import common

from symdae.codegen.build import library_sources
from symdae.codegen.cc import CFLAGS, compiler
from symdae.model.builder import ModelBuilder
from symdae.model.loader import load
from symdae.model.system import System

DEFAULT = ("sines:K=2000", "sines:K=6000", "wide:n=100", "wide:n=200", "wide:n=280", "models/heat.py:n=1000",
           "models/elastic_rotor.py:modes=125")
#: Seconds after which one compilation is abandoned.
TIMEOUT_S = 3600


def sines(K: int) -> System:
    """Four states; ``x_i' = -x_i + 1e-3 sum_k sin(a_k x_j + b_k x_l)`` over ``K`` terms."""
    m = ModelBuilder("sines", source=__file__)
    s = m.submodel("big")
    x = [s.state(f"x{i}", 0.1 * (i + 1)) for i in range(4)]
    acc = [ca.SX(0)] * 4
    for k in range(K):
        i, j, l = k % 4, (k * 7 + 1) % 4, (k * 13 + 2) % 4
        acc[i] = acc[i] + ca.sin((1.0 + 1e-4 * k) * x[j] + x[l] * (0.5 + 1e-5 * k))
    for i in range(4):
        s.der(f"x{i}", -x[i] + 1e-3 * acc[i])
    s.output("y", x[0])
    return m.build({})


def wide(n: int) -> System:
    """Two states (an oscillator) and ``n`` direct outputs ``y_i = (1 + i/n) x0``."""
    m = ModelBuilder("wide", source=__file__)
    s = m.submodel("w")
    x0, x1 = s.state("x0", 1.0), s.state("x1", 0.0)
    s.der("x0", x1)
    s.der("x1", -x0)
    for i in range(n):
        s.output(f"y{i}", (1.0 + i / n) * x0)
    return m.build({})


def system_of(spec: str) -> System:
    """``name:k=v,...``: a synthetic model of this script or a model file with ``build()`` arguments."""
    name, _, args = spec.partition(":")
    kwargs = {k: int(v) for k, v in (a.split("=") for a in args.split(",") if a)}
    return {"sines": sines, "wide": wide}[name](**kwargs) if name in ("sines", "wide") else load(name, **kwargs)


def measure(spec: str, folder: Path) -> dict:
    """Instruction counts and the compiler's CPU seconds on the unit of the largest function."""
    system = system_of(spec)
    sources = library_sources(system, force=True)
    for name, text in sources.files.items():
        (folder / name).write_text(text)
    unit = max(sources.units, key=lambda f: sources.units[f]["instructions"])
    flags = sources.unit_flags[unit]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    cmd = [*compiler(), *CFLAGS, *flags, "-c", str(folder / unit), "-o", str(folder / "unit.o")]
    try:
        ok = subprocess.run(cmd, capture_output=True, timeout=TIMEOUT_S, check=False).returncode == 0
    except subprocess.TimeoutExpired:
        ok = False
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"model": spec, "n_x": system.n_x, "n_y": system.n_y, "unit": unit,
            "functions": sources.units[unit]["functions"], "instructions": sources.units[unit]["instructions"],
            "flags": " ".join(flags), "cpu_s": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime,
            "wall_s": time.perf_counter() - start, "ok": ok}


def main(specs: list[str]) -> None:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs or DEFAULT:
            r = measure(spec, Path(tmp))
            rows.append(r)
            print(f"{r['model']}: {r['unit']} {r['instructions']} instructions, cc {r['cpu_s']:.1f} s CPU", flush=True)
    print(common.markdown_table(["model", "n_x", "n_y", "functions of the unit", "instructions", "flags", "cc CPU s", "ok"],
                                [[r["model"], r["n_x"], r["n_y"], ", ".join(r["functions"]), r["instructions"], r["flags"],
                                  r["cpu_s"], str(r["ok"])] for r in rows]))
    print(common.machine_line())
    common.write_json(Path(__file__).parent / "data" / "compile_limit.json", {"machine": common.machine(), "rows": rows})


if __name__ == "__main__":
    main(sys.argv[1:])
