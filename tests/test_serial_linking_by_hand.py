"""The loop argument's pieces on placements computed by hand: the walk of each
finger's capsules from the end nearer the point before (links written either
way round, and a tie), the face's label, the narrowest of several loops that
hold, the capture of a ring around a bent finger's top link, and the capture's
exact margins (cageopt.proofs.serial_linking).

The hands are two or three fingers on a flat rectangular palm, each a post of
height H at x = ∓D with a top link turned towards the others, as in
tests/test_serial_linking.py; the ring (core R, tube t) hangs around a link."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_serial_linking import (
    CORE,
    DELTA,
    HEIGHT,
    LIMIT,
    RADIUS,
    SQUARE,
    D,
    H,
    fingers_at,
    top_length,
)

from cageopt.geometry.distances import segment_circle_bounds
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import CONTACT_ACCURACY, SAFETY
from cageopt.objects import Pose
from cageopt.proofs import Verdict
from cageopt.proofs.serial_linking import finger_loop, prove_serial_linking

#: A flip by π about x: the ring's orientation, hence its linking number's sign, reversed.
FLIP = np.array([0.0, 1.0, 0.0, 0.0])


def test_each_capsule_is_walked_from_its_end_nearer_the_point_before() -> None:
    """Finger a's top link and finger b's post written tip to base: the loop
    still runs face, base, post top, post top, tip on a and back down b; the
    face points are labelled −1, every capsule's ends by its index."""
    top, tip = [-D, 0.0, H], [-D + 0.03, 0.0, H]
    top_b, tip_b = [D, 0.0, H], [D - 0.03, 0.0, H]
    starts = np.array([[-D, 0.0, 0.0], tip, top_b, top_b])
    ends = np.array([top, top, [D, 0.0, 0.0], tip_b])
    shape = HandShape(starts, ends, RADIUS, np.array(SQUARE))
    points, sizes, bodies = finger_loop(shape, [0, 0, 1, 1], 0, 1)
    base_a, base_b = [-D, 0.0, 0.0], [D, 0.0, 0.0]
    expected = [base_a, base_a, top, top, tip, tip_b, top_b, top_b, base_b, base_b]
    np.testing.assert_array_equal(points, np.array(expected))
    assert bodies.tolist() == [-1, 0, 0, 1, 1, 3, 3, 2, 2, -1]
    assert sizes.tolist() == [0.0] + [RADIUS] * 8 + [0.0]


def test_a_capsule_whose_ends_are_equally_near_keeps_its_own_order() -> None:
    """A level link from (−3, 0, 4) to (3, 0, 4) cm, both ends 5 cm from the
    palm's origin (the point before the first capsule): walked start first."""
    start, end = [-0.03, 0.0, 0.04], [0.03, 0.0, 0.04]
    starts = np.array([start, [D, 0.0, 0.0]])
    ends = np.array([end, [D, 0.0, H]])
    shape = HandShape(starts, ends, RADIUS, np.array(SQUARE))
    points, _, _ = finger_loop(shape, [0, 1], 0, 1)
    np.testing.assert_array_equal(points[1:3], np.array([start, end]))


@pytest.mark.parametrize("quaternion", [np.array([1.0, 0.0, 0.0, 0.0]), FLIP])
def test_the_narrowest_of_the_loops_that_hold_is_taken(quaternion: np.ndarray) -> None:
    """The ring around finger 1's post; fingers 2 and 3 stand at x = D, their
    tips 0.1 mm and 0.3 mm narrower than the limit from finger 1's: both loops
    hold, the one through finger 3 is the narrower. Either way round the ring."""
    wide, narrow = LIMIT - 1e-4, LIMIT - 3e-4
    # Finger 1's tip surface at x = 0: a tip at D − l leaves D − l − r beside it.
    problem = fingers_at((-D, D - RADIUS), (D, D - RADIUS - wide), (D, D - RADIUS - narrow))
    proof = prove_serial_linking(problem, [math.pi / 2] * 6,
                                 Pose(np.array([-D, 0.0, HEIGHT]), quaternion))
    assert proof.verdict is Verdict.CAGED
    details = proof.details.to_json(proof)
    assert details["fingers"] == [1, 3]
    assert details["widest_gap"] == pytest.approx(narrow, abs=1e-12)


