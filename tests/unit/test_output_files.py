"""Output files: path checks and permissions that follow the umask (issue 10, items 1 and 4)."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from symdae.codegen.build import build_library
from symdae.errors import OutputError
from symdae.fileio import check_output_dir, check_output_file
from symdae.model.loader import load
from symdae.plotting import save_figure
from symdae.solution import Solution, Stats

TANKS = "models/water_tanks.toml"


@pytest.fixture(params=[0o022, 0o027])
def umask(request: pytest.FixtureRequest) -> Iterator[int]:
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def _solution() -> Solution:
    t = np.linspace(0.0, 1.0, 3)
    return Solution(t=t, x=t[:, None], y=np.zeros((3, 0)), x_names=("a.x",), y_names=(), stats=Stats(2, 2, 0, 0, 2, 0, 0.0),
                    method="herk1", step=0.5, split="none", backend="python")


@pytest.mark.parametrize("name", ["run.csv", "run.npz"])
def test_saved_solution_follows_the_umask(tmp_path: Path, umask: int, name: str) -> None:
    p = _solution().save(tmp_path / name)
    assert _mode(p) == 0o666 & ~umask
    assert [q.name for q in tmp_path.iterdir()] == [name]


def test_saved_figure_follows_the_umask(tmp_path: Path, umask: int) -> None:
    fig, _ = plt.subplots()
    p = save_figure(fig, tmp_path / "f.png")
    assert _mode(p) == 0o666 & ~umask
    assert [q.name for q in tmp_path.iterdir()] == ["f.png"]


def test_build_folder_follows_the_umask(tmp_path: Path, umask: int) -> None:
    build = build_library(load(TANKS), root=tmp_path)
    assert _mode(build.folder) == 0o777 & ~umask


def test_save_into_a_missing_folder_is_an_output_error(tmp_path: Path) -> None:
    with pytest.raises(OutputError, match="does not exist"):
        _solution().save(tmp_path / "nodir" / "x.csv")
    with pytest.raises(OutputError, match=r"unknown file type \('.txt'\); use one of .csv, .npz"):
        _solution().save(tmp_path / "x.txt")


@pytest.mark.parametrize(("make", "target", "needle"), [
    (None, "nodir/x.csv", "folder '{tmp}/nodir' does not exist"),
    ("file", "f/x.csv", "'{tmp}/f' is not a folder"),
    ("dir", "d.csv", "is a folder, expected a file name"),
    (None, "x.CSV", None),
    (None, "x", "unknown file type (no suffix)"),
])
def test_check_output_file(tmp_path: Path, make: str | None, target: str, needle: str | None) -> None:
    if make == "file":
        (tmp_path / "f").write_text("")
    if make == "dir":
        (tmp_path / "d.csv").mkdir()
    path = tmp_path / target
    if needle is None:
        assert check_output_file(path, "--out", (".csv",)) == path
        return
    with pytest.raises(OutputError) as exc:
        check_output_file(path, "--out", (".csv",))
    assert str(exc.value).startswith(f"--out {path}: ") and needle.format(tmp=tmp_path) in str(exc.value)


def test_check_output_dir(tmp_path: Path) -> None:
    assert check_output_dir(tmp_path / "new" / "deeper", "-o") == tmp_path / "new" / "deeper"
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        check_output_dir(tmp_path / "f", "-o")
    with pytest.raises(OutputError, match="is not a folder"):
        check_output_dir(tmp_path / "f" / "sub", "-o")


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_folder(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="is not writable"):
        check_output_file(ro / "x.csv", "--out", (".csv",))
