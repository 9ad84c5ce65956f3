"""The cell engine's object bounds (``cageopt.proofs.bounds``) one by one, on a
small hand (three fingers of two 6 cm links on a palm of circumradius 5 cm,
r_f = 8 mm) and on single bodies placed by hand.

Every number a bound is checked against is the tests' own: the hand rebuilt
from the paper's kinematics (tests/own_geometry.py), clearances sampled densely
(a lower bound with its Lipschitz slack, an upper bound from distances actually
attained), poses moved inside their cells by at most Δ, and the crossing and
palm tests' thresholds computed here from the placement.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import reach
from own_geometry import Body, OwnHand, clearance_upper, plane_basis

from cageopt.errors import UnsupportedProblemError
from cageopt.geometry.distances import circle_polygon_bounds
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import axis_cells, level_for
from cageopt.geometry.rotations import frames
from cageopt.geometry.tolerances import SAFETY
from cageopt.hand import Hand
from cageopt.objects import Disk, Sphere, Torus
from cageopt.proofs.bounds import (
    _BOUNDS,
    DiskBounds,
    SphereBounds,
    TorusBounds,
    bounded,
    bounds_for,
    register,
)

THETA = [0.9, 0.6]
FINGER = 0.008
LINKS = [0.06, 0.06]
PALM = 0.05
#: The bounds' accuracy asked for [m].
TOLERANCE = 1e-5


def small_hand() -> tuple[HandShape, OwnHand]:
    """The hand as the bounds see it and as the tests' own geometry rebuilds it."""
    hand = Hand(3, np.array(LINKS), PALM, FINGER, np.array([[0.0, 1.6]] * 2))
    return HandShape.of(hand, np.array(THETA)), OwnHand(3, PALM, LINKS, FINGER, THETA)


def units(rng: np.random.Generator, count: int) -> np.ndarray:
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def near_the_hand(rng: np.random.Generator, own: OwnHand, count: int, spread: float
                  ) -> np.ndarray:
    """(count, 3) points: half within ``spread`` of a link's axis, a quarter near
    the palm, a quarter anywhere about the hand."""
    picks = rng.integers(0, len(own.segments), count)
    t = rng.uniform(0.0, 1.0, count)[:, None]
    on_links = np.array([own.segments[k][0] for k in picks]) * (1 - t) + t * np.array(
        [own.segments[k][1] for k in picks])
    points = on_links + rng.uniform(-spread, spread, (count, 3))
    palm = rng.uniform(-PALM, PALM, (count, 3)) * [1.0, 1.0, 0.0] + rng.uniform(
        -spread, spread, (count, 3))
    anywhere = rng.uniform([-0.12, -0.12, -0.03], [0.12, 0.12, 0.12], (count, 3))
    which = rng.uniform(size=count)
    return np.where((which < 0.5)[:, None], points,
                    np.where((which < 0.75)[:, None], palm, anywhere))


def moved(rng: np.random.Generator, centre: np.ndarray, axis: np.ndarray, delta: float,
          radius: float) -> tuple[np.ndarray, np.ndarray]:
    """A pose whose object points (within ``radius`` of the centre) move by at most
    ``delta``: a shift of up to Δ/2 and a tilt of up to Δ/(2 r), often exactly those."""
    shift = units(rng, 1)[0] * 0.5 * delta * rng.choice([1.0, rng.uniform()])
    tilt = np.cross(axis, units(rng, 1)[0])
    tilt /= np.linalg.norm(tilt)
    # A tilt by φ moves a point at distance r by 2 r sin(φ/2) ≤ r φ.
    angle = 0.5 * delta / radius * rng.choice([1.0, rng.uniform()])
    return centre + shift, math.cos(angle) * axis + math.sin(angle) * tilt


