"""Smoke tests: each benchmark script's ``--quick`` mode runs and writes its JSON.

The scripts run as subprocesses with this interpreter, writing into a temporary
``--out`` folder.  No timing is asserted, ever: the numbers depend on the machine.
Each takes 3-45 s on a busy 2-core machine (under the ~60 s limit for unmarked tests).
The error function itself is tested in test_error_function.py.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks"


def _run(script: str, out: Path, timeout: float = 600, extra: tuple[str, ...] = ()) -> dict:
    proc = subprocess.run(
        [sys.executable, str(BENCH / script), "--quick", "--out", str(out), *extra],
        cwd=ROOT, capture_output=True, text=True, timeout=timeout, check=False,
    )
    assert proc.returncode == 0, f"{script} --quick failed (exit {proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    name = Path(script).stem + ".json"
    path = out / name
    assert path.is_file(), f"{script} --quick wrote no {name}"
    return json.loads(path.read_text())


def test_work_precision_quick(tmp_path: Path) -> None:
    data = _run("work_precision.py", tmp_path)
    assert data["quick"] is True
    level = data["levels"][0]
    assert level["Ks"] == 3e4
    names = {r["contender"] for r in level["rows"]}
    assert {"symdae heerk4 declared", "casadi idas", "casadi cvodes"} <= names
    ok = [r for r in level["rows"] if r["contender"] == "symdae heerk4 declared" and r["status"] == "ok"]
    assert ok and all(0 <= r["rel_rms"] < 1 and 0 <= r["rel_rms_stacked"] < 1 for r in ok)
    # the peers are run over rtol and over atol (atol = ratio * rtol)
    cvodes = [r for r in level["rows"] if r["contender"] == "casadi cvodes"]
    assert len({r["rtol"] for r in cvodes}) >= 2 and len({round(r["atol"] / r["rtol"], 12) for r in cvodes}) >= 2
    assert set(level["targets"]) == {"0.001", "1e-05"}
    assert len(data["load_average_start"]) == len(data["load_average_end"]) == 3
    assert (tmp_path / "work_precision_ks3e4.png").is_file()
    # the state-following splits are on symdae's ladder, and the dominant split's target line is evaluated
    assert {"symdae heerk4 dominant/1", "symdae heerk4 dominant/2"} <= names
    (tt,) = data["track_target"]["levels"]
    assert tt["Ks"] == 3e4 and tt["status"] == "ok" and 0 < tt["rel_rms"] < 1 and isinstance(tt["passed"], bool)
    assert data["speedup_goals"] == {"30000": 10.0}
    # issue 12: the rtol ladders, output on the fixed runs' grid, and the two tables built from them
    tol = [r for r in level["rows"] if r["contender"] == "symdae heerk4 declared rtol" and r["status"] == "ok"]
    assert {r["rtol"] for r in tol} == {1e-3, 1e-5} and all(r["f_evals"] > 0 and r["rejected_steps"] >= 0 for r in tol)
    assert {"symdae heerk4 dominant rtol", "symdae herk4 rtol"} <= names
    vs = data["rtol_vs_fixed"]["rows"]
    assert {r["rtol_contender"] for r in vs} == {"symdae heerk4 declared rtol", "symdae heerk4 dominant rtol", "symdae herk4 rtol"}
    assert all(r["met"] in (True, False, None) for r in vs)
    reached = [r for r in vs if r["rtol_best"] and r["fixed_best"]]
    assert reached and all(r["f_ratio"] == r["rtol_best"]["f_evals"] / r["fixed_best"]["f_evals"] for r in reached)
    ratios = {r["contender"]: r for r in data["tolerance_ratios"]["rows"]}
    assert ratios["symdae heerk4 declared rtol"]["ratios"]["0.001"] > 0 and not ratios["symdae heerk4 declared rtol"]["complete"]


def test_split_analysis_quick(tmp_path: Path) -> None:
    data = _run("split_analysis.py", tmp_path)
    (row,) = data["table3_auto_split"]
    assert row["Ks"] == 3e4 and 0 < row["rel_rms"] < 1 and 0 < row["rel_rms_stacked"] < 1
    t4 = data["table4_tracking_splits"]
    assert {r["split"] for r in t4} == {"declared", "full (frozen)", "dominant/1", "dominant/5", "relinearised/1", "relinearised/10"}
    assert all(r["Ks"] == 3e4 and (not r["stable"] or 0 < r["rel_rms"] < 1) for r in t4)


def test_scaling_quick(tmp_path: Path) -> None:
    # the heat-rod part (the elastic rotor's quick part recompiles in a fresh build root: 35 s more)
    data = _run("scaling.py", tmp_path, extra=("--model", "heat"))
    assert [r["n"] for r in data["rows"]] == [20, 50]
    assert all(r["per_step_s"] > 0 for r in data["rows"])


def test_thesis_quick(tmp_path: Path) -> None:
    data = _run("thesis.py", tmp_path)
    items = data["items"]
    # the stability-function values of Table 3.1.2 are deterministic: compare with the thesis
    for inv_h, row in items["table_3_1_2"].items():
        if inv_h != "h0":
            assert abs(row["phi"] - row["phi_thesis"]) < 1e-4, inv_h
    assert (tmp_path / "thesis.md").is_file()
    assert (tmp_path / "fig_2_3_52.png").is_file()


def test_step_cost_quick(tmp_path: Path) -> None:
    data = _run("step_cost.py", tmp_path)
    assert data["quick"] is True
    splits = [(r["split"], r["update_every"]) for r in data["splits"]]
    assert splits == [("declared", None), ("dominant", 1), ("dominant", 2), ("dominant", 5), ("relinearised", 1), ("relinearised", 10)]
    assert all(r["us_per_step_median"] > 0 and r["wall_ratio"] > 0 for r in data["splits"])
    (dom,) = [r for r in data["splits"] if r.get("target")]
    assert dom["split"] == "dominant" and dom["update_every"] == 1 and isinstance(dom["target"]["met"], bool)
    assert {r["method"] for r in data["rows"]} == {"heerk4", "herk4"}
    assert len(data["load_average_start"]) == 3


def test_robertson_quick(tmp_path: Path) -> None:
    data = _run("robertson.py", tmp_path)
    names = {r["contender"] for r in data["rows"]}
    assert {"symdae heerk4 relinearised", "symdae heerk4 relinearised rtol", "symdae herk4 rtol", "casadi idas", "casadi cvodes"} <= names
    ok = [r for r in data["rows"] if r["status"] == "ok"]
    assert ok and all(0 <= r["rel_err_t40"] < 1 and r["f_evals"] > 0 for r in ok)
    assert {r["rtol_contender"] for r in data["rtol_vs_fixed"]["rows"]} == {
        "symdae heerk4 relinearised rtol", "symdae heerk4 dominant rtol", "symdae herk4 rtol"}
    assert (tmp_path / "robertson.png").is_file()


def test_error_control_quick(tmp_path: Path) -> None:
    data = _run("error_control.py", tmp_path)
    # (a): the run without an embedded solution makes exactly one f-evaluation fewer and the same numbers
    assert [(r["method"], r["split"]) for r in data["overhead"]] == [("heerk4", "declared"), ("heerk4", "dominant"), ("herk4", "none")]
    assert all(r["f_extra_as_expected"] and r["max_rel_difference"] < 1e-12 and r["estimate_without"] == {} for r in data["overhead"])
    assert [r["bit_identical"] for r in data["overhead"]] == [False, False, True]  # heerk4's estimate needs phi_4
    # (b): estimate and true error measured for fixed steps and tolerances on both problems
    rows = [r for r in data["estimate_vs_true"] if r["status"] == "ok"]
    assert {r["problem"] for r in rows} == {"rotor Ks=30000", "water tanks"}
    assert all(r["true_error"] > 0 and r["estimate"] > 0 and r["ratio"] == r["estimate"] / r["true_error"] for r in rows)
    assert {len(r["fall_per_100x"]) for r in data["proportionality"]} == {3}


def test_default_choice_quick(tmp_path: Path) -> None:
    """One case of the quick subset (the whole subset takes about a minute)."""
    data = _run("default_choice.py", tmp_path, extra=("--cases", "two_masses@h=0.001"))
    assert data["quick"] is True and len(data["load_average_start"]) == len(data["load_average_end"]) == 3
    (case,) = data["cases"]
    assert case["case"] == "two_masses@h=0.001" and case["h"] == 1e-3
    rows = {r["contender"]: r for r in case["rows"]}
    assert {"none", "declared", "structural", "column", "block", "full", "dominant", "relinearised", "default", "herk4"} <= set(rows)
    ok = [r for r in rows.values() if r["status"] == "ok"]
    assert all(0 < r["rel_rms"] < 1 and 0 < r["rel_rms_stacked"] < 1 and r["us_per_step"] > 0 and r["estimate"] > 0 for r in ok)
    assert rows["default"]["split"] in rows and rows["default"]["split_reason"]
    crit = case["criteria"]
    assert {"accuracy_ratio", "accuracy_ok", "cost_ratio", "cost_ok", "estimate_ratio", "estimate_ok"} <= set(crit)
    assert crit["accuracy_ratio"] > 0 and isinstance(crit["accuracy_ok"], bool)
