"""The ring's linking number with the hand loop (cageopt.proofs.linking), on a
hand whose loop is a rectangle: every expected number is worked out here.

The two-fingered hand with three 0.1 m links at θ̄ = (π/2, 0, π/2) on a palm
segment of 0.2 m: finger 1 rises from (0.1, 0, 0) to (0.1, 0, 0.2) and turns
in to (0, 0, 0.2), finger 2 mirrors it. The loop lies in y = 0; in the plane's
coordinates (s, z) = (x, z) it is the rectangle [−0.1, 0.1] × [0, 0.2], run
counter-clockwise (up the right side first). m = u₁ × e_z = (0, −1, 0).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
import pytest
from internals import hand_loop_2d, prove_linking, ring_linking_number, winding_2d

from cageopt.errors import UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Pose, SweptCircleRing, Torus
from cageopt.problem import Problem
from cageopt.proofs import Method, Verdict

THETA = np.array([0.5 * math.pi, 0.0, 0.5 * math.pi])
HAND = Hand(2, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, math.pi]] * 3))
#: The loop's vertices in (s, z): finger 1 base to tip, finger 2 tip to base.
LOOP = [(0.1, 0.0), (0.1, 0.1), (0.1, 0.2), (0.0, 0.2),
        (0.0, 0.2), (-0.1, 0.2), (-0.1, 0.1), (-0.1, 0.0)]
RECTANGLE = np.array([(0.1, 0.0), (0.1, 0.2), (-0.1, 0.2), (-0.1, 0.0)])
#: A quarter turn about x: the ring's local z (its axis) onto −y.
UPRIGHT = np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0])
FLIPPED = np.array([0.0, 1.0, 0.0, 0.0])  # half a turn about x: the axis onto −z


@dataclass(frozen=True)
class PolygonRing(SweptCircleRing):
    """A ring whose core is the closed polygon ``corners`` (object frame) [m]."""

    corners: tuple[tuple[float, float, float], ...]

    @property
    def tube_diameter(self) -> float:
        return 0.01

    def core_polyline(self, segments: int) -> tuple[np.ndarray, float]:
        return np.array(self.corners, dtype=float), 0.0

    def to_json(self) -> dict[str, object]:
        return {"shape": self.shape}


def test_the_hand_loop_is_the_rectangle() -> None:
    polygon, basis = hand_loop_2d(HAND, THETA)
    np.testing.assert_allclose(polygon, LOOP, atol=1e-12)
    np.testing.assert_allclose(basis, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-15)
    with pytest.raises(ValueError, match="two-fingered"):
        hand_loop_2d(Hand(3, np.array([0.1]), 0.1, 0.01, np.array([[0.0, 3.0]])), [1.0])


@pytest.mark.parametrize(("point", "expected"), [
    ((0.0, 0.1), 1), ((0.05, 0.19), 1), ((0.3, 0.1), 0), ((0.0, -0.05), 0), ((0.0, 0.25), 0),
    ((0.1 - 2e-9, 0.05), 1), ((0.1 + 2e-9, 0.05), 0), ((0.0, 2e-9), 1), ((0.0, -2e-9), 0),
    ((0.1, 0.05), None), ((0.1 - 5e-10, 0.05), None), ((0.1, 0.2), None), ((0.0, 0.0), None),
    ((-0.1, 0.2 + 5e-10), None),
    # On the sides' lines but beyond their ends: off the loop.
    ((0.1, -0.05), 0), ((0.1, 0.25), 0), ((0.15, 0.2), 0), ((-0.2, 0.0), 0),
])
def test_winding_numbers_about_the_rectangle(point: tuple[float, float],
                                             expected: int | None) -> None:
    """+1 inside, 0 outside, None on the loop or within 1e-9 m of it; −1 for the
    loop run backwards."""
    p = np.array(point)
    assert winding_2d(p, RECTANGLE) == expected
    assert winding_2d(p, RECTANGLE[::-1]) == (None if expected is None else -expected)
    # The loop's own vertices, some doubled, give the same numbers.
    assert winding_2d(p, np.array(LOOP)) == expected


def test_a_point_level_with_a_vertex_is_counted_once() -> None:
    """The point (0, 0.1) is level with the vertices (±0.1, 0.1) that split the
    sides: the half-open rule counts each side once, +1."""
    assert winding_2d(np.array([0.0, 0.1]), np.array(LOOP)) == 1
    assert winding_2d(np.array([-0.2, 0.1]), np.array(LOOP)) == 0


def test_a_ring_around_a_finger_is_linked_once_with_the_sign_of_its_turn() -> None:
    """A horizontal core of radius 0.05 around finger 1 at (0.1, 0, 0.1) meets
    y = 0 at x = 0.05 (inside the rectangle, w = 1) and x = 0.15 (outside). At
    x = 0.05 the counter-clockwise core runs along −y, i.e. along m: +1.
    Turned over (axis −z) it runs along +y: −1. Raised above the loop, 0."""
    ring = Torus(0.12, 0.08)  # core radius 0.05
    assert ring_linking_number(HAND, THETA, ring, Pose(np.array([0.1, 0.0, 0.1]))) == 1
    assert ring_linking_number(HAND, THETA, ring,
                               Pose(np.array([0.1, 0.0, 0.1]), FLIPPED)) == -1
    assert ring_linking_number(HAND, THETA, ring, Pose(np.array([0.1, 0.0, 0.3]))) == 0
    # Upright in the loop's plane (axis −y): no crossing at all.
    assert ring_linking_number(HAND, THETA, ring,
                               Pose(np.array([0.0, 0.0, 0.1]), UPRIGHT)) == 0
    # Turned about its axis the core is the same circle: the same number at any
    # starting point of its parametrisation.
    for turn in np.radians([30.0, 90.0, 135.0, 200.0, 290.0]):
        about_z = np.array([math.cos(turn / 2), 0.0, 0.0, math.sin(turn / 2)])
        assert ring_linking_number(HAND, THETA, ring, Pose(np.array([0.1, 0.0, 0.1]),
                                                           about_z)) == 1
    # The core through a point of the loop: undefined.
    assert ring_linking_number(HAND, THETA, ring, Pose(np.array([0.05, 0.0, 0.2]))) is None


def test_a_core_tangent_to_the_loops_plane_does_not_count() -> None:
    """Centred at (0.05, 0.05, 0.1), the horizontal core of radius 0.05 touches
    y = 0 at one point inside the rectangle: a tangency, no crossing."""
    ring = Torus(0.12, 0.08)
    assert ring_linking_number(HAND, THETA, ring, Pose(np.array([0.05, 0.05, 0.1]))) == 0


def test_a_polygonal_core_is_counted_by_its_edges() -> None:
    """A square core (side 0.1) around finger 1, counter-clockwise about +z:
    linked +1 like the circle; the diamond with two corners on y = 0 (one
    inside the loop, at x = 0.05) counts that crossing once; far away, 0."""
    square = PolygonRing(((0.05, -0.05, 0.0), (0.15, -0.05, 0.0), (0.15, 0.05, 0.0),
                          (0.05, 0.05, 0.0)))
    at = Pose(np.array([0.0, 0.0, 0.1]))
    assert ring_linking_number(HAND, THETA, square, at) == 1
    assert ring_linking_number(HAND, THETA, square, Pose(np.array([0.0, 0.0, 0.1]),
                                                         FLIPPED)) == -1
    diamond = PolygonRing(((0.05, 0.0, 0.0), (0.1, -0.05, 0.0), (0.15, 0.0, 0.0),
                           (0.1, 0.05, 0.0)))
    assert ring_linking_number(HAND, THETA, diamond, at) == 1
    assert ring_linking_number(HAND, THETA, square, Pose(np.array([0.0, 0.0, 0.5]))) == 0
    # Two loops of the same square: linked twice.
    double = PolygonRing(square.corners * 2)
    assert ring_linking_number(HAND, THETA, double, at) == 2


@dataclass(frozen=True)
class CircleRing(SweptCircleRing):
    """A ring whose core is the regular polygon of ``segments`` vertices on a
    circle of 0.05 m in the local x–y plane (the resolution the count asks for)."""

    @property
    def tube_diameter(self) -> float:
        return 0.01

    def core_polyline(self, segments: int) -> tuple[np.ndarray, float]:
        angles = 2.0 * math.pi * np.arange(segments) / segments
        return 0.05 * np.stack([np.cos(angles), np.sin(angles), 0.0 * angles], axis=1), 0.0

    def to_json(self) -> dict[str, object]:
        return {"shape": self.shape}


def rectangle_loop() -> np.ndarray:
    """The hand loop in space (y = 0), from this file's numbers."""
    return np.array([(s, 0.0, z) for s, z in LOOP])


