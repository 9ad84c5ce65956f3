"""The Shadow hand's ring (problems/shadow_ring.toml): the ring search's pinch,
the linking argument for a loop of two fingers and the palm face
(cageopt.proofs.serial_linking), and the ring in MuJoCo.

Expected values are the tests' own: MuJoCo's posed geoms (capsule ends from
``geom_xpos``/``geom_xmat``/``geom_size``), the palm face's centre from the
palm box, the core circle sampled densely, point–segment distances and the
Gauss integral by the midpoint rule (``own_geometry``).
"""

from __future__ import annotations

import importlib.util
import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from own_geometry import gauss_linking, point_segment

mujoco = pytest.importorskip("mujoco")
if importlib.util.find_spec("gymnasium_robotics") is None:
    pytest.skip("the Shadow hand's MJCF comes with gymnasium-robotics (the test extra)",
                allow_module_level=True)

from cageopt.objects import Pose, Torus  # noqa: E402
from cageopt.posture_search import search_cage  # noqa: E402
from cageopt.problem import Problem, load_problem  # noqa: E402
from cageopt.proofs import Method, Verdict  # noqa: E402
from cageopt.proofs.serial_linking import prove_serial_linking  # noqa: E402
from cageopt.verify import verify  # noqa: E402

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "shadow_ring.toml"
INDEX = ("robot0:C_ffproximal", "robot0:C_ffmiddle", "robot0:C_ffdistal")
THUMB = ("robot0:C_thproximal", "robot0:C_thmiddle", "robot0:C_thdistal")


@lru_cache(maxsize=1)
def _problem() -> Problem:
    return load_problem(PROBLEM)


@lru_cache(maxsize=1)
def _found() -> Any:
    return search_cage(_problem())


@lru_cache(maxsize=1)
def _model() -> Any:
    source = _problem().hand.source
    assert source is not None
    return mujoco.MjModel.from_xml_path(source.path)


