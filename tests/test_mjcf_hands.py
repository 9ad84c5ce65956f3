"""Hands read from MJCF files (``[hand] mjcf = …``, cageopt.mjcf).

Expected values: MuJoCo's own kinematics of the file (capsule ends from
``geom_xpos``/``geom_xmat`` at joint values set by name), the thumb hand's
finger tables (the file being its exported scene), and couplings written in
the test's own MJCF.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2

from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.problem import load_problem, problem_from_dict
from cageopt.proofs import Verdict
from cageopt.verify import verify

mujoco = pytest.importorskip("mujoco")

from cageopt.sim.scene import ContactModel, scene_xml  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
THUMB = ROOT / "problems" / "thumb_sphere.toml"


def _finger(index: int, angle: float, axis: str = "0 -1 0", geom: str = "capsule") -> str:
    """A two-link finger at ``angle`` about the palm's z, its links along x."""
    c, s = math.cos(angle), math.sin(angle)
    half = 0.5 * angle
    size = 'size="0.006"' if geom == "capsule" else 'size="0.006 0.006 0.02"'
    shape = ('fromto="0 0 0 0.05 0 0"' if geom == "capsule" else 'pos="0.025 0 0"')
    frame = f'pos="{0.04 * c} {0.04 * s} 0" quat="{math.cos(half)} 0 0 {math.sin(half)}"'
    return f"""
      <body name="f{index}a" {frame}>
        <joint name="f{index}j1" type="hinge" axis="0 -1 0" range="0 1.6"/>
        <geom type="{geom}" {shape} {size}/>
        <body name="f{index}b" pos="0.05 0 0">
          <joint name="f{index}j2" type="hinge" axis="{axis}" range="0 1.6"/>
          <geom type="capsule" fromto="0 0 0 0.04 0 0" size="0.006"/>
        </body>
      </body>"""


def _mjcf(tmp_path: Path, *, axis: str = "0 -1 0", geom: str = "capsule",
          coupled: bool = True) -> Path:
    fingers = "".join(_finger(i, 2.0 * math.pi * i / 3, axis if i == 1 else "0 -1 0",
                              geom if i == 2 else "capsule") for i in range(3))
    equality = "".join(f'<joint joint1="f{i}j2" joint2="f{i}j1" polycoef="0 0.8 0 0 0"/>'
                       for i in range(3)) if coupled else ""
    path = tmp_path / "hand.xml"
    path.write_text(f"""<mujoco model="three">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm" pos="0.1 0.2 0.3" quat="0.9238795 0 0 0.3826834">
      <geom type="box" size="0.04 0.04 0.005" pos="0 0 -0.005"/>{fingers}
    </body>
  </worldbody>
  <equality>{equality}</equality>
</mujoco>
""")
    return path


def _problem(path: Path, radius: float = 0.03) -> Any:
    return problem_from_dict({"hand": {"mjcf": path.name, "palm": "palm"},
                              "object": {"shape": "sphere", "radius": radius},
                              "start": {"theta": [0.0, 0.0, 0.0]}}, base=path.parent)


def test_couplings_and_kinematics_are_mujocos(tmp_path: Path) -> None:
    path = _mjcf(tmp_path)
    hand = _problem(path).hand
    assert hand.coordinates == 3 and hand.joint_names[:2] == ("f0j1", "f0j2")
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    palm = model.body("palm").id
    rng = np.random.default_rng(0)
    for _ in range(5):
        theta = rng.uniform(0.0, 1.6, 3)
        angles = np.concatenate(hand.joint_angles(theta))
        np.testing.assert_allclose(angles[1::2], 0.8 * theta)  # the file's equalities
        for name, value in zip(hand.joint_names, angles, strict=True):
            data.qpos[model.joint(name).qposadr[0]] = value
        mujoco.mj_kinematics(model, data)
        rotation, origin = data.xmat[palm].reshape(3, 3), data.xpos[palm]
        starts, ends, radii = hand.segments(theta)
        for k, g in enumerate(g for g in range(model.ngeom) if model.geom_bodyid[g] != palm):
            centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
            half = model.geom_size[g][1]
            ours = {tuple(np.round(rotation @ p + origin, 9)) for p in (starts[k], ends[k])}
            theirs = {tuple(np.round(centre + sign * half * axis, 9)) for sign in (-1, 1)}
            assert ours == theirs
            assert radii[k] == model.geom_size[g][0]


