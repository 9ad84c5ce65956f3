"""``cageopt verify``: JSON fields, exit codes (0 caged, 1 otherwise, 2 bad
input) and one-line errors naming the field."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_checks import main_output, one_line_exit_2

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")
RING = str(PROBLEMS / "paper_ring.toml")
DISK = str(PROBLEMS / "paper_disk.toml")


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict | str, str]:
    return main_output(capsys, "verify", *args)


def test_paper_sphere_is_caged_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = run(capsys, SPHERE, "--theta", "1.063,0.994,0.402", "--json")
    assert code == 0
    assert isinstance(payload, dict)
    assert payload["verdict"] == "caged"
    assert payload["method"] == "cspace-cells"
    assert payload["capture"]["translation"] > 0.0
    assert payload["cells"]["visited"] > 0
    assert payload["resolution"] > 0.0
    assert payload["escape_path"] == []
    assert payload["escape_radius"] is None
    assert payload["time_s"] >= 0.0


def test_open_hand_escape_path_from_start_to_outside(capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    code, payload, _ = run(capsys, SPHERE, "--theta", "0,0,0", "--position", "0,0,0.15",
                           "--json")
    assert code == 1
    assert isinstance(payload, dict)
    assert payload["verdict"] == "escapes"
    path = payload["escape_path"]
    assert path[0]["position"] == [0.0, 0.0, 0.15]
    for pose in path:
        assert len(pose["position"]) == 3 and len(pose["quaternion"]) == 4
    # Outside: farther from the palm centre than the straight fingers' tips
    # (palm circumradius + 3 links) plus the radius and the finger radius.
    reach = 0.1412 / (2 * math.sin(math.pi / 4)) + 0.3 + 0.01
    assert np.linalg.norm(path[-1]["position"]) > reach + 0.1


def test_threshold_brackets_the_escape_radius(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = run(capsys, SPHERE, "--theta", "1.063,0.994,0.402", "--threshold",
                           "--resolution", "0.005", "--json")
    assert code == 0
    assert isinstance(payload, dict)
    lo, hi = payload["escape_radius"]
    assert 0.0 < lo < hi <= 0.1
    assert 0.0 < payload["certified_radius"] < 0.1


def test_ring_caged_by_linking_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = run(capsys, RING, "--theta", "0.914,1.069,0.669", "--position",
                           "0,0,0.2", "--budget", "50", "--json")
    assert code == 0
    assert isinstance(payload, dict)
    assert payload["verdict"] == "caged"  # the linking argument needs no cells
    assert payload["method"] == "linking"
    assert payload["cells"] is None
    assert payload["capture"]["translation"] > 0.0
    assert payload["linking_number"] in (1, -1)


def test_opened_ring_escapes_exit_1_with_linking_number(capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    # The opened ring hand (0.84 of the optimiser's θ): linked, but the
    # tips are too far apart for the linking argument, and the cells prove the escape.
    theta = ",".join(str(0.84 * v) for v in
                     (1.2533237814256855, 0.6349440413218076, 1.253325631246345))
    code, payload, _ = run(capsys, RING, "--theta", theta, "--position",
                           "-4.055813474075245e-07,0,0.1900054403343014", "--quaternion",
                           "0.7071067811865476,0,0.7071067811865476,0", "--json")
    assert code == 1
    assert isinstance(payload, dict)
    assert payload["verdict"] == "escapes"
    assert payload["method"] == "cspace-cells"
    assert payload["capture"] is None
    assert payload["linking_number"] in (1, -1)
    assert "tip gap" in payload["stats"]["linking"]["reason"]
    assert len(payload["escape_path"]) >= 2


def test_disk_unknown_exit_1_when_the_budget_is_small(capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    code, payload, _ = run(capsys, DISK, "--theta", "0.991,1.240,1.276", "--budget", "50",
                           "--json")
    assert code == 1
    assert isinstance(payload, dict)
    assert payload["verdict"] == "unknown"  # 50 cells are too few for either proof
    assert payload["method"] == "cspace-cells"
    assert payload["cells"]["reason"] == "budget"
    assert payload["stats"]["centre_flood"]["status"] == "unresolved"
    assert payload["capture"] is None
    assert payload["escape_path"] == []


def test_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, text, _ = run(capsys, SPHERE, "--theta", "1.063,0.994,0.402")
    assert code == 0
    assert isinstance(text, str) and "CAGED" in text and "cspace-cells" in text


@pytest.mark.parametrize(("args", "field"), [
    (["--theta", "1,2"], "--theta"),
    (["--theta", "1,2,x"], "--theta"),
    (["--theta", "0,0,0", "--resolution", "-1"], "--resolution"),
    (["--theta", "0,0,0", "--resolution", "nan"], "--resolution"),
    (["--theta", "0,0,0", "--budget", "abc"], "--budget"),
    (["--theta", "0,0,0", "--budget", "0"], "--budget"),
    (["--theta", "0,0,0", "--seed", "-2"], "--seed"),
    (["--theta", "0,0,0", "--quaternion", "0,0,0,0", "--position", "0,0,0.2"], "--quaternion"),
])
def test_bad_input_exit_2_one_line(capsys: pytest.CaptureFixture[str], args: list[str],
                                   field: str) -> None:
    assert field in one_line_exit_2(*run(capsys, SPHERE, *args))


def test_missing_problem_file_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert "file not found" in one_line_exit_2(*run(capsys, "no/such/file.toml", "--theta",
                                                     "0,0,0"))


def test_entry_point_prints_one_json_object() -> None:
    done = subprocess.run([sys.executable, "-m", "cageopt", "verify", SPHERE, "--theta",
                           "1.063,0.994,0.402", "--json"], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0
    assert json.loads(done.stdout)["verdict"] == "caged"
