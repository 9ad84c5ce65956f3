"""The escape paths' re-check (``recheck_poses``, the proof behind every escape
the provers and the shake report): a path is accepted only when every pose
of it, between the given ones too, is collision-free.

The paths here have free poses and segments that are not: a sphere, a disk
and a torus driven straight through a link, a disk turned through one, and
random two-pose paths across links. What is true is decided with the tests'
own geometry (tests/own_geometry.py) and scipy's Slerp for the motion between
two poses: never with cageopt's distances.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reach
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from internals import HandShape, recheck_poses, slerp
from own_geometry import Body, OwnHand, clearance_upper
from scipy.spatial.transform import Rotation, Slerp

from cageopt.hand import Hand
from cageopt.objects import Disk, Sphere, Torus

FLAT = [0.0, 0.0, 0.0]
BENT = [0.4, 0.3, 0.2]
FINGER = 0.01


def hand_at(theta: list[float]) -> tuple[HandShape, OwnHand]:
    """Four fingers of three 0.1 m links on a palm of circumradius 0.1 m, r_f = 1 cm:
    as the re-check sees it, and as the tests' own geometry rebuilds it."""
    hand = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1, FINGER, np.array([[0.0, 1.6]] * 3))
    return HandShape.of(hand, np.array(theta)), OwnHand(4, 0.1, [0.1] * 3, FINGER, theta)


def quaternion(axis_angle: np.ndarray) -> np.ndarray:
    return Rotation.from_rotvec(axis_angle).as_quat(scalar_first=True)


def recheck(theta: list[float], obj: object, positions: list, quaternions: list) -> float:
    shape, _ = hand_at(theta)
    value, _ = recheck_poses(shape, obj, np.array(positions, float),
                             np.array(quaternions, float), 1e-5)
    return value


def path_collides(hand: OwnHand, body: Body, positions: np.ndarray, quaternions: np.ndarray,
                  samples: int = 100) -> bool:
    """Whether some pose of the path (positions linear, orientations by scipy's
    Slerp) surely meets the hand, from dense samples."""
    for k in range(len(positions) - 1):
        s = np.linspace(0.0, 1.0, samples)
        turn = Slerp([0.0, 1.0], Rotation.from_quat(quaternions[k:k + 2], scalar_first=True))(s)
        centres = positions[k] + s[:, None] * (positions[k + 1] - positions[k])
        if np.any(clearance_upper(hand, body, centres, turn.as_matrix()[:, :, 2]) <= 0.0):
            return True
    return False


IDENTITY = [1.0, 0.0, 0.0, 0.0]


# --- by hand: free poses, a segment through a link -----------------------------------------

def test_a_two_pose_sphere_path_through_a_link_is_refused() -> None:
    """Flat hand: finger 0's middle link lies on the x axis from x = 0.2 to 0.3. A
    sphere of 0.05 m at (0.25, ±0.2, 0) clears it by 0.2 − 0.05 − 0.01 = 0.14 m at
    both poses (the other bodies are farther), but the straight move between them
    passes through the link: refused. Beside it, rising from (0.25, 0, 0.2) to
    (0.25, 0, 0.6), the smallest clearance is 0.2 − 0.06 = 0.14 m, at the start."""
    sphere = Sphere(0.05)
    _, own = hand_at(FLAT)
    ends = np.array([[0.25, -0.2, 0.0], [0.25, 0.2, 0.0]])
    assert np.all(own.sphere_clearance(ends, 0.05) == pytest.approx(0.14, abs=1e-12))
    assert recheck(FLAT, sphere, ends, [IDENTITY] * 2) == -math.inf
    rising = [[0.25, 0.0, 0.2], [0.25, 0.0, 0.6]]
    assert recheck(FLAT, sphere, rising, [IDENTITY] * 2) == pytest.approx(0.14, abs=1e-9)