def dense_disk_upper(own: OwnHand, centres: np.ndarray, axes: np.ndarray, radius: float
                     ) -> np.ndarray:
    """(M,) upper bounds [m] on disk clearances: distances from 16 × 240 disk
    points (rings to the rim) to the hand; ≤ 0 where a chord point is in the palm."""
    e1, e2 = plane_basis(axes)
    angles = 2.0 * math.pi * np.arange(240) / 240
    rings = np.linspace(0.0, radius, 16)
    offsets = rings[:, None, None] * (np.cos(angles)[None, :, None] * np.array([1.0, 0, 0])
                                      + np.sin(angles)[None, :, None] * np.array([0, 1.0, 0]))
    flat = offsets.reshape(-1, 3)
    points = (centres[:, None] + flat[None, :, 0, None] * e1[:, None]
              + flat[None, :, 1, None] * e2[:, None])
    near = own.solid_distance(points.reshape(-1, 3)).reshape(len(centres), -1).min(axis=1)
    return np.where(own.chord_in_palm(centres, axes, radius), np.minimum(near, 0.0), near)


# --- the sphere -------------------------------------------------------------------------------

def test_sphere_bounds_are_its_exact_clearance_and_block_only_deeper_than_delta() -> None:
    """lower is the exact clearance (the tests' own); blocked exactly when the
    centre is more than Δ (+ SAFETY) deep inside a grown body; a quarter of the
    cases at least on each side."""
    shape, own = small_hand()
    bounds = SphereBounds(shape, 0.02)
    rng = np.random.default_rng(1)
    centres = near_the_hand(rng, own, 600, 0.03)
    delta = rng.uniform(0.0, 0.006, len(centres))
    exact = own.sphere_clearance(centres, 0.02)
    lower, blocked = bounds.classify(centres, frames(units(rng, len(centres))), delta)
    np.testing.assert_allclose(lower, exact, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(blocked, exact < -delta - SAFETY)
    counts = reach.counter("test_object_bounds: sphere")
    counts.update(cases=len(centres), blocked=int(blocked.sum()), free=int(np.sum(~blocked)))
    reach.require(counts, "blocked", "free")
    np.testing.assert_allclose(bounds.lower(centres, frames(units(rng, len(centres))), 1e-3),
                               exact, rtol=0.0, atol=1e-12)
    # Δ within SAFETY of the depth: blocked only beyond Δ + SAFETY.
    deep = exact < 0.0
    for margin, expected in ((0.5 * SAFETY, False), (2.0 * SAFETY, True)):
        _, sure = bounds.classify(centres[deep], frames(units(rng, int(deep.sum()))),
                                     -exact[deep] - margin)
        assert np.all(sure == expected)


def test_sphere_bounds_describe_the_sphere() -> None:
    shape, _ = small_hand()
    bounds = SphereBounds(shape, 0.02)
    assert (bounds.kind, bounds.oriented, bounds.contains_centre) == ("sphere", False, True)
    assert bounds.reach == 0.02 and bounds.wall == pytest.approx(0.02 + FINGER, abs=1e-15)
    np.testing.assert_array_equal(bounds.half_extent(frames(units(np.random.default_rng(0),
                                                                  4))), np.full((4, 3), 0.02))
    assert bounds.orientations(0.3).count == 1


# --- the disk ---------------------------------------------------------------------------------

def test_disk_lower_bound_is_below_the_attained_distance_and_within_tolerance_of_it() -> None:
    """lower(·, tolerance) ≤ the distance of disk points actually attained, and ≥
    the tests' own lower bound less the tolerance (tight everywhere: Δ = 1 m);
    classify's lower with Δ = 5 mm is as sound, and tight below Δ."""
    shape, own = small_hand()
    bounds = DiskBounds(shape, 0.03)
    rng = np.random.default_rng(2)
    centres = near_the_hand(rng, own, 120, 0.03)
    axes = units(rng, len(centres))
    upper = dense_disk_upper(own, centres, axes, 0.03)
    own_lower = own.disk_clearance(centres, axes, 0.03)
    lower = bounds.lower(centres, frames(axes), TOLERANCE)
    assert np.all(lower <= upper + 1e-12)
    assert np.all(lower >= own_lower - TOLERANCE - 1e-12)
    delta = np.full(len(centres), 0.005)
    coarse, blocked = bounds.classify(centres, frames(axes), delta, TOLERANCE)
    assert np.all(coarse <= upper + 1e-12)
    # Tight where it decides: below Δ and not blocked (a blocking pair needs no more).
    near = (own_lower < 0.005) & ~blocked
    assert near.sum() > len(centres) // 4
    assert np.all(coarse[near] >= own_lower[near] - TOLERANCE - 1e-12)


def test_blocked_disk_cells_collide_at_every_pose_within_delta() -> None:
    """Each blocked cell (Δ = 4 mm): three poses moved by up to Δ, most at the
    edge, each colliding by the tests' own dense samples; each cell whose lower
    bound exceeds Δ: the moved poses are free by the tests' own lower bound."""
    shape, own = small_hand()
    bounds = DiskBounds(shape, 0.03)
    rng = np.random.default_rng(3)
    centres = near_the_hand(rng, own, 400, 0.02)
    axes = units(rng, len(centres))
    delta = 0.004
    lower, blocked = bounds.classify(centres, frames(axes), np.full(len(centres), delta))
    free = lower > delta
    counts = reach.counter("test_object_bounds: disk cells")
    counts.update(cases=len(centres), blocked=int(blocked.sum()), free=int(free.sum()))
    reach.require(counts, "blocked", "free")
    for i in np.flatnonzero(blocked)[:40].tolist() + np.flatnonzero(free)[:20].tolist():
        poses = [moved(rng, centres[i], axes[i], delta, 0.03) for _ in range(3)]
        c, n = np.array([p for p, _ in poses]), np.array([q for _, q in poses])
        if blocked[i]:
            assert np.all(dense_disk_upper(own, c, n, 0.03) <= 0.0), (centres[i], axes[i])
        else:
            assert np.all(own.disk_clearance(c, n, 0.03) > -2e-4), (centres[i], axes[i])


def one_link(start: list[float], end: list[float], radius: float = 0.0) -> HandShape:
    """A hand of one link (capsule ``radius``) and a palm segment far away."""
    palm = np.array([[5.0, 5.0, 5.0], [5.0, 5.1, 5.0]])
    return HandShape(np.array([start]), np.array([end]), radius, palm)


@pytest.mark.parametrize(("start", "end", "centre", "threshold"), [
    # A vertical link through the plane z = 0 at (1, 0, 0) cm, the disk (r = 3 cm)
    # centred 1.5 cm beside it: m = 1.5 cm from the crossing to the rim, sin β = 1.
    ([0.01, 0.0, -0.02], [0.01, 0.0, 0.05], [0.025, 0.0, 0.0], 0.015),
    # The link's start 1 cm below the plane: |h_a| = 1 cm decides.
    ([0.0, 0.0, -0.01], [0.0, 0.0, 0.05], [0.005, 0.0, 0.0], 0.01),
    # Its end 8 mm below (the link runs downwards): |h_b| decides.
    ([0.0, 0.0, 0.05], [0.0, 0.0, -0.008], [0.005, 0.0, 0.0], 0.008),
    # A link at 30° to the plane through the origin: m sin β = 2.5 cm × 0.5.
    ([-0.1 * math.cos(math.pi / 6), 0.0, -0.1 * math.sin(math.pi / 6)],
     [0.1 * math.cos(math.pi / 6), 0.0, 0.1 * math.sin(math.pi / 6)],
     [0.0, 0.005, 0.0], 0.5 * (0.03 - 0.005)),
])
def test_a_link_crossing_the_disk_blocks_exactly_below_its_threshold(
        start: list[float], end: list[float], centre: list[float], threshold: float) -> None:
    """The crossing test: blocked when Δ + SAFETY < min(|h_a|, |h_b|, m sin β), pinned
    to ±SAFETY/2 (each threshold computed here from the placement)."""
    bounds = DiskBounds(one_link(start, end), 0.03)
    c, n = np.array([centre]), np.array([[0.0, 0.0, 1.0]])
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        found = bounds._segments_cross_disk(c, n, np.array([threshold + margin]))[0]
        assert found == expected, (threshold, margin)
    # Through classify: the crossing blocks the cell (zero-thickness link).
    assert bounds.classify(c, frames(n), np.array([0.5 * threshold]))[1][0]


def test_a_link_end_nearer_than_its_radius_less_delta_blocks() -> None:
    """A link (capsule r_f = 8 mm) rising from D = 5 mm above the centre of a flat
    disk: its nearest point is its start, at D; blocked by the distance test when
    D − r_f < −Δ − SAFETY, pinned to ±SAFETY/2."""
    bounds = DiskBounds(one_link([0.0, 0.0, 0.005], [0.0, 0.0, 0.1], FINGER), 0.03)
    c, turn = np.zeros((1, 3)), frames(np.array([[0.0, 0.0, 1.0]]))
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        assert bounds.classify(c, turn, np.array([0.003 + margin]))[1][0] == expected


def test_a_pierced_capsule_blocks_by_its_depth() -> None:
    """A vertical link (r_f = 5 mm) from z = −2 cm to 5 cm through a flat disk
    (r = 3 cm) 1.5 cm from the disk's centre: the capsule is pierced r_f +
    min(1.5 cm to the rim, 2 cm to the nearer end) = 2 cm deep. The crossing test
    (min(2, 5, 1.5) cm) and the distance test (r_f) block less: between 1.5 and
    2 cm the depth alone blocks, pinned to ±SAFETY/2."""
    bounds = DiskBounds(one_link([0.0, 0.0, -0.02], [0.0, 0.0, 0.05], 0.005), 0.03)
    c, turn = np.array([[0.015, 0.0, 0.0]]), frames(np.array([[0.0, 0.0, 1.0]]))
    assert not bounds._segments_cross_disk(c, turn[:, :, 2], np.array([0.016]))[0]
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        assert bounds.classify(c, turn, np.array([0.02 + margin]))[1][0] == expected


def test_a_link_that_does_not_cross_the_disk_is_not_a_crossing() -> None:
    """A link passing beside the rim (m < 0), and one ending above the plane."""
    beside = DiskBounds(one_link([0.05, 0.0, -0.02], [0.05, 0.0, 0.02]), 0.03)
    above = DiskBounds(one_link([0.0, 0.0, 0.01], [0.0, 0.0, 0.05]), 0.03)
    c, n, small = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.array([1e-4])
    assert not beside._segments_cross_disk(c, n, small)[0]
    assert not above._segments_cross_disk(c, n, small)[0]


SQUARE = np.array([[0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0],
                   [-0.05, -0.05, 0.0]])


def square_palm(lift: float = 0.0) -> HandShape:
    """A square palm of half side 5 cm in z = ``lift`` and one link far above it."""
    return HandShape(np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.1]]), FINGER,
                     SQUARE + np.array([0.0, 0.0, lift]))


