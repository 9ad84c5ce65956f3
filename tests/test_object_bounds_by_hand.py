"""The disk bounds' thresholds pinned on placements computed by hand: which
pairs the distance search refines (``relevant`` and ``blocking``), the
strict comparisons at exactly −Δ − SAFETY, the depth test on the numpy path
(:meth:`DiskBounds._bounds` with ``deep``), and the palm's separating
direction taken horizontally from the polygon.

Each case is a flat disk (normal e_z, r = 3 cm) or an upright one, a link far
from it or a single link near it, and the square palm of half side 5 cm in
z = 0 or a palm segment 8 m away (see tests/test_object_bounds.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import test_object_bounds as placed
from test_object_bounds import FINGER

from cageopt.geometry import distances
from cageopt.geometry.tolerances import SAFETY
from cageopt.proofs.bounds import DiskBounds

RADIUS = 0.03
TOLERANCE = 1e-5
UP = np.array([[0.0, 0.0, 1.0]])


def one_link(start: list[float], end: list[float], radius: float) -> DiskBounds:
    """The disk's bounds for a hand of one link (capsule ``radius``) and a palm
    segment far away."""
    return DiskBounds(placed.one_link(start, end, radius), RADIUS)


def square_palm() -> DiskBounds:
    """The square palm in z = 0 and one link 1 m above it."""
    return DiskBounds(placed.square_palm(), RADIUS)


def refined_pairs(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the segment–disk pairs handed to the distance search."""
    seen: list[int] = []
    search = distances.paired_segment_disk_bounds

    def counted(starts, ends, *rest):  # type: ignore[no-untyped-def]
        seen.append(len(starts))
        return search(starts, ends, *rest)

    monkeypatch.setattr(distances, "paired_segment_disk_bounds", counted)
    return seen


def test_a_link_whose_end_value_bound_is_delta_is_refined_and_the_cell_is_free() -> None:
    """A link 1 cm long held level 2 cm above the disk's inside: its distance is
    2 cm all along, its end-value bound (2 + 2 − 1) / 2 = 1.5 cm. With
    Δ = 1.5 cm − r_f the pair is relevant (the bound is not above Δ + r_f +
    SAFETY): the search gives 2 cm, the cell's bound 2 cm − r_f > Δ (free);
    without the search the bound would be Δ itself."""
    radius = 0.005
    bounds = one_link([-0.005, 0.0, 0.02], [0.005, 0.0, 0.02], radius)
    delta = 0.5 * (0.02 + 0.02 - 0.01) - radius
    lower, blocked = bounds._bounds(np.zeros((1, 3)), UP, np.array([delta]), TOLERANCE)
    assert not blocked[0]
    assert 0.02 - radius - TOLERANCE <= lower[0] <= 0.02 - radius + 1e-12


def test_a_palm_edge_whose_end_value_bound_is_delta_is_refined() -> None:
    """A flat disk 5 cm above the square palm's centre: each edge's ends are
    e = √((5√2 − 3)² + 5²) cm from the disk, its end-value bound e − 5 cm
    (≈ 1.45 cm) while the palm's plane is 5 cm below. With Δ that bound, every
    edge is refined (its true distance ≥ 5 cm) and the palm's bound is the
    plane's 5 cm: the cell is free; unrefined edges would hold it at Δ."""
    bounds = square_palm()
    corner = math.hypot(math.hypot(0.05, 0.05) - RADIUS, 0.05)
    delta = corner - 0.05
    lower, blocked = bounds._bounds(np.array([[0.0, 0.0, 0.05]]), UP, np.array([delta]),
                                    TOLERANCE)
    assert not blocked[0]
    assert 0.05 - TOLERANCE <= lower[0] <= 0.05 + 1e-12


def test_a_link_end_at_exactly_its_radius_less_delta_is_refined_not_blocked() -> None:
    """A link leaving the rim level at D = 5 mm over it, outwards: its nearest
    point is its start, at D; its end-value bound (D + √(L² + D²) − L) / 2 is
    below D. With D − r_f = −Δ exactly the pair's upper bound is not below
    the blocking threshold r_f − Δ − SAFETY: it is searched, the cell's bound is
    −Δ within the tolerance, and the cell is not blocked (strictly below only)."""
    height, length = 0.005, 0.04
    bounds = one_link([RADIUS, 0.0, height], [RADIUS + length, 0.0, height], FINGER)
    delta = FINGER - height
    assert 0.5 * (height + math.hypot(length, height) - length) - FINGER < -delta - 1e-3
    lower, blocked = bounds._bounds(np.zeros((1, 3)), UP, np.array([delta]), TOLERANCE)
    assert not blocked[0]
    assert -delta - TOLERANCE <= lower[0] <= -delta + 1e-12


