"""The centre flood (``prove_disk_cage``, here through ``disk_flood``) on boxes
whose answer is known, each proof a second or two: the guard of the disk proof
and its bounds in the mutation runs (benchmarks/mutation.py), and soundness
checks of their own.

* A flat disk 8 mm from eight thick posts under a lid (caged, by the argument
  of tests/test_verify_cspace.py's thick box): proven, and every pose that the
  tests' own random walks reach from the start has its centre in the flood's
  component U; U holds the start's cube and stays in the hand's reach.
* The same box without its lid (the second links point up): the disk slides
  out over the top (a free motion by our own check), an escape.
* A small disk between four posts slides out: the slide the proof names is
  collision-free by our own check.

Expected values come from the boxes' geometry and tests/own_geometry.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from internals import (
    DiskBodies,
    disk_flood,
    palm_depth,
    palm_wall,
    pierce_depth,
    probe_axes,
    prove_disk_cage,
    split_axes,
    symmetry,
    upper_hemisphere,
)
from own_geometry import Body, OwnHand, motion_free, random_walks

from cageopt.hand import Hand
from cageopt.proofs import Budget, Reason, Verdict

POSTS, FINGER, POST = 8, 0.03, 0.05
UP = np.array([0.0, 0.0, 1.0])


def posts(lid: bool, count: int = POSTS) -> tuple[Hand, list[float]]:
    """``count`` posts of radius 0.03 m and 0.05 m tall on a circle of 0.1 m, with a
    lid of bars meeting on the axis (θ2 = π/2) or a second link straight up."""
    hand = Hand(count, np.array([POST, 0.1]), 0.1, FINGER, np.array([[0.0, math.pi]] * 2))
    return hand, [0.5 * math.pi, 0.5 * math.pi if lid else 0.0]


def own(theta: list[float], count: int = POSTS) -> OwnHand:
    return OwnHand(count, 0.1, [POST, 0.1], FINGER, theta)


def in_component(component: np.ndarray, side: float, lift: float, start: np.ndarray,
                 centres: np.ndarray) -> np.ndarray:
    """(K,) whether each centre lies in a closed cube of U (cube o centred at
    start + (0, 0, lift) + side · o)."""
    cubes = {tuple(o) for o in component}
    scaled = (centres - start - np.array([0.0, 0.0, lift])) / side + 0.5
    return np.array([any(tuple(np.floor(x + e).astype(int)) in cubes for e in (-1e-9, 1e-9))
                     for x in scaled])


@pytest.fixture(scope="module")
def caged() -> tuple:
    hand, theta = posts(lid=True)
    start = np.array([0.0, 0.0, 0.01])
    return hand, theta, start, disk_flood(hand, theta, 0.062, start, UP)


def test_the_jammed_disk_is_proven_and_every_free_motion_stays_in_the_flood(caged) -> None:
    _, theta, start, proof = caged
    flood = proof.details
    assert proof.verdict is Verdict.CAGED and proof.proven and not proof.ran_out
    assert flood.component is not None and len(flood.component) == flood.cubes
    assert flood.cube == pytest.approx(0.5 * FINGER)  # half the finger radius
    assert abs(flood.lift) <= 0.5 * flood.cube
    # The palm z = 0 is a plane of cube faces: (0.01 + lift) is a multiple of the side
    # plus half of one.
    assert ((start[2] + flood.lift) / flood.cube) % 1.0 == pytest.approx(0.5, abs=1e-9)
    assert [0, 0, 0] in flood.component.tolist()
    assert flood.walls > 0 and flood.cells > flood.cubes
    # U within the hand's reach: every cube's centre within R + r of the hub.
    centres = start + np.array([0.0, 0.0, flood.lift]) + flood.cube * flood.component
    assert np.linalg.norm(centres[:, :2], axis=1).max() < 0.1 + FINGER + 0.062
    walks = random_walks(own(theta), Body("disk", 0.062), start, UP, walkers=16, steps=60)
    assert not walks.escaped
    assert in_component(flood.component, flood.cube, flood.lift, start, walks.centres).all()
    assert proof.summary == f"the disk's centre is confined to {flood.cubes} cubes of 0.015 m"
    payload = proof.details_json()
    assert payload["status"] == "proven" and payload["proven"] is True
    assert payload["point"] is None and payload["cubes"] == flood.cubes
    assert (payload["walls"], payload["cells"]) == (flood.walls, flood.cells)


def test_the_flood_is_deterministic(caged) -> None:
    hand, theta, start, proof = caged
    again = disk_flood(hand, theta, 0.062, start, UP)
    assert dataclasses.replace(again, time_s=0.0) == dataclasses.replace(proof, time_s=0.0)
    assert np.array_equal(again.details.component, proof.details.component)


def test_without_the_lid_the_disk_slides_out_over_the_top() -> None:
    """Straight up from 1 cm over the palm to 0.35 m (beyond the hand's reach,
    √(0.1² + 0.15²) + 0.03 + 0.062 m, from the origin) is free by our own check;
    the proof finds that slide: an escape, never a cage."""
    hand, theta = posts(lid=False)
    start = np.array([0.0, 0.0, 0.01])
    top = start + np.array([0.0, 0.0, 0.35])
    assert motion_free(own(theta), Body("disk", 0.062), (start, UP), (top, UP))
    assert math.hypot(0.1, 0.15) + FINGER + 0.062 < 0.35
    proof = disk_flood(hand, theta, 0.062, start, UP)
    assert proof.verdict is Verdict.ESCAPES and proof.details.component is None
    assert proof.details.point is not None and np.allclose(proof.details.point, UP)


def test_a_small_disk_slides_out_along_a_free_line() -> None:
    """Four posts: a flat disk of 0.03 m between the lid and the palm slides out
    diagonally between two posts (their surfaces 0.1 √2 − 0.06 = 81 mm apart)."""
    hand, theta = posts(lid=True, count=4)
    start = np.array([0.0, 0.0, 0.01])
    proof = disk_flood(hand, theta, 0.03, start, UP)
    flood = proof.details
    assert proof.verdict is Verdict.ESCAPES and not proof.proven
    assert (flood.cubes, flood.walls, flood.cells) == (0, 0, 0)
    direction = np.asarray(flood.point)
    assert np.linalg.norm(direction) == pytest.approx(1.0)
    assert abs(direction[2]) < 1e-12  # level: up or down meets the lid or the palm
    far = start + 0.35 * direction
    assert motion_free(own(theta, 4), Body("disk", 0.03), (start, UP), (far, UP))
    assert proof.summary.startswith("the disk slides out along a straight line (direction (")
    assert proof.details_json()["point"] == pytest.approx(list(direction))


def test_a_budget_too_small_is_unresolved(caged) -> None:
    hand, theta, start, proof = caged
    cells = proof.details.cells
    short = disk_flood(hand, theta, 0.062, start, UP, max_cells=cells // 4)
    assert short.reason is Reason.BUDGET and short.ran_out and not short.proven
    assert short.details.budget == cells // 4 and short.details.component is None
    assert short.summary.startswith(f"the budget of {cells // 4} cells ran out (at (")


def test_the_centre_flood_capture_of_the_jammed_disk(caged) -> None:
    """verify's second proof on the same box: U does not depend on the axis, so
    every tilt is covered (π/2, all 2π sr of axis lines); the volume is U's; the
    start's own cube is in U, so the translation is at least half a cube, and
    less than the play to the posts (8 mm) plus a cube's diagonal."""
    from cageopt import Pose, Problem
    from cageopt.objects import Disk

    hand, theta, start, proof = caged
    flood = proof.details
    second = prove_disk_cage(Problem(hand, Disk(0.062), np.array(theta)), theta, Pose(start),
                             budget=Budget(cells=600_000))
    assert second.proven and second.capture is not None
    capture = second.capture
    assert capture.rotation == pytest.approx(0.5 * math.pi)
    assert capture.orientation_solid_angle == pytest.approx(2.0 * math.pi)
    assert capture.position_volume == pytest.approx(flood.cubes * flood.cube ** 3)
    assert 0.5 * flood.cube <= capture.translation < 0.008 + math.sqrt(3.0) * flood.cube
    stats = second.details_json()
    assert stats["status"] == "proven" and stats["cubes"] == flood.cubes


