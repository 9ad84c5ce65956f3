"""The pierce and palm depths with the cell's axis turn (cageopt.proofs.disk_depth):
a sub-disk about the crossing moves less than the rim when the axis turns, so
it may block a cell the whole disk's depth leaves open. Expected values by
hand; soundness by disks moved to the cell's extremes, checked with this
suite's own geometry (tests/own_geometry.py), never with the bounds under test."""

from __future__ import annotations

import math

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from internals import DiskBodies, palm_depth, pierce_depth
from own_geometry import OwnHand, point_disk
from scipy.spatial.transform import Rotation

from cageopt.hand import Hand

#: Finger radius [m] of the one-link bodies below, and the disks' radius [m].
FINGER, RADIUS = 0.01, 0.1


def one_link(a: list[float], b: list[float]) -> DiskBodies:
    """A single link a–b of radius 10 mm and no palm."""
    empty = np.zeros((0, 3))
    return DiskBodies(np.array([a], float), np.array([b], float), FINGER, empty, 0.0, empty,
                      empty)


def oblique_link(x: float, degrees: float, half: float) -> list[list[float]]:
    """The ends of a link through (x, 0, 0) at ``degrees`` to the plane z = 0,
    ``half`` [m] from the crossing to each end."""
    d = [math.cos(math.radians(degrees)), 0.0, math.sin(math.radians(degrees))]
    return [[x - half * d[0], 0.0, -half * d[2]], [x + half * d[0], 0.0, half * d[2]]]


@pytest.mark.parametrize(("x", "degrees", "half", "w", "expected"), [
    # Through the centre at 30°: the crossing itself is r_f deep and does not move
    # as the axis turns: the rim's 0.9 r spared, r_f + 0.09 m, where the whole
    # disk gives r_f + r sin 30° = r_f + 0.05 m.
    (0.0, 30.0, 0.5, 0.9, FINGER + 0.9 * RADIUS),
    # Square to the disk 5 cm off centre, a long link: the sub-disk of radius
    # ρ_D = 5 cm is the whole disk's best, r_f + 5 cm, as without the turn.
    (0.05, 90.0, 0.5, 0.4, FINGER + 0.05),
    # Square, 5 cm off centre, 1 cm to the link's ends: the sub-disk of radius
    # 1 cm reaches 1 cm deeper than r_f and is 5 cm − 1 cm from the rim:
    # r_f + 0.01 + 0.04 × 0.4 (the whole disk: r_f + 0.01 m).
    (0.05, 90.0, 0.01, 0.4, FINGER + 0.01 + 0.04 * 0.4),
    # The same with no turn: the whole disk's bound.
    (0.05, 90.0, 0.01, 0.0, FINGER + 0.01),
    # At 30° 2 cm off centre, 1 cm to the ends, w = 0.9 > sin 30°: the crossing
    # itself, r_f deep and 8 cm from the rim, r_f + 0.08 × 0.9 (the short link
    # decides nothing); the whole disk gives r_f + 0.01 × 0.5.
    (0.02, 30.0, 0.01, 0.9, FINGER + 0.08 * 0.9),
])
def test_the_pierce_depth_with_a_turn_by_hand(x: float, degrees: float, half: float, w: float,
                                              expected: float) -> None:
    """A flat disk (r = 0.1 m) at the origin, one link crossing it; the cell's
    rim moves w r as its axis turns."""
    a, b = oblique_link(x, degrees, half)
    depth = pierce_depth(one_link(a, b), np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]),
                         RADIUS, np.array([w * RADIUS]))
    assert depth[0] == pytest.approx(expected, abs=1e-12)


