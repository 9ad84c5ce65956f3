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
from box_distances import box_distance, exact_box_clearance, point_segment
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cageopt.collision.bodies import THIN
from cageopt.collision.mesh_bounds import MeshClearance, solid_side, winding_rounding
from cageopt.hand import Hand
from cageopt.mesh_objects.load import mug

#: The paper's two-fingered hand and its ring θ̄ (docs/reference.md).
RING_HAND = Hand(2, np.array([0.1, 0.1, 0.1]), 0.1, 0.01, np.array([[0.0, 1.5708]] * 3))
RING_THETA = np.array([0.914, 1.069, 0.669])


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
    rotations = Rotation.random(50, random_state=5)
    positions = rng.uniform([-0.2, -0.1, 0.0], [0.2, 0.1, 0.3], size=(50, 3))
    lower = clearance.lower(positions, rotations.as_quat(scalar_first=True))
    joints = RING_HAND.joint_positions(RING_THETA)
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    palm = RING_HAND.palm_vertices
    free = 0
    for k in range(50):
        world = (samples - reference) @ rotations[k].as_matrix().T + positions[k]
        links = min(float(np.min(point_segment(world, a, b))) for a, b in
                    zip(starts, ends, strict=True)) - RING_HAND.finger_radius
        brute = min(links, float(np.min(point_segment(world, palm[0], palm[1]))) - THIN)
        assert_sound(lower[k:k + 1], np.array([brute]))
        if lower[k] > 0.0:
            free += 1
            assert lower[k] >= brute - 3e-3  # the samples are about 1.4 mm apart
    assert 8 <= free <= 48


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