def test_exported_thumb_hand_reads_back_and_proves_alike(tmp_path: Path) -> None:
    problem = load_problem(THUMB)
    theta = np.tile([1.3, 0.3, 0.5], 3) + np.linspace(0.0, 0.08, 9)
    xml = tmp_path / "thumb.xml"
    xml.write_text(scene_xml(problem.hand, problem.object, theta,
                             Pose(np.array([0.0, 0.0, 0.2])), ContactModel.for_speed(
                                 problem.hand, 1.0)))
    read = problem_from_dict({"hand": {"mjcf": str(xml), "palm": "palm"},
                              "object": {"shape": "sphere", "radius": 0.04},
                              "start": {"theta": [0.0] * 9}})
    for ours, theirs in zip(read.hand.digits, problem.hand.digits, strict=True):
        for field in ("base", "direction", "normal", "link_lengths", "limits"):
            np.testing.assert_allclose(getattr(ours, field), getattr(theirs, field),
                                       atol=1e-12)
        assert ours.radius == theirs.radius
    cage = np.array([1.3233, 0.2263, 0.3156, 1.4910, 0.0520, 0.4623, 1.4626, 0.1361, 0.4396])
    pose = Pose(np.array([0.002066666666666668, 0.0, 0.068]))
    a, b = verify(read, cage, pose), verify(problem, cage, pose)
    assert a.verdict is b.verdict
    again = problem_from_dict(json.loads(json.dumps(read.to_dict())))
    assert again.hand.joint_names == read.hand.joint_names == tuple(
        f"finger{i}_joint{j}" for i in (1, 2, 3) for j in (1, 2, 3))


def test_the_three_finger_file_cages_a_sphere(tmp_path: Path) -> None:
    """Three coordinates (each finger's distal joint tied to its proximal one by
    the file): the optimiser's cage of a 50 mm sphere, proven."""
    from cageopt.posture_search import SearchStatus, search_cage

    problem = _problem(_mjcf(tmp_path), 0.05)
    result = search_cage(problem)
    assert result.status is SearchStatus.CAGED and result.found_by == "optimiser"
    assert verify(problem, result.theta, result.object_pose).verdict is Verdict.CAGED
    angles = np.concatenate(problem.hand.joint_angles(result.theta))
    np.testing.assert_allclose(angles[1::2], 0.8 * angles[0::2])


@pytest.mark.parametrize(("changes", "field", "words"), [
    ({"axis": "1 0 0"}, "hand.mjcf", "not parallel"),
    ({"geom": "box"}, "hand.mjcf", "not a capsule"),
])
def test_unreadable_fingers_are_named(tmp_path: Path, changes: dict[str, str], field: str,
                                      words: str) -> None:
    with pytest.raises(ProblemError) as error:
        _problem(_mjcf(tmp_path, **changes))
    assert error.value.field == field and words in error.value.reason


def test_missing_file_and_body_exit_2(tmp_path: Path, capsys: Any) -> None:
    path = _mjcf(tmp_path, coupled=False)
    problem = tmp_path / "p.toml"
    for mjcf, palm, field in (("nothere.xml", "palm", "hand.mjcf"),
                              (path.name, "hand", "hand.palm")):
        problem.write_text(f'[hand]\nmjcf = "{mjcf}"\npalm = "{palm}"\n'
                           '[object]\nshape = "sphere"\nradius = 0.03\n'
                           '[start]\ntheta = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n')
        message = main_exit_2(capsys, main(["verify", str(problem), "--theta",
                                            ",".join(["0"] * 6)]))
        assert field in message
