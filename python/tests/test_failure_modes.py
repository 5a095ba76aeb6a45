"""scripts/failure_modes.py: the causes it gives first placements, on hand-made steps and on a real report."""

import importlib.util
import json
import subprocess
import sys

from conftest import SOURCE_DIR

SCRIPT = SOURCE_DIR / "scripts" / "failure_modes.py"
spec = importlib.util.spec_from_file_location("failure_modes", SCRIPT)
failure_modes = importlib.util.module_from_spec(spec)
spec.loader.exec_module(failure_modes)


def step(theta, needed, xy=1.0, success=False):
    return {"first_placement": True, "action": {"theta_deg": theta}, "needed_turn_deg": needed,
            "verdict": {"success": success, "xy_error_mm": xy}}


def test_each_cause_from_the_turn_error_and_the_distance():
    cat = failure_modes.category
    assert cat(step(0, 0, success=True)) == "ok"
    assert cat(step(170, -10)) == "half_turn"      # 180 degrees off
    assert cat(step(-175, 178)) == "seat"          # 7 degrees apart across +-180: the turn is right
    assert cat(step(-175, 172)) == "one_bin"       # 13 degrees apart across +-180
    assert cat(step(40, 0)) == "other_turn"
    assert cat(step(355, -3, xy=8)) == "place"     # turn right modulo 360, 8 mm off
    assert cat(step(2, 0, xy=1)) == "seat"
    assert cat({"first_placement": True, "verdict": {"success": False}}) == "unknown"


def test_counts_add_up_to_the_placements_of_a_real_report(cli, tmp_path):
    cli("eval", "success", "--model", "tape-runner", "--kit", "tape-runner", "--trials", "2", "--seed", "3",
        "--planner", "paper", "--out", tmp_path)
    report = json.loads((tmp_path / "success.json").read_text())
    counts = failure_modes.failure_modes(report)
    placements = sum(len(t["placed"]) for t in report["per_trial"])
    assert sum(counts.values()) == placements
    assert counts["ok"] == sum(1 for t in report["per_trial"] for p in t["placed"] if p == 1)
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "success.json"), "--json"],
                         check=True, capture_output=True, text=True).stdout
    assert json.loads(out)["ok"] == counts["ok"]


def test_a_file_that_is_no_report_is_one_line_naming_it(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"kit": "x"}')
    r = subprocess.run([sys.executable, str(SCRIPT), str(bad)], capture_output=True, text=True)
    assert r.returncode != 0
    assert str(bad) in r.stderr and len(r.stderr.strip().splitlines()) == 1