def test_the_recheck_bisects_only_where_it_must_and_checks_both_halves() -> None:
    """The rising sphere is proven from its two poses alone (two bounds); through
    the link, the midpoint's bound (the third) is in the link. From
    (0.25, −0.6, 0) to (0.25, 0.2, 0) the first half is free (0.54 + 0.14 m of
    clearance for 0.4 m of motion), the second crosses the link: refused."""
    shape, _ = hand_at(FLAT)
    sphere = Sphere(0.05)
    identity = np.array([IDENTITY] * 2)
    rising = np.array([[0.25, 0.0, 0.2], [0.25, 0.0, 0.6]])
    assert recheck_poses(shape, sphere, rising, identity, 1e-5) == (pytest.approx(0.14), 2)
    # Kept at an orientation whose dot product with itself rounds above 1: no turn.
    turned = quaternion(np.array([0.14849498327759197, 0.3, -0.2]))
    assert float(np.abs(turned[None] @ turned)[0]) > 1.0
    assert recheck_poses(shape, sphere, rising, np.array([turned, turned]), 1e-5) == (
        pytest.approx(0.14), 2)
    through = np.array([[0.25, -0.2, 0.0], [0.25, 0.2, 0.0]])
    assert recheck_poses(shape, sphere, through, identity, 1e-5) == (-math.inf, 3)
    late = np.array([[0.25, -0.6, 0.0], [0.25, 0.2, 0.0]])
    assert recheck_poses(shape, sphere, late, identity, 1e-5)[0] == -math.inf
    # Three poses, the second segment through the link.
    three = np.array([[0.25, 0.0, 0.6], [0.25, -0.2, 0.0], [0.25, 0.2, 0.0]])
    assert recheck_poses(shape, sphere, three, np.array([IDENTITY] * 3), 1e-5)[0] == -math.inf


def test_a_path_that_starts_or_ends_in_a_body_is_refused_and_quaternions_are_normalised(
        ) -> None:
    """From inside the link (its axis) out to 0.2 m: refused. Quaternions of any
    length name their rotation: twice the identity is the identity. Positions and
    quaternions must pair up."""
    shape, _ = hand_at(FLAT)
    sphere = Sphere(0.05)
    identity = np.array([IDENTITY] * 2)
    out = np.array([[0.25, 0.0, 0.0], [0.25, 0.0, 0.2]])
    assert recheck_poses(shape, sphere, out, identity, 1e-5)[0] == -math.inf
    assert recheck_poses(shape, sphere, out[::-1], identity, 1e-5)[0] == -math.inf
    rising = np.array([[0.25, 0.0, 0.2], [0.25, 0.0, 0.6]])
    turned = np.array([quaternion(np.array([0.0, 0.0, 0.1]))] * 2)
    assert recheck_poses(shape, Disk(0.05), rising, 2.0 * turned, 1e-5) == pytest.approx(
        recheck_poses(shape, Disk(0.05), rising, turned, 1e-5))
    with pytest.raises(ValueError):
        recheck_poses(shape, sphere, rising, identity[:1], 1e-5)


def test_a_path_grazing_a_link_is_refused_at_the_depth_limit() -> None:
    """A sphere (r = 0.05) passing over the link from (0.25, −0.2, 0.06) to
    (0.25, 0.3, 0.06) touches it at y = 0 (0.06 = r + r_f from its axis), a point
    no halving lands on: the pieces about it are never proven, the bisection
    stops at its depth limit and refuses the path."""
    shape, _ = hand_at(FLAT)
    grazing = np.array([[0.25, -0.2, 0.06], [0.25, 0.3, 0.06]])
    value, count = recheck_poses(shape, Sphere(0.05), grazing, np.array([IDENTITY] * 2), 1e-5)
    assert value == -math.inf
    assert 24 < count < 5000  # it halved down to the limit, near the contact only


def test_the_motion_bound_uses_the_given_radius_and_the_rotation_angle() -> None:
    """A sphere turned in place by 0.5 rad, 0.14 m from the hand: with ρ = 1 m
    (a caller's larger object) its points may move 0.5 m > 0.28 m: one halving
    (two pieces of 0.25 m) proves it, three bounds; with the sphere's own ρ
    (0.025 m of motion) the two ends suffice."""
    shape, _ = hand_at(FLAT)
    centre = [[0.25, 0.0, 0.2]] * 2
    turn = np.array([IDENTITY, quaternion(np.array([0.5, 0.0, 0.0]))])
    assert recheck_poses(shape, Sphere(0.05), np.array(centre), turn, 1e-5, rho=1.0) == (
        pytest.approx(0.14), 3)
    assert recheck_poses(shape, Sphere(0.05), np.array(centre), turn, 1e-5) == (
        pytest.approx(0.14), 2)