def test_the_palm_depth_with_a_turn_by_hand() -> None:
    """A disk (r = 0.1 m) standing in the plane x = 0 across the square palm
    |x| + |y| ≤ 0.08 m: along the chord y, ρ_D = r − |y| and ρ_P = (0.08 − |y|)/√2,
    both largest at y = 0; there the sub-disk of radius ρ_P = 0.0566 m adds
    the motion it is spared, (r − ρ_P) w with w = 1/2."""
    hand = Hand(4, np.array([0.1, 0.1]), 0.08, 0.01, np.array([[0.0, 3.0]] * 2))
    bodies = DiskBodies.of(hand, hand.joint_positions([0.6, 0.6]))
    inside = 0.08 / math.sqrt(2.0)
    depth = palm_depth(bodies, np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0]]), RADIUS,
                       np.array([0.5 * RADIUS]))
    assert depth[0] == pytest.approx(inside + (RADIUS - inside) * 0.5, abs=1e-6)


def test_a_disk_touching_the_palm_s_edge_spares_no_motion() -> None:
    """Disks (r = 0.1 m) standing in the planes x = a and x = a − 2 mm over the
    square palm |x|, |y| ≤ a = 1 cm, the rim moving w r = r/2 as the axis
    turns. The first only touches the palm along its edge (ρ_P = 0 on the
    chord |y| ≤ a): no sub-disk lies in the palm, depth 0. The second cuts it
    2 mm deep along |y| ≤ a − 2 mm: at y = 0 the sub-disk of radius 2 mm
    (tilt 1) adds (r − 2 mm) w."""
    side = 0.01
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    corners = np.array([[side, -side, 0.0], [side, side, 0.0], [-side, side, 0.0],
                        [-side, -side, 0.0]])
    empty = np.zeros((0, 3))
    palm = DiskBodies(empty, empty, FINGER, normals, side, corners, np.roll(corners, -1, axis=0))
    centres = np.array([[side, 0.0, 0.0], [side - 0.002, 0.0, 0.0]])
    depth = palm_depth(palm, centres, np.array([[1.0, 0.0, 0.0]] * 2), RADIUS,
                       np.full(2, 0.5 * RADIUS))
    assert depth[0] == 0.0
    assert depth[1] == pytest.approx(0.002 + (RADIUS - 0.002) * 0.5, abs=1e-6)