def test_a_ring_around_a_bent_top_link_is_captured_by_its_distance_from_that_link() -> None:
    """Top links rising 0.3 rad towards each other, the tips 0.1 mm narrower
    than the limit; the ring's axis along finger 1's top link, centred half way
    along it: that link passes through the core's centre, square to it, R from
    the core circle, and the rest of the loop is farther (sampled here), so the
    capture translation is R − δ − SAFETY within the core's accuracy."""
    bend, gap = 0.3, LIMIT - 1e-4
    length = top_length(gap, bend)
    problem = fingers_at((-D, length), (D, length))
    axis = np.array([math.cos(bend), 0.0, math.sin(bend)])
    centre = np.array([-D, 0.0, H]) + 0.5 * length * axis
    turn = 0.5 * (0.5 * math.pi - bend)  # about y: e_z onto the link's axis
    pose = Pose(centre, np.array([math.cos(turn), 0.0, math.sin(turn), 0.0]))
    tip_a = np.array([-D, 0.0, H]) + length * axis
    tip_b = tip_a * np.array([-1.0, 1.0, 1.0])
    loop = np.array([[-D, 0.0, 0.0], [-D, 0.0, H], tip_a, tip_b, [D, 0.0, H], [D, 0.0, 0.0]])
    side = np.cross(axis, [0.0, 1.0, 0.0])
    angles = np.linspace(0.0, 2.0 * math.pi, 720, endpoint=False)
    circle = centre + CORE * (np.cos(angles)[:, None] * side + np.sin(angles)[:, None]
                              * np.array([0.0, 1.0, 0.0]))
    along = np.linspace(0.0, 1.0, 401)[:, None, None]
    dense = (loop[None] + along * (np.roll(loop, -1, axis=0) - loop)[None]).reshape(-1, 3)
    nearest = np.linalg.norm(dense[:, None] - circle[None], axis=2).min()
    assert nearest == pytest.approx(CORE, abs=1e-6)
    proof = prove_serial_linking(problem, [math.pi / 2, math.pi / 2 - bend] * 2, pose)
    assert proof.verdict is Verdict.CAGED and proof.capture is not None
    translation = CORE - DELTA - SAFETY
    assert translation - 2.0 * CONTACT_ACCURACY <= proof.capture.translation <= translation


def test_the_capture_is_the_loop_bound_less_the_polygons_gap_and_safety_exactly() -> None:
    """The pinch of tests/test_serial_linking.py: its loop's bound from the core
    circle, computed here on the loop built by hand (the post is nearest), less
    δ and 10⁻⁹ m is the capture translation to the last bits; the proof took
    some time and reports no resolution (it samples no cells)."""
    gap = LIMIT - 1e-4
    length = top_length(gap)
    problem = fingers_at((-D, length), (D, length))
    proof = prove_serial_linking(problem, [math.pi / 2] * 4, Pose(np.array([-D, 0.0, HEIGHT])))
    inner = -D + length
    loop = np.array([[-D, 0.0, 0.0], [-D, 0.0, H], [inner, 0.0, H], [-inner, 0.0, H],
                     [D, 0.0, H], [D, 0.0, 0.0]])
    lower, _ = segment_circle_bounds(loop, np.roll(loop, -1, axis=0),
                                     np.array([[-D, 0.0, HEIGHT]]), np.array([[0.0, 0.0, 1.0]]),
                                     CORE, CONTACT_ACCURACY)
    assert proof.capture is not None
    assert proof.capture.translation == pytest.approx(float(lower.min()) - DELTA - SAFETY,
                                                      abs=1e-12)
    assert proof.time_s > 0.0 and proof.resolution == 0.0
    wide = top_length(LIMIT + 1e-5)
    failed = prove_serial_linking(fingers_at((-D, wide), (D, wide)), [math.pi / 2] * 4,
                                  Pose(np.array([-D, 0.0, HEIGHT])))
    assert failed.verdict is Verdict.UNKNOWN
    assert failed.time_s > 0.0 and failed.resolution == 0.0
