"""Hand-computed values of the circle, disk and polygon bounds of
``cageopt.geometry.distances``: disks and circles in the z = 0 plane, segments
whose end distances and crude bounds are written out by hand, and polygons far
from the origin whose normal must survive the rounding of large coordinates.
"""

from __future__ import annotations

import math

import numpy as np
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from own_geometry import point_disk

from cageopt.geometry.distances import (
    circle_polygon_bounds,
    polygon_normal,
    samples_for,
    segment_disk_bounds,
)
from cageopt.geometry.rotations import perpendicular_basis

Z = np.array([[0.0, 0.0, 1.0]])
ORIGIN = np.zeros((1, 3))


def test_distances_samples_for_bound_a_point_and_a_small_circle() -> None:
    # A point circle needs one sample; a small one the floor of 16; else ⌈π R / tol⌉.
    assert samples_for(0.0, 1e-3) == 1
    assert samples_for(1e-3, 1.0) == 16
    assert samples_for(1.0, 0.01) == 315


def test_distances_polygon_normal_bound_far_from_the_origin() -> None:
    # A unit quadrilateral in the plane x + y + z = const, 1e15 m from the origin
    # (integer corners: exact in floats). Edges (1, −1, 0) then (0, 2, −2): its
    # normal is (1, 1, 1)/√3. Only centring on its own mean keeps the cross
    # products small enough for the rounding at 1e15 (an ulp of 0.125) to cancel.
    quad = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, -2.0], [0.0, 1.0, -1.0]])
    for offset in ([1e15, 0.0, 0.0], [1e15, 3e14, -2e14]):
        normal = polygon_normal(quad + np.array(offset))
        assert np.allclose(normal, np.ones(3) / math.sqrt(3.0), atol=1e-9)


def test_distances_circle_polygon_bound_from_two_samples() -> None:
    # Unit circle about the origin in z = 0; two samples sit at ±u. A triangle
    # with its nearest corner at −3u: the sample −u is 2 m from it, +u 4 m; any
    # other sample (e.g. −v) would be farther than 2 m.
    (u,), (v,) = perpendicular_basis(Z)
    triangle = np.array([-3.0 * u, -4.0 * u + v, -4.0 * u - v])
    lower, upper = circle_polygon_bounds(triangle, ORIGIN, Z, 1.0, 2)
    assert np.allclose(upper, [2.0], atol=1e-12)
    assert np.allclose(lower, [2.0 - math.pi / 2.0], atol=1e-12)


def test_distances_disk_bounds_unrefined_by_hand() -> None:
    # Unit disk about the origin, normal +z. With relevant = −1 no pair is
    # refined: lower = max((g0 + g1 − |b − a|) / 2, 0), upper = min(g0, g1), and
    # the reported parameter is the nearer end (0 on a tie).
    a = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 6.0], [-3.0, 0.0, 1.0]])
    b = np.array([[0.0, 0.0, 6.0], [0.0, 0.0, 5.0], [3.0, 0.0, 1.0]])
    where: list[np.ndarray] = []
    lower, upper = segment_disk_bounds(a, b, ORIGIN, Z, 1.0, 1e-6, relevant=-1.0, where=where)
    root5 = math.sqrt(5.0)  # from (±3, 0, 1): 2 m out radially, 1 m up
    assert np.allclose(lower, [[5.0, 5.0, max(root5 - 3.0, 0.0)]], atol=1e-12)
    assert np.allclose(upper, [[5.0, 5.0, root5]], atol=1e-12)
    assert np.array_equal(where[0], [[0.0, 1.0, 0.0]])


def test_distances_disk_bounds_not_refined_below_blocking() -> None:
    # The segment at height 1 over the unit disk is 1 m away (refined), but its
    # upper bound √5 is below blocking = 100: left crude, lower 0 and upper √5.
    a, b = np.array([[-3.0, 0.0, 1.0]]), np.array([[3.0, 0.0, 1.0]])
    lower, upper = segment_disk_bounds(a, b, ORIGIN, Z, 1.0, 1e-6, blocking=100.0)
    assert np.allclose(lower, [[0.0]]) and np.allclose(upper, [[math.sqrt(5.0)]])
    lower, upper = segment_disk_bounds(a, b, ORIGIN, Z, 1.0, 1e-6)
    assert np.allclose(lower, [[1.0]], atol=1e-5) and np.allclose(upper, [[1.0]], atol=1e-5)


def test_distances_disk_bounds_are_within_their_tolerance_of_the_sampled_distance() -> None:
    """The promise of ``segment_disk_bounds``: lower within ``tolerance`` of the
    truth. Segments centred within 2 cm of the origin (a ≈ −b, so the steps
    must come from the segments' own length |b − a|, not from |b + a|); the
    truth from the test's own point–disk distance at 20,001 points (within
    |b − a| / 40,000 above it). Most segments miss the disk, where the lower
    bound comes from the search and not from the clamp at 0."""
    reached = reach.counter("test_distances_by_hand: disk bound tolerance")

    @settings(max_examples=60, deadline=None)
    @given(st.floats(0.02, 0.3), st.floats(-0.02, 0.02), st.floats(-0.02, 0.02),
           st.floats(0.02, 0.15), st.integers(0, 2**31 - 1))
    def check(half: float, rise: float, shift: float, radius: float, seed: int) -> None:
        rng = np.random.default_rng(seed)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        # The disk sits 3 cm beside the origin, so most segments through it miss it.
        disk = np.array([[0.0, 0.03, 0.0]]) + 0.05 * rng.uniform(-1.0, 1.0, (1, 3))
        centre = np.array([shift, 0.5 * shift, rise])
        a, b = centre - half * direction, centre + half * direction
        tolerance = 1e-4
        lower, upper = segment_disk_bounds(a[None], b[None], disk, normal[None], radius,
                                           tolerance)
        points = a + np.linspace(0.0, 1.0, 20_001)[:, None] * (b - a)
        sampled = float(point_disk(points, disk, normal[None], radius).min())
        slack = 2.0 * half / 40_000 + 1e-12
        assert lower[0, 0] <= sampled + 1e-12 and upper[0, 0] >= sampled - slack
        assert sampled - lower[0, 0] <= tolerance + slack
        reached["cases"] += 1
        reached["off the disk"] += int(lower[0, 0] > 0.0)

    check()
    reach.require(reached, "off the disk")