def moved(centre: np.ndarray, normal: np.ndarray, shift: float, angle: float,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A disk of the cell: the centre moved by ``shift`` [m], the axis turned
    by ``angle`` [rad] about a random line square to it."""
    direction = rng.normal(size=3)
    turned = Rotation.from_rotvec(angle * np.cross(normal, direction)
                                  / np.linalg.norm(np.cross(normal, direction))).apply(normal)
    return centre + shift * direction / np.linalg.norm(direction), turned


def extreme_disks(centre: np.ndarray, normal: np.ndarray, shift: float, angle: float,
                  point: np.ndarray, along: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Disks of the cell that move ``point`` of the centre disk the most: the
    axis turned by ``angle`` [rad] about n × (point − centre), both ways, so
    that the point leaves the disk's plane by the most; the centre moved by
    ``shift`` [m] along ±n, ±``along`` and ±(point − centre)."""
    arm = point - centre
    if np.linalg.norm(arm) < 1e-9:
        arm = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    axis = np.cross(normal, arm) / np.linalg.norm(np.cross(normal, arm))
    ways = [normal, along / np.linalg.norm(along), arm / np.linalg.norm(arm)]
    return [(centre + sign * shift * way, Rotation.from_rotvec(turn * angle * axis).apply(normal))
            for turn in (-1.0, 1.0) for way in ways for sign in (-1.0, 1.0)]


def crossings(hand: OwnHand, centre: np.ndarray, normal: np.ndarray
              ) -> list[tuple[np.ndarray, np.ndarray]]:
    """(point, link direction) where a link's axis crosses the disk inside its
    rim (this suite's geometry)."""
    found = []
    for a, b in hand.segments:
        ha, hb = (a - centre) @ normal, (b - centre) @ normal
        if ha * hb < 0.0:
            point = a + ha / (ha - hb) * (b - a)
            if np.linalg.norm(point - centre) < RADIUS:
                found.append((point, b - a))
    return found


def chord_foot(centre: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The point of the disk's plane ∩ {z = 0} nearest the centre and the
    chord's direction, or None when the planes are parallel."""
    along = np.cross(normal, [0.0, 0.0, 1.0])
    if np.linalg.norm(along) < 1e-9:
        return None
    down = np.cross(along, normal)  # in the disk's plane, square to the chord
    return centre - centre[2] / down[2] * down, along


def meets_a_link(hand: OwnHand, centre: np.ndarray, normal: np.ndarray) -> bool:
    """Whether a sampled point of a link's axis lies within r_f of the disk
    (an upper bound of their distance: a sure collision)."""
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    return any(point_disk(a + t * (b - a), centre[None], normal[None], RADIUS).min()
               < hand.finger_radius for a, b in hand.segments)


def random_cells(rng: np.random.Generator, hand: OwnHand, count: int, near_palm: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Centres (M, 3) near the links (or near the palm's plane), unit axes
    (M, 3), each cell's shift ρ (M,) [m] and axis angle α (M,) [rad]."""
    if near_palm:
        centres = rng.uniform([-0.1, -0.1, -0.03], [0.1, 0.1, 0.03], (count, 3))
    else:
        link = rng.integers(len(hand.segments), size=count)
        a = np.array([hand.segments[k][0] for k in link])
        b = np.array([hand.segments[k][1] for k in link])
        centres = a + rng.random((count, 1)) * (b - a) + rng.uniform(-0.08, 0.08, (count, 3))
    normals = rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return centres, normals, rng.uniform(0.0, 0.01, count), rng.uniform(0.0, 1.2, count)


@pytest.mark.parametrize("near_palm", [False, True])
def test_a_cell_the_turned_depth_blocks_holds_only_colliding_disks(near_palm: bool) -> None:
    """Where the pierce (palm) depth with the turn exceeds Δ = ρ + 2 r sin(α/2)
    by 50 µm, disks of the cell moved to its extremes (centre ρ away, axis α
    off) and within it all still meet a link (the palm, or a link); at least
    a quarter of the draws have a cell only the turned depth blocks."""
    kind = "palm" if near_palm else "pierce"
    reached = reach.counter(f"test_sub_disk_depth: the turned {kind} depth blocks soundly")

    @settings(max_examples=25, deadline=None)
    @given(st.integers(0, 2**32 - 1))
    def check(seed: int) -> None:
        rng = np.random.default_rng(seed)
        theta = list(rng.uniform(0.6, 1.6, 2))
        own = OwnHand(4, 0.08, [0.1, 0.1], 0.01, theta)
        hand = Hand(4, np.array([0.1, 0.1]), 0.08, 0.01, np.array([[0.0, 3.0]] * 2))
        bodies = DiskBodies.of(hand, hand.joint_positions(theta))
        centres, normals, shift, angle = random_cells(rng, own, 600, near_palm)
        turn = 2.0 * RADIUS * np.sin(0.5 * angle)
        bound = palm_depth if near_palm else pierce_depth
        delta = shift + turn + 5e-5
        blocked = bound(bodies, centres, normals, RADIUS, turn) > delta
        gained = blocked & (bound(bodies, centres, normals, RADIUS) <= delta)
        reached["cases"] += 1
        reached["gained"] += bool(gained.any())
        for m in np.concatenate([np.flatnonzero(gained)[:8], np.flatnonzero(blocked)[:4]]):
            disks = [moved(centres[m], normals[m], share * shift[m], share * angle[m], rng)
                     for share in (1.0, rng.uniform())]
            foot = chord_foot(centres[m], normals[m])
            for point, along in (([foot] if near_palm and foot is not None else [])
                                 + ([] if near_palm else crossings(own, centres[m], normals[m]))):
                disks += extreme_disks(centres[m], normals[m], shift[m], angle[m], point, along)
            reached["extremes"] += len(disks) > 2
            for c, n in disks:
                assert meets_a_link(own, c, n) or (
                    near_palm and bool(own.chord_in_palm(c[None], n[None], RADIUS)[0]))

    check()
    reach.require(reached, "gained", "extremes")