def test_the_motion_between_two_poses_is_the_shortest_arc() -> None:
    """The re-check's orientations between two poses are scipy's Slerp (as
    rotations), whatever the signs of the quaternions and however close they are."""
    rng = np.random.default_rng(7)
    for k in range(40):
        qa = Rotation.random(random_state=rng).as_quat(scalar_first=True)
        step = [1.0, 1e-3, 1e-7][k % 3] * rng.normal(size=3)
        qb = (Rotation.from_quat(qa, scalar_first=True) * Rotation.from_rotvec(step)).as_quat(
            scalar_first=True) * (1.0 if k % 2 else -1.0)
        truth = Slerp([0.0, 1.0], Rotation.from_quat([qa, qb], scalar_first=True))
        for s in (0.0, 0.25, 0.5, 0.75, 1.0):
            mine = Rotation.from_quat(slerp(qa, qb, s), scalar_first=True)
            assert (mine.inv() * truth([s])[0]).magnitude() < 1e-9


def test_a_clearance_of_the_callers_is_used() -> None:
    """``clearance=`` replaces the bounds (objects the re-check does not know): here
    the sphere's exact clearance from the tests' own geometry gives the same
    answers as the re-check's own."""
    shape, own = hand_at(FLAT)
    asked: set[float] = set()

    def exact(pose: object, tolerance: float) -> float:
        asked.add(tolerance)
        return float(own.sphere_clearance(np.asarray(pose.position)[None], 0.05)[0])

    rising = np.array([[0.25, 0.0, 0.2], [0.25, 0.0, 0.6]])
    through = np.array([[0.25, -0.2, 0.0], [0.25, 0.2, 0.0]])
    identity = np.array([IDENTITY] * 2)
    value, count = recheck_poses(shape, Sphere(0.05), rising, identity, 1e-5, clearance=exact,
                                 rho=0.05)
    assert (value, count) == (pytest.approx(0.14), 2)
    assert recheck_poses(shape, Sphere(0.05), through, identity, 1e-5, clearance=exact,
                         rho=0.05)[0] == -math.inf
    assert asked == {1e-5}  # asked at the caller's tolerance


def test_a_disk_rising_from_near_contact_is_proven_with_a_tight_bound() -> None:
    """A flat disk (r = 0.05) 50 µm over the palm's centre, lifted to 0.1 m: its
    clearance is 50 µm at the start (the fingers begin 0.05 m away), below twice
    the tolerance of 100 µm, where the re-check tightens its bound."""
    ends = [[0.0, 0.0, 5e-5], [0.0, 0.0, 0.1]]
    shape, _ = hand_at(FLAT)
    value, _ = recheck_poses(shape, Disk(0.05), np.array(ends), np.array([IDENTITY] * 2), 1e-4)
    assert value == pytest.approx(5e-5, abs=2e-6)


def test_a_disk_and_a_torus_driven_down_through_a_link_are_refused() -> None:
    """Flat disk (r = 0.05) and flat torus (core 0.05, tube 0.01) centred over the
    link at x = 0.25, from z = 0.1 down to z = −0.1: 0.09 m (disk) and 0.08 m
    (torus) of clearance at both ends, the link crossed in between."""
    ends = [[0.25, 0.0, 0.1], [0.25, 0.0, -0.1]]
    assert recheck(FLAT, Disk(0.05), ends, [IDENTITY] * 2) == -math.inf
    torus = Torus(0.12, 0.08)  # core radius 0.05, tube diameter 0.02
    assert recheck(FLAT, torus, ends, [IDENTITY] * 2) == -math.inf
    # Lifted instead, both keep the clearance of their lower pose.
    up = [[0.25, 0.0, 0.1], [0.25, 0.0, 0.3]]
    assert recheck(FLAT, Disk(0.05), up, [IDENTITY] * 2) == pytest.approx(0.09, abs=2e-5)
    assert recheck(FLAT, torus, up, [IDENTITY] * 2) == pytest.approx(0.08, abs=2e-5)