@pytest.mark.parametrize(("height", "beta", "shift", "lift"), [
    (0.005, math.pi / 6, 0.01, 0.0),     # h₊ = 2 cm, h₋ = −1 cm: h₋ decides
    (-0.004, math.pi / 4, 0.03, 0.01),   # q near the edge y = 5 cm: its depth decides
    (0.012, math.pi / 3, -0.03, -0.02),  # q near the edge y = −5 cm: its depth decides
])
def test_a_disk_crossing_the_palm_blocks_exactly_below_its_threshold(
        height: float, beta: float, shift: float, lift: float) -> None:
    """The disk (r = 3 cm) tilted by β about x, centre at (0, shift, lift + height)
    over the square palm in z = lift: its steepest diameter meets the palm's plane
    at q = c − (h / sin β) ŵ; with h± = h ± r sin β and d the depth of q in the
    square, blocked when Δ + SAFETY < min(h₊, −h₋, d sin β), pinned to ±SAFETY/2."""
    bounds = DiskBounds(square_palm(lift), 0.03)
    n = np.array([[0.0, -math.sin(beta), math.cos(beta)]])
    c = np.array([[0.0, shift, lift + height]])
    w = np.array([0.0, math.cos(beta), math.sin(beta)])  # steepest direction, rising
    q = c[0] - height / math.sin(beta) * w
    assert abs(q[2] - lift) < 1e-15
    depth = 0.05 - max(abs(q[0]), abs(q[1]))
    r_sin = 0.03 * math.sin(beta)
    threshold = min(height + r_sin, r_sin - height, depth * math.sin(beta))
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        found = bounds._disk_crosses_palm(c, n, np.array([threshold + margin]))[0]
        assert found == expected, (threshold, margin)
    assert bounds.classify(c, frames(n), np.array([0.5 * threshold]))[1][0]


