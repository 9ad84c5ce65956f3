"""The exact point distances of ``cageopt.geometry.distances`` (point–segments,
point–convex polygon) and the sphere clearance built on them, against the
tests' own computation: each polygon is drawn in its own plane's frame, where
the distance is √(h² + d²), h the height above the plane and d the in-plane
distance to the polygon (0 inside, by the sign of every edge's cross product;
else the nearest edge's), written out here with no cageopt code.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from own_geometry import OwnHand, point_segment
from scipy.spatial.transform import Rotation

from cageopt.geometry.distances import (
    BLOCK,
    circle_samples,
    nearest_segment_distance,
    point_polygon_distance,
    point_segment_distance,
    segment_circle_bounds,
)
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import Hand

#: Agreement of two exact computations of one distance [m] (rounding only).
EXACT = 1e-12


def in_plane_distance(xy: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """(P,) in-plane distances from (P, 2) points to the counter-clockwise convex
    polygon with (n, 2) ``corners``: 0 inside."""
    inside = np.ones(len(xy), dtype=bool)
    edges = []
    for i in range(len(corners)):
        a, b = corners[i], corners[(i + 1) % len(corners)]
        inside &= (b[0] - a[0]) * (xy[:, 1] - a[1]) - (b[1] - a[1]) * (xy[:, 0] - a[0]) >= 0.0
        t = np.clip((xy - a) @ (b - a) / float((b - a) @ (b - a)), 0.0, 1.0)
        edges.append(np.hypot(*(xy - a - t[:, None] * (b - a)).T))
    return np.where(inside, 0.0, np.min(edges, axis=0))


@st.composite
def polygons_and_points(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A convex polygon on a circle (3–8 corners at sorted angles) in a random
    plane, and points about it: its (n, 2) corners in its own frame, the (n, 3)
    vertices in space, and (P, 3) points given in the polygon's frame."""
    count = draw(st.integers(3, 8))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, count))
    radius = rng.uniform(0.02, 0.2)
    corners = radius * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    # Half the points above the polygon's inside, half beside it or beyond its corners.
    points = np.concatenate([rng.uniform(-0.4, 0.4, (8, 2)) * radius,
                             rng.uniform(-1.5, 1.5, (8, 2)) * radius])
    heights = rng.choice([0.0, 1.0], 16) * rng.uniform(-0.1, 0.1, 16)
    return corners, rng.uniform(-1.0, 1.0, 3), np.column_stack([points, heights])


def test_point_polygon_distance_is_the_distance_in_the_polygons_own_frame() -> None:
    """Random convex polygons in random planes, either vertex order; a quarter of
    the points at least fall over the polygon and a quarter beside it."""
    reached = reach.counter("test_distances: point-polygon")

    @settings(max_examples=60, deadline=None)
    @given(polygons_and_points(), st.booleans())
    def check(case: tuple[np.ndarray, np.ndarray, np.ndarray], clockwise: bool) -> None:
        corners, rotvec, local = case
        turn = Rotation.from_rotvec(rotvec)
        shift = np.array([0.3, -0.1, 0.2])
        vertices = turn.apply(np.column_stack([corners, np.zeros(len(corners))])) + shift
        points = turn.apply(local) + shift
        flat = in_plane_distance(local[:, :2], corners)
        found = point_polygon_distance(points, vertices[::-1] if clockwise else vertices)
        np.testing.assert_allclose(found, np.hypot(local[:, 2], flat), rtol=0.0, atol=EXACT)
        reached["cases"] += len(points)
        reached["over the polygon"] += int(np.sum(flat == 0.0))
        reached["beside it"] += int(np.sum(flat > 0.0))

    check()
    reach.require(reached, "over the polygon", "beside it")


def test_a_two_vertex_polygon_is_its_segment() -> None:
    """n = 2: the distance to the segment (a point beyond an end: to that end)."""
    a, b = np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.0, 0.0])
    points = np.array([[0.05, 0.03, 0.04], [0.13, 0.0, 0.04], [-0.03, 0.04, 0.0]])
    np.testing.assert_allclose(point_polygon_distance(points, np.stack([a, b])),
                               [0.05, 0.05, 0.05], rtol=0.0, atol=EXACT)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 7), st.booleans())
