"""``cageopt simulate``: exit codes (0 stayed, 1 escaped, 2 bad input), one-line
errors naming the field, the JSON fields, the MJCF file and the GIF."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_checks import main_exit_2, main_output

from cageopt.cli import main

pytest.importorskip("mujoco")

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict | str, str]:
    return main_output(capsys, "simulate", *args)


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("solve") / "sphere.json"
    assert main(["solve", SPHERE, "--starts", "2", "--out", str(out)]) == 0
    return out


def test_a_solved_cage_stays_exit_0_and_writes_the_scene(
        capsys: pytest.CaptureFixture[str], solved: Path, tmp_path: Path) -> None:
    import mujoco

    capsys.readouterr()
    scene = tmp_path / "scene.xml"
    code, payload, _ = run(capsys, str(solved), "--mjcf", str(scene), "--json")
    assert code == 0, payload
    assert isinstance(payload, dict)
    assert payload["verdict"] == "stayed" and payload["escaped_tests"] == 0
    assert payload["tests"] == 26 and payload["escape_proven"] is False
    assert payload["escape_directions"] == [] and payload["max_penetration"] >= 0.0
    assert payload["time_s"] > 0.0 and payload["certified"] is True
    result = json.loads(solved.read_text())
    assert payload["theta"] == pytest.approx(result["theta"])
    model = mujoco.MjModel.from_xml_string(scene.read_text())
    assert model.nkey == 1 and model.key("cage").id == 0


def test_the_text_counts_the_tests_its_verdict_names(capsys: pytest.CaptureFixture[str],
                                                     solved: Path) -> None:
    """"STAYED in k of n": the stays; "ESCAPED in k of n": the escapes (from the JSON)."""
    open_hand = [SPHERE, "--theta", "0.3,0.2,0.1", "--position", "0,0,0.15", "--seed", "5"]
    for args in ([str(solved)], open_hand):
        _, payload, _ = run(capsys, *args, "--json")
        assert isinstance(payload, dict)
        _, text, _ = run(capsys, *args)
        tests, escaped = payload["tests"], payload["escaped_tests"]
        counted = tests - escaped if payload["verdict"] == "stayed" else escaped
        assert f"{payload['verdict'].upper()}" in str(text).splitlines()[0]
        assert f" in {counted} of {tests} tests" in str(text).splitlines()[0]
        assert counted > 0


def test_an_open_hand_lets_the_sphere_out_exit_1(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, err = run(capsys, SPHERE, "--theta", "0.3,0.2,0.1", "--position", "0,0,0.15",
                             "--json", "--seed", "5", "--progress")
    assert code == 1
    assert "shake" in err and "test/s" in err  # tqdm's bar
    assert isinstance(payload, dict)
    assert payload["verdict"] == "escaped" and payload["escape_proven"] is True
    assert payload["escaped_tests"] == len(payload["escape_directions"]) > 0
    assert payload["settings"]["seed"] == 5
    assert payload["object_pose"]["position"] == [0.0, 0.0, 0.15]


def test_text_report_and_gif(tmp_path: Path) -> None:
    # A fresh process, as a user's: the GL backend is chosen when mujoco is imported.
    gif = tmp_path / "worst.gif"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    result = subprocess.run([sys.executable, "-m", "cageopt", "simulate", SPHERE, "--theta",
                             "0.3,0.2,0.1", "--position", "0,0,0.15", "--gif", str(gif)],
                            capture_output=True, text=True, timeout=300, env=env)
    if result.returncode == 2 and "offscreen renderer" in result.stderr:
        pytest.skip("no offscreen OpenGL here")  # refused in one line, not a crash
    assert result.returncode == 1, result.stderr
    assert "ESCAPED (proven: yes)" in result.stdout and str(gif) in result.stdout
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames > 1


def test_export_only(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    scene = tmp_path / "s.xml"
    code, out, _ = run(capsys, SPHERE, "--theta", "1.063,0.994,0.402", "--mjcf", str(scene),
                       "--no-shake")
    assert code == 0 and "wrote" in str(out)
    assert scene.read_text().startswith("<mujoco")


@pytest.mark.parametrize("args, field", [
    ([SPHERE], "--theta"),
    ([SPHERE, "--theta", "1,2"], "--theta"),
    ([SPHERE, "--theta", "1,1,1", "--tests", "3"], "--tests"),
    ([SPHERE, "--theta", "1,1,1", "--seed", "x"], "--seed"),
    ([SPHERE, "--theta", "1,1,1", "--mjcf", "scene.txt"], "--mjcf"),
    ([SPHERE, "--theta", "1,1,1", "--gif", "worst.png"], "--gif"),
    ([SPHERE, "--theta", "1,1,1", "--no-shake"], "--no-shake"),
    ([SPHERE, "--theta", "1.063,0.994,0.402", "--position", "0,0,0.01"], "object_pose"),
    (["/no/such/file.json"], "file not found"),
])
def test_bad_input_exit_2_one_line(capsys: pytest.CaptureFixture[str], args: list[str],
                                   field: str) -> None:
    line = main_exit_2(capsys, main(["simulate", *args]))
    assert field in line


def test_bad_result_files_exit_2(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                 solved: Path) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert "cannot read JSON" in main_exit_2(capsys, main(["simulate", str(broken)]))
    result = json.loads(solved.read_text())
    result["object_pose"]["quaternion"] = [1.0, 0.0]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(result))
    line = main_exit_2(capsys, main(["simulate", str(bad)]))
    assert "object_pose.quaternion" in line and str(bad) in line
    result["theta"] = None
    bad.write_text(json.dumps(result))
    assert "theta" in main_exit_2(capsys, main(["simulate", str(bad)]))


def test_without_mujoco_one_line_exit_2(capsys: pytest.CaptureFixture[str],
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now fails
    line = main_exit_2(capsys, main(["simulate", SPHERE, "--theta", "1.063,0.994,0.402"]))
    assert "pip install -e '.[sim]' -c requirements/lock.txt" in line


def test_solve_and_check_do_not_import_mujoco() -> None:
    code = ("import sys; from cageopt.cli import main; "
            f"main(['check', {SPHERE!r}, '--theta', '1.063,0.994,0.402', '--json']); "
            f"main(['solve', {SPHERE!r}, '--starts', '1', '--json']); "
            "import cageopt.sim, cageopt.sim.scene; "
            "print(sorted({'mujoco'} & set(sys.modules)))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, timeout=120)
    assert result.stdout.strip().splitlines()[-1] == "[]"


def test_a_mesh_is_shaken_as_its_mesh_and_its_escape_proven_on_the_mesh(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = run(capsys, str(PROBLEMS / "cuboid.toml"), "--theta", "0.3,0.3,0.3",
                           "--json")
    assert code == 1
    assert isinstance(payload, dict)
    assert payload["through"] == "mesh: 1 convex piece"  # a box is convex
    assert payload["verdict"] == "escaped"
    # Re-checked against the exact box (fcl), not a primitive inside it.
    assert payload["escape_proven"] is True and "primitive_escape_proven" not in payload


def test_a_refused_start_writes_no_scene(capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    scene = tmp_path / "scene.xml"
    line = main_exit_2(capsys, main(["simulate", SPHERE, "--theta", "1.063,0.994,0.402",
                                     "--position", "0,0,0.01", "--mjcf", str(scene)]))
    assert "object_pose" in line and "collides" in line
    assert not scene.exists()
