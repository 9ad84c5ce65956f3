"""MeshClearance (cageopt.collision.mesh_bounds): a sound lower bound on the
distance between a mesh solid and the hand, checked against distances computed
here — exact ones for a box (convex minimisation along each finger core),
dense surface samples for the mug — and the inside/outside decision of
solid_side against an analytic solid."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cageopt.collision.bodies import THIN
from cageopt.collision.mesh_bounds import MeshClearance, solid_side, winding_rounding
from cageopt.hand import Hand
from cageopt.mesh.load import mug

#: The paper's two-fingered hand and its ring θ̄ (docs/reference.md).
RING_HAND = Hand(2, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, 1.5708]] * 3))
RING_THETA = np.array([0.914, 1.069, 0.669])


def box_distance(points: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(P,) exact distances [m] from points to the solid box |x_i| ≤ half_i."""
    return np.linalg.norm(points - np.clip(points, -half, half), axis=-1)


def golden_minimum(f, count: int) -> np.ndarray:
    """(count,) minima over t ∈ [0, 1] of ``count`` convex functions ``f(t)`` (t (count,)),
    by golden-section search (and the ends)."""
    lo, hi = np.zeros(count), np.ones(count)
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(80):
        m1, m2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        left = f(m1) <= f(m2)
        hi, lo = np.where(left, m2, hi), np.where(left, lo, m1)
    return np.minimum(f(0.5 * (lo + hi)), np.minimum(f(np.zeros(count)), f(np.ones(count))))


def point_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K,) distances from points (K, 3) to segments a–b ((3,) or (K, 3) each)."""
    d = b - a
    t = np.clip(np.sum((points - a) * d, axis=-1) / np.sum(d * d, axis=-1), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[..., None] * d), axis=-1)


def polygon_edges(polygons: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Starts and ends (K, e, 3) of the edges of (K, n, 3) convex polygons (n = 2: one)."""
    if polygons.shape[1] == 2:
        return polygons[:, :1], polygons[:, 1:]
    return polygons, np.roll(polygons, -1, axis=1)