@pytest.mark.parametrize(("centre", "rotvec"), [
    ((0.06, 0.04, 0.1), (0.0, 0.0, 0.0)),     # both crossings inside: 0
    ((0.06, 0.04, 0.1), (0.5, 0.0, 0.0)),     # tilted about x
    ((0.06, -0.03, 0.1), (0.0, 0.6, 0.3)),    # tilted about y and z
    ((0.09, 0.02, 0.15), (0.9, 0.4, 0.0)),    # near finger 1, off the plane
    ((-0.02, 0.03, 0.19), (0.3, -1.2, 0.5)),  # near the top edge
    ((0.0, 0.02, 0.03), (1.3, 0.0, 0.7)),     # near the palm
    ((0.027, 0.017, 0.141), (0.22, 0.58, -1.25)),  # crossings where the core's
    ((-0.096, 0.038, 0.01), (-0.89, 1.54, -0.68)),  # height changes fast with tilt
])
def test_rings_off_the_loops_plane_agree_with_gauss(centre: tuple[float, float, float],
                                                    rotvec: tuple[float, float, float]) -> None:
    """Tori (core 0.05 m) centred off the plane y = 0, turned: the crossing count
    equals Gauss's integral of tests/own_geometry.py."""
    from own_geometry import gauss_linking
    from scipy.spatial.transform import Rotation

    quaternion = Rotation.from_rotvec(rotvec).as_quat(scalar_first=True)
    pose = Pose(np.array(centre), quaternion)
    angles = 2.0 * math.pi * np.arange(400) / 400
    core = pose.apply(0.05 * np.stack([np.cos(angles), np.sin(angles), 0.0 * angles], axis=1))
    expected = round(gauss_linking(rectangle_loop(), core, 200, 2))
    assert ring_linking_number(HAND, THETA, Torus(0.12, 0.08), pose) == expected