def test_nearest_segment_distance_is_the_least_of_each_segments_distance_less_its_thickness(
        seed: int, segments: int, point_segment_too: bool) -> None:
    """Against the tests' own point–segment distance, segment by segment, over
    more points than one block (BLOCK + 5: the last block is short) and with a
    segment of length 0 among them when drawn."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-0.1, 0.1, (segments, 3))
    b = a + rng.uniform(-0.1, 0.1, (segments, 3))
    if point_segment_too:
        b[0] = a[0]
    thickness = rng.uniform(0.0, 0.02, segments)
    points = rng.uniform(-0.2, 0.2, (BLOCK + 5, 3))
    each = np.stack([np.linalg.norm(points - a[k], axis=1) if point_segment_too and k == 0
                     else point_segment(points, a[k], b[k]) for k in range(segments)])
    expected = (each - thickness[:, None]).min(axis=0)
    found = nearest_segment_distance(points, a, b, thickness)
    np.testing.assert_allclose(found, expected, rtol=0.0, atol=EXACT)
    np.testing.assert_allclose(nearest_segment_distance(points, a, b), each.min(axis=0),
                               rtol=0.0, atol=EXACT)


def test_a_point_beyond_either_end_is_nearest_that_end() -> None:
    """t is clipped to [0, 1]: beyond b the nearest point is b, before a it is a."""
    a, b = np.array([[0.0, 0.0, 0.0]]), np.array([[0.1, 0.0, 0.0]])
    points = np.array([[0.14, 0.03, 0.0], [-0.03, 0.0, 0.04], [0.05, 0.0, 0.02]])
    np.testing.assert_allclose(nearest_segment_distance(points, a, b), [0.05, 0.05, 0.02],
                               rtol=0.0, atol=EXACT)
    for k, expected in enumerate([0.05, 0.05, 0.02]):  # one point: one short block
        assert abs(nearest_segment_distance(points[k:k + 1], a, b)[0] - expected) < EXACT


@settings(max_examples=20, deadline=None)
@given(st.lists(st.floats(0.0, 1.4), min_size=3, max_size=3), st.integers(0, 2**32 - 1))
def test_sphere_clearance_is_the_own_hands_exact_clearance(theta: list[float], seed: int
                                                           ) -> None:
    """The paper's hand (4 fingers, three 0.1 m links, r_f = 1 cm) at θ̄: every
    centre's clearance as the tests' own hand computes it."""
    hand = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, 1.6]] * 3))
    shape = HandShape.of(hand, np.array(theta))
    own = OwnHand(4, 0.1, [0.1] * 3, 0.01, theta)
    centres = np.random.default_rng(seed).uniform(-0.3, 0.3, (BLOCK + 7, 3)) * [1, 1, 0.5]
    np.testing.assert_allclose(shape.sphere_clearance(centres, 0.03),
                               own.sphere_clearance(centres, 0.03), rtol=0.0, atol=EXACT)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_point_segment_distance_is_the_own_distance(seed: int, degenerate: bool) -> None:
    """Random segments anywhere (every coordinate of both ends matters), and a
    segment of length 0 (its point) when drawn."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-0.1, 0.1, 3)
    b = a.copy() if degenerate else a + rng.uniform(-0.1, 0.1, 3)
    points = rng.uniform(-0.2, 0.2, (40, 3))
    expected = (np.linalg.norm(points - a, axis=1) if degenerate
                else point_segment(points, a, b))
    np.testing.assert_allclose(point_segment_distance(points, a, b), expected, rtol=0.0,
                               atol=EXACT)


@pytest.mark.parametrize("count", [7, 16])
def test_circle_samples_are_equally_spaced_and_their_cover_is_tight(count: int) -> None:
    """Sample k at angle 2π k / K from the first axis towards the second; every
    point of the circle within the cover 2 R sin(π / 2K) of a sample, and the
    point halfway between two samples at exactly that distance."""
    centre, x, y = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.8]), np.array(
        [1.0, 0.0, 0.0])
    points, cover = circle_samples(centre, x, y, 0.05, count)
    angles = 2.0 * math.pi * np.arange(count) / count
    expected = centre + 0.05 * (np.cos(angles)[:, None] * x + np.sin(angles)[:, None] * y)
    np.testing.assert_allclose(points, expected, rtol=0.0, atol=EXACT)
    dense = 2.0 * math.pi * np.arange(20 * count) / (20 * count)
    circle = centre + 0.05 * (np.cos(dense)[:, None] * x + np.sin(dense)[:, None] * y)
    nearest = np.linalg.norm(circle[:, None] - points[None], axis=2).min(axis=1)
    assert nearest.max() <= cover + EXACT
    assert nearest.max() == pytest.approx(cover, abs=EXACT)  # the halfway point


