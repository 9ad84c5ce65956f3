"""The centre flood's outcomes other than the jammed cage of tests/test_flood_fast.py,
each pinned to what the boxes' geometry gives (tests/own_geometry.py), and
the numbers a proof reports: the guard of ``proofs/centre_flood.py`` in the
mutation runs (benchmarks/mutation.py).

* Six posts under a lid, a small disk: no straight slide gets out, and the
  flood, on cubes of 2 cm, reaches a cube that meets the outside of the ball B
  of the hand's reach grown by r (docs: "reaches-outside"). B is rebuilt here
  from the joints: the box of the hand's vertices, its centre, the farthest
  vertex plus the finger radius, plus r.
* Deadlines, Ctrl-C and the cube side given or by default.
* The jammed disk's walls and capture, counted here from its component U: the
  walls are the 26-neighbours of U not in U above the palm (the palm wall bars
  the steps below it), the translation the distance to the nearest cube not in U.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from internals import disk_flood, interrupt, prove_disk_cage
from own_geometry import hand_joints
from test_flood_fast import posts as lidded_posts

from cageopt import Pose, Problem, load_problem
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import Hand
from cageopt.objects import Disk
from cageopt.proofs import Budget, Method, Reason, Verdict
from cageopt.proofs import centre_flood as centre_flood_module
from cageopt.proofs.centre_flood import FloodDetails, default_cube

UP = np.array([0.0, 0.0, 1.0])
FINGER, POST, RING, LID = 0.03, 0.05, 0.1, 0.1
START = np.array([0.0, 0.0, 0.01])
PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def posts(count: int, lid: bool = True) -> tuple[Hand, list[float]]:
    """``count`` posts of radius 3 cm, 5 cm tall on a circle of 0.1 m, under a lid
    of bars meeting on the axis (θ2 = π/2) or with their second links straight up."""
    return lidded_posts(lid, count)


def disk_problem(hand: Hand, theta: list[float], radius: float) -> Problem:
    return Problem(hand, Disk(radius), np.array(theta))


def reach_ball(count: int, theta: list[float], radius: float) -> tuple[np.ndarray, float]:
    """B: centre (3,) and radius [m], from this file's joints."""
    vertices = hand_joints(count, RING, [POST, LID], theta).reshape(-1, 3)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))
    return centre, float(np.linalg.norm(vertices - centre, axis=1).max()) + FINGER + radius


@pytest.fixture(scope="module")
def leaking() -> tuple:
    """One rung (tests/test_centre_flood_rungs.py has the others), 400 k cells."""
    hand, theta = posts(6)
    with pytest.MonkeyPatch.context() as monkeypatch:
        monkeypatch.setattr(centre_flood_module, "PER_CUBE_RUNGS", (2000,))
        proof = prove_disk_cage(disk_problem(hand, theta, 0.03), theta, Pose(START),
                                budget=Budget(cells=400_000), cube=0.02)
    return theta, proof


def test_the_flood_that_reaches_outside_names_a_cube_on_the_rim_of_the_reach(leaking) -> None:
    """The witness is a cube of the grid (centred at start + lift e_z + h o, o
    integer) that meets the outside of B, reached from a cube that does not:
    R_B − h√3/2 ≤ |p − c_B| < R_B + h√3/2."""
    theta, proof = leaking
    flood = proof.details
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.REACHES_OUTSIDE
    assert not proof.proven and proof.capture is None and proof.path == ()
    assert proof.method is Method.CENTRE_FLOOD and proof.resolution == 0.02
    assert flood.cube == 0.02 and flood.component is None and flood.cubes > 1
    point = np.asarray(flood.point)
    offset = (point - START - np.array([0.0, 0.0, flood.lift])) / flood.cube
    np.testing.assert_allclose(offset, np.round(offset), atol=1e-9)
    centre, radius = reach_ball(6, theta, 0.03)
    half_diagonal = 0.5 * math.sqrt(3.0) * flood.cube
    assert radius - half_diagonal <= np.linalg.norm(point - centre) < radius + half_diagonal
    where = ", ".join(f"{v:.4f}" for v in point)
    summary = ("the disk's centre may reach the outside of the hand's reach through cubes "
               f"where a disk may be collision-free (at ({where}) m)")
    assert proof.summary == summary
    assert proof.details_json() == {
        "status": "reaches_outside", "proven": False, "reason": summary, "cube": 0.02,
        "cubes": flood.cubes, "walls": flood.walls, "cells": flood.cells,
        "per_cube": 2000, "point": [float(v) for v in point], "time_s": proof.time_s}