def test_a_polygonal_core_crossing_at_a_vertex_or_near_the_loop() -> None:
    """The diamond run the other way (its vertex on the plane inside the loop
    reached from above): −1, counted once. A core whose slanted edge crosses
    y = 0 at x = 0.11 (just outside the loop) and whose last edge crosses at
    x = 0 (inside): +1. A regular polygon of the resolution asked for: the
    circle's +1."""
    at = Pose(np.array([0.0, 0.0, 0.1]))
    reversed_diamond = PolygonRing(((0.05, 0.0, 0.0), (0.1, 0.05, 0.0), (0.15, 0.0, 0.0),
                                    (0.1, -0.05, 0.0)))
    assert ring_linking_number(HAND, THETA, reversed_diamond, at) == -1
    slanted = PolygonRing(((0.09, -0.05, 0.0), (0.13, 0.05, 0.0), (0.0, 0.05, 0.0),
                           (0.0, -0.05, 0.0)))
    assert ring_linking_number(HAND, THETA, slanted, at) == 1
    assert ring_linking_number(HAND, THETA, CircleRing(), Pose(np.array([0.1, 0.0, 0.1]))) == 1


@dataclass(frozen=True)
class PalmGiven(Hand):
    """The rectangle hand's kinematics with its palm segment given apart: the
    same bases in either order, or moved off them."""

    palm: tuple[tuple[float, float, float], ...] = ()

    @property
    def palm_vertices(self) -> np.ndarray:
        return np.array(self.palm, dtype=float)


