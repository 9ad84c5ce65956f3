"""``cageopt plan`` as a user runs it: a subprocess, exit codes, JSON with the
path, one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_checks import main_exit_2

from cageopt.certificate import certify
from cageopt.objects import Pose
from cageopt.problem import load_problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = PROBLEMS / "paper_sphere.toml"
#: docs/reference.md, "Machine-readable output", plus what plan adds.
KEYS = {"caged", "theta", "margin", "clearance", "object_pose", "conditions", "enclosure",
        "time_s", "path", "stats"}


def run_plan(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", "plan", *args],
                          capture_output=True, text=True, timeout=300, check=False)


def test_rrt_json_has_the_path_to_a_certified_cage() -> None:
    result = run_plan(str(SPHERE), "--method", "rrt", "--seed", "3", "--max-iterations", "2000",
                      "--json")
    assert result.returncode == 0, result.stderr
    payload = json.loads(result.stdout)
    assert KEYS <= payload.keys()
    assert payload["caged"] is True and payload["status"] == "caged"
    path = np.array(payload["path"])
    assert np.array_equal(path[0], [0.0, 0.0, 0.0])  # start.theta of the file
    assert np.array_equal(path[-1], payload["theta"])
    problem = load_problem(SPHERE)
    pose = Pose(payload["object_pose"]["position"], payload["object_pose"]["quaternion"])
    assert certify(problem, payload["theta"], pose).caged  # independently re-checked
    for key in ("iterations", "nodes", "collision_checks", "time_s"):
        assert payload["stats"][key] > 0


def test_optimise_json_ends_at_the_synthesised_optimum() -> None:
    from cageopt.synthesis import synthesize

    result = run_plan(str(SPHERE), "--json")  # --method optimise is the default
    assert result.returncode == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["method"] == "optimise" and payload["caged"] is True
    optimum = synthesize(load_problem(SPHERE), starts=8, seed=0)
    assert optimum.theta is not None
    assert np.allclose(payload["path"][-1], optimum.theta, atol=1e-9)
    assert np.allclose(payload["theta"], optimum.theta, atol=1e-9)
    assert payload["stats"]["path_certified"] is True


def test_blocked_problem_exits_1_with_no_cage_within_budget(tmp_path: Path) -> None:
    tiny = tmp_path / "tiny.toml"
    tiny.write_text(SPHERE.read_text().replace("radius = 0.1 ", "radius = 0.01 "))
    assert load_problem(tiny).object.size == 0.01
    result = run_plan(str(tiny), "--method", "rrt", "--max-iterations", "200", "--json")
    assert result.returncode == 1, result.stderr
    payload = json.loads(result.stdout)
    assert payload["caged"] is False and payload["status"] == "no_cage_within_budget"
    assert payload["stats"]["iterations"] == 200
    assert payload["path"] == [[0.0, 0.0, 0.0]]


def test_readable_report_names_the_status() -> None:
    result = run_plan(str(SPHERE), "--method", "rrt", "--max-iterations", "2000")
    assert result.returncode == 0, result.stderr
    assert "CAGED" in result.stdout and "proven collision-free" in result.stdout


@pytest.mark.parametrize(("args", "field"), [
    (("--max-iterations", "-1"), "--max-iterations"),
    (("--time-limit", "0"), "--time-limit"),
    (("--step-size", "nan"), "--step-size"),
    (("--method", "astar"), "--method"),
    (("--seed", "x"), "--seed"),
])
def test_bad_input_exits_2_with_one_line(args: tuple[str, ...], field: str,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    # In-process (the subprocess path is covered above): main's exit code and streams.
    from cageopt.cli import main

    try:
        code = main(["plan", str(SPHERE), *args])
    except SystemExit as stop:  # argparse usage errors
        code = int(stop.code or 0)
    assert field in main_exit_2(capsys, code)


def test_optimise_honours_a_given_position() -> None:
    # --position must not be ignored by the default method.
    result = run_plan(str(SPHERE), "--position", "0,0,0.13", "--json")
    assert result.returncode == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["method"] == "optimise"
    assert np.allclose(payload["object_pose"]["position"], [0.0, 0.0, 0.13])
    pose = Pose([0.0, 0.0, 0.13], [1.0, 0.0, 0.0, 0.0])
    assert certify(load_problem(SPHERE), payload["theta"], pose).caged


def test_paper_geometry_ring_is_caged_only_on_a_proven_path() -> None:
    # Seed 1's polyhedral path goes 6.6 mm into the torus: never caged on it.
    ring = PROBLEMS / "paper_ring.toml"
    result = run_plan(str(ring), "--method", "rrt", "--geometry", "paper", "--seed", "1",
                      "--max-iterations", "2000", "--json")
    payload = json.loads(result.stdout)
    assert payload["goal_certified"] is True
    if payload["caged"]:
        assert result.returncode == 0 and payload["status"] == "caged"
        assert payload["stats"]["path_certified"] is True
    else:
        assert result.returncode == 1 and payload["status"] == "path_not_certified"
