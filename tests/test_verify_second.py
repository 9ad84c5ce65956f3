"""Verify's second proofs — the disk's centre flood and the torus'
linking argument (cageopt/proofs/centre_flood.py, cageopt/proofs/linking.py).

* The paper's own disk and ring θ̄, which the cells leave unknown within a
  small budget, are proven caged, and the method is named.
* Cases where the second proof must not prove: the disk counterexample of
  docs/reference.md, an unlinked ring, a linked ring whose fingertips stand
  wide open, and the opened ring hand (0.84 of the optimiser's θ),
  whose tip gap misses the bound by 0.7 mm and which really escapes.
* The capture numbers against hand computations: a ring around one finger of
  a closed two-fingered hand (D = the core radius, tilt π/3), and cube sets
  whose nearest missing cube is known.

Expected values come from the configurations' geometry worked out by hand
(below), and the test's own kinematics (docs/reference.md, eqs. 9–10).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from internals import flood_capture, prove, prove_disk_cage, prove_linking
from own_geometry import CEX_POSITION, CEX_QUATERNION

from cageopt import Pose, Problem, load_problem
from cageopt.proofs import Budget, Reason
from cageopt.verify import Method, Verdict, verify

linking = prove_linking

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
PAPER_DISK = [0.991, 1.240, 1.276]
PAPER_RING = [0.914, 1.069, 0.669]
# The optimiser's ring cage, as `cageopt solve problems/paper_ring.toml --json` printed it.
OPTIMISER_RING = ([1.2533237814256855, 0.6349440413218076, 1.253325631246345],
                  [-4.055813474075245e-07, 0.0, 0.1900054403343014],
                  [0.7071067811865476, 0.0, 0.7071067811865476, 0.0])
HALF_PI = 0.5 * math.pi
COUNTEREXAMPLE = PROBLEMS / "disk_counterexample.toml"  # docs/reference.md


def tips(fingers: int, palm_radius: float, links: list[float], theta: list[float]
         ) -> np.ndarray:
    """(N, 3) fingertip centres from the paper's kinematics (docs/reference.md)."""
    phi = 2.0 * math.pi * np.arange(fingers) / fingers
    psi = np.cumsum(theta)
    rho = palm_radius + float(np.sum(np.array(links) * np.cos(psi)))
    z = float(np.sum(np.array(links) * np.sin(psi)))
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), np.full(fingers, z)], axis=1)


def ring_problem() -> Problem:
    return load_problem(PROBLEMS / "paper_ring.toml")


# --- the paper's cages --------------------------------------------------------------------

def test_paper_disk_is_caged_by_the_centre_flood() -> None:
    """The cells stop at their first budget; the centre flood proves the cage
    (certify's proof, in about 7 s)."""
    report = verify(load_problem(PROBLEMS / "paper_disk.toml"), PAPER_DISK)
    assert report.verdict is Verdict.CAGED and report.method is Method.CENTRE_FLOOD
    assert report.to_json()["method"] == "centre_flood"
    assert report.cells is not None and report.cells.reason is Reason.BUDGET
    flood = report.to_json()["stats"]["centre_flood"]
    assert flood["status"] == "proven"
    capture = report.capture
    assert capture is not None
    assert capture.rotation == pytest.approx(HALF_PI)  # U holds every axis
    # The start cube is in U (at least half a cube of play); the centre is
    # 0.066 m above the palm, and the palm's cubes are blocked: far below that.
    side = flood["cube"]
    assert 0.5 * side <= capture.translation < 0.066
    assert capture.position_volume == pytest.approx(flood["cubes"] * side ** 3)


def test_paper_ring_is_caged_by_linking() -> None:
    problem = ring_problem()
    report = verify(problem, PAPER_RING)
    assert report.verdict is Verdict.CAGED and report.method is Method.LINKING
    assert report.to_json()["method"] == "linking"
    assert report.cells is None  # the cells did not have to run
    linked = report.to_json()["stats"]["linking"]
    assert linked["linking_number"] in (1, -1)
    # The tip gap from this file's kinematics: both tips at the same height,
    # 2 |ρ| apart; the bound is 2 (tube 0.05 + finger 0.01) m.
    t = tips(2, 0.1, [0.1, 0.1, 0.1], PAPER_RING)
    assert linked["tip_gap"] == pytest.approx(float(np.linalg.norm(t[0] - t[1])), abs=1e-12)
    assert linked["tip_gap"] <= 0.12
    capture = report.capture
    assert capture is not None and capture.position_volume is None
    # A collision-free core is farther than tube + finger radius from every link.
    assert 0.06 < capture.translation == linked["loop_distance"]
    assert capture.rotation == pytest.approx(
        2.0 * math.asin(capture.translation / 0.2), abs=1e-12)


# --- where the second proofs must not prove -----------------------------------------------

