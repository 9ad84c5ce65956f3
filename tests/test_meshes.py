"""Meshes: generated shapes, loading, and clear errors for bad files."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from cli_checks import run_exit_2

from cageopt.errors import ProblemError
from cageopt.mesh_objects import load as meshes
from cageopt.problem import load_problem, problem_from_dict

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"

HAND = """\
[hand]
fingers = 4
link_lengths = [0.1, 0.1, 0.1]
palm_side = 0.1412
finger_radius = 0.01
joint_limits = [[0.0, 1.5708], [0.0, 1.5708], [0.0, 1.5708]]

[object]
shape = "mesh"
path = "{path}"

[start]
theta = [0.0, 0.0, 0.0]
"""


def test_generated_shapes_are_closed_solids_of_the_right_volume() -> None:
    box = meshes.cuboid([0.2, 0.3, 0.4])
    assert box.is_watertight and box.volume == pytest.approx(0.024)
    cylinder = meshes.cylinder(0.05, 0.1, sections=256)
    assert cylinder.volume == pytest.approx(math.pi * 0.05**2 * 0.1, rel=1e-3)
    ellipsoid = meshes.ellipsoid([0.1, 0.2, 0.3], subdivisions=4)
    assert ellipsoid.volume == pytest.approx(4 / 3 * math.pi * 0.006, rel=0.01)
    mug = meshes.mug()
    assert mug.is_watertight and mug.euler_number == 0  # one handle: genus 1


def test_problem_files_load_their_meshes_relative_to_the_file() -> None:
    for name in ("cuboid", "ellipsoid", "mug"):
        problem = load_problem(PROBLEMS / f"{name}.toml")
        assert problem.object.shape == "mesh"
        assert Path(problem.object.path).is_file()
        again = problem_from_dict(problem.to_dict())  # absolute path: round-trips anywhere
        assert again.object.path == problem.object.path
    assert load_problem(PROBLEMS / "mug.toml").object.primitive == "ring"


def test_committed_meshes_match_their_generator() -> None:
    box = trimesh.load(PROBLEMS / "meshes" / "cuboid.stl", force="mesh")
    assert np.allclose(box.extents, [0.2, 0.2, 0.22], atol=1e-6)


def _write_problem(tmp_path: Path, mesh_name: str) -> Path:
    problem = tmp_path / "bad.toml"
    problem.write_text(HAND.format(path=mesh_name))
    return problem


def _open_box(tmp_path: Path) -> str:
    box = meshes.cuboid([0.1, 0.1, 0.1])
    box.update_faces(np.arange(len(box.faces)) != 0)  # drop a triangle: a hole
    box.export(tmp_path / "open.stl")
    return "open.stl"


def test_not_watertight_mesh_is_refused(tmp_path: Path) -> None:
    name = _open_box(tmp_path)
    with pytest.raises(ProblemError, match="not watertight") as error:
        load_problem(_write_problem(tmp_path, name))
    assert error.value.field == "object.path"
    assert "open.stl" in str(error.value) and "bad.toml" in str(error.value)


@pytest.mark.parametrize(("content", "message"), [
    (b"", "empty|cannot read"),
    (b"solid nothing\nendsolid nothing\n", "empty|cannot read"),
    (bytes(range(256)) * 4, "cannot read|empty"),
])
def test_empty_or_unreadable_mesh_is_refused(tmp_path: Path, content: bytes,
                                             message: str) -> None:
    (tmp_path / "broken.stl").write_bytes(content)
    with pytest.raises(ProblemError, match=message) as error:
        load_problem(_write_problem(tmp_path, "broken.stl"))
    assert error.value.field == "object.path"


def test_missing_and_unknown_mesh_files(tmp_path: Path) -> None:
    with pytest.raises(ProblemError, match="not found"):
        load_problem(_write_problem(tmp_path, "nowhere.stl"))
    (tmp_path / "mesh.xyz").write_text("1 2 3\n")
    with pytest.raises(ProblemError, match="unknown mesh type"):
        load_problem(_write_problem(tmp_path, "mesh.xyz"))


def test_bad_primitive_is_named(tmp_path: Path) -> None:
    meshes.cuboid([0.1, 0.1, 0.1]).export(tmp_path / "box.stl")
    problem = tmp_path / "p.toml"
    problem.write_text(HAND.format(path="box.stl").replace(
        'path = "box.stl"', 'path = "box.stl"\nprimitive = "cone"'))
    with pytest.raises(ProblemError, match=r"object\.primitive"):
        load_problem(problem)


@pytest.mark.parametrize("command", ["solve", "check"])
def test_cli_bad_mesh_exits_2_with_one_line(tmp_path: Path, command: str) -> None:
    problem = _write_problem(tmp_path, _open_box(tmp_path))
    extra = ["--theta", "1,1,1"] if command == "check" else []
    run = subprocess.run([sys.executable, "-m", "cageopt", command, str(problem), *extra],
                         capture_output=True, text=True, timeout=120, check=False)
    line = run_exit_2(run)
    assert "object.path" in line and "not watertight" in line


def test_truncated_stl_is_not_a_mesh_and_a_folder_is_a_folder(tmp_path: Path) -> None:
    meshes.cuboid([0.1, 0.1, 0.1]).export(tmp_path / "box.stl")
    whole = (tmp_path / "box.stl").read_bytes()  # binary STL: 84 + 50 bytes per triangle
    (tmp_path / "cut.stl").write_bytes(whole[: 84 + 50 * 5 + 17])
    with pytest.raises(ProblemError, match="not a readable STL mesh") as error:
        load_problem(_write_problem(tmp_path, "cut.stl"))
    assert "charset" not in str(error.value) and "cut.stl" in str(error.value)
    (tmp_path / "folder.stl").mkdir()
    with pytest.raises(ProblemError, match="is a folder") as error:
        load_problem(_write_problem(tmp_path, "folder.stl"))
    assert error.value.field == "object.path" and "not found" not in str(error.value)
