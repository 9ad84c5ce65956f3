"""An asymmetric hand, a thumb opposing two fingers (problems/thumb_sphere.toml):
the posture search finds a cage the prover proves, it stays in MuJoCo, an
opened hand is a proven escape, and the MJCF scene of a hand written finger
by finger has each finger's links where the rotations written here put them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_output
from scipy.spatial.transform import Rotation

from cageopt.hand_model import Finger, HandModel
from cageopt.objects import Pose, Sphere
from cageopt.posture_search import SearchStatus, search_cage
from cageopt.problem import Problem, load_problem
from cageopt.proofs import Verdict
from cageopt.verify import verify

ROOT = Path(__file__).resolve().parent.parent
THUMB = ROOT / "problems" / "thumb_sphere.toml"


@pytest.fixture(scope="module")
def found() -> Any:
    problem = load_problem(THUMB)
    return problem, search_cage(problem)


@pytest.fixture(scope="module")
def searched() -> Any:
    problem = load_problem(THUMB)
    return problem, search_cage(problem, optimiser=False)


@pytest.mark.parametrize(("which", "by"), [("found", "optimiser"), ("searched", "search")])
def test_a_proven_cage(request: Any, which: str, by: str) -> None:
    problem, result = request.getfixturevalue(which)
    assert result.status is SearchStatus.CAGED and result.found_by == by
    theta, pose = result.theta, result.object_pose
    assert problem.hand.within_limits(theta)
    # The fingers are not all at one posture: the search used the asymmetry.
    per_finger = theta.reshape(3, 3)
    assert np.ptp(per_finger, axis=0).max() > 1e-3
    report = verify(problem, theta, pose)  # proven again, from scratch
    assert report.verdict is Verdict.CAGED and report.capture is not None
    # The sphere at the proven pose is clear of every capsule (distances by hand).
    starts, ends, radii = problem.hand.segments(theta)
    d = ends - starts
    t = np.clip(np.einsum("kj,kj->k", pose.position - starts, d) / np.einsum("kj,kj->k", d, d),
                0.0, 1.0)
    gaps = np.linalg.norm(pose.position - (starts + t[:, None] * d), axis=1) - radii
    assert gaps.min() > problem.object.radius


def test_opened_hand_is_a_proven_escape() -> None:
    problem = load_problem(THUMB)
    report = verify(problem, problem.start_theta, Pose(np.array([0.0, 0.0, 0.06])))
    assert report.verdict is Verdict.ESCAPES


def test_solve_cli_writes_a_result_verify_reads(tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "thumb.json"
    code, payload, _ = main_output(capsys, "solve", str(THUMB), "--json", "--out", str(out))
    assert code == 0 and payload["caged"] and payload["found_by"] == "optimiser"
    code, checked, _ = main_output(capsys, "verify", str(out), "--json")
    assert code == 0 and checked["verdict"] == "caged"


def test_simulate_cli_proves_then_shakes(tmp_path: Path, capsys: Any, found: Any) -> None:
    pytest.importorskip("mujoco")
    _, result = found
    theta = ",".join(repr(float(v)) for v in result.theta)
    position = ",".join(repr(float(v)) for v in result.object_pose.position)
    mjcf = tmp_path / "thumb.xml"
    code, payload, _ = main_output(capsys, "simulate", str(THUMB), "--theta", theta,
                                   "--position", position, "--json", "--mjcf", str(mjcf),
                                   "--tests", "26")
    assert code == 0 and payload["certified"] and payload["escaped_tests"] == 0
    assert 'name="finger1_joint3"' in mjcf.read_text()


def test_too_small_a_sphere_is_not_proven(capsys: Any) -> None:
    problem = load_problem(THUMB)
    small = Problem(problem.hand, Sphere(0.008), problem.start_theta)
    result = search_cage(small)
    assert result.status is SearchStatus.NOT_PROVEN and result.proven >= 1
    assert result.status.exit_code == 1


def test_it_stays_in_mujoco(found: Any) -> None:
    pytest.importorskip("mujoco")
    from cageopt.sim.shake import shake

    problem, result = found
    outcome = shake(problem, result.theta, result.object_pose)
    assert outcome.to_json()["escaped_tests"] == 0 and outcome.tests == 26


def _rotated_finger(finger: Finger, q: np.ndarray) -> np.ndarray:
    """The finger's joints by rotations: the straight finger turned by the
    abduction about the normal, link j turned by ψ_j about (direction × normal)."""
    normal, direction = np.array(finger.normal), np.array(finger.direction)
    if finger.abduction:
        direction = Rotation.from_rotvec(q[0] * normal).apply(direction)
    axis = np.cross(direction, normal)
    points, psi = [finger.base], 0.0
    for angle, length in zip(q[int(finger.abduction):], finger.link_lengths, strict=True):
        psi += angle
        points.append(points[-1] + Rotation.from_rotvec(psi * axis).apply(length * direction))
    return np.array(points)


def test_mjcf_of_fingers_puts_links_where_rotations_do() -> None:
    mujoco = pytest.importorskip("mujoco")
    from cageopt.sim.scene import ContactModel, scene_xml

    s = math.sqrt(0.5)
    fingers = (
        Finger([0.04, 0.0, 0.0], 0.0, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.04, 0.03], 0.008,
               [[-0.5, 0.5], [0.0, 1.6], [0.0, 1.6]], abduction=True, name="thumb"),
        Finger([-0.02, 0.03, 0.0], 0.0, [-s, s, 0.0], [0.0, 0.0, 1.0], [0.05, 0.04], 0.006,
               [[0.0, 1.6], [0.0, 1.6]], name="index"),
        Finger([-0.02, -0.03, 0.0], 0.0, [0.0, -s, s], [0.0, s, s], [0.05, 0.04], 0.006,
               [[0.0, 1.6], [0.0, 1.6]], name="tilted"),
    )
    hand = HandModel(fingers, np.array([f.base for f in fingers]))
    theta = np.array([0.3, 1.0, 0.7, 1.2, 0.4, 0.9, 0.5])
    xml = scene_xml(hand, Sphere(0.02), theta, Pose(np.array([0.0, 0.0, 0.3])),
                    ContactModel.for_speed(hand, 5.0))
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("cage").id)
    mujoco.mj_forward(model, data)
    for index, (finger, q) in enumerate(zip(fingers, hand.joint_angles(theta), strict=True)):
        expected = _rotated_finger(finger, q)
        for j in range(len(finger.link_lengths)):
            g = model.geom(f"finger{index + 1}_link{j + 1}").id
            centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
            half = model.geom_size[g][1]
            ends = sorted([centre - half * axis, centre + half * axis],
                          key=lambda p: float(np.linalg.norm(p - expected[j])))
            np.testing.assert_allclose(ends[0], expected[j], atol=1e-9)
            np.testing.assert_allclose(ends[1], expected[j + 1], atol=1e-9)
            assert model.geom_size[g][0] == pytest.approx(finger.radius)
    assert model.nu == 7 and np.allclose(data.qpos[:7], theta)


def _segment_gaps(point: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    d = ends - starts
    t = np.clip(np.einsum("kj,kj->k", point - starts, d) / np.einsum("kj,kj->k", d, d), 0.0, 1.0)
    return np.linalg.norm(point - (starts + t[:, None] * d), axis=1)


def test_optimiser_solution_meets_its_conditions_by_hand() -> None:
    """The program's answer, checked with distances written here: neighbouring
    fingers' joints within the sphere's diameter (less the margin), tips within
    its radius of their centroid, the sphere clear of every capsule and above
    the palm and below the tips."""
    from cageopt.nlp.fingers import GapProgram

    problem = load_problem(THUMB)
    hand, r = problem.hand, problem.object.radius
    solution = GapProgram(hand, r, 1e-5).solve(np.tile([1.4452, 0.1256, 0.5552], 3), 0.05)
    assert solution.converged and solution.margin > 0.0
    joints = hand.joint_positions(solution.theta)
    radii = np.array([f.radius for f in hand.digits])
    slack = 1e-7
    for i in range(3):
        k = (i + 1) % 3
        gaps = np.linalg.norm(joints[i, 1:] - joints[k, 1:], axis=1) - radii[i] - radii[k]
        assert gaps.max() <= 2.0 * (r - solution.margin) + slack
    tips = joints[:, -1]
    assert (np.linalg.norm(tips - tips.mean(axis=0), axis=1) - radii).max() \
        <= r - solution.margin + slack
    starts, ends, link_radii = hand.segments(solution.theta)
    assert (_segment_gaps(solution.centre, starts, ends) - link_radii).min() > r
    assert r < solution.centre[2] <= tips[:, 2].mean() + slack


def test_prover_sees_each_links_radius() -> None:
    """HandShape's sphere clearance against distances by hand, with the
    thumb's thicker capsules."""
    from cageopt.geometry import HandShape

    problem = load_problem(THUMB)
    theta = np.tile([1.3, 0.3, 0.5], 3)
    starts, ends, radii = problem.hand.segments(theta)
    assert len(set(radii.tolist())) == 2
    rng = np.random.default_rng(3)
    centres = rng.uniform([-0.05, -0.05, 0.01], [0.05, 0.05, 0.1], (200, 3))
    shape = HandShape.of(problem.hand, theta)
    ours = shape.sphere_clearance(centres, 0.01)
    links = np.array([(_segment_gaps(c, starts, ends) - radii).min() for c in centres]) - 0.01
    # Above the palm plane (z >= 0.01 > radius): the palm is farther than the links here
    # or the clearance is the palm's, never below the links'.
    assert np.all(ours <= links + 1e-12)
    near = links < centres[:, 2] - 0.01  # a link nearer than the palm's plane
    np.testing.assert_allclose(ours[near], links[near], atol=1e-12)
    assert near.sum() > 50


def test_render_draws_each_finger(tmp_path: Path, found: Any) -> None:
    pytest.importorskip("matplotlib")
    from cageopt.viz.scene import hand_parts, scene_from_problem

    problem, result = found
    parts = hand_parts(problem.hand, result.theta)
    capsules = [p for p in parts if p.name.startswith("finger")]
    assert len(capsules) == 9
    # The thumb's capsules are its own radius thick: their meshes span it.
    starts, ends, radii = problem.hand.segments(result.theta)
    for part, a, b, r in zip(capsules, starts, ends, radii, strict=True):
        axis = (b - a) / np.linalg.norm(b - a)
        offsets = part.mesh.vertices - a
        across = np.linalg.norm(offsets - np.outer(offsets @ axis, axis), axis=1)
        assert across.max() == pytest.approx(r, rel=1e-6)
    scene = scene_from_problem(problem, result.theta, result.object_pose)
    assert scene.caged and "CAGED (proven)" in scene.notes