def test_blocking_is_strict_at_exactly_minus_delta_less_safety() -> None:
    """A link rising from D = 5 mm over a flat disk's centre: distance D
    exactly. With Δ chosen so that D − r_f equals −Δ − SAFETY in floating point,
    the cell is not blocked; the next smaller Δ (−Δ − SAFETY above D − r_f) blocks it."""
    height = 0.005
    bounds = one_link([0.0, 0.0, height], [0.0, 0.0, 0.1], FINGER)
    gap = height - FINGER
    delta = -gap - SAFETY
    while -delta - SAFETY != gap:
        delta = np.nextafter(delta, 1.0 if -delta - SAFETY > gap else -1.0)
    less = np.nextafter(delta, 0.0)
    while -less - SAFETY == gap:
        less = np.nextafter(less, 0.0)
    for motion, expected in ((delta, False), (less, True)):
        assert bounds._bounds(np.zeros((1, 3)), UP, np.array([motion]), TOLERANCE)[1][0] \
            == expected


def test_pairs_their_ends_block_are_not_searched(monkeypatch: pytest.MonkeyPatch) -> None:
    """A link rising from 1 mm over a flat disk's centre (r_f = 8 mm, Δ = 1 mm):
    its start's distance is below r_f − Δ − SAFETY, the cell is blocked by it and
    the pair needs no search; a link rising from 6 mm (= r_f − Δ − 1 mm) is
    searched as well if its end lies exactly on the threshold (7 mm)."""
    seen = refined_pairs(monkeypatch)
    deep = one_link([0.0, 0.0, 0.001], [0.0, 0.0, 0.1], FINGER)
    assert deep._bounds(np.zeros((1, 3)), UP, np.array([0.001]), TOLERANCE)[1][0]
    assert seen == []
    edge = one_link([0.0, 0.0, 0.007], [0.0, 0.0, 0.1], FINGER)
    assert not edge._bounds(np.zeros((1, 3)), UP, np.array([0.001]), TOLERANCE)[1][0]
    assert seen == [1]


def test_the_numpy_depth_test_blocks_exactly_deeper_than_delta() -> None:
    """The capsule pierced 2 cm deep of tests/test_object_bounds.py (r_f = 5 mm,
    the link 1.5 cm from the disk's centre, 2 cm to its nearer end), on the
    numpy path: blocked with Δ 1.5 SAFETY below the depth, not 0.5 SAFETY below."""
    bounds = one_link([0.0, 0.0, -0.02], [0.0, 0.0, 0.05], 0.005)
    c = np.array([[0.015, 0.0, 0.0]])
    for margin, expected in ((-1.5 * SAFETY, True), (-0.5 * SAFETY, False)):
        assert bounds._bounds(c, UP, np.array([0.02 + margin]), TOLERANCE)[1][0] == expected


def test_a_single_pose_cutting_the_palm_beside_its_crossing_point_is_blocked() -> None:
    """A disk tilted 45° about x, centred at (6, 0, 0) cm on the palm's plane:
    its steepest diameter meets the plane at its centre, outside the square
    (the crossing test says no), but its chord x ∈ [3, 9] cm cuts the palm
    from x = 3 to 5 cm, 1 cm deep at x = 4 cm (ρ_D = ρ_P = 1 cm): a depth of
    at least 1 cm × sin 45° > 0. Its palm bound is 0 (it touches the palm), so
    the depth test blocks it even for Δ = 0."""
    bounds = square_palm()
    c = np.array([[0.06, 0.0, 0.0]])
    n = np.array([[0.0, -math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    assert not bounds._disk_crosses_palm(c, n, np.zeros(1))[0]
    lower, blocked = bounds._bounds(c, n, np.zeros(1), TOLERANCE)
    assert lower[0] <= 0.0 and blocked[0]


def test_the_palm_separation_along_the_horizontal_offset_with_no_edge_searched() -> None:
    """An upright disk (normal e_x) centred 1 cm beside the edge x = 5 cm and
    1 cm above the plane: it reaches z = 0 and its nearest palm point is on the
    edge, 1 cm away. With no edge searched (nothing relevant) the edges' end
    values and the plane bound nothing, and the corner's direction separates
    nothing; the polygon's horizontal offset to the centre's foot (e_x)
    separates the disk (x ≥ 6 cm) from the palm (x ≤ 5 cm) by exactly 1 cm."""
    bounds = square_palm()
    c, n = np.array([[0.06, 0.0, 0.01]]), np.array([[1.0, 0.0, 0.0]])
    found = bounds._disk_palm_lower(c, n, TOLERANCE, np.array([[-1.0]]))[0]
    assert found == pytest.approx(0.01, abs=1e-12)
