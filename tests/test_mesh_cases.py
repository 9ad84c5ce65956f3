"""The mesh cases with known answers (tests/mesh_cases.py), checked as far as
possible without a mesh prover: the caged ones by the cage of a ball they
contain (cageopt.certify), a MuJoCo shake and a sampled escape search of our
own; the escaping one by its escape path re-checked densely and a proof that
no straight translation gets it out."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from escape_checks import check_path, rrt_escape, translations_blocked
from mesh_cases import (
    FINGER_RADIUS,
    PLUS_HEIGHT,
    PLUS_SIDE,
    UPPER_BALL,
    Answer,
    MeshCase,
    cube_in_a_box,
    dumbbell_through_the_roof,
    l_block_that_must_turn,
    plus_through_the_windows,
)
from own_geometry import OwnHand
from scipy.spatial.transform import Rotation

from cageopt.certificate import certify
from cageopt.collision import MeshClearance, MeshSurface
from cageopt.geometry.hand_shape import HandShape
from cageopt.mesh.composite import certify_composite
from cageopt.mesh.inner_spheres import inner_spheres, surface_distances
from cageopt.problem import problem_from_dict


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("mesh_cases")


@pytest.fixture(autouse=True)
def own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CAGEOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("CAGEOPT_NO_CACHE", raising=False)


def clearance_of(case: MeshCase, theta: np.ndarray | None = None) -> MeshClearance:
    mesh = case.mesh
    return MeshClearance(case.problem.hand, case.theta if theta is None else theta,
                         np.asarray(mesh.vertices), np.asarray(mesh.faces), np.zeros(3))


def start_clearance(case: MeshCase) -> float:
    pose = case.pose
    return float(clearance_of(case).lower(pose.position[None], pose.quaternion[None])[0])


def certify_the_ball(case: MeshCase) -> float:
    """Certify the case's ball, at its exact inscribed radius; return that radius."""
    assert case.caged_ball is not None
    centre = case.caged_ball.centre
    radius = float(surface_distances(case.mesh, centre[None])[0]) - 1e-9
    assert 0.99 * case.caged_ball.radius < radius <= case.caged_ball.radius
    hand = case.problem.hand
    world = case.pose.apply(centre[None])[0]
    ball = problem_from_dict({
        "hand": {"fingers": hand.fingers, "link_lengths": hand.link_lengths.tolist(),
                 "palm_circumradius": hand.palm_radius, "finger_radius": hand.finger_radius,
                 "joint_limits": hand.joint_limits.tolist()},
        "object": {"shape": "sphere", "radius": radius, "position": world.tolist()},
        "start": {"theta": [0.0] * hand.links}}, name=f"{case.name}:ball")
    certificate = certify(ball, case.theta)
    assert certificate.caged, certificate.failures
    assert certificate.margin > 0.01
    return radius


def search(case: MeshCase, theta: np.ndarray | None = None, iterations: int = 400,
           step: float = 0.003):
    """Our RRT from the case's start (``step`` [m] of point motion per extension,
    3 mm by default: the cages here leave millimetres)."""
    shape = HandShape.of(case.problem.hand, case.theta if theta is None else theta)
    centre, radius = shape.bounding_sphere()
    return rrt_escape(clearance_of(case, theta), case.pose.position, case.pose.quaternion,
                      centre, radius, iterations=iterations, step=step)


def test_the_cube_in_a_box_is_caged_by_the_ball_it_contains(folder: Path) -> None:
    case = cube_in_a_box(folder)
    assert case.answer is Answer.CAGED
    assert certify_the_ball(case) == pytest.approx(0.055, abs=1e-9)
    # The cube itself starts collision-free: our bound and fcl's surface distance.
    assert 0.004 < start_clearance(case) < 0.0045
    surface = MeshSurface(np.asarray(case.mesh.vertices), np.asarray(case.mesh.faces))
    joints = case.problem.hand.joint_positions(case.theta)
    assert surface.hand_clearance(case.problem.hand, joints, case.pose)[0] > 0.004
    # The composite certificate (its inscribed sphere is the same ball) agrees.
    assert certify_composite(case.problem, case.theta, case.pose).caged


