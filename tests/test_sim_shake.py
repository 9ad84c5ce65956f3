"""The shake test: the optimiser's cages stay, the documented enclosure
counterexample and opened hands let the object out (with a proof)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cageopt.errors import ProblemError
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import Hand
from cageopt.objects import Pose, Sphere
from cageopt.problem import load_problem, problem_from_dict
from cageopt.synthesis import synthesize

pytest.importorskip("mujoco")

from cageopt.proofs import recheck_poses
from cageopt.sim.scene import escape_radius
from cageopt.sim.shake import ShakeSettings, ShakeVerdict, directions, shake

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
_CAGES: dict[str, tuple] = {}


def optimiser_cage(shape: str) -> tuple:
    """(problem, θ̄, pose) of the optimiser's certified cage for the paper's problem."""
    if shape not in _CAGES:
        problem = load_problem(PROBLEMS / f"paper_{shape}.toml")
        result = synthesize(problem, starts=2)
        assert result.caged
        _CAGES[shape] = (problem, result.theta, result.object_pose)
    return _CAGES[shape]


def enclosure_counterexample():
    """docs/reference.md, "Enclosure": every inequality holds, yet the sphere escapes."""
    problem = problem_from_dict({
        "hand": {"fingers": 4, "link_lengths": [0.1, 0.1, 0.1], "palm_side": 0.1412,
                 "finger_radius": 0.01, "joint_limits": [[0.0, math.pi]] * 3},
        "object": {"shape": "sphere", "radius": 0.1, "position": [0.0, 0.0, 0.15]},
        "start": {"theta": [0.0, 0.0, 0.0]}}, name="enclosure")
    return problem, np.array([2.928, 0.361, 2.29]), Pose(np.array([0.0, 0.0, 0.15]))


@pytest.mark.parametrize("shape", ["sphere", "ring"])
def test_the_optimisers_paper_cages_stay(shape: str) -> None:
    problem, theta, pose = optimiser_cage(shape)
    report = shake(problem, theta, pose)
    assert report.verdict is ShakeVerdict.STAYED
    assert report.escaped_tests == () and not report.escape_proven
    assert report.tests == 26
    # Soft contacts give way, but by far less than a finger radius.
    assert 0.0 < report.max_penetration < 0.25 * problem.hand.finger_radius
    # The recorded worst test stayed inside the escape ball.
    distance = np.linalg.norm(report.worst_path[:, :3], axis=1)
    assert distance.max() < escape_radius(problem.hand, problem.object)


def test_the_enclosure_counterexample_escapes_with_a_proof() -> None:
    problem, theta, pose = enclosure_counterexample()
    report = shake(problem, theta, pose)
    assert report.verdict is ShakeVerdict.ESCAPED
    assert report.escape_proven and report.proof_test in report.escaped_tests
    assert report.proof_clearance is not None and report.proof_clearance > 0.0
    assert len(report.escape_directions) == len(report.escaped_tests)
    # The recorded escape ends outside the ball of the hand's reach plus the radius:
    # R_p + 3 l + r_f + r = 0.1412/√2 + 0.3 + 0.01 + 0.1.
    reach = 0.1412 / math.sqrt(2.0) + 0.3 + 0.01 + 0.1
    assert np.linalg.norm(report.worst_path[-1, :3]) > reach
    assert np.allclose(report.worst_path[0, :3], pose.position)


def test_a_hand_opened_far_from_the_cage_lets_the_sphere_out() -> None:
    problem, theta, pose = optimiser_cage("sphere")
    report = shake(problem, 0.3 * theta, pose)
    assert report.verdict is ShakeVerdict.ESCAPED
    assert len(report.escaped_tests) >= 13 and report.escape_proven


def test_a_hand_opened_far_from_the_ring_cage_lets_the_ring_out() -> None:
    problem, theta, pose = optimiser_cage("ring")
    report = shake(problem, 0.2 * theta, pose)
    assert report.verdict is ShakeVerdict.ESCAPED


def test_same_seed_same_shake_other_seed_other_kicks() -> None:
    problem, theta, pose = enclosure_counterexample()
    a = shake(problem, theta, pose, ShakeSettings(seed=3))
    b = shake(problem, theta, pose, ShakeSettings(seed=3))
    c = shake(problem, theta, pose, ShakeSettings(seed=4))
    assert np.array_equal(a.worst_path, b.worst_path)
    assert a.escaped_tests == b.escaped_tests
    assert not np.array_equal(a.worst_path, c.worst_path)


def test_json_fields() -> None:
    problem, theta, pose = enclosure_counterexample()
    payload = shake(problem, theta, pose, ShakeSettings(tests=30)).to_json()
    for key in ("verdict", "tests", "escaped_tests", "escape_proven", "escape_directions",
                "max_penetration", "time_s", "sim_seconds_per_wall_second", "timestep",
                "solref"):
        assert key in payload
    assert payload["verdict"] == "escaped" and payload["tests"] == 30
    assert payload["escaped_tests"] == len(payload["escape_directions"])
    assert payload["sim_seconds_per_wall_second"] > 0.0


def test_26_cube_directions_then_random_ones() -> None:
    pushes = directions(30, np.random.default_rng(0))
    assert pushes.shape == (30, 3)
    assert np.allclose(np.linalg.norm(pushes, axis=1), 1.0)
    # Faces, edges and corners of a cube: 6 + 12 + 8, all distinct.
    cube = pushes[:26] * np.sqrt((np.abs(pushes[:26]) > 1e-9).sum(axis=1))[:, None]
    signs = (-1, 0, 1)
    assert sorted(map(tuple, np.round(cube).astype(int))) == sorted(
        (x, y, z) for x in signs for y in signs for z in signs if (x, y, z) != (0, 0, 0))


@pytest.mark.parametrize("field, value", [("tests", 25), ("acceleration", 0.0), ("kicks", -1),
                                          ("seed", -2), ("threads", 0), ("tests", True)])
def test_bad_settings_name_the_field(field: str, value: object) -> None:
    with pytest.raises(ProblemError, match=field):
        ShakeSettings(**{field: value})


def test_a_start_in_collision_is_refused() -> None:
    problem, theta, _ = optimiser_cage("sphere")
    with pytest.raises(ProblemError, match="object_pose"):
        shake(problem, theta, Pose(np.array([0.0, 0.0, 0.05])))


def test_recheck_of_a_recorded_path_proves_only_free_paths() -> None:
    # A flat open hand (θ̄ = 0, everything in the plane z = 0 within radius 0.4):
    # a sphere of 0.05 rising straight up from z = 0.1 keeps a clearance of
    # 0.1 − 0.05 − 0.01 (the finger capsules' radius) = 0.04 at its lowest.
    hand = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, 1.6]] * 3))
    shape = HandShape.of(hand, np.zeros(3))
    sphere = Sphere(0.05)
    x = hand.palm_radius + 0.15  # above finger 1's middle link
    up = np.stack([np.full(20, x), np.zeros(20), np.linspace(0.1, 1.0, 20)], axis=1)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (20, 1))
    assert recheck_poses(shape, sphere, up, q, 1e-4)[0] == pytest.approx(0.04, abs=1e-9)
    # The same sphere driven straight down through that link is refused: both
    # poses are free (0.2 from the link's axis: 0.14 of clearance), the motion
    # between them is not.
    down = np.array([[x, 0.0, 0.2], [x, 0.0, -0.2]])
    for end, away in zip(down, (0.01, -0.01), strict=True):  # a short move away from the link
        short = np.array([end, end + np.array([0.0, 0.0, away])])
        assert recheck_poses(shape, sphere, short, q[:2], 1e-4)[0] == pytest.approx(0.14)
    assert recheck_poses(shape, sphere, down, q[:2], 1e-4)[0] == -math.inf