def test_a_disk_turned_through_a_link_is_refused() -> None:
    """A disk (r = 0.05) centred 0.04 m above the link, turned about x from 60° to
    120° of tilt: its plane passes 0.04 |cos φ| from the link's axis, 0.01 m of
    clearance at both ends, none at 90°. Turned from −30° to 30° instead it keeps
    0.04 cos 30° − 0.01 at both ends and more in between."""
    centre = [0.25, 0.0, 0.04]
    tilt = [quaternion(np.array([math.radians(a), 0.0, 0.0])) for a in (60.0, 120.0)]
    assert recheck(FLAT, Disk(0.05), [centre, centre], tilt) == -math.inf
    level = [quaternion(np.array([math.radians(a), 0.0, 0.0])) for a in (-30.0, 30.0)]
    expected = 0.04 * math.cos(math.radians(30.0)) - 0.01
    assert recheck(FLAT, Disk(0.05), [centre, centre], level) == pytest.approx(expected,
                                                                                 abs=2e-5)
    # The end's rotation written as −q: still the 60° turn through the level disk.
    flipped = [level[0], -level[1]]
    assert recheck(FLAT, Disk(0.05), [centre, centre], flipped) == pytest.approx(expected,
                                                                                   abs=2e-5)


# --- random two-pose paths across links ----------------------------------------------------

BODIES = {"sphere": (Sphere(0.03), Body("sphere", 0.03)),
          "disk": (Disk(0.04), Body("disk", 0.04)),
          "torus": (Torus(0.1, 0.06), Body("torus", 0.04, 0.01))}


@st.composite
def crossings(draw: st.DrawFn) -> tuple[str, np.ndarray, np.ndarray]:
    """A two-pose path across a link of the bent hand: the ends 1 to 4 (object
    radius + finger radius) before and after the point nearest a point of the
    link's axis, the line passing that point at up to twice that distance, and
    the orientation turned by up to 0.6 rad."""
    kind = draw(st.sampled_from(sorted(BODIES)))
    _, own = hand_at(BENT)
    a, b = own.segments[draw(st.integers(0, len(own.segments) - 1))]
    point = a + draw(st.floats(0.1, 0.9)) * (b - a)
    direction = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(3)])
    assume(np.linalg.norm(direction) > 0.1)
    direction /= np.linalg.norm(direction)
    reach = BODIES[kind][1].rho + FINGER
    near, far = (draw(st.floats(1.0, 4.0)) * reach for _ in range(2))
    # Passing the axis at a distance of up to 2 (radius + finger radius): often beside it.
    side = np.cross(direction, b - a)
    assume(np.linalg.norm(side) > 1e-3)
    miss = draw(st.floats(0.0, 2.0)) * reach * side / np.linalg.norm(side)
    positions = np.array([point + miss - near * direction, point + miss + far * direction])
    start = np.array([draw(st.floats(-math.pi, math.pi)) for _ in range(3)])
    turn = np.array([draw(st.floats(-0.35, 0.35)) for _ in range(3)])
    # q and −q are one rotation: half the paths give the end with the other sign.
    sign = draw(st.sampled_from([1.0, -1.0]))
    quaternions = np.array([quaternion(start), sign * quaternion(start + turn)])
    return kind, positions, quaternions


def test_random_paths_across_links_are_accepted_only_when_free() -> None:
    """Wherever the tests' own dense samples find a pose of the path in a body,
    the re-check refuses it; what it accepts it reports with a clearance no larger
    than the true one at its ends; the sign of a quaternion changes nothing. Both
    branches are reached by at least a quarter of the paths whose ends are free."""
    reached = reach.counter("test_path_recheck: random paths across links")

    @settings(max_examples=30, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
    @given(crossings())
    def check(case: tuple[str, np.ndarray, np.ndarray]) -> None:
        kind, positions, quaternions = case
        obj, body = BODIES[kind]
        shape, own = hand_at(BENT)
        axes = Rotation.from_quat(quaternions, scalar_first=True).as_matrix()[:, :, 2]
        ends = body.clearance(own, positions, axes)
        assume(bool(np.all(ends > 0.0)))  # both poses free, by our own bound
        value, _ = recheck_poses(shape, obj, positions, quaternions, 1e-4)
        # The same rotations written with the other sign: the same path, the same answer.
        other, _ = recheck_poses(shape, obj, positions, quaternions * [[1.0], [-1.0]], 1e-4)
        assert other == pytest.approx(value, abs=1e-12)
        reached["cases"] += 1
        if path_collides(own, body, positions, quaternions):
            reached["through a link"] += 1
            assert value == -math.inf
        elif value > 0.0:
            reached["accepted"] += 1
            assert value <= float(clearance_upper(own, body, positions, axes).min()) + 1e-12

    check()
    reach.require(reached, "through a link", "accepted")