def test_disk_counterexample_is_not_proven_by_the_centre_flood() -> None:
    problem = load_problem(COUNTEREXAMPLE)
    theta = problem.start_theta
    pose = Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION))
    flood = prove_disk_cage(problem, theta, pose, budget=Budget(cells=1_000_000))
    assert not flood.proven and flood.capture is None
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.ESCAPES and report.method is Method.CSPACE_CELLS


def test_unlinked_ring_is_not_proven_by_linking() -> None:
    """Closed hand (links up, up, inward: the tips meet on the axis at z = 0.2),
    ring 0.4 m above the tips: its core meets the loop's plane y = 0 only
    outside the loop, so the linking number is 0; it escapes straight up."""
    problem = ring_problem()
    theta, pose = [HALF_PI, 0.0, HALF_PI], Pose(np.array([0.0, 0.0, 0.6]))
    second = linking(problem, theta, pose)
    assert not second.proven and second.details.linking_number == 0
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.ESCAPES and report.method is Method.CSPACE_CELLS


def test_linked_ring_with_open_tips_is_not_proven_by_linking() -> None:
    """Fingers straight up (tips 0.2 m apart > 0.12 m), a horizontal ring around
    finger 1: linked, yet it slides off over the fingertip."""
    problem = ring_problem()
    theta, pose = [HALF_PI, 0.0, 0.0], Pose(np.array([0.1, 0.0, 0.15]))
    second = linking(problem, theta, pose)
    assert not second.proven and second.details.linking_number in (1, -1)
    assert second.details.tip_gap == pytest.approx(0.2, abs=1e-12)
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.ESCAPES and report.method is Method.CSPACE_CELLS


def test_opened_ring_hand_at_084_is_not_proven_by_linking() -> None:
    """The opened ring hand really escapes (shaken in a physics engine,
    and proven by the cells); linked, but its tip gap is 0.7 mm too wide."""
    theta, position, quaternion = OPTIMISER_RING
    theta_open = list(0.84 * np.array(theta))
    pose = Pose(np.array(position), np.array(quaternion))
    problem = ring_problem()
    second = linking(problem, theta_open, pose)
    assert not second.proven and second.details.linking_number in (1, -1)
    t = tips(2, 0.1, [0.1, 0.1, 0.1], theta_open)
    assert float(np.linalg.norm(t[0] - t[1])) > 0.12
    report = verify(problem, theta_open, pose)
    assert report.verdict is Verdict.ESCAPES and report.method is Method.CSPACE_CELLS


# --- the capture numbers by hand ----------------------------------------------------------

def test_linking_capture_of_a_ring_around_one_finger() -> None:
    """Hand closed as a rectangle in y = 0: fingers from (±0.1, 0, 0) up to z = 0.2,
    then inward to meet at (0, 0, 0.2). A horizontal ring (core radius R = 0.1)
    centred on finger 1 at (0.1, 0, 0.1): every core point is exactly 0.1 from
    finger 1's vertical links, and no nearer to the palm (z = 0), the top links
    (z = 0.2) or finger 2 (reached 0.1 away, at (0, 0, 0.1)). So D = 0.1, and
    rotation = 2 asin(D / 2R) = 2 asin(1/2) = π/3."""
    problem = ring_problem()
    second = linking(problem, [HALF_PI, 0.0, HALF_PI], Pose(np.array([0.1, 0.0, 0.1])))
    assert second.proven and second.capture is not None
    assert second.details.linking_number in (1, -1)
    assert second.details.tip_gap == pytest.approx(0.0, abs=1e-12)
    assert 0.1 - 2e-6 <= second.capture.translation <= 0.1 - 1e-9
    assert second.capture.rotation == pytest.approx(math.pi / 3.0, abs=1e-4)
    assert second.capture.position_volume is None


def test_flood_capture_of_cube_sets() -> None:
    h = 0.004
    block = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)])
    # A 3×3×3 block about the start cube: the nearest missing cube is a face
    # neighbour of the block, two cubes out: 2h − h/2 = 1.5 h.
    capture = flood_capture(block, h)
    assert capture.translation == pytest.approx(1.5 * h, rel=1e-12)
    assert capture.position_volume == pytest.approx(27 * h ** 3, rel=1e-12)
    assert capture.rotation == pytest.approx(HALF_PI)
    assert capture.orientation_solid_angle == pytest.approx(2.0 * math.pi)
    # Without the face neighbour (1, 0, 0): half a cube.
    holed = block[~np.all(block == (1, 0, 0), axis=1)]
    assert flood_capture(holed, h).translation == pytest.approx(0.5 * h, rel=1e-12)
    # Without a corner (1, 1, 1) only: √3 h / 2 away.
    cornered = block[~np.all(block == (1, 1, 1), axis=1)]
    assert flood_capture(cornered, h).translation == pytest.approx(
        math.sqrt(3.0) * 0.5 * h, rel=1e-12)
    # The grid lifted by h/4 (the palm wall's shift): the missing cube (0, 0, −2)
    # spans z ≤ −2h + h/4 + h/2 = −1.25 h below the start centre, nearer than
    # (0, 0, 2) (1.75 h above) or a side neighbour (1.5 h).
    assert flood_capture(block, h, 0.25 * h).translation == pytest.approx(1.25 * h, rel=1e-12)


