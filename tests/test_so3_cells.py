"""The SO(3) cells (cageopt.geometry.so3_cells): every rotation lies within its
cell's radius, children tile their parent, the edges are exactly the shared
faces, generic paths cross only edges (the antipodal wrap included), and the
checks used here catch a planted bug.

Rotation angles are measured with scipy's rotations (not the module's
quaternion code); the edges are checked against corner sets (two cells of the
cubed sphere share a 2-dimensional face exactly when they share four corners).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cageopt.geometry.so3_cells import So3Cells, level_for, point_motion, so3_cells


def angles(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """(n,) rotation angles [rad] between quaternion rows [w, x, y, z] (scipy)."""
    ra = Rotation.from_quat(np.atleast_2d(qa), scalar_first=True)
    rb = Rotation.from_quat(np.atleast_2d(qb), scalar_first=True)
    return (ra.inv() * rb).magnitude()


def uniform_rotations(count: int, seed: int) -> np.ndarray:
    """(count, 4) uniform unit quaternions (Shoemake's method, written here)."""
    u1, u2, u3 = np.random.default_rng(seed).random((3, count))
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    return np.stack([b * np.cos(2 * np.pi * u3), a * np.sin(2 * np.pi * u2),
                     a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3)], axis=1)


def radius_violations(cells: So3Cells, quaternions: np.ndarray) -> int:
    """How many rotations are farther from their located cell's centre than its radius."""
    k = cells.locate_all(quaternions)
    return int(np.sum(angles(cells.centres[k], quaternions) > cells.radius[k]))