def test_a_flat_disk_and_a_disk_beside_the_palm_do_not_cross_it() -> None:
    bounds = DiskBounds(square_palm(), 0.03)
    small = np.array([1e-4])
    flat = bounds._disk_crosses_palm(np.array([[0.0, 0.0, 0.001]]),
                                     np.array([[0.0, 0.0, 1.0]]), small)
    beside = bounds._disk_crosses_palm(np.array([[0.09, 0.0, 0.0]]),
                                       np.array([[0.0, -1.0, 0.0]]), small)
    assert not flat[0] and not beside[0]


@pytest.mark.parametrize(("centre", "axis", "expected"), [
    # Flat, 2 cm above the palm's inside: the plane's distance.
    ([0.0, 0.0, 0.02], [0.0, 0.0, 1.0], 0.02),
    # Upright beside the palm, its rim 1 cm beyond the edge x = 5 cm: the
    # separating direction x gives it.
    ([0.09, 0.0, 0.0], [0.0, 1.0, 0.0], 0.01),
    # Flat, beside and above the palm's corner: √(1² + 1²) cm to the corner.
    ([0.05 + 0.01 / math.sqrt(2) + 0.03 / math.sqrt(2), 0.05 + 0.01 / math.sqrt(2)
      + 0.03 / math.sqrt(2), 0.01], [0.0, 0.0, 1.0], math.hypot(0.01, 0.01)),
    # Upright above the palm, its lowest point 1.5 cm above it.
    ([0.0, 0.0, 0.045], [1.0, 0.0, 0.0], 0.015),
])
def test_the_disk_palm_bound_on_closed_cases(centre: list[float], axis: list[float],
                                             expected: float) -> None:
    """The palm's lower bound against distances computed by hand: at most the
    true distance, within the tolerance of it; the same with palm and disk lifted
    by 1 cm."""
    for lift in (0.0, 0.01):
        bounds = DiskBounds(square_palm(lift), 0.03)
        c, n = np.array([centre]) + np.array([0.0, 0.0, lift]), np.array([axis])
        found = bounds._disk_palm_lower(c, n, TOLERANCE, np.array([[1.0]]))[0]
        assert expected - TOLERANCE - 1e-9 <= found <= expected + 1e-12, lift


