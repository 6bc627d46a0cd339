"""Build cache, atomicity, concurrency, tampering and compiler failures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from symdae.codegen import cc
from symdae.codegen.build import LIBRARY, MANIFEST, build_library
from symdae.errors import BuildError
from symdae.model.loader import load

TANKS = "models/water_tanks.toml"


def test_second_build_is_reused_and_manifest_is_complete(tmp_path):
    sys_ = load(TANKS)
    first = build_library(sys_, root=tmp_path)
    second = build_library(sys_, root=tmp_path)
    assert not first.reused and second.reused
    assert first.folder == second.folder and first.folder.name.startswith("water_tanks-")
    m = json.loads((first.folder / MANIFEST).read_text())
    for key in ("n_x", "n_y", "x_names", "y_names", "parameters", "casadi_version", "compiler", "cflags", "hash", "files"):
        assert key in m
    assert m["x_names"] == ["tank1.x", "tank2.x"]


def test_parameter_change_reuses_the_build(tmp_path):
    """Parameter values are run-time data: a new value (by load or with_parameters) is the same library."""
    a = build_library(load(TANKS), root=tmp_path)
    b = build_library(load(TANKS, alpha=0.25), root=tmp_path)
    c = build_library(load(TANKS).with_parameters(beta=0.7), root=tmp_path)
    assert not a.reused and b.reused and c.reused
    assert a.library == b.library == c.library
    assert json.loads((a.folder / MANIFEST).read_text())["parameters"] == ["alpha", "beta", "x1_0", "x2_0"]


def test_tampered_source_is_rebuilt_not_used(tmp_path):
    sys_ = load(TANKS)
    b = build_library(sys_, root=tmp_path)
    src = b.folder / "water_tanks_model.c"
    src.write_text(src.read_text() + "\n/* tampered */\n")
    again = build_library(sys_, root=tmp_path)
    assert not again.reused
    assert "tampered" not in (again.folder / "water_tanks_model.c").read_text()


def test_half_finished_build_is_repaired(tmp_path):
    """A compile killed half-way: a stray temp folder and a final folder without library."""
    sys_ = load(TANKS)
    b = build_library(sys_, root=tmp_path)
    (b.folder / LIBRARY).unlink()
    stray = tmp_path / f".{b.folder.name}.tmp-killed"
    stray.mkdir()
    (stray / "water_tanks_model.c").write_text("/* partial */")
    again = build_library(sys_, root=tmp_path)
    assert not again.reused and (again.folder / LIBRARY).is_file()


def test_killed_compile_leaves_no_valid_looking_build(tmp_path):
    """Kill the compiler mid-build: no folder under the final name, next build succeeds."""
    slow_cc = tmp_path / "slowcc"
    # Answers the identity check (--version) at once, then hangs in the compile itself.
    slow_cc.write_text('#!/bin/sh\nif [ "$1" = --version ]; then echo slowcc 1.0; exit 0; fi\nsleep 30\n')
    slow_cc.chmod(0o755)
    code = textwrap.dedent(f"""
        import os, sys
        os.environ["CC"] = {str(slow_cc)!r}
        from symdae.codegen.build import build_library
        from symdae.model.loader import load
        build_library(load({TANKS!r}), root={str(tmp_path / 'gen')!r})
    """)
    gen = tmp_path / "gen"
    proc = subprocess.Popen([sys.executable, "-c", code], start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (gen.exists() and list(gen.glob(".*.tmp-*"))):
            time.sleep(0.05)
        assert list(gen.glob(".*.tmp-*")), "the build never started"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the compiler too
        proc.wait()
    assert [p for p in gen.iterdir() if not p.name.startswith(".")] == []
    again = build_library(load(TANKS), root=gen)
    assert (again.folder / LIBRARY).is_file()


def test_compile_timeout_stops_the_compiler_and_its_children(tmp_path, monkeypatch):
    """A compile past TIMEOUT_S is a BuildError naming the file, and the processes the compiler
    started are gone too (a killed driver alone would leave its cc1 compiling)."""
    pidfile = tmp_path / "child.pid"
    slow_cc = tmp_path / "slowcc"
    slow_cc.write_text('#!/bin/sh\nif [ "$1" = --version ]; then echo slowcc 1.0; exit 0; fi\n'
                       f'sleep 60 &\necho $! > {pidfile}\nwait\n')
    slow_cc.chmod(0o755)
    monkeypatch.setenv("CC", str(slow_cc))
    monkeypatch.setattr(cc, "TIMEOUT_S", 2.0)
    with pytest.raises(BuildError, match=r"on \w+\.c of water_tanks failed: no result within 2 s"):
        build_library(load(TANKS), root=tmp_path / "gen")
    child = int(pidfile.read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    with pytest.raises(ProcessLookupError):
        os.kill(child, 0)


def test_concurrent_builds_both_end_valid(tmp_path):
    code = textwrap.dedent(f"""
        from symdae.codegen.build import build_library
        from symdae.model.loader import load
        b = build_library(load({TANKS!r}), root={str(tmp_path)!r})
        print(b.folder)
    """)
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300)[0].strip() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert outs[0] == outs[1]
    folder = Path(outs[0])
    assert (folder / LIBRARY).is_file()
    # The result is loadable and valid: reuse without rebuilding.
    assert build_library(load(TANKS), root=tmp_path).reused


def test_failing_compiler_gives_build_error_with_stderr(tmp_path, monkeypatch):
    bad = tmp_path / "badcc"
    bad.write_text("#!/bin/sh\necho 'fatal: this compiler is broken on purpose' >&2\nexit 1\n")
    bad.chmod(0o755)
    monkeypatch.setenv("CC", str(bad))
    with pytest.raises(BuildError) as info:
        build_library(load(TANKS), root=tmp_path / "gen")
    assert "broken on purpose" in str(info.value)
    assert "broken on purpose" in info.value.stderr
    assert not [p for p in (tmp_path / "gen").iterdir() if not p.name.startswith(".")]


def test_missing_compiler_gives_build_error(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(BuildError, match="not found"):
        build_library(load(TANKS), root=tmp_path)