def test_segment_circle_bounds_are_within_the_tolerance_of_the_sampled_distance() -> None:
    """Lower bounds of segments to circles (R = 0.1 m) at most ``tolerance`` = 1e-4 m
    below the distance of 20001 samples along each segment less their Lipschitz
    slack (≤ 5e-6 m here), and never above it; the same for a single pair (the
    refinement runs while any pair is left)."""
    rng = np.random.default_rng(9)
    c = rng.uniform(-0.1, 0.1, (20, 3))
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    a = rng.uniform(-0.2, 0.2, (10, 3))
    b = a + rng.normal(scale=0.08, size=(10, 3))
    t = np.linspace(0.0, 1.0, 20001)
    for count in (10, 1):
        lower, _ = segment_circle_bounds(a[:count], b[:count], c[:count], n[:count], 0.1, 1e-4)
        for k in range(count):
            points = a[k] + t[:, None] * (b[k] - a[k])
            rel = points[None] - c[:count, None]
            h = np.einsum("mpk,mk->mp", rel, n[:count])
            radial = np.sqrt(np.maximum(np.einsum("mpk,mpk->mp", rel, rel) - h * h, 0.0))
            sampled = np.hypot(h, radial - 0.1).min(axis=1)
            slack = float(np.linalg.norm(b[k] - a[k])) / (2 * (len(t) - 1))
            assert np.all(lower[:, k] <= sampled + 1e-12)
            assert np.all(lower[:, k] >= sampled - slack - 1e-4 - 1e-12)


def test_a_hand_with_a_thinner_finger_keeps_each_links_radius() -> None:
    """The paper's hand written finger by finger, its second finger 4 mm thick
    instead of 1 cm: a sphere at each link's midpoint of finger 2 and of finger 1,
    offset 3 cm from the axis sideways, has clearance 3 cm − r − that finger's
    own radius (the nearest body being that link, by the tests' own hand)."""
    hand = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, 1.6]] * 3))
    model = hand.model
    thin = dataclasses.replace(model.digits[1], radius=0.004)
    model = dataclasses.replace(model, digits=(model.digits[0], thin, *model.digits[2:]))
    theta = np.array([0.3, 0.2, 0.1])
    shape = HandShape.of(model, theta)
    np.testing.assert_array_equal(shape.link_radii, [0.01] * 3 + [0.004] * 3 + [0.01] * 6)
    own = OwnHand(4, 0.1, [0.1] * 3, 0.01, list(theta))
    for finger, radius in ((1, 0.004), (0, 0.01)):
        a, b = own.segments[3 * finger + 1]
        side = np.cross(b - a, [0.0, 0.0, 1.0])
        centre = 0.5 * (a + b) + 0.03 * side / np.linalg.norm(side)
        assert shape.sphere_clearance(centre[None], 0.005)[0] == pytest.approx(
            0.03 - 0.005 - radius, abs=1e-12)


def test_circle_polygon_bounds_sample_the_circle_from_its_first_basis_vector() -> None:
    """Three samples (an odd count: the reflected set would be other points) on a
    circle (r = 3 cm, normal e_z) at the origin; a triangle in its plane whose
    vertex nearest to it lies 1 cm beyond the first sample c + r u (u the
    circle's first basis vector): the upper bound is that 1 cm exactly, the
    lower 1 cm − r π / 3."""
    from cageopt.geometry.distances import circle_polygon_bounds
    from cageopt.geometry.rotations import perpendicular_basis

    normal = np.array([[0.0, 0.0, 1.0]])
    u, v = (w[0] for w in perpendicular_basis(normal))
    tip = 0.04 * u
    triangle = np.array([tip, tip + 0.02 * u + 0.01 * v, tip + 0.02 * u - 0.01 * v])
    lower, upper = circle_polygon_bounds(triangle, np.zeros((1, 3)), normal, 0.03, 3)
    assert upper[0] == pytest.approx(0.01, abs=1e-15)
    assert lower[0] == pytest.approx(0.01 - 0.03 * math.pi / 3, abs=1e-15)


def test_segment_circle_lower_bound_is_within_the_tolerance_when_a_sample_is_nearest() -> None:
    """A segment rising along e_z from 1 cm beyond a circle (r = 3 cm, in z = 0):
    its distance √(d² + z²) is least, d = 1 cm, at its start, a sample; its
    length 1.01 cm over twice the tolerance 10⁻⁴ m is 50.5: 52 samples, and the
    lower bound d − L / (2 · 51) is within the tolerance of d (fewer samples
    would leave it further below)."""
    from cageopt.geometry.distances import segment_circle_bounds

    length, tolerance = 0.0101, 1e-4
    lower, upper = segment_circle_bounds(np.array([[0.04, 0.0, 0.0]]),
                                         np.array([[0.04, 0.0, length]]), np.zeros((1, 3)),
                                         np.array([[0.0, 0.0, 1.0]]), 0.03, tolerance)
    assert upper[0, 0] == pytest.approx(0.01, abs=1e-15)
    assert lower[0, 0] == pytest.approx(0.01 - length / 102, abs=1e-15)
    assert 0.01 - tolerance <= lower[0, 0] <= 0.01