def test_the_linking_argument_needs_the_palm_to_close_the_loop() -> None:
    """The ring of core radius 0.1 m and tube 0.05 m around finger 1 at
    (0.1, 0, 0.1) is linked with the rectangle (both tips at (0, 0, 0.2): gap 0)
    and clears every body by 0.1 − 0.05 − 0.01 = 0.04 m: caged, whichever way
    round the palm segment between the bases (±0.1, 0, 0) is given. Moved along
    its line by 5e-9 m, the palm leaves a gap at one base and no longer closes
    the loop: the argument does not hold."""
    ring, pose = Torus(0.3, 0.1), Pose(np.array([0.1, 0.0, 0.1]))
    bases = ((0.1, 0.0, 0.0), (-0.1, 0.0, 0.0))

    def proof(palm: tuple[tuple[float, float, float], ...]):  # type: ignore[no-untyped-def]
        hand = PalmGiven(2, HAND.link_lengths, 0.1, 0.01, HAND.joint_limits, palm)
        return prove_linking(Problem(hand, ring, THETA), THETA, pose)

    for palm in (bases, bases[::-1]):
        assert proof(palm).verdict is Verdict.CAGED
    moved = tuple((x + 5e-9, y, z) for x, y, z in bases)  # along the palm: a gap at one end
    for palm in (moved, moved[::-1]):
        refused = proof(palm)
        assert refused.verdict is Verdict.UNKNOWN and refused.capture is None
        assert refused.details.failure == "the palm is not the segment between the finger bases"


def test_a_linking_proof_reports_its_method_and_numbers() -> None:
    """The ring around finger 1 (previous test) on the hand itself: the linking
    argument, no cell resolution (0), a time within the call's, and a summary
    naming the linking number ±1, the tip gap 0 against 2 (0.05 + 0.01) m and a
    core about 0.1 m from the loop; a failed hypothesis is summarised by its name."""
    import time

    problem = Problem(HAND, Torus(0.3, 0.1), THETA)
    began = time.perf_counter()
    proven = prove_linking(problem, THETA, Pose(np.array([0.1, 0.0, 0.1])))
    elapsed = time.perf_counter() - began
    assert proven.verdict is Verdict.CAGED and proven.method is Method.LINKING
    assert proven.resolution == 0.0
    assert 0.0 < proven.time_s <= elapsed
    summary = proven.details.summary(proven)
    assert re.fullmatch(r"holds: linking number -?1, tip gap 0\.000000 m <= 0\.120000 m, "
                        r"core 0\.(100000|09999\d) m from the hand loop", summary), summary
    unlinked = prove_linking(problem, THETA, Pose(np.array([0.1, 0.0, 0.5])))
    assert unlinked.verdict is Verdict.UNKNOWN and unlinked.method is Method.LINKING
    assert unlinked.details.summary(unlinked) == "the core is not linked with the hand loop"


def test_a_start_a_few_micrometres_from_the_palm_is_refined_until_free() -> None:
    """The ring around finger 1 lowered until its tube is 5 µm above the palm
    segment (core at z = 0.05 m + 5 µm, tube 0.05 m; every other body 0.04 m
    away): the coarse bound (1e-4 m) is below 0 but above −2e-4 m, so a finer one
    decides, and it is positive: caged, with a start clearance in (0, 5 µm]."""
    problem = Problem(HAND, Torus(0.3, 0.1), THETA)
    proven = prove_linking(problem, THETA, Pose(np.array([0.1, 0.0, 0.05 + 5e-6])))
    assert proven.verdict is Verdict.CAGED, proven.details.summary(proven)
    assert 0.0 < proven.details.start_clearance <= 5e-6 + 1e-12


def test_a_hand_written_finger_by_finger_is_refused_by_name() -> None:
    """The argument takes the paper's symmetric hand; the same hand as a
    HandModel is refused, the error naming the argument."""
    problem = Problem(HAND.model, Torus(0.3, 0.1), THETA)
    with pytest.raises(UnsupportedProblemError, match=r"^hand\.finger: the ring's linking "
                       r"argument takes"):
        prove_linking(problem, THETA, Pose(np.array([0.1, 0.0, 0.1])))