@pytest.mark.parametrize("scale", [0.845, 0.85, 0.9, 1.0])
def test_when_linking_proves_the_cells_never_prove_an_escape(scale: float) -> None:
    """Soundness against the other method: the ring hand opened less than at
    0.84 (whose escape the cells prove): wherever the linking argument holds,
    the cells (a small budget) must not find an escape."""
    theta, position, quaternion = OPTIMISER_RING
    opened = list(scale * np.array(theta))
    pose = Pose(np.array(position), np.array(quaternion))
    problem = ring_problem()
    second = linking(problem, opened, pose)
    assert second.proven  # the tip gap is below 0.12 m from 0.845 up
    assert prove(problem, opened, pose, budget=20_000).verdict is not Verdict.ESCAPES


def test_linking_capture_of_rings_around_the_tip_gap_and_the_palm() -> None:
    """The nearest loop point on the virtual tip segment, then on the palm
    segment. (a) Fingers of links 0.1, 0.1, 0.05 m at (π/2, 0, π/2), r_f 11 mm: the
    tips (±0.05, 0, 0.2) stand 0.1 m apart (≤ 2 (tube + r_f) = 0.102 m). A ring of
    core radius R = 0.05 m (tube 0.04 m) in the plane x = 0 about (0, 0, 0.2)
    threads the gap: its core is R from the gap's midpoint, √(0.05² + R²) from
    the links' ends. (b) The rectangular hand and a ring (R = 0.05, tube 0.02) in
    x = 0 about the palm's middle: its core is R from the palm segment and
    farther from everything else. Both: D = R, rotation = 2 asin(1/2) = π/3."""
    from cageopt.hand import Hand
    from cageopt.objects import Torus

    upright = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])  # z onto x
    gap = Hand(2, np.array([0.1, 0.1, 0.05]), 0.1, 0.011, np.array([[0.0, math.pi]] * 3))
    cases = [(Problem(gap, Torus(0.18, 0.02), np.zeros(3)), [HALF_PI, 0.0, HALF_PI],
              [0.0, 0.0, 0.2]),
             (ring_problem(), [HALF_PI, 0.0, HALF_PI], [0.0, 0.0, 0.0])]
    cases[1] = (Problem(cases[1][0].hand, Torus(0.14, 0.06), np.zeros(3)), *cases[1][1:])
    for problem, theta, centre in cases:
        second = linking(problem, theta, Pose(np.array(centre), upright))
        assert second.proven and second.capture is not None, second.details_json()
        assert abs(second.details_json()["linking_number"]) == 1
        assert 0.05 - 2e-6 <= second.capture.translation <= 0.05 - 1e-9
        assert second.capture.rotation == pytest.approx(math.pi / 3.0, abs=1e-4)


def test_linking_names_why_it_does_not_prove_and_reports_its_numbers() -> None:
    """Each failed hypothesis is named (the reason in the stats), with the
    numbers behind it; a proof reports the start's clearance (the ring around
    one finger: 0.1 − 0.01 − 0.05 = 0.04 m, by hand), D and its time."""
    problem, closed = ring_problem(), [HALF_PI, 0.0, HALF_PI]
    proven = linking(problem, closed, Pose(np.array([0.1, 0.0, 0.1])))
    stats = proven.details_json()
    assert proven.proven and proven.capture is not None and "reason" not in stats
    assert stats["start_clearance"] == pytest.approx(0.04, abs=2e-4)
    assert stats["loop_distance"] == proven.capture.translation
    assert stats["tip_gap_limit"] == pytest.approx(2.0 * (0.05 + 0.01) - 2e-9, abs=1e-15)
    assert proven.time_s > 0.0

    def reason(problem: Problem, theta: list[float], pose: Pose) -> str:
        second = linking(problem, theta, pose)
        assert not second.proven and second.capture is None and second.time_s > 0.0
        return second.details_json()["reason"]

    assert reason(problem, closed, Pose(np.array([0.0, 0.0, 0.6]))) == (
        "the core is not linked with the hand loop")
    opened = linking(problem, [HALF_PI, 0.0, 0.0], Pose(np.array([0.1, 0.0, 0.15])))
    stats = opened.details_json()
    assert stats["reason"] == "the fingertip gap exceeds 2 (tube radius + finger radius)"
    assert stats["tip_gap"] == pytest.approx(0.2, abs=1e-12)
    assert stats["tip_gap_limit"] == pytest.approx(2.0 * (0.05 + 0.01) - 2e-9, abs=1e-15)
