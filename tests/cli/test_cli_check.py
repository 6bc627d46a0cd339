"""``symdae check`` end to end: in-process through ``symdae.cli.main`` and once through
the installed console script in a subprocess."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from symdae.cli import main

ROOT = Path(__file__).resolve().parents[2]
ROTOR = ROOT / "models" / "rotor.toml"
TANKS = ROOT / "models" / "water_tanks.toml"

LOOP = ["blades.domega1", "blades.domega2", "blades.domega3", "blades.domega4", "mast.alphaRH"]


def _command() -> list[str]:
    """The console script next to this interpreter, else ``python -m symdae.cli``."""
    script = Path(sys.executable).with_name("symdae")
    if script.is_file():
        return [str(script)]
    found = shutil.which("symdae")
    return [found] if found else [sys.executable, "-m", "symdae.cli"]


def _check_rotor_json(out: dict) -> None:
    assert out["n_x"] == 14 and out["n_y"] == 7
    assert out["algebraic_loops"] == [LOOP]
    assert out["index1"] is True
    assert 1.0 < out["cond_I_minus_gy"] < 1e5
    eig = np.array(out["eigenvalues"])
    assert eig.shape == (14, 2)
    mod = np.hypot(eig[:, 0], eig[:, 1])
    assert np.all(np.diff(mod) <= 1e-9 * mod[0]), "largest moduli first"
    # Table 3.4.7, Ks = 3e5: 326 (the thesis truncates; we get 326.67).
    assert 326.0 <= mod[0] < 327.0
    assert out["parameters"]["Ks"] == 3e5
    assert out["x_names"][2:6] == ["blades.phi1", "blades.phi2", "blades.phi3", "blades.phi4"]
    assert set(out["direct_outputs"]) == {"mast.phiRH", "mast.omegaRH"}


def test_check_rotor_json_in_process(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(ROTOR), "--set", "Ks=3e5", "--json"]) == 0
    captured = capsys.readouterr()
    _check_rotor_json(json.loads(captured.out))


@pytest.mark.parametrize(("ks", "modulus"), [(3e4, 114.0), (3e6, 1021.0)])
def test_check_rotor_table_347(ks: float, modulus: float, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(ROTOR), "--set", f"Ks={ks:g}", "--json"]) == 0
    eig = np.array(json.loads(capsys.readouterr().out)["eigenvalues"])
    assert modulus <= np.hypot(eig[0, 0], eig[0, 1]) < modulus + 1.0  # the thesis truncates


def test_check_rotor_json_subprocess() -> None:
    proc = subprocess.run([*_command(), "check", str(ROTOR), "--set", "Ks=3e5", "--json"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    _check_rotor_json(json.loads(proc.stdout))


def test_python_m_symdae_cli() -> None:
    proc = subprocess.run([sys.executable, "-m", "symdae.cli", "check", str(TANKS), "--json"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["n_x"] == 2 and out["algebraic_loops"] == [] and out["index1"] is True


def test_check_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(TANKS)]) == 0
    out = capsys.readouterr().out
    assert "model water_tanks" in out
    assert "global DAE: n_x = 2, n_y = 2" in out
    assert "algebraic loops: 0" in out
    assert "index 1 (no algebraic loops" in out
    assert "y0 tank1.y = 0.5" in out and "y0 tank2.y = 0.15" in out
    assert "-0.35" in out


def test_check_text_rotor_shows_loop(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(ROTOR), "--eigs", "2"]) == 0
    out = capsys.readouterr().out
    assert "algebraic loops: 1" in out and "[" + ", ".join(LOOP) + "]" in out
    assert "(2 of 14)" in out
    assert "|.| = 114.4" in out


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["check", "no/such/model.toml"], ("no/such/model.toml", "not found")),
        (["check", str(ROTOR), "--set", "Kz=3"], (str(ROTOR), "unknown parameter 'Kz'", "Ks")),
        (["check", str(ROTOR), "--set", "Ks"], ("--set expects NAME=VALUE", "'Ks'")),
        (["check", str(ROTOR), "--set", "Ks=big"], ("--set Ks", "not a number")),
        (["check", str(ROTOR), "--set", "Ks=nan"], ("--set Ks", "finite")),
    ],
    ids=["missing-file", "unknown-set", "malformed-set", "non-numeric-set", "nan-set"],
)
def test_user_errors_exit_2_with_one_line(argv: list[str], needles: tuple[str, ...], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("symdae: error: ")
    assert "Traceback" not in captured.err and captured.out == ""
    for needle in needles:
        assert needle in err, err


def test_user_error_subprocess_has_no_traceback() -> None:
    proc = subprocess.run([*_command(), "check", str(ROTOR), "--set", "Kz=3"], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert "unknown parameter 'Kz'" in proc.stderr


def test_debug_shows_traceback() -> None:
    from symdae.errors import ParameterError

    with pytest.raises(ParameterError):
        main(["--debug", "check", str(ROTOR), "--set", "Kz=3"])


def test_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "usage: symdae" in out and "check" in out and "simulate" in out
    with pytest.raises(SystemExit) as exc:
        main(["check", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "usage: symdae check" in out and "--set NAME=VALUE" in out and "--json" in out


def test_help_subprocess() -> None:
    proc = subprocess.run([*_command(), "--help"], capture_output=True, text=True, timeout=60,
                          env={**os.environ, "COLUMNS": "100"})
    assert proc.returncode == 0 and "usage: symdae" in proc.stdout


def test_no_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "symdae: error:" in err and "--help" in err and len(err.strip().splitlines()) == 1