def test_the_capture_is_the_loops_bound_less_safety_exactly() -> None:
    """The ring around finger 1 (above): the capture translation is the bound
    on the core's distance from the loop (both fingers' links, the tips'
    segment, the palm segment, built here from the joints) less 10⁻⁹ m, to the
    last bits; that bound is within the contact accuracy below the 0.1 m the
    finger's axis keeps from the core."""
    from cageopt.geometry.distances import segment_circle_bounds
    from cageopt.geometry.tolerances import CONTACT_ACCURACY, SAFETY

    problem = Problem(HAND, Torus(0.3, 0.1), THETA)
    proven = prove_linking(problem, THETA, Pose(np.array([0.1, 0.0, 0.1])))
    joints = HAND.joint_positions(THETA)
    starts = np.concatenate([joints[0, :-1], joints[1, :-1], [joints[0, -1], joints[1, 0]]])
    ends = np.concatenate([joints[0, 1:], joints[1, 1:], [joints[1, -1], joints[0, 0]]])
    lower, _ = segment_circle_bounds(starts, ends, np.array([[0.1, 0.0, 0.1]]),
                                     np.array([[0.0, 0.0, 1.0]]), 0.1, CONTACT_ACCURACY)
    assert proven.capture is not None
    assert proven.capture.translation == pytest.approx(float(lower.min()) - SAFETY, abs=1e-12)
    assert 0.1 - CONTACT_ACCURACY - SAFETY <= proven.capture.translation <= 0.1 - SAFETY


def test_a_start_bound_well_below_contact_is_not_refined(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """The ring around finger 1 moved 4.015 cm along x: 0.15 mm into the
    finger (R − t − r_f = 4 cm from its axis, less the shift). Its coarse start
    bound (accuracy 0.1 mm) lies between three and two accuracies below 0: a
    start in collision that no finer bound frees, bounded once."""
    from cageopt.geometry.hand_shape import HandShape
    from cageopt.geometry.tolerances import PATH_ACCURACY
    from cageopt.proofs import linking
    from cageopt.proofs.paths import clearance_bound

    ring, shape = Torus(0.3, 0.1), HandShape.of(HAND, THETA)
    pose = Pose(np.array([0.1 + 0.04015, 0.0, 0.1]))
    coarse = clearance_bound(shape, ring, pose, PATH_ACCURACY)
    assert -3.0 * PATH_ACCURACY <= coarse < -2.0 * PATH_ACCURACY
    calls: list[float] = []

    def counted(*args):  # type: ignore[no-untyped-def]
        calls.append(args[-1])
        return clearance_bound(*args)

    monkeypatch.setattr(linking, "clearance_bound", counted)
    assert linking.start_clearance(shape, ring, pose) == coarse
    assert calls == [PATH_ACCURACY]


@pytest.mark.parametrize("coarse", [0.0, -2.0e-4])
def test_a_start_bound_of_zero_or_at_twice_its_accuracy_below_is_refined(
        monkeypatch: pytest.MonkeyPatch, coarse: float) -> None:
    """Bounds given here: the coarse one (accuracy 0.1 mm) exactly 0, or exactly
    two accuracies below 0, neither positive nor below that: the next, finer
    one (1 µm, positive) is taken."""
    from cageopt.geometry.hand_shape import HandShape
    from cageopt.geometry.tolerances import CONTACT_ACCURACY, PATH_ACCURACY
    from cageopt.proofs import linking

    given = {PATH_ACCURACY: coarse, CONTACT_ACCURACY: 5e-7}
    monkeypatch.setattr(linking, "clearance_bound", lambda *args: given[args[-1]])
    shape = HandShape.of(HAND, THETA)
    assert linking.start_clearance(shape, Torus(0.3, 0.1), Pose(np.zeros(3))) == 5e-7