def test_the_centre_flood_refuses_the_lidless_box() -> None:
    """verify's second proof where the disk slides out: not proven, no capture,
    the proof's verdict in the stats, its time measured (and below a minute)."""
    from cageopt import Pose, Problem
    from cageopt.objects import Disk

    hand, theta = posts(lid=False)
    second = prove_disk_cage(Problem(hand, Disk(0.062), np.array(theta)), theta,
                             Pose(np.array([0.0, 0.0, 0.01])), budget=Budget(cells=10_000))
    assert not second.proven and second.capture is None
    stats = second.details_json()
    assert stats["status"] == "escapes" and stats["proven"] is False
    assert 0.0 < second.time_s < 60.0


def one_link(a: list[float], b: list[float]) -> DiskBodies:
    """A single link a–b of radius 10 mm (and no palm) as the depth bounds see it."""
    empty = np.zeros((0, 3))
    return DiskBodies(np.array([a], float), np.array([b], float), 0.01, empty, 0.0, empty,
                      empty)


@pytest.mark.parametrize(("a", "b", "expected"), [
    # Through the centre, square to the disk: t = 3/8 of 0.08 m, so ρ_s = 0.03 m < ρ_D = 0.1 m.
    ([0.0, 0.0, -0.03], [0.0, 0.0, 0.05], 0.01 + 0.03),
    # Tilted, crossing at (0.015, 0, 0): ρ_D = 0.085 m, ρ_s = |b − a| / 2, |ŝ · n| = 0.06/|b − a|.
    ([0.0, 0.0, -0.03], [0.03, 0.0, 0.03], 0.01 + 0.5 * math.hypot(0.03, 0.06)
     * 0.06 / math.hypot(0.03, 0.06)),
    # Parallel to the disk, 5 cm under it: no crossing.
    ([0.02, 0.0, -0.05], [0.06, 0.0, -0.05], 0.0),
    # Ending 4 mm short of the disk's plane (the plane at t = 1.1): no crossing.
    ([0.02, 0.0, -0.044], [0.02, 0.0, -0.004], 0.0),
    # Crossing the plane outside the rim: no crossing of the disk.
    ([0.15, 0.0, -0.03], [0.15, 0.0, 0.03], 0.0),
])
def test_the_pierce_depth_by_hand(a: list[float], b: list[float], expected: float) -> None:
    """r_f + min(ρ_D, ρ_s) |ŝ · n| where the link crosses the flat disk (r = 0.1 m,
    centred at the origin) inside its rim, 0 where it does not."""
    depth = pierce_depth(one_link(a, b), np.zeros((1, 3)), UP[None], 0.1)
    assert depth[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("x0", [0.0, 0.02, -0.035])
def test_the_palm_depth_by_hand(x0: float) -> None:
    """A disk (r = 0.1 m) standing in the plane x = x0 across the square palm
    |x| + |y| ≤ 0.08 m: its chord in z = 0 is the palm's section x = x0, and the
    deepest chord point is its middle (x0, 0), ρ_D = r and ρ_P = (0.08 − |x0|)/√2
    from the nearest edge; |n × e_z| = 1."""
    hand = Hand(4, np.array([0.1, 0.1]), 0.08, 0.01, np.array([[0.0, 3.0]] * 2))
    bodies = DiskBodies.of(hand, hand.joint_positions([0.6, 0.6]))
    depth = palm_depth(bodies, np.array([[x0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]), 0.1)
    assert depth[0] == pytest.approx(min(0.1, (0.08 - abs(x0)) / math.sqrt(2.0)), abs=1e-6)


def solid_angle(triangles: np.ndarray) -> np.ndarray:
    """(M,) solid angles [sr] of (M, 3, 3) geodesic triangles (Van Oosterom–Strackee)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    top = np.einsum("ij,ij->i", a, np.cross(b, c))
    bottom = (1.0 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c)
              + np.einsum("ij,ij->i", c, a))
    return 2.0 * np.abs(np.arctan2(top, bottom))


def holds(triangles: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(P,) whether each unit axis is inside one of the geodesic triangles (its
    barycentric weights all ≥ −1e-12)."""
    weights = np.einsum("tij,pj->pti", np.linalg.inv(np.transpose(triangles, (0, 2, 1))), axes)
    return np.any(np.all(weights >= -1e-12, axis=2), axis=1)


def test_the_axis_cells_cover_every_axis_line() -> None:
    """The flood's cells of axes: every axis line has a representative in one of
    the four faces, the faces fill the upper hemisphere (2π sr) without overlap,
    and so do their children, each inside its parent."""
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(3000, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    lines = np.where(axes[:, 2:] >= 0.0, axes, -axes)
    faces = upper_hemisphere()
    assert solid_angle(faces).sum() == pytest.approx(2.0 * math.pi)
    assert holds(faces, lines).all()
    children = split_axes(faces)
    assert children.shape == (16, 3, 3)
    np.testing.assert_allclose(np.linalg.norm(children, axis=2), 1.0)
    assert solid_angle(children).sum() == pytest.approx(2.0 * math.pi)
    assert holds(children, lines).all()
    for k, child in enumerate(children):
        assert holds(faces[k // 4][None], child).all()
    grandchildren = split_axes(children)
    assert solid_angle(grandchildren).sum() == pytest.approx(2.0 * math.pi)
    assert holds(grandchildren, lines).all()


@pytest.mark.parametrize(("fingers", "centre", "expected"), [
    # On the palm axis of a four-fingered hand: y → −y, x → −x and x ↔ y.
    (4, (0.0, 0.0, 0.3), [(1, 2, 3), (0, 2, -1), (2, 2, 0)]),
    # Six fingers: both reflections, no swap (x ↔ y does not map the hand to itself).
    (6, (0.0, 0.0, 0.3), [(2, 1, 3), (0, 2, -1), (2, 2, 0)]),
    # Three fingers: only y → −y.
    (3, (0.0, 0.0, 0.3), [(-2, 1, 3), (0, 2, -1), (2, 2, 0)]),
    # Off the axis along x: only y → −y fixes the centre; along y: only x → −x.
    (4, (0.01, 0.0, 0.3), [(-2, 1, 3), (0, 2, -1), (2, 2, 0)]),
    (4, (0.0, 0.01, 0.3), [(2, -1, 3), (0, -2, -1), (2, -2, 0)]),
])
def test_the_cube_symmetries_fix_the_start_and_map_the_hand_to_itself(
        fingers: int, centre: tuple[float, float, float], expected: list[tuple[int, ...]]
) -> None:
    """The orbit representatives of the offsets (−2, −1, 3), (0, −2, −1) and
    (2, −2, 0) under the reflections and the swap that fix the start centre
    and map the N-fingered hand (fingers at φ_i = 2π i / N) to itself."""
    canonical = symmetry(fingers, np.array(centre))
    offsets = np.array([(-2, -1, 3), (0, -2, -1), (2, -2, 0)], dtype=np.int64)
    np.testing.assert_array_equal(canonical(offsets), expected)
    np.testing.assert_array_equal(offsets, [(-2, -1, 3), (0, -2, -1), (2, -2, 0)])  # a copy


def test_the_probe_axes_ring_the_start_axis_at_15_and_30_degrees() -> None:
    """The start axis, then six axes 15° from it and six 30° from it, each six
    60° apart about it (measured in a basis of this test's own)."""
    start = np.array([1.0, 2.0, 2.0]) / 3.0
    axes = probe_axes(start)
    assert axes.shape == (13, 3)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)
    tilts = np.degrees(np.arccos(np.clip(axes @ start, -1.0, 1.0)))
    np.testing.assert_allclose(tilts, [0.0] + [15.0] * 6 + [30.0] * 6, atol=1e-6)
    e1 = np.cross(start, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(start, e1)
    for ring in (axes[1:7], axes[7:]):
        azimuths = np.sort(np.degrees(np.arctan2(ring @ e2, ring @ e1)) % 360.0)
        np.testing.assert_allclose(np.diff(azimuths), 60.0, atol=1e-6)


def test_the_palm_wall_bars_the_steps_through_the_palm_only() -> None:
    """Cubes of 1 cm, span 20, cube (20, 20, 20) centred at (−0.12, 0, 0.015): cube i
    spans x ∈ −0.12 + 0.01 (i − 20) ± 0.005, cube j likewise in y, and the palm
    plane z = 0 lies between the layers k = 18 and 19. The square palm of four
    fingers (|x| + |y| < 0.1) bars a step down through it where the step's face
    lies wholly inside: at x = 0.06 and 0.08 and −0.06 (y = 0), not at x = −0.17
    (beside the palm) nor at x = 0.08, y = 0.02 (the face's corner (0.085, 0.025)
    is outside). Steps within a layer cross nothing. A triangular palm bars the
    step at the palm's centre too; a two-fingered palm (a segment) bars none."""
    from cageopt.geometry.grids import NEIGHBOURS

    down = int(np.flatnonzero(np.all(NEIGHBOURS == (0, 0, -1), axis=1))[0])
    up = int(np.flatnonzero(np.all(NEIGHBOURS == (0, 0, 1), axis=1))[0])
    side_step = int(np.flatnonzero(np.all(NEIGHBOURS == (1, 0, 0), axis=1))[0])
    origin = np.array([-0.12, 0.0, 0.015])

    def hand(fingers: int) -> Hand:
        return Hand(fingers, np.array([0.1]), 0.1, 0.005, np.array([[0.0, math.pi]]))

    steps = palm_wall(hand(4), origin, 0.01, 20)
    above = np.array([(38, 20, 19), (40, 20, 19), (26, 20, 19), (15, 20, 19), (40, 22, 19)])
    allowed = steps(above)
    assert list(allowed[:, down]) == [False, False, False, True, True]
    assert allowed[:, side_step].all() and allowed[:, up].all()
    below = above - (0, 0, 1)
    assert list(steps(below)[:, up]) == [False, False, False, True, True]
    centre = np.array([(32, 20, 19)])  # x = 0
    assert not palm_wall(hand(3), origin, 0.01, 20)(centre)[0, down]
    assert palm_wall(hand(2), origin, 0.01, 20)(centre).all()
