"""The torus' loop argument for any hand of capsules on a palm face
(cageopt.proofs.serial_linking), on a hand built here: two fingers written
finger by finger, each a vertical post of height H at x = ∓D with a top link
of length l turned towards the other (θ̄ = π/2 at every joint), on a flat
rectangular palm. The ring (core radius R, tube radius t) hangs horizontally
around the left post at mid-height.

Every expected number is computed here from that geometry: the tips' gap
|tip_a − tip_b| − 2 r_f, the limit 2 (t − δ) − 2·10⁻⁹ m with
δ = R (1 − cos(π/256)), the ring's start clearance R − t − r_f (the post is
its nearest body), the loop's distance from the core circle (R: the post's
axis), the capture translation R − δ − 10⁻⁹ m and rotation 2 asin(D / 2R),
and the linking number by the tests' own Gauss integral.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from own_geometry import gauss_linking

from cageopt.geometry.tolerances import SAFETY
from cageopt.objects import Pose
from cageopt.problem import Problem, problem_from_dict
from cageopt.proofs import Method, Verdict
from cageopt.proofs.serial_linking import CORE_VERTICES, LoopDetails, prove_serial_linking
from cageopt.verify import verify

#: Half the posts' spacing, post height, finger radius [m].
D, H, RADIUS = 0.05, 0.06, 0.005
#: The ring: core radius and tube radius [m]; its centre height [m].
CORE, TUBE, HEIGHT = 0.02, 0.008, 0.03
DELTA = CORE * (1.0 - math.cos(math.pi / CORE_VERTICES))
LIMIT = 2.0 * (TUBE - DELTA) - 2.0 * SAFETY
THETA = [math.pi / 2] * 4
LIMITS = [[0.0, 1.5708], [0.0, 1.5708]]
SQUARE = [[-0.07, -0.03, 0.0], [0.07, -0.03, 0.0], [0.07, 0.03, 0.0], [-0.07, 0.03, 0.0]]


def top_length(gap: float, bend: float = 0.0) -> float:
    """The top link's length [m] leaving ``gap`` between the tips' surfaces when
    each top link rises by ``bend`` [rad] from the horizontal."""
    return (D - 0.5 * (gap + 2.0 * RADIUS)) / math.cos(bend)


def fingers_at(*placed: tuple[float, float], palm: list[list[float]] = SQUARE) -> Problem:
    """Fingers (base x [m], top link length [m]), each turned towards x = 0, on ``palm``."""
    fingers = [{"normal": [0.0, 0.0, 1.0], "finger_radius": RADIUS, "joint_limits": LIMITS,
                "link_lengths": [H, length], "base": [x, 0.0, 0.0],
                "direction": [math.copysign(1.0, x), 0.0, 0.0]} for x, length in placed]
    return problem_from_dict({
        "hand": {"coupling": "independent", "palm": palm, "finger": fingers},
        "object": {"shape": "ring", "outer_diameter": 2.0 * (CORE + TUBE),
                   "inner_diameter": 2.0 * (CORE - TUBE)},
        "start": {"theta": [0.0] * 2 * len(placed)}}, name="pinch")


def pinch(gap: float, palm: list[list[float]] = SQUARE) -> Problem:
    """The two posts at x = ∓D, their tips' surfaces ``gap`` [m] apart."""
    return fingers_at((-D, top_length(gap)), (D, top_length(gap)), palm=palm)


RING = Pose(np.array([-D, 0.0, HEIGHT]))


def own_loop(gap: float) -> np.ndarray:
    """The loop through the two fingers and the palm, from the hand's geometry."""
    inner = -D + top_length(gap)
    return np.array([[-D, 0.0, 0.0], [-D, 0.0, H], [inner, 0.0, H], [-inner, 0.0, H],
                     [D, 0.0, H], [D, 0.0, 0.0]])


def core_circle() -> np.ndarray:
    angles = np.linspace(0.0, 2.0 * math.pi, 400, endpoint=False)
    return np.column_stack([-D + CORE * np.cos(angles), CORE * np.sin(angles),
                            np.full(400, HEIGHT)])


