"""The mesh's cells in the engine: SO(3) cells as the engine's orientation
cells (their neighbour table against shared cube corners), and the mesh
bounds' blocked cells against trimesh's own signed distances at poses
spread over each cell."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mesh_cases import l_block_that_must_turn
from mesh_paths import hand_points
from scipy.spatial.transform import Rotation

import cageopt.mesh.verification  # noqa: F401  (registers the mesh's verify)
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.so3_cells import so3_cells, so3_orientations
from cageopt.mesh.cell_bounds import MeshBounds, prover_mesh


@pytest.mark.parametrize("level", [1, 2])
def test_the_engines_so3_neighbours_are_the_cells_sharing_a_face(level: int) -> None:
    cells = so3_orientations(level)
    # Two cells share a 2-dimensional face exactly when four of their (projected)
    # cube corners coincide, as rotations (q and −q alike).
    def canonical(q: np.ndarray) -> tuple[float, ...]:
        first = q[np.flatnonzero(np.abs(q) > 1e-9)[0]]
        return tuple(np.round(q * np.sign(first), 9) + 0.0)

    keys = [{canonical(c) for c in so3_cells(level).corners(k)} for k in range(cells.count)]
    expected = {(i, j) for i in range(cells.count) for j in range(cells.count)
                if i != j and len(keys[i] & keys[j]) >= 4}
    table = {(i, int(j)) for i in range(cells.count) for j in cells.neighbours[i]}
    assert table == expected
    assert cells.neighbours.shape == (cells.count, 6)
    # Locating a cell's centre rotation gives the cell back.
    k = cells.count // 3
    assert cells.locate(cells.rotations[k]) == k


def collides(mesh_query, cores: np.ndarray, palm: np.ndarray, radius: float, reach: float,
             position: np.ndarray, rotation: np.ndarray) -> bool:
    """trimesh's own test: a link core point within the finger radius of the solid
    (or inside it), or a palm point inside it."""
    points = np.concatenate([cores, palm])
    limit = np.concatenate([np.full(len(cores), -radius), np.zeros(len(palm))])
    near = np.linalg.norm(points - position, axis=1) <= reach + radius
    depth = mesh_query.signed_distance((points[near] - position) @ rotation)
    return bool(np.any(depth >= limit[near]))


def test_blocked_mesh_cells_collide_at_poses_across_the_whole_cell(tmp_path: Path) -> None:
    import trimesh

    case = l_block_that_must_turn(tmp_path)
    obj = prover_mesh(case.problem.object)
    shape = HandShape.of(case.problem.hand, case.theta)
    bounds = MeshBounds(shape, obj)
    orientations = so3_orientations(4)
    rng = np.random.default_rng(4)
    count, edge = 2000, 0.006
    start = obj.from_user(case.pose)
    positions = np.asarray(start.position) + rng.uniform(-0.04, 0.04, (count, 3))
    picks = rng.integers(0, orientations.count, count)
    rotations = orientations.rotations[picks]
    turn = orientations.radius[picks]
    delta = 0.5 * math.sqrt(3.0) * edge + bounds.reach * turn
    _, blocked = bounds.classify(positions, rotations, delta, turn=turn)
    assert blocked.sum() >= 40 and (~blocked).sum() >= 40, blocked.sum()
    query = trimesh.proximity.ProximityQuery(obj.mesh)
    cores, palm = hand_points(case.problem.hand, case.theta, 0.003)
    corners = 0.5 * edge * np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1)
                                     for k in (-1, 1)], dtype=float)
    checked = 0
    for m in np.flatnonzero(blocked)[:25]:
        # Every corner of the cube, each with a turn by the cell's whole radius
        # about a random axis: the farthest poses the blocked test answers for.
        axes = rng.normal(size=(8, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        turns = Rotation.from_rotvec(axes * (turn[m] * (1.0 - 1e-9))).as_matrix()
        for corner, extra in zip(corners, turns, strict=True):
            assert collides(query, cores, palm, shape.finger_radius, bounds.reach,
                            positions[m] + corner,
                            rotations[m] @ extra)
            checked += 1
    assert checked >= 200


def test_the_exact_mesh_bound_keeps_its_margin_below_a_known_distance(tmp_path: Path) -> None:
    import trimesh
    from mesh_cases import BOX_THETA, box_hand

    from cageopt.collision import MeshClearance
    from cageopt.problem import problem_from_dict

    hand = problem_from_dict({"hand": box_hand(0.08, 0.14, 0.08),
                              "object": {"shape": "sphere", "radius": 0.01},
                              "start": {"theta": [0.0, 0.0]}}).hand
    shape = HandShape.of(hand, BOX_THETA)
    base, top = shape.starts[0], shape.ends[0]
    assert np.allclose(base[:2], top[:2])  # the first post is vertical
    # A cube whose face is 0.02 m from the post's axis, facing it: the clearance is
    # exactly 0.02 − r_f (every other body is farther: the roof 0.045 m above it,
    # the palm 0.045 m below it).
    side, gap = 0.05, 0.02
    radial = base[:2] / np.linalg.norm(base[:2])
    centre = np.array([*(base[:2] - (gap + 0.5 * side) * radial), 0.07])
    angle = math.atan2(radial[1], radial[0])
    q = np.array([math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0)])
    cube = trimesh.creation.box(extents=[side, side, side])
    bound = MeshClearance(hand, BOX_THETA, np.asarray(cube.vertices), np.asarray(cube.faces),
                          np.zeros(3)).lower(centre[None], q[None])[0]
    exact = gap - hand.finger_radius
    assert exact - 1e-9 - 1e-12 <= bound <= exact - 0.5e-9