def test_the_slide_out_of_the_lidless_box_is_a_proven_path() -> None:
    """Straight up: its two poses, the start's and one beyond B, and a positive
    clearance along it; the summary names the direction."""
    hand, theta = posts(8, lid=False)
    proof = disk_flood(hand, theta, 0.062, START, UP)
    assert proof.verdict is Verdict.ESCAPES and proof.method is Method.CENTRE_FLOOD
    centre, radius = reach_ball(8, theta, 0.062)
    assert len(proof.path) == 2 and np.allclose(proof.path[0].position, START)
    assert np.linalg.norm(proof.path[-1].position - centre) > radius
    assert proof.path_clearance is not None and proof.path_clearance > 0.0
    assert proof.summary == "the disk slides out along a straight line (direction (0.0000, " \
                            "0.0000, 1.0000))"


@pytest.mark.parametrize("compiled", [True, False])
def test_the_slides_are_the_same_with_and_without_the_kernels(compiled: bool) -> None:
    """The compiled pre-screen of the slides only drops slides that collide: the
    same escapes, straight up out of the lidless box, level between four posts,
    and between three posts along −x, whose opposite, +x, runs into post 0."""
    pytest.importorskip("numba")
    from cageopt import kernels

    expected = {8: (UP, 0.062), 4: (None, 0.03), 3: (np.array([-1.0, 0.0, 0.0]), 0.03)}
    try:
        kernels.use_compiled(compiled)
        for count, (direction, radius) in expected.items():
            hand, theta = posts(count, lid=count != 8)
            proof = disk_flood(hand, theta, radius, START, UP)
            assert proof.verdict is Verdict.ESCAPES
            point = np.asarray(proof.details.point)
            if direction is not None:
                np.testing.assert_allclose(point, direction, atol=1e-12)
            else:  # level, between two posts 45° from each
                assert abs(point[2]) < 1e-12
                azimuth = math.degrees(math.atan2(point[1], point[0])) % 90.0
                assert azimuth == pytest.approx(45.0)
    finally:
        kernels.use_compiled(None)


def test_a_fresh_process_slides_out_in_numpy(fresh_kernels) -> None:
    """A fresh process (numba not loaded, no cell classified yet) skips the
    compiled pre-screen of the slides and finds the same slide."""
    hand, theta = posts(8, lid=False)
    proof = disk_flood(hand, theta, 0.062, START, UP)
    assert proof.verdict is Verdict.ESCAPES
    np.testing.assert_allclose(np.asarray(proof.details.point), UP, atol=1e-12)
    assert "numba" not in sys.modules


@pytest.fixture(scope="module")
def jammed() -> tuple:
    hand, theta = posts(8)
    return hand, theta, disk_flood(hand, theta, 0.062, START, UP)