def chart_box(corners: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """A cell's facet, other axes, and low/high chart coordinates, from its corners."""
    facet = int(np.argmax(np.abs(corners.mean(axis=0))))
    others = np.array([a for a in range(4) if a != facet])
    chart = corners[:, others] / corners[:, facet:facet + 1]
    return facet, others, chart.min(axis=0), chart.max(axis=0)


def holds(corners: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M,) whether rotations (M, 4) lie strictly inside the cell with these corners."""
    facet, others, low, high = chart_box(corners)
    chart = q[:, others] / q[:, facet:facet + 1]
    return np.all((chart > low) & (chart < high), axis=1)


def edge_set(cells: So3Cells) -> set[tuple[int, int]]:
    return {(int(a), int(b)) for a, b in cells.edges}


def path_violations(cells: So3Cells, path: Callable[[np.ndarray], np.ndarray],
                    samples: int) -> tuple[int, int]:
    """(steps between cells that are neither equal nor joined, cells visited) along
    ``path(t)`` (t ∈ [0, 1]) sampled at ``samples`` points, a step between
    non-adjacent cells bisected (up to 40 times) before it counts."""
    joined = edge_set(cells)
    t = np.linspace(0.0, 1.0, samples)
    located = cells.locate_all(path(t))
    bad, visited = 0, {int(located[0])}
    for i in np.flatnonzero(located[1:] != located[:-1]):
        lo, hi, a, b = t[i], t[i + 1], int(located[i]), int(located[i + 1])
        stack = [(lo, hi, a, b)]
        while stack:
            lo, hi, a, b = stack.pop()
            visited.update((a, b))
            if a == b or (min(a, b), max(a, b)) in joined:
                continue
            if hi - lo < 1e-13:
                bad += 1
                continue
            mid = 0.5 * (lo + hi)
            m = int(cells.locate_all(path(np.array([mid])))[0])
            stack += [(lo, mid, a, m), (mid, hi, m, b)]
    return bad, len(visited)


@pytest.mark.parametrize("level", range(6))
def test_uniform_rotations_lie_within_the_radius_of_their_cell(level: int) -> None:
    cells = so3_cells(level)
    q = uniform_rotations(20000, seed=level)
    assert radius_violations(cells, q) == 0
    # Either sign of a quaternion is the same rotation, in the same cell.
    assert np.array_equal(cells.locate_all(q), cells.locate_all(-q))
    # The radius is not loose: sampled rotations come within 10 % of it.
    k = cells.locate_all(q)
    ratio = angles(cells.centres[k], q) / cells.radius[k]
    assert ratio.max() > 0.9


@pytest.mark.parametrize("level", [1, 2, 3, 4])
def test_the_radius_holds_on_every_face_of_a_cell(level: int) -> None:
    cells = so3_cells(level)
    rng = np.random.default_rng(level)
    for k in rng.choice(cells.count, size=12, replace=False):
        corners = cells.corners(int(k))
        _, others, low, high = chart_box(corners)
        # Points on the six faces: one chart coordinate at an end, two random.
        u = rng.uniform(low, high, size=(600, 3))
        axis = rng.integers(0, 3, size=600)
        u[np.arange(600), axis] = np.where(rng.random(600) < 0.5, low[axis], high[axis])
        points = np.ones((600, 4))
        points[:, others] = u
        found = angles(np.repeat(cells.centres[k][None], 600, axis=0), points)
        corner_angles = angles(np.repeat(cells.centres[k][None], 8, axis=0), corners)
        assert found.max() <= cells.radius[k]
        # The radius is the farthest corner (the cap argument), to rounding.
        assert corner_angles.max() == pytest.approx(cells.radius[k], abs=1e-9)


@pytest.mark.parametrize("level", [0, 1, 2, 3])
def test_children_tile_their_parent(level: int) -> None:
    parent, child = so3_cells(level), so3_cells(level + 1)
    rng = np.random.default_rng(10 + level)
    measure = child.measure().reshape(-1, 8).sum(axis=1)
    assert np.allclose(measure, parent.measure(), rtol=1e-9, atol=0.0)
    for k in rng.choice(parent.count, size=min(parent.count, 16), replace=False):
        corners = parent.corners(int(k))
        # Random points of the parent: positive combinations of its corners.
        q = rng.dirichlet(np.ones(8), size=400) @ corners
        assert holds(corners, q).all()
        kids = child.children(int(k))
        inside = np.stack([holds(child.corners(int(c)), q) for c in kids])
        assert np.array_equal(inside.sum(axis=0), np.ones(len(q)))  # exactly one child
        located = child.locate_all(q)
        assert np.array_equal(located, kids[np.argmax(inside, axis=0)])
        assert all(child.parent(int(c)) == k for c in located)


@pytest.mark.parametrize("level", [0, 1, 2])
def test_the_edges_are_exactly_the_shared_faces(level: int) -> None:
    cells = so3_cells(level)
    edges = cells.edges
    assert np.all(edges[:, 0] < edges[:, 1]) and len(edge_set(cells)) == len(edges)
    degree = np.bincount(edges.ravel(), minlength=cells.count)
    assert set(degree) == ({3} if level == 0 else {6})
    # Corners as rotations (±q): a 2-dimensional face is four shared corners.
    keys = [{tuple(np.round(c * np.sign(c[np.argmax(np.abs(c))]), 9))
             for c in cells.corners(k)} for k in range(cells.count)]
    shared = {(i, j): len(keys[i] & keys[j])
              for i in range(cells.count) for j in range(i + 1, cells.count)}
    faces = {pair for pair, n in shared.items() if n >= 4}
    assert faces == edge_set(cells)
    if level >= 1:
        assert max(n for pair, n in shared.items() if pair not in faces) <= 2


def random_path(coefficients: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """A smooth path in SO(3): a cubic curve in R⁴ (4 coefficient rows), projected."""
    def path(t: np.ndarray) -> np.ndarray:
        powers = np.stack([np.ones_like(t), t, t * t, t * t * t], axis=1)
        q = powers @ coefficients
        return q / np.linalg.norm(q, axis=1, keepdims=True)
    return path


def test_generic_smooth_paths_pass_only_between_joined_cells() -> None:
    many = []

    @settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(level=st.integers(1, 4), seed=st.integers(0, 2 ** 32 - 1))
    def crossing(level: int, seed: int) -> None:
        cells = so3_cells(level)
        coefficients = np.random.default_rng(seed).normal(size=(4, 4))
        coefficients[1:] *= 3.0  # long paths: they cross many cells
        bad, visited = path_violations(cells, random_path(coefficients), 3000)
        event(f"cells visited >= 5: {visited >= 5}")
        many.append(visited >= 5)
        assert bad == 0

    crossing()
    assert sum(many) >= 0.6 * len(many)


def test_a_full_turn_wraps_from_q_to_minus_q_through_edges() -> None:
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    start = Rotation.from_euler("xyz", [0.4, -0.2, 1.1]).as_quat(scalar_first=True)

    def turn(t: np.ndarray) -> np.ndarray:
        half = math.pi * t  # a full turn: q(1) = −q(0)
        spin = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=1)
        w1, v1 = spin[:, 0], spin[:, 1:]
        w2, v2 = start[0], start[1:]
        return np.concatenate([(w1 * w2 - v1 @ v2)[:, None],
                               w1[:, None] * v2 + w2 * v1 + np.cross(v1, v2)], axis=1)

    for level in (1, 3):
        cells = so3_cells(level)
        q = turn(np.linspace(0.0, 1.0, 4001))
        assert np.allclose(q[-1], -q[0])
        bad, visited = path_violations(cells, turn, 4001)
        assert bad == 0 and visited > 3
        k = cells.locate_all(q)
        assert k[0] == k[-1]
        # The path leaves the half of S³ its start is in: some steps join cells whose
        # centres represent the path's quaternion with opposite signs (the wrap).
        sign = np.sign(np.einsum("ij,ij->i", q, cells.centres[k]))
        flips = np.flatnonzero(sign[1:] != sign[:-1])
        assert len(flips) >= 1
        assert all((min(k[i], k[i + 1]), max(k[i], k[i + 1])) in edge_set(cells)
                   or k[i] == k[i + 1] for i in flips)


def test_level_for_and_the_point_motion() -> None:
    for angle in (2.0, 0.5, 0.3, 0.2):
        level = level_for(angle)
        assert so3_cells(level).radius.max() <= angle
        assert level == 0 or so3_cells(level - 1).radius.max() > angle
    # A point at distance ρ from a rotation's axis moves by the chord 2 ρ sin(θ/2).
    rng = np.random.default_rng(3)
    for _ in range(50):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        theta = rng.uniform(0.0, math.pi)
        point = np.cross(axis, rng.normal(size=3))
        moved = Rotation.from_rotvec(theta * axis).apply(point)
        assert np.linalg.norm(moved - point) == pytest.approx(
            float(point_motion(float(np.linalg.norm(point)), theta)), rel=1e-12)


def test_the_measure_matches_uniform_rotations() -> None:
    cells = so3_cells(1)
    assert cells.measure().sum() == pytest.approx(1.0, abs=1e-12)
    q = uniform_rotations(200000, seed=99)
    counts = np.bincount(cells.locate_all(q), minlength=cells.count)
    expected = cells.measure() * len(q)
    assert np.all(np.abs(counts - expected) < 5.0 * np.sqrt(expected))


def test_the_checks_catch_planted_bugs() -> None:
    cells = so3_cells(2)
    q = uniform_rotations(20000, seed=5)
    # The radius halved: rotations fall outside it.
    halved = dataclasses.replace(cells, radius=0.5 * cells.radius)
    assert radius_violations(halved, q) > 0
    # An edge dropped: the straight path between the two cells' centres crosses
    # their shared face without an edge.
    i, j = (int(v) for v in cells.edges[17])
    dropped = dataclasses.replace(cells, edges=np.delete(cells.edges, 17, axis=0))
    ci, cj = cells.centres[i], cells.centres[j] * np.sign(cells.centres[i] @ cells.centres[j])

    def straight(t: np.ndarray) -> np.ndarray:
        p = (1.0 - t)[:, None] * ci + t[:, None] * cj
        return p / np.linalg.norm(p, axis=1, keepdims=True)

    assert path_violations(cells, straight, 500)[0] == 0
    assert path_violations(dropped, straight, 500)[0] > 0
