"""``cageopt solve``: JSON contract, exit codes, --out, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from cli_checks import run_exit_2

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
KEYS = {"caged", "theta", "margin", "clearance", "object_pose", "conditions", "enclosure",
        "time_s", "status", "starts"}


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", "solve", *args],
                          capture_output=True, text=True, timeout=120)


def test_solve_json_and_out_file(tmp_path):
    out = tmp_path / "result.json"
    done = run(str(PROBLEMS / "paper_sphere.toml"), "--starts", "3", "--exhaustive", "--json",
               "--out", str(out))
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert KEYS <= set(payload)
    assert payload["caged"] is True and payload["status"] == "caged"
    assert set(payload["object_pose"]) == {"position", "quaternion"}
    assert len(payload["starts"]) == 3
    assert {start["solver"] for start in payload["starts"]} <= {"sqp", "ipopt"}
    # The result is certified: every condition residual holds, eq. (7) strictly.
    assert all(v >= 0 for k, v in payload["conditions"].items() if k != "eq7")
    assert payload["conditions"]["eq7"] > 0
    saved = json.loads(out.read_text())
    assert saved["theta"] == payload["theta"]
    assert saved["problem"]["hand"]["fingers"] == 4


def test_no_cage_exits_1(tmp_path):
    text = (PROBLEMS / "paper_sphere.toml").read_text().replace("radius = 0.1 ", "radius = 0.01 ")
    problem = tmp_path / "small.toml"
    problem.write_text(text)
    done = run(str(problem), "--starts", "2", "--json")
    assert done.returncode == 1, done.stderr
    payload = json.loads(done.stdout)
    assert payload["caged"] is False and payload["status"] == "no_cage"
    assert "sufficient conditions" in payload["blocking"]


def test_readable_report():
    done = run(str(PROBLEMS / "paper_ring.toml"), "--starts", "2")
    assert done.returncode == 0, done.stderr
    assert "CAGED" in done.stdout and "eq18" in done.stdout


def test_bad_input_is_one_line_exit_2(tmp_path):
    for args in (["--starts", "0"], ["--starts", "x"], ["--seed", "1.5"],
                 ["--solver", "snopt"]):
        run_exit_2(run(str(PROBLEMS / "paper_disk.toml"), *args))
    off_axis = tmp_path / "off.toml"
    off_axis.write_text((PROBLEMS / "paper_sphere.toml").read_text().replace(
        "[start]", "position = [0.02, 0.0, 0.15]\n\n[start]"))
    assert "object.position" in run_exit_2(run(str(off_axis)))


def test_solver_flag_selects_the_method():
    done = run(str(PROBLEMS / "paper_sphere.toml"), "--starts", "2", "--solver", "ipopt",
               "--json")
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert [start["solver"] for start in payload["starts"]] == ["ipopt", "ipopt"]
    assert payload["polish"]["solver"] == "ipopt"
