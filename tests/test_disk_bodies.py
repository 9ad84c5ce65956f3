"""The disk proof's view of the hand (``cageopt.proofs.disk_depth.DiskBodies``)
against the hand's own geometry: link segments joint to joint, and the palm
polygon by *outward* edge normals, on palms with an odd number of sides too
(where an inward normal is not the opposite edge's outward one)."""

from __future__ import annotations

import numpy as np
import pytest

from cageopt import kernels
from cageopt.hand import Hand
from cageopt.proofs.disk_depth import DiskBodies, classify_cells, disk_depth, palm_depth


@pytest.mark.parametrize("fingers", [3, 4, 5])
def test_the_palm_edges_face_outwards_and_the_links_run_joint_to_joint(fingers: int) -> None:
    hand = Hand(fingers, np.array([0.06, 0.05]), 0.05, 0.008, np.array([[0.0, 1.6]] * 2))
    joints = hand.joint_positions(np.array([0.9, 0.6]))
    bodies = DiskBodies.of(hand, joints)
    vertices = np.asarray(hand.palm_vertices, dtype=float)
    centroid = vertices.mean(axis=0)
    for normal, start, end in zip(bodies.edge_normals, bodies.edge_starts, bodies.edge_ends,
                                  strict=True):
        assert np.linalg.norm(normal) == pytest.approx(1.0)
        assert normal[2] == pytest.approx(0.0)
        # Both ends of its edge lie on the line n · x = apothem, every other
        # vertex and the centroid on the inner side.
        assert normal @ start == pytest.approx(bodies.apothem, abs=1e-12)
        assert normal @ end == pytest.approx(bodies.apothem, abs=1e-12)
        assert normal @ centroid < bodies.apothem - 1e-3
        assert np.all(vertices @ normal <= bodies.apothem + 1e-12)
    segments = [(joints[f, k], joints[f, k + 1]) for f in range(fingers)
                for k in range(joints.shape[1] - 1)]
    assert bodies.starts.shape == bodies.ends.shape == (len(segments), 3)
    for (a, b), start, end in zip(segments, bodies.starts, bodies.ends, strict=True):
        np.testing.assert_array_equal(start, a)
        np.testing.assert_array_equal(end, b)
    assert bodies.finger_radius == 0.008


@pytest.mark.parametrize("compiled", [False, True])
def test_a_disk_parallel_to_the_palm_has_no_palm_depth_and_int8_classes(
        compiled: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """A disk whose plane is the palm's or parallel to it (|n × e_z| ≤ 1e-9)
    cuts no chord out of the palm: the palm's depth bound is 0 on both paths."""
    monkeypatch.setenv(kernels.SWITCH, "numba" if compiled else "numpy")
    if compiled and not kernels.compiled(1):
        pytest.skip("numba is not installed")
    hand = Hand(3, np.array([0.06, 0.05]), 0.05, 0.008, np.array([[0.0, 1.6]] * 2))
    bodies = DiskBodies.of(hand, hand.joint_positions(np.array([1.5, 1.5])))
    centres = np.array([[0.0, 0.0, 0.0], [0.01, 0.0, 0.002], [0.0, 0.01, -0.003]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1e-10, 0.0, 1.0]])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    # A link far away: the depth is the palm's alone.
    far = DiskBodies(np.array([[1.0, 1.0, 1.0]]), np.array([[1.0, 1.0, 1.1]]),
                     bodies.finger_radius, bodies.edge_normals, bodies.apothem,
                     bodies.edge_starts, bodies.edge_ends)
    assert disk_depth(far, bodies, centres, normals, 0.02).tolist() == [0.0, 0.0, 0.0]
    assert palm_depth(bodies, centres, normals, 0.02).tolist() == [0.0, 0.0, 0.0]
    classes = classify_cells(bodies, centres, normals, 0.02, np.full(3, 1e-3))
    assert classes.dtype == np.int8