def test_the_depth_bound_ignores_a_palm_outside_z_zero() -> None:
    """A palm lifted to z = 2 cm and a disk (r = 3 cm) at the origin tilted by
    0.6 rad: its highest point stays 2 − 3 sin 0.6 ≈ 0.31 cm below the palm, so
    a cell of Δ = 1 cm about it is not blocked (some of its poses are free), though
    a depth bound that took the palm to lie in z = 0 would find the disk cutting
    it 3 sin 0.6 ≈ 1.7 cm > Δ deep. With the palm in z = 0 the same cell is blocked."""
    tilt = np.array([[0.0, -math.sin(0.6), math.cos(0.6)]])
    for lift, expected in ((0.02, False), (0.0, True)):
        bounds = DiskBounds(square_palm(lift), 0.03)
        lower, blocked = bounds.classify(np.zeros((1, 3)), frames(tilt), np.array([0.01]))
        assert blocked[0] == expected
    assert lower[0] <= 0.0  # (the palm in z = 0) and the lifted one's bound is below Δ:
    assert DiskBounds(square_palm(0.02), 0.03).lower(np.zeros((1, 3)), frames(tilt),
                                                     TOLERANCE)[0] < 0.01


def test_circle_half_extents_are_the_sampled_extents() -> None:
    """R √(1 − n_k²) + tube along each axis: the largest |x_k − c_k| over 3600
    samples of the circle, plus the tube."""
    shape, _ = small_hand()
    axes = units(np.random.default_rng(5), 6)
    e1, e2 = plane_basis(axes)
    phi = 2.0 * math.pi * np.arange(3600) / 3600
    for bounds, tube in ((DiskBounds(shape, 0.03), 0.0), (TorusBounds(shape, 0.03, 0.004),
                                                          0.004)):
        circle = 0.03 * (np.cos(phi)[None, :, None] * e1[:, None]
                         + np.sin(phi)[None, :, None] * e2[:, None])
        sampled = np.abs(circle).max(axis=1) + tube
        found = bounds.half_extent(frames(axes))
        assert np.all(found >= sampled - 1e-12) and np.all(found <= sampled + 1e-7)
        # An axis a rounding error longer than 1 (a product of rotations): R · 0 along it.
        long = np.eye(3)[None].copy()
        long[0, 2, 2] = np.nextafter(1.0, 2.0)
        np.testing.assert_allclose(bounds.half_extent(long)[0], [0.03 + tube, 0.03 + tube, tube],
                                   rtol=0.0, atol=1e-12)