def test_the_cube_stays_in_a_shake_and_our_search_finds_no_way_out(folder: Path) -> None:
    pytest.importorskip("mujoco")
    from cageopt.sim.shake import ShakeVerdict, shake

    case = cube_in_a_box(folder)
    assert shake(case.problem, case.theta, case.pose).verdict is ShakeVerdict.STAYED
    found = search(case)
    assert not found.escaped and found.nodes > 30
    # The same search gets the cube out of the hand opened to 0.3 θ̄.
    opened = search(case, 0.3 * case.theta)
    assert opened.escaped
    assert check_path(clearance_of(case, 0.3 * case.theta), opened.path[:, :3],
                      opened.path[:, 3:]).free


def test_the_l_block_escapes_by_turning(folder: Path) -> None:
    case = l_block_that_must_turn(folder)
    assert case.answer is Answer.ESCAPES and case.escape is not None
    assert start_clearance(case) > 0.005
    clearance = clearance_of(case)
    path = check_path(clearance, case.escape.positions, case.escape.quaternions)
    assert path.free and path.smallest > 0.01
    # It ends out of the hand's reach (then moving straight on is free).
    centre, radius = HandShape.of(case.problem.hand, case.theta).bounding_sphere()
    assert np.linalg.norm(case.escape.positions[-1] - centre) > radius + clearance.reach
    # Without the roll, the same slide (both ends free, far apart) is refused: the
    # flat L does not pass the window.
    flat = np.repeat(case.escape.quaternions[:1], 2, axis=0)
    straight = check_path(clearance, case.escape.positions[[0, -1]], flat)
    assert not straight.free and straight.smallest <= 0.0
    # The path turns the L by 90°.
    first, last = case.escape.quaternions[0], case.escape.quaternions[-1]
    assert 2.0 * math.degrees(math.acos(min(1.0, abs(float(first @ last))))) == pytest.approx(90.0)


def test_no_straight_translation_gets_the_l_block_out(folder: Path) -> None:
    case = l_block_that_must_turn(folder)
    spheres = inner_spheres(case.mesh, count=16)
    assert np.allclose(spheres.reference, 0.0, atol=0.01)  # near the frame's origin
    shape = HandShape.of(case.problem.hand, case.theta)
    centre, radius = shape.bounding_sphere()
    length = float(np.linalg.norm(case.pose.position - centre)) + radius + 0.1
    proof = translations_blocked(spheres, lambda x: shape.sphere_clearance(x, 0.0),
                                 case.pose.position, case.pose.quaternion, length, step=0.004)
    assert proof.proven, proof.unproven
    assert proof.cells >= 6 * 64
    # The same proof fails once the L stands in the window's plane: it slides out
    # (coarse cells only: the one about the window's normal stays unproven).
    assert case.escape is not None
    upright = translations_blocked(spheres, lambda x: shape.sphere_clearance(x, 0.0),
                                   case.escape.positions[30], case.escape.quaternions[30],
                                   length, level=2, finest=2, step=0.004)
    out = case.escape.positions[-1] - case.escape.positions[30]
    out /= np.linalg.norm(out)
    assert not upright.proven and np.max(upright.unproven @ out) > 0.95


def test_the_dumbbell_is_caged_though_its_largest_ball_is_not(folder: Path) -> None:
    case = dumbbell_through_the_roof(folder)
    assert case.answer is Answer.CAGED
    certify_the_ball(case)
    assert start_clearance(case) > 0.005
    composite = certify_composite(case.problem, case.theta, case.pose)
    assert not composite.caged
    fitted = composite.fitted.primitive
    assert fitted.size == pytest.approx(UPPER_BALL, rel=0.01)  # the upper ball
    # That ball alone slides straight up and away (exact sphere clearances, 1 mm
    # steps: consecutive clearances add up to more than the step).
    shape = HandShape.of(case.problem.hand, case.theta)
    heights = np.arange(0.0, 0.5, 0.001)
    centres = composite.primitive_pose.position + heights[:, None] * np.array([0.0, 0.0, 1.0])
    gaps = shape.sphere_clearance(centres, fitted.size)
    assert gaps.min() > 0.0 and np.all(gaps[1:] + gaps[:-1] > 0.001)


def test_the_dumbbell_stays_in_a_shake_and_our_search_finds_no_way_out(folder: Path) -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("coacd")
    from cageopt.sim.shake import ShakeVerdict, shake

    case = dumbbell_through_the_roof(folder)
    assert shake(case.problem, case.theta, case.pose).verdict is ShakeVerdict.STAYED
    found = search(case)
    assert not found.escaped and found.nodes > 50