def point_polygon(points: np.ndarray, polygons: np.ndarray) -> np.ndarray:
    """(K,) distances from points (K, 3) to planar convex polygons (K, n, 3) (filled;
    n = 2: a segment)."""
    starts, ends = polygon_edges(polygons)
    edges = np.min([point_segment(points, starts[:, k], ends[:, k])
                    for k in range(starts.shape[1])], axis=0)
    if polygons.shape[1] == 2:
        return edges
    normal = np.cross(polygons[:, 1] - polygons[:, 0], polygons[:, 2] - polygons[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    height = np.sum((points - polygons[:, 0]) * normal, axis=1)
    foot = points - height[:, None] * normal
    sides = np.sum(np.cross(ends - starts, foot[:, None] - starts) * normal[:, None], axis=2)
    return np.where(np.all(sides >= 0.0, axis=1), np.abs(height), edges)


def segments_box_distance(a: np.ndarray, b: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(K,) exact distances [m] from segments a–b (K, 3) to the solid box (convex
    along each segment: golden-section search)."""
    return golden_minimum(lambda t: box_distance(a + t[:, None] * (b - a), half), len(a))


#: The box's twelve edges, as pairs of its corners' signs.
_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
_BOX_EDGES = [(i, j) for i in range(8) for j in range(i + 1, 8)
              if np.count_nonzero(_SIGNS[i] != _SIGNS[j]) == 1]


def polygons_box_distance(polygons: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(K,) exact distances [m] from convex polygons (K, n, 3) (n = 2: segments; box
    frame) to the solid box. Apart, some nearest pair has a polygon vertex or a point
    of a box edge (a nearest pair on higher-dimensional faces slides along them, at
    the same distance, to one); along a box edge the distance to the filled polygon
    is convex (golden-section search). Intersecting, a box edge meets the polygon or
    a polygon edge meets the box (distance 0 along it, found the same way)."""
    count = len(polygons)
    vertices = box_distance(polygons, half).min(axis=1)
    a = np.tile(np.array([_SIGNS[i] for i, _ in _BOX_EDGES]) * half, (count, 1))
    b = np.tile(np.array([_SIGNS[j] for _, j in _BOX_EDGES]) * half, (count, 1))
    rows = np.repeat(polygons, len(_BOX_EDGES), axis=0)
    along = golden_minimum(lambda t: point_polygon(a + t[:, None] * (b - a), rows), len(a))
    starts, ends = polygon_edges(polygons)
    through = segments_box_distance(starts.reshape(-1, 3), ends.reshape(-1, 3), half)
    return np.minimum(np.minimum(vertices, along.reshape(count, -1).min(axis=1)),
                      through.reshape(count, -1).min(axis=1))


def exact_box_clearance(hand: Hand, theta: np.ndarray, half: np.ndarray,
                        rotations: np.ndarray, centres: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (M,) on the distance [m] between the box solid (at each of (M, 3)
    centres, turned by (M, 3, 3) rotations) and the hand's bodies: exact, but for the
    palm's THIN thickness below it."""
    joints = hand.joint_positions(theta)
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    # Into each box's frame: (p − c) R.
    a = np.einsum("mkj,mji->mki", starts[None] - centres[:, None], rotations).reshape(-1, 3)
    b = np.einsum("mkj,mji->mki", ends[None] - centres[:, None], rotations).reshape(-1, 3)
    link = segments_box_distance(a, b, half).reshape(len(centres), -1).min(axis=1)
    link -= hand.finger_radius
    palm = np.einsum("mkj,mji->mki", hand.palm_vertices[None] - centres[:, None], rotations)
    palm_distance = polygons_box_distance(palm, half)
    return np.minimum(link, palm_distance - THIN), np.minimum(link, palm_distance)


def assert_sound(lower: np.ndarray, truth: np.ndarray) -> None:
    """A bound is sound when it is at most the true distance of bodies that are
    apart, and ≤ 0 for bodies that touch (a negative value is no depth)."""
    assert np.all(np.where(truth > 0.0, lower <= truth + 1e-12, lower <= 0.0))


PAPER_SPHERE_HAND = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1412 / math.sqrt(2.0), 0.01,
                         np.array([[0.0, 1.5708]] * 3))


def test_the_bound_is_exact_for_a_box_to_rounding() -> None:
    half = np.array([0.04, 0.03, 0.05])
    box = trimesh.creation.box(extents=2 * half)
    theta = np.array([1.063, 0.994, 0.402])
    clearance = MeshClearance(PAPER_SPHERE_HAND, theta, box.vertices, box.faces, np.zeros(3))
    rng = np.random.default_rng(4)
    rotations = Rotation.random(120, random_state=4)
    centres = rng.uniform([-0.12, -0.12, 0.03], [0.12, 0.12, 0.3], size=(120, 3))
    lower = clearance.lower(centres, rotations.as_quat(scalar_first=True))
    lo, hi = exact_box_clearance(PAPER_SPHERE_HAND, theta, half, rotations.as_matrix(), centres)
    assert_sound(lower, hi)
    free, touching = hi > 1e-6, hi <= 0.0
    assert np.all(lower[free] >= lo[free] - 2e-9)  # exact but for the tolerance
    assert np.all(lower[touching] <= 0.0)
    assert free.sum() >= 10 and touching.sum() >= 10


def test_the_bound_is_below_dense_surface_samples_of_the_mug() -> None:
    mesh = mug()
    reference = np.asarray(mesh.center_mass)
    clearance = MeshClearance(RING_HAND, RING_THETA, mesh.vertices, mesh.faces, reference)
    samples, _ = trimesh.sample.sample_surface_even(mesh, 20000, seed=1)
    rng = np.random.default_rng(5)
    rotations = Rotation.random(80, random_state=5)
    positions = rng.uniform([-0.2, -0.1, 0.0], [0.2, 0.1, 0.3], size=(80, 3))
    lower = clearance.lower(positions, rotations.as_quat(scalar_first=True))
    joints = RING_HAND.joint_positions(RING_THETA)
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    palm = RING_HAND.palm_vertices
    free = 0
    for k in range(80):
        world = (samples - reference) @ rotations[k].as_matrix().T + positions[k]
        links = min(float(np.min(point_segment(world, a, b))) for a, b in
                    zip(starts, ends, strict=True)) - RING_HAND.finger_radius
        brute = min(links, float(np.min(point_segment(world, palm[0], palm[1]))) - THIN)
        assert_sound(lower[k:k + 1], np.array([brute]))
        if lower[k] > 0.0:
            free += 1
            assert lower[k] >= brute - 3e-3  # the samples are about 1.4 mm apart
    assert 10 <= free <= 75


def test_a_hand_inside_the_solid_or_crossing_its_surface_gets_no_positive_bound() -> None:
    # A big box around the whole hand: every skeleton point is inside, far from the surface.
    box = trimesh.creation.box(extents=[1.0, 1.0, 1.0])
    clearance = MeshClearance(RING_HAND, RING_THETA, box.vertices, box.faces, np.zeros(3))
    identity = np.array([[1.0, 0.0, 0.0, 0.0]])
    assert clearance.lower(np.array([[0.0, 0.0, 0.1]]), identity)[0] <= 0.0
    # Moved so that its surface cuts the fingers: triangles intersect.
    assert clearance.lower(np.array([[0.0, 0.0, 0.6]]), identity)[0] <= 0.0
    # A thin slab through the middle of the fingers: they pierce it.
    slab = trimesh.creation.box(extents=[0.6, 0.6, 0.004])
    thin = MeshClearance(RING_HAND, RING_THETA, slab.vertices, slab.faces, np.zeros(3))
    assert thin.lower(np.array([[0.0, 0.0, 0.1]]), identity)[0] <= 0.0
    # And far above the hand, the slab is free by its height less the fingertips'.
    top = RING_HAND.joint_positions(RING_THETA)[:, :, 2].max() + RING_HAND.finger_radius
    assert thin.lower(np.array([[0.0, 0.0, 0.5]]), identity)[0] == pytest.approx(
        0.5 - 0.002 - top, abs=1e-8)


def test_solid_side_decides_far_points_and_leaves_the_surface_undecided() -> None:
    half = np.array([0.05, 0.05, 0.05])
    box = trimesh.creation.box(extents=2 * half).subdivide().subdivide()
    rng = np.random.default_rng(6)
    points = rng.uniform(-0.1, 0.1, size=(4000, 3))
    inside = np.all(np.abs(points) < half, axis=1)
    depth = np.where(inside, np.min(half - np.abs(points), axis=1), box_distance(points, half))
    side = solid_side(points, box.vertices[box.faces], depth)
    assert not np.any(side.inside & side.outside)
    assert np.array_equal(side.inside, inside & (side.inside | side.outside))
    assert np.array_equal(side.outside, ~inside & (side.inside | side.outside))
    decided = side.inside | side.outside
    assert decided[depth > 1e-4].all()  # far enough, rounding cannot flip it
    # On the surface, and nearer to it than the rounding analysis allows: undecided.
    near = np.array([[0.05, 0.01, 0.02], [0.05 - 1e-9, 0.01, 0.02], [0.05 + 1e-9, 0.01, 0.02],
                     [0.02, -0.05 + 1e-8, 0.0]])
    close = solid_side(near, box.vertices[box.faces], np.array([0.0, 1e-9, 1e-9, 1e-8]))
    assert not (close.inside | close.outside).any()
    # The rounding bound grows as the clearance shrinks.
    bounds = winding_rounding(len(box.faces), np.array([1e-2, 1e-4, 1e-6]), np.full(3, 0.2))
    assert bounds[0] < bounds[1] < bounds[2] and bounds[0] < 1e-6 < 0.5 < bounds[2]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fingers=st.integers(2, 5), seed=st.integers(0, 2 ** 31 - 1))
def test_random_hands_and_poses_never_get_a_bound_above_the_truth(fingers: int,
                                                                  seed: int) -> None:
    rng = np.random.default_rng(seed)
    links = rng.uniform(0.04, 0.12, size=int(rng.integers(1, 4)))
    hand = Hand(fingers, links, float(rng.uniform(0.04, 0.1)), 0.008,
                np.array([[0.0, math.pi]] * len(links)))
    theta = rng.uniform(0.0, 2.0, size=len(links))
    half = rng.uniform(0.01, 0.06, size=3)
    box = trimesh.creation.box(extents=2 * half)
    reference = rng.uniform(-0.5, 0.5, size=3) * half  # any point of the solid
    clearance = MeshClearance(hand, theta, box.vertices, box.faces, reference)
    rotations = Rotation.random(6, random_state=seed)
    positions = rng.uniform([-0.15, -0.15, -0.02], [0.15, 0.15, 0.25], size=(6, 3))
    lower = clearance.lower(positions, rotations.as_quat(scalar_first=True))
    matrices = rotations.as_matrix()
    centres = positions - np.einsum("mij,j->mi", matrices, reference)
    lo, hi = exact_box_clearance(hand, theta, half, matrices, centres)
    assert_sound(lower, hi)
    for value in hi:
        event("free" if value > 0 else "touching")
    free = hi > 1e-6
    assert np.all(lower[free] >= lo[free] - 2e-9)


def test_fcls_negative_contact_value_counts_as_contact(monkeypatch: pytest.MonkeyPatch) -> None:
    # fcl documents its distance on contact as implementation-defined ("mostly −1");
    # this build returns 0 for triangle models. Make it return −1 and the bound must
    # still say contact, not a distance of 1 m.
    from cageopt.collision import mesh_bounds

    real = mesh_bounds.fcl.distance

    def documented(*args: object) -> float:
        value = real(*args)
        return -1.0 if value <= 0.0 else value

    monkeypatch.setattr(mesh_bounds.fcl, "distance", documented)
    slab = trimesh.creation.box(extents=[0.6, 0.6, 0.004])
    thin = MeshClearance(RING_HAND, RING_THETA, slab.vertices, slab.faces, np.zeros(3))
    identity = np.array([[1.0, 0.0, 0.0, 0.0]] * 2)
    lower = thin.lower(np.array([[0.0, 0.0, 0.1], [0.0, 0.0, 0.5]]), identity)
    assert lower[0] <= 0.0 < lower[1]