def test_circle_orientation_cells_are_no_wider_than_asked() -> None:
    shape, _ = small_hand()
    for angle in (0.8, 0.3, 0.1):
        cells = DiskBounds(shape, 0.03).orientations(angle)
        assert cells.count == axis_cells(level_for(angle)).count
        assert float(np.max(cells.radius)) <= angle


def test_disk_and_torus_bounds_describe_their_objects() -> None:
    shape, _ = small_hand()
    disk, torus = DiskBounds(shape, 0.03), TorusBounds(shape, 0.03, 0.004)
    assert (disk.kind, disk.oriented, disk.contains_centre) == ("disk", True, True)
    assert (torus.kind, torus.oriented, torus.contains_centre) == ("torus", True, False)
    assert disk.reach == 0.03 and disk.wall == FINGER
    assert torus.reach == pytest.approx(0.034) and torus.wall == pytest.approx(0.004 + FINGER)
    assert not disk.full_rotation and disk.path_clearance is None


# --- the torus --------------------------------------------------------------------------------

def test_torus_bounds_are_sound_tight_and_block_only_colliding_cells() -> None:
    """lower ≤ the distance attained by core samples less the tube, ≥ the tests'
    own lower bound less the tolerance; each blocked cell (Δ = 3 mm) collides at
    three poses moved within it (core samples inside a body by more than the tube)."""
    shape, own = small_hand()
    core, tube = 0.025, 0.004
    bounds = TorusBounds(shape, core, tube)
    body = Body("torus", core, tube)
    rng = np.random.default_rng(6)
    centres = near_the_hand(rng, own, 200, 0.025)
    axes = units(rng, len(centres))
    lower = bounds.lower(centres, frames(axes), TOLERANCE)
    assert np.all(lower <= clearance_upper(own, body, centres, axes) + 1e-12)
    own_lower = own.torus_clearance(centres, axes, core, tube)
    assert np.all(lower >= own_lower - TOLERANCE - 1e-12)
    delta = 0.003
    coarse, blocked = bounds.classify(centres, frames(axes), np.full(len(centres), delta),
                                      TOLERANCE)
    # Tight where it decides: below Δ and not blocked.
    near = (own_lower < delta) & ~blocked
    assert near.sum() > 10
    assert np.all(coarse[near] >= own_lower[near] - TOLERANCE - 1e-12)
    counts = reach.counter("test_object_bounds: torus cells")
    counts.update(cases=len(centres), blocked=int(blocked.sum()))
    reach.require(counts, "blocked")
    for i in np.flatnonzero(blocked)[:30].tolist():
        poses = [moved(rng, centres[i], axes[i], delta, core + tube) for _ in range(3)]
        c, n = np.array([p for p, _ in poses]), np.array([q for _, q in poses])
        assert np.all(clearance_upper(own, body, c, n) < 0.0), (centres[i], axes[i])