def own_hand(case: MeshCase, theta: np.ndarray | None = None) -> OwnHand:
    """The case's hand in the tests' own geometry (tests/own_geometry.py)."""
    hand = case.problem.hand
    return OwnHand(hand.fingers, float(hand.palm_radius), [float(v) for v in hand.link_lengths],
                   float(hand.finger_radius),
                   [float(v) for v in (case.theta if theta is None else theta)])


def test_no_ball_inside_the_plus_is_caged(folder: Path) -> None:
    case = plus_through_the_windows(folder)
    # Every ball inside lies in the plus's slab: radius at most half its height,
    # which is less than half the window between two posts' surfaces.
    vertices = np.asarray(case.mesh.vertices)
    height = float(np.ptp(vertices[:, 2]))
    assert height == pytest.approx(PLUS_HEIGHT)
    window = PLUS_SIDE - 2.0 * FINGER_RADIUS
    assert 0.5 * height < 0.5 * window - 0.005
    # The largest one sits at the crossing, with exactly that radius.
    assert float(surface_distances(case.mesh, np.zeros((1, 3)))[0]) == pytest.approx(
        0.5 * height, abs=1e-9)
    assert inner_spheres(case.mesh).radii.max() <= 0.5 * height
    # From the crossing, a ball of that radius slides straight out along an arm
    # through its window (our own distances, 1 mm steps: consecutive clearances
    # add up to more than the step) to beyond the hand's reach.
    hand = own_hand(case)
    arm = case.pose.rotation @ np.array([1.0, 0.0, 0.0])
    steps = np.arange(0.0, 0.4, 0.001)
    centres = case.pose.position + steps[:, None] * arm
    gaps = hand.sphere_clearance(centres, 0.5 * height)
    assert gaps.min() > 0.0 and np.all(gaps[1:] + gaps[:-1] > 0.001)
    assert np.linalg.norm(centres[-1]) > hand.reach + 0.5 * height
    # A ball a little wider than the window does not pass (the slide's test can fail).
    assert own_hand(case).sphere_clearance(centres, 0.5 * window + 0.001).min() < 0.0


def test_the_plus_neither_slides_nor_turns_and_our_search_finds_no_way_out(
        folder: Path) -> None:
    case = plus_through_the_windows(folder)
    assert case.answer is Answer.CAGED
    # 2 mm of play (less the mesh bound's margin) to the posts, the palm and the roof.
    assert 0.0015 < start_clearance(case) <= 0.002
    spheres = inner_spheres(case.mesh, count=16)
    reference = case.pose.apply(np.array(spheres.reference)[None])[0]
    hand = own_hand(case)
    length = float(np.linalg.norm(reference)) + hand.reach + 0.1
    proof = translations_blocked(spheres, hand.solid_distance, reference,
                                 case.pose.quaternion, length, step=0.004)
    assert proof.proven, proof.unproven
    # Every turn by 12° about its centre, about any of 300 axes, puts one of its
    # inner balls into a hand body (our own distances): it cannot spin.
    axes = np.random.default_rng(3).normal(size=(300, 3))
    turns = Rotation.from_rotvec(math.radians(12.0) * axes / np.linalg.norm(axes, axis=1)[:, None])
    start = Rotation.from_quat(case.pose.quaternion, scalar_first=True)
    centres = np.stack([(turn * start).apply(np.array(spheres.centres)) for turn in turns])
    depth = (hand.solid_distance((centres + case.pose.position).reshape(-1, 3))
             .reshape(len(axes), -1) - spheres.radii)
    assert np.all(depth.min(axis=1) < 0.0)
    # Our sampled search (half-millimetre extensions: 2 mm of play) finds no way out.
    found = search(case, iterations=1500, step=0.0005)
    assert not found.escaped and found.nodes > 30
    # With the top links straight up the roof is open: the plus lifts straight out,
    # free all the way, and the translation proof sees that way.
    opened = np.array([math.pi / 2.0, 0.0])
    up = own_hand(case, opened)
    lifted = translations_blocked(spheres, up.solid_distance, reference,
                                  case.pose.quaternion, length, level=2, finest=2, step=0.004)
    assert not lifted.proven and np.max(lifted.unproven[:, 2]) > 0.9
    lift = case.pose.position + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, length]])
    assert check_path(clearance_of(case, opened), lift,
                      np.repeat(case.pose.quaternion[None], 2, axis=0)).free
