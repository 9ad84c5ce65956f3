"""The blocked test on inner spheres (cageopt.geometry.sphere_set_bounds): a cell
it calls blocked has the object (a box) overlapping the hand at every sampled
pose of the cell, by exact box distances computed in the tests."""

from __future__ import annotations

import math

import numpy as np
import trimesh
from box_distances import exact_box_clearance
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.so3_cells import point_motion
from cageopt.geometry.sphere_set_bounds import sphere_centres, spheres_blocked
from cageopt.hand import Hand
from cageopt.mesh.inner_spheres import inner_spheres

HAND = Hand(4, np.array([0.1, 0.1, 0.1]), 0.1412 / math.sqrt(2.0), 0.01,
            np.array([[0.0, 1.5708]] * 3))
THETA = np.array([1.063, 0.994, 0.402])
HALF = np.array([0.03, 0.02, 0.025])
BOX = trimesh.creation.box(extents=2 * HALF)
SPHERES = inner_spheres(BOX, count=12)
SHAPE = HandShape.of(HAND, THETA)


def clearance(points: np.ndarray) -> np.ndarray:
    return SHAPE.sphere_clearance(points, 0.0)


def cell_poses(position: np.ndarray, rotation: Rotation, edge: float, angle: float,
               count: int, rng: np.random.Generator) -> tuple[np.ndarray, Rotation]:
    """Poses of the cell: the reference within the cube of ``edge`` about ``position``,
    the orientation within ``angle`` [rad] of ``rotation`` (corners included)."""
    shifts = rng.uniform(-0.5, 0.5, size=(count, 3)) * edge
    shifts[: count // 4] = np.sign(shifts[: count // 4]) * 0.5 * edge  # cube corners
    axes = rng.normal(size=(count, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = angle * np.where(np.arange(count) < count // 2, 1.0, rng.random(count))
    return position + shifts, Rotation.from_rotvec(axes * angles[:, None]) * rotation


def test_a_blocked_cell_collides_at_every_pose() -> None:
    checked = []

    @settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(seed=st.integers(0, 2 ** 31 - 1))
    def cells(seed: int) -> None:
        rng = np.random.default_rng(seed)
        # Cell centres near the fingers and the palm, where balls overlap bodies.
        joints = HAND.joint_positions(THETA).reshape(-1, 3)
        positions = (joints[rng.integers(0, len(joints), size=30)]
                     + rng.normal(scale=0.02, size=(30, 3)))
        rotations = Rotation.random(30, random_state=seed)
        edges = rng.uniform(0.001, 0.02, size=30)
        angles = rng.uniform(0.0, 0.4, size=30)
        delta = 0.5 * math.sqrt(3.0) * edges + point_motion(SPHERES.reach, angles)
        blocked = spheres_blocked(clearance, positions, rotations.as_quat(scalar_first=True),
                                  delta, SPHERES.centres, SPHERES.radii, SPHERES.reference)
        poses = [cell_poses(positions[k], rotations[k], edges[k], angles[k], 8, rng)
                 for k in np.flatnonzero(blocked)]
        if poses:
            place = np.concatenate([p for p, _ in poses])
            matrices = np.concatenate([t.as_matrix() for _, t in poses])
            centres = place - np.einsum("mij,j->mi", matrices, SPHERES.reference)
            _, upper = exact_box_clearance(HAND, THETA, HALF, matrices, centres)
            assert np.all(upper <= 1e-12)  # touching or overlapping (to the search precision)
        event(f"blocked cells: {'some' if blocked.any() else 'none'}")
        checked.append((int(blocked.sum()), int((~blocked).sum())))

    cells()
    assert sum(b for b, _ in checked) >= 60 and sum(f for _, f in checked) >= 60


def test_blocked_cells_are_found_and_delta_matters() -> None:
    # The largest ball placed on a finger joint, the box turned anyhow: blocked for
    # a small cell, not for a cell so large that the ball may move off the finger.
    joint = HAND.joint_positions(THETA)[0, 2]
    rotation = Rotation.from_euler("xyz", [0.3, -0.7, 1.2])
    position = joint - rotation.apply(SPHERES.centres[0] - SPHERES.reference)
    quaternion = rotation.as_quat(scalar_first=True)[None]
    depth = SPHERES.radii[0] + HAND.finger_radius  # how far the ball is into the finger
    small = spheres_blocked(clearance, position[None], quaternion, np.array([0.5 * depth]),
                            SPHERES.centres[:1], SPHERES.radii[:1], SPHERES.reference)
    large = spheres_blocked(clearance, position[None], quaternion, np.array([1.01 * depth]),
                            SPHERES.centres[:1], SPHERES.radii[:1], SPHERES.reference)
    assert small[0] and not large[0]
    # The ball centres follow the pose: rotation about the reference, then the position.
    placed = sphere_centres(position[None], quaternion, SPHERES.centres, SPHERES.reference)
    assert np.allclose(placed[0], rotation.apply(SPHERES.centres - SPHERES.reference) + position)
    assert np.allclose(placed[0, 0], joint)