def test_the_jammed_disk_walls_and_capture_counted_from_its_component(jammed) -> None:
    _, _, proof = jammed
    flood = proof.details
    cubes = {tuple(int(v) for v in o) for o in flood.component}
    steps = [s for s in itertools.product((-1, 0, 1), repeat=3) if s != (0, 0, 0)]
    around = {tuple(np.add(o, s)) for o in cubes for s in steps} - cubes
    lift = START[2] + flood.lift
    assert flood.walls == sum(lift + flood.cube * o[2] > 0.0 for o in around)
    low = np.min(flood.component, axis=0) - 2
    high = np.max(flood.component, axis=0) + 2
    gaps = []
    for o in itertools.product(*(range(a, b + 1) for a, b in zip(low, high, strict=True))):
        if o not in cubes:
            middle = START + np.array([0.0, 0.0, flood.lift]) + flood.cube * np.array(o)
            gaps.append(np.linalg.norm(np.maximum(np.abs(START - middle) - 0.5 * flood.cube,
                                                  0.0)))
    assert proof.capture is not None
    assert proof.capture.translation == pytest.approx(min(gaps), abs=1e-12)
    assert proof.capture.position_volume == pytest.approx(len(cubes) * flood.cube ** 3)
    assert proof.details_json() == {
        "status": "proven", "proven": True, "reason": proof.summary, "cube": flood.cube,
        "cubes": flood.cubes, "walls": flood.walls, "cells": flood.cells,
        "per_cube": 2000, "point": None,  # the first rung's cells a cube
        "time_s": proof.time_s}


def test_a_start_half_a_cube_above_the_palm_lifts_the_grid_up() -> None:
    """At 5 mm over the palm the cubes of 15 mm rise by 2.5 mm to put the palm's
    plane on their faces (the start's cube spans 0 to 15 mm)."""
    hand, theta = posts(8)
    proof = disk_flood(hand, theta, 0.062, np.array([0.0, 0.0, 0.005]), UP)
    assert proof.proven
    assert proof.details.lift == pytest.approx(0.0025, abs=1e-12)


def test_a_deadline_passed_before_the_flood_ends_it_out_of_time(jammed) -> None:
    """The flood's own clock check comes first: no cell is spent, and the witness
    is the start's cube."""
    hand, theta, _ = jammed
    proof = disk_flood(hand, theta, 0.062, START, UP, deadline=-math.inf)
    assert proof.reason is Reason.TIME and proof.ran_out
    assert proof.details.cells == 0
    np.testing.assert_allclose(proof.details.point, START + np.array([0, 0, proof.details.lift]))
    assert proof.summary == (f"the deadline passed after 0 cells (at ({START[0]:.4f}, "
                             f"{START[1]:.4f}, {START[2] + proof.details.lift:.4f}) m)")
    assert proof.details_json()["status"] == "out_of_time"


@pytest.mark.parametrize("stopped_clock", ["cageopt.proofs.flood.clock",
                                           "cageopt.proofs.disk_cubes.clock"])
def test_either_clock_alone_ends_the_flood_at_its_deadline(jammed, monkeypatch,
                                                          stopped_clock: str) -> None:
    """With one of the two deadline checks (the flood's between batches, the
    cells' while classifying) seeing a clock that never moves, the other one
    still stops the flood at a deadline that has passed."""
    hand, theta, _ = jammed
    monkeypatch.setattr(stopped_clock, lambda: -math.inf)
    proof = disk_flood(hand, theta, 0.062, START, UP, deadline=0.0)
    assert proof.reason is Reason.TIME and not proof.proven


def test_ctrl_c_during_the_flood_is_interrupted(jammed, monkeypatch) -> None:
    hand, theta, _ = jammed
    monkeypatch.setattr(centre_flood_module, "search_cubes", interrupt)
    proof = disk_flood(hand, theta, 0.062, START, UP)
    assert proof.verdict is Verdict.INTERRUPTED and proof.details.cells == 0
    assert proof.summary == "interrupted (Ctrl-C)"
    assert proof.details_json()["status"] == "interrupted"


def test_ctrl_c_after_the_flood_keeps_its_cells(jammed, monkeypatch) -> None:
    hand, theta, done = jammed
    monkeypatch.setattr(centre_flood_module, "flood_capture", interrupt)
    proof = disk_flood(hand, theta, 0.062, START, UP)
    assert proof.verdict is Verdict.INTERRUPTED
    assert proof.details.cells == done.details.cells > 0


