"""``cageopt check`` as a user runs it: a subprocess, exit codes, JSON, one-line errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from cli_checks import run_exit_2

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")
SPHERE_THETA = "1.063,0.994,0.402"
SPHERE_CONDITIONS = ("eq12", "eq11_j2", "eq11_j3", "eq14", "eq7")

GOOD_HAND = """\
[hand]
fingers = {fingers}
link_lengths = [{length}, 0.1, 0.1]
{palm}
finger_radius = 0.01
joint_limits = [[0.0, 1.5708], [0.0, 1.5708], [0.0, 1.5708]]
"""
GOOD_REST = """\
[object]
shape = "sphere"
{radius_key} = 0.1

[start]
theta = [0.0, 0.0, 0.0]
"""


def run_check(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", "check", *args],
                          capture_output=True, text=True, timeout=120, check=False)


def write_problem(directory: Path, *, fingers: int = 4, length: str = "0.1",
                  palm: str = "palm_side = 0.1412", radius_key: str = "radius") -> Path:
    path = directory / "problem.toml"
    path.write_text(GOOD_HAND.format(fingers=fingers, length=length, palm=palm) + "\n"
                    + GOOD_REST.format(radius_key=radius_key))
    return path


def assert_bad_input(result: subprocess.CompletedProcess[str], *fields: str) -> str:
    """Exit 2, nothing on stdout, one stderr line naming one of ``fields``, no traceback."""
    line = run_exit_2(result)
    assert any(field in line for field in fields), line
    return line


def test_paper_sphere_json() -> None:
    result = run_check(SPHERE, "--theta", SPHERE_THETA, "--json")
    assert result.returncode == 0, result.stderr
    payload = json.loads(result.stdout)  # exactly one JSON object on stdout
    assert isinstance(payload, dict)
    for key in ("caged", "theta", "margin", "clearance", "object_pose", "conditions",
                "enclosure", "time_s"):
        assert key in payload, key
    assert payload["caged"] is True
    assert payload["theta"] == pytest.approx([1.063, 0.994, 0.402])
    assert set(payload["object_pose"]) >= {"position", "quaternion"}
    assert len(payload["object_pose"]["position"]) == 3
    assert len(payload["object_pose"]["quaternion"]) == 4
    # On the palm axis: x = y = 0 (the axis of symmetry).
    assert payload["object_pose"]["position"][:2] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert set(payload["conditions"]) >= set(SPHERE_CONDITIONS)
    assert all(value >= 0 for value in payload["conditions"].values())
    assert payload["margin"] == pytest.approx(0.00091, abs=1e-5)
    assert payload["clearance"] > 0
    assert payload["enclosure"] == pytest.approx(1.0)
    assert isinstance(payload["time_s"], float) and payload["time_s"] >= 0
    assert math.isfinite(payload["margin"])


def test_paper_sphere_table() -> None:
    result = run_check(SPHERE, "--theta", SPHERE_THETA, "--position", "0,0,0.11")
    assert result.returncode == 0, result.stderr
    assert "CAGED" in result.stdout and "NOT CAGED" not in result.stdout
    for name in SPHERE_CONDITIONS:
        assert name in result.stdout, name
    assert "enclosure" in result.stdout


def test_open_hand_exit_1() -> None:
    result = run_check(SPHERE, "--theta", "0,0,0", "--json")
    assert result.returncode == 1, result.stderr
    payload = json.loads(result.stdout)
    assert payload["caged"] is False


@pytest.mark.parametrize("theta", ["1.0,2.0", "a,b,c", "nan,0,0"])
def test_bad_theta(theta: str) -> None:
    assert_bad_input(run_check(SPHERE, "--theta", theta), "--theta")


def test_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "absent.toml"
    line = assert_bad_input(run_check(str(missing), "--theta", SPHERE_THETA), "problem")
    assert str(missing) in line


def test_misspelt_key_file(tmp_path: Path) -> None:
    path = write_problem(tmp_path, radius_key="raduis")
    line = assert_bad_input(run_check(str(path), "--theta", SPHERE_THETA), "object.raduis")
    assert str(path) in line and "did you mean" in line


def test_two_finger_sphere_file(tmp_path: Path) -> None:
    path = write_problem(tmp_path, fingers=2, palm="palm_length = 0.2")
    line = assert_bad_input(run_check(str(path), "--theta", SPHERE_THETA), "hand.fingers")
    assert str(path) in line
    # With the N-gon's palm_side kept, the file is refused on the hand as well.
    path = write_problem(tmp_path, fingers=2)
    assert_bad_input(run_check(str(path), "--theta", SPHERE_THETA), "hand.fingers",
                     "hand.palm_side")


def test_nan_length_file(tmp_path: Path) -> None:
    path = write_problem(tmp_path, length="nan")
    line = assert_bad_input(run_check(str(path), "--theta", SPHERE_THETA), "hand.link_lengths")
    assert str(path) in line