def test_a_torus_is_blocked_by_a_link_exactly_deeper_than_delta() -> None:
    """A zero-thickness link running radially away from the core circle (R = 3 cm,
    in z = 0), its start D = 2 mm outside it: the nearest core point is at D, the
    link's start (a sampled end). With the tube t = 4 mm, blocked when
    D < t − Δ − SAFETY, pinned to ±SAFETY/2; and the lower bound is D − t."""
    bounds = TorusBounds(one_link([0.032, 0.0, 0.0], [0.1, 0.0, 0.0]), 0.03, 0.004)
    c, turn = np.zeros((1, 3)), frames(np.array([[0.0, 0.0, 1.0]]))
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        assert bounds.classify(c, turn, np.array([0.002 + margin]))[1][0] == expected
    assert bounds.lower(c, turn, TOLERANCE)[0] == pytest.approx(0.002 - 0.004, abs=1e-12)


def test_a_flat_torus_over_the_palm_is_blocked_exactly_deeper_than_delta() -> None:
    """A flat torus (core 3 cm, tube 4 mm) whose core lies H = 1 mm above the square
    palm's inside: every core point is at H, so blocked when H < t − Δ − SAFETY,
    pinned to ±SAFETY/2."""
    bounds = TorusBounds(square_palm(), 0.03, 0.004)
    c, turn = np.array([[0.0, 0.0, 0.001]]), frames(np.array([[0.0, 0.0, 1.0]]))
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        assert bounds.classify(c, turn, np.array([0.003 + margin]))[1][0] == expected


def test_circle_palm_bounds_stay_below_a_crossing() -> None:
    """Circles (R = 3 cm) crossing the square palm's plane over its inside, at
    random phases: the true distance is 0, so the lower bound of 16 samples must
    be ≤ 0 though the samples miss the crossing by up to R π / 16."""
    rng = np.random.default_rng(8)
    count = 200
    axes = units(rng, count) * [1.0, 1.0, 0.2]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    centres = np.column_stack([rng.uniform(-0.01, 0.01, (count, 2)),
                               rng.uniform(-0.02, 0.02, count)])
    lower, upper = circle_polygon_bounds(SQUARE, centres, axes, 0.03, 16)
    assert np.all(lower <= 1e-12)
    # A quarter at least miss it by more than R / (16 π): a slack that small would fail.
    assert np.mean(upper > 0.03 / (16 * math.pi)) > 0.25


def test_a_torus_through_the_palm_is_blocked_and_one_above_it_is_not() -> None:
    """An upright torus (core 3 cm, tube 4 mm) centred in the square palm's plane
    cuts it (core points 3 cm inside the palm); lifted so its lowest point is
    1 cm above the palm its bound (Δ = 12 mm: refined) is that, within the tolerance."""
    bounds = TorusBounds(square_palm(), 0.03, 0.004)
    upright = frames(np.array([[1.0, 0.0, 0.0]]))
    assert bounds.classify(np.zeros((1, 3)), upright, np.array([0.003]))[1][0]
    lower, blocked = bounds.classify(np.array([[0.0, 0.0, 0.044]]), upright, np.array([0.012]),
                                     TOLERANCE)
    assert not blocked[0] and 0.01 - TOLERANCE - 1e-9 <= lower[0] <= 0.01 + 1e-12


# --- the table of kinds -----------------------------------------------------------------------

def test_bounds_for_each_kind_and_a_registered_one() -> None:
    shape, _ = small_hand()
    sphere = bounds_for(shape, Sphere(0.02))
    disk = bounds_for(shape, Disk(0.03))
    torus = bounds_for(shape, Torus(0.08, 0.04))
    assert isinstance(sphere, SphereBounds) and sphere.radius == 0.02
    assert isinstance(disk, DiskBounds) and disk.radius == 0.03
    assert isinstance(torus, TorusBounds)
    assert (torus.radius, torus.tube) == pytest.approx((0.03, 0.01))

    class Blob:
        shape = "blob"

    assert not bounded(Blob())
    with pytest.raises(UnsupportedProblemError, match="blob"):
        bounds_for(shape, Blob())  # type: ignore[arg-type]
    register(Blob, lambda shape, obj: SphereBounds(shape, 0.01))
    try:
        assert bounded(Blob())
        assert bounds_for(shape, Blob()).reach == 0.01  # type: ignore[arg-type]
    finally:
        _BOUNDS.pop(Blob)