def test_the_default_cube_is_half_the_finger_radius_within_400_cubes_a_side() -> None:
    # A grid of 2 ceil(reach / h) + 5 cubes a side (the start's, ceil(reach / h)
    # reaching B and 2 to spare each way) has fewer than 2 reach / h + 7: at most
    # 400 for h ≥ 2 reach / 393.
    assert default_cube(0.03, 0.3) == pytest.approx(0.015)  # 0.015 > 2 · 0.3 / 393
    thin = default_cube(0.001, 0.3)
    assert thin == pytest.approx(2 * 0.3 / 393)
    span, _, _ = centre_flood_module._grid(np.zeros(3), thin, (np.zeros(3), 0.3))
    assert 2 * span + 1 <= 400


def test_a_thin_hand_s_proof_takes_the_cube_its_reach_allows() -> None:
    """Posts of 1 mm, second links straight up, a disk of 6.2 cm (it slides out):
    the proof's cube is set by B (from this file's joints) grown by r, and that
    cube's grid covers B within 400 cubes a side."""
    theta = [0.5 * math.pi, 0.0]
    hand = Hand(8, np.array([POST, LID]), RING, 0.001, np.array([[0.0, math.pi]] * 2))
    proof = disk_flood(hand, theta, 0.062, START, UP)
    assert proof.verdict is Verdict.ESCAPES
    vertices = hand_joints(8, RING, [POST, LID], theta).reshape(-1, 3)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))  # B's
    ball = float(np.linalg.norm(vertices - centre, axis=1).max()) + 0.001 + 0.062
    reach = float(np.linalg.norm(START - centre)) + ball
    side = proof.details.cube
    assert side == pytest.approx(2 * reach / 393)
    span, _, _ = centre_flood_module._grid(START, side, (centre, ball))
    assert span * side >= reach + side and 2 * span + 1 <= 400
    grown = centre_flood_module._grown_ball(HandShape.of(hand, theta), 0.062)
    np.testing.assert_allclose(grown[0], centre, atol=1e-12)
    assert grown[1] == pytest.approx(ball, abs=1e-12)
    for start in (centre, START, START + np.array([0.3, -0.2, 0.1])):
        got = centre_flood_module._reach(start, grown)
        assert got == pytest.approx(float(np.linalg.norm(start - centre)) + ball, abs=1e-12)
        # The grid covers every body point grown by r, seen from the start.
        assert got >= float(np.linalg.norm(vertices - start, axis=1).max()) + 0.063 - 1e-12


def test_a_hand_written_finger_by_finger_is_refused_by_name() -> None:
    problem = load_problem(PROBLEMS / "thumb_sphere.toml")
    disk = dataclasses.replace(problem, object=Disk(0.03))
    with pytest.raises(UnsupportedProblemError, match="the disk's centre flood takes"):
        prove_disk_cage(disk, np.zeros(3), Pose(np.zeros(3)))


def test_the_details_point_is_a_frozen_3_vector() -> None:
    details = FloodDetails(0.01, 0, 0, 0, np.array([1.0, 2.0, 3.0]), 10)
    assert details.point is not None and not details.point.flags.writeable
    np.testing.assert_array_equal(details.point, [1.0, 2.0, 3.0])
    with pytest.raises(ProblemError, match=r"^centre_flood\.point: "):
        FloodDetails(0.01, 0, 0, 0, np.array([1.0, 2.0]), 10)


def test_a_cage_summary_names_no_point(jammed) -> None:
    """The summary adds a witness only to a failure."""
    _, _, proof = jammed
    marked = dataclasses.replace(proof.details, point=np.array([0.1, 0.2, 0.3]))
    assert marked.summary(proof) == proof.summary