def test_a_pinch_narrower_than_the_tube_cages_the_ring_with_the_numbers_of_its_geometry(
        ) -> None:
    gap = LIMIT - 1e-4
    proof = prove_serial_linking(pinch(gap), THETA, RING)
    assert proof.verdict is Verdict.CAGED and proof.method is Method.LINKING
    details = proof.details.to_json(proof)
    assert abs(round(gauss_linking(core_circle(), own_loop(gap)))) == 1
    assert abs(details["linking_number"]) == 1
    assert details["fingers"] == [1, 2]
    assert details["widest_gap"] == pytest.approx(gap, abs=1e-12)
    assert details["gap_limit"] == pytest.approx(LIMIT, abs=1e-15)
    start = CORE - TUBE - RADIUS  # a lower bound within the paths' accuracy, 1e-4 m
    assert start - 1e-4 <= details["start_clearance"] <= start
    translation = CORE - DELTA - SAFETY
    assert proof.capture is not None
    assert translation - 1e-6 <= proof.capture.translation <= translation
    rotation = 2.0 * math.asin(proof.capture.translation / (2.0 * CORE))
    assert proof.capture.rotation == pytest.approx(rotation, abs=1e-12)
    own = 2.0 * math.asin(translation / (2.0 * CORE))  # about π/3
    assert proof.capture.rotation == pytest.approx(own, abs=1e-4)
    assert "holds: fingers 1 and 2" in proof.details.summary(proof)
    assert proof.time_s is not None and 0.0 <= proof.time_s < 60.0


def test_a_pinch_just_wider_than_the_limit_proves_nothing() -> None:
    proof = prove_serial_linking(pinch(LIMIT + 1e-5), THETA, RING)
    assert proof.verdict is Verdict.UNKNOWN and proof.capture is None
    details = proof.details.to_json(proof)
    assert details["gap_limit"] == pytest.approx(LIMIT, abs=1e-15)
    assert "narrower than the tube" in details["reason"]


def test_a_ring_beside_the_post_is_not_linked() -> None:
    beside = Pose(np.array([0.0, 0.0, HEIGHT]))
    assert round(gauss_linking(
        core_circle() + np.array([D, 0.0, 0.0]), own_loop(LIMIT - 1e-4))) == 0
    proof = prove_serial_linking(pinch(LIMIT - 1e-4), THETA, beside)
    assert proof.verdict is Verdict.UNKNOWN


def test_a_ring_touching_the_post_is_not_a_start() -> None:
    touching = Pose(np.array([-D + CORE - TUBE - RADIUS + 1e-4, 0.0, HEIGHT]))
    proof = prove_serial_linking(pinch(LIMIT - 1e-4), THETA, touching)
    assert proof.verdict is Verdict.UNKNOWN
    assert proof.details.to_json(proof)["start_clearance"] <= 0.0


def test_verify_takes_the_loop_for_a_hand_written_finger_by_finger() -> None:
    report = verify(pinch(LIMIT - 1e-4), THETA, RING)
    assert report.verdict is Verdict.CAGED and report.proof.method is Method.LINKING


def test_a_start_within_the_paths_accuracy_of_contact_is_measured_finely() -> None:
    """50 µm from the post (below the 0.1 mm of the first bound): the start's
    clearance is bounded again to 1 µm, and the ring is caged."""
    near = Pose(np.array([-D + CORE - TUBE - RADIUS - 5e-5, 0.0, HEIGHT]))
    proof = prove_serial_linking(pinch(LIMIT - 1e-4), THETA, near)
    assert proof.verdict is Verdict.CAGED
    clearance = proof.details.to_json(proof)["start_clearance"]
    assert 5e-5 - 1e-6 <= clearance <= 5e-5


def test_a_finger_beside_a_small_palm_needs_its_bridge_to_the_face() -> None:
    """A 2 cm palm: the posts stand 4 cm from its corners, a bridge far wider
    than the tube, so the loop does not hold (the face point is a corner)."""
    small = [[-0.01, -0.01, 0.0], [0.01, -0.01, 0.0], [0.01, 0.01, 0.0], [-0.01, 0.01, 0.0]]
    corner = math.hypot(D - 0.01, 0.01) - RADIUS
    assert corner > LIMIT
    proof = prove_serial_linking(pinch(LIMIT - 1e-4, small), THETA, RING)
    assert proof.verdict is Verdict.UNKNOWN


def test_a_triangular_palm_face_carries_the_loop() -> None:
    triangle = [[-0.1, -0.04, 0.0], [0.1, -0.04, 0.0], [0.0, 0.1, 0.0]]
    proof = prove_serial_linking(pinch(LIMIT - 1e-4, triangle), THETA, RING)
    assert proof.verdict is Verdict.CAGED


def test_the_summary_names_the_failed_hypothesis_or_the_loop() -> None:
    failed = prove_serial_linking(pinch(LIMIT + 1e-5), THETA, RING)
    assert failed.details.summary(failed) == ("no loop of two fingers and the palm face links "
                                              "the core with every gap narrower than the tube")
    assert LoopDetails().summary(failed) == "not reached"