def _palm_frame(theta: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
    """MuJoCo's data at θ̄, and the palm frame's rotation and origin in the world."""
    hand, model = _problem().hand, _model()
    data = mujoco.MjData(model)
    for name, value in zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    palm = model.body("robot0:palm").id
    rotation = data.xmat[palm].reshape(3, 3) @ hand.palm_rotation
    return data, rotation, data.xpos[palm] + data.xmat[palm].reshape(3, 3) @ hand.palm_origin


def _axis(data: Any, name: str) -> tuple[np.ndarray, np.ndarray, float]:
    g = _model().geom(name).id
    centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
    half, radius = _model().geom_size[g][1], _model().geom_size[g][0]
    return centre - half * axis, centre + half * axis, float(radius)


def _core(pose: Pose, rotation: np.ndarray, origin: np.ndarray, count: int = 720) -> np.ndarray:
    """The core circle in the world, ``count`` points."""
    torus = _problem().object
    assert isinstance(torus, Torus)
    angles = 2 * np.pi * np.arange(count) / count
    local = torus.core_radius * np.stack([np.cos(angles), np.sin(angles), 0 * angles], 1)
    return origin + pose.apply(local) @ rotation.T


def _own_loop(data: Any, rotation: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """Palm face centre → index axes → index tip → thumb tip → thumb axes → back."""
    face = origin
    index = [p for name in INDEX for p in _axis(data, name)[:2]]
    thumb = [p for name in THUMB for p in _axis(data, name)[:2]]
    return np.array([face, *index, *thumb[::-1]])


def test_the_ring_search_finds_a_pinch_proven_by_linking() -> None:
    """The search's ring is linked with the tests' own loop (index, thumb, palm),
    clear of every MuJoCo capsule of the loop, and verify proves it by linking."""
    found = _found()
    assert found.caged and found.report.method is Method.LINKING
    c = found.candidate
    data, rotation, origin = _palm_frame(c.theta)
    core = _core(c.pose, rotation, origin)
    loop = _own_loop(data, rotation, origin)
    assert abs(gauss_linking(core, loop)) == pytest.approx(1.0, abs=0.05)
    torus = _problem().object
    assert isinstance(torus, Torus)
    tube = 0.5 * torus.tube_diameter
    cover = 2 * torus.core_radius * math.sin(math.pi / 720)
    for name in (*INDEX, *THUMB):
        a, b, radius = _axis(data, name)
        assert float(point_segment(core, a, b).min()) - cover > radius + tube
    tips = _axis(data, INDEX[-1]), _axis(data, THUMB[-1])
    (a1, b1, r1), (a2, b2, r2) = tips
    ends = [(p, q) for p in (a1, b1) for q in (a2, b2)]
    assert min(np.linalg.norm(p - q) for p, q in ends) - r1 - r2 < 2 * tube
    assert verify(_problem(), c.theta, c.pose).verdict is Verdict.CAGED


def test_an_opened_pinch_is_not_proven_by_linking() -> None:
    """The thumb's distal joint opened: the tips (in MuJoCo's geoms) are farther
    apart than the tube is thick while the tests' own loop, bridged across that
    gap, is still linked with the core: the argument must refuse the bridge."""
    c = _found().candidate
    theta = np.array(c.theta)
    theta[-1] = -0.5  # THJ0, the thumb's distal joint
    data, rotation, origin = _palm_frame(theta)
    (a1, b1, r1), (a2, b2, r2) = _axis(data, INDEX[-1]), _axis(data, THUMB[-1])
    gap = min(np.linalg.norm(p - q) for p in (a1, b1) for q in (a2, b2)) - r1 - r2
    torus = _problem().object
    assert isinstance(torus, Torus) and gap > 2 * torus.tube_diameter
    own = gauss_linking(_core(c.pose, rotation, origin), _own_loop(data, rotation, origin))
    assert abs(own) == pytest.approx(1.0, abs=0.05)
    proof = prove_serial_linking(_problem(), theta, c.pose)
    assert proof.verdict is Verdict.UNKNOWN


def test_the_ring_stays_in_mujoco() -> None:
    from cageopt.sim.shake import shake

    c = _found().candidate
    report = shake(_problem(), c.theta, c.pose)
    assert report.tests >= 26 and not report.escaped_tests


def test_a_ring_beside_the_loop_is_not_linked() -> None:
    """The ring moved off the finger (6 cm out of the palm, clear of the hand):
    the tests' own Gauss integral is 0, and the argument does not hold."""
    c = _found().candidate
    pose = Pose(c.pose.position + np.array([0.0, 0.0, 0.06]), c.pose.quaternion)
    data, rotation, origin = _palm_frame(c.theta)
    assert abs(gauss_linking(_core(pose, rotation, origin),
                             _own_loop(data, rotation, origin))) < 0.05
    assert prove_serial_linking(_problem(), c.theta, pose).verdict is Verdict.UNKNOWN


def test_the_capture_keeps_the_ring_linked() -> None:
    """Moved by 0.95 of the proven capture translation (six directions) or
    tilted by 0.95 of its rotation, the ring is still linked with the tests'
    own loop."""
    from cageopt.geometry.rotations import about, multiply

    c = _found().candidate
    capture = _found().report.capture
    assert capture is not None and capture.translation > 0.0 and capture.rotation is not None
    data, rotation, origin = _palm_frame(c.theta)
    loop = _own_loop(data, rotation, origin)
    moved = [Pose(c.pose.position + 0.95 * capture.translation * d, c.pose.quaternion)
             for d in np.vstack([np.eye(3), -np.eye(3)])]
    moved += [Pose(c.pose.position, multiply(about(axis, 0.95 * capture.rotation),
                                             c.pose.quaternion))
              for axis in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))]
    for pose in moved:
        assert abs(gauss_linking(_core(pose, rotation, origin), loop)) == pytest.approx(
            1.0, abs=0.05)


def test_a_given_ring_position_is_refused() -> None:
    import dataclasses

    from cageopt.errors import UnsupportedProblemError

    placed = dataclasses.replace(_problem(), position=np.array([0.0, 0.0, 0.05]))
    with pytest.raises(UnsupportedProblemError, match="ring search"):
        search_cage(placed)
