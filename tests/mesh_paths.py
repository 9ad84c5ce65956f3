"""Whether a mesh's escape path is collision-free, checked with trimesh's own
signed distances (not the prover's fcl bounds): dense poses along the path
(positions linear, orientations slerped, at most ``step`` of point motion
apart), and at each, points along every link's core ``step`` apart, which must
lie outside the solid by more than the finger radius, and points on the palm
polygon, which must lie outside it. A sampled check: a contact narrower than
``step`` could slip between the samples, so ``step`` is kept to a few
millimetres, well below the clearances of the cases."""

from __future__ import annotations

import itertools
import math

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation, Slerp

from cageopt.hand import Hand


def hand_points(hand: Hand, theta: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """(P, 3) points on the link cores and (Q, 3) points on the palm polygon [m]."""
    joints = hand.joint_positions(theta)
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    cores = []
    for a, b in zip(starts, ends, strict=True):
        count = max(2, math.ceil(float(np.linalg.norm(b - a)) / step) + 1)
        cores.append(a + np.linspace(0.0, 1.0, count)[:, None] * (b - a))
    palm = np.asarray(hand.palm_vertices, dtype=float)
    if len(palm) == 2:  # a palm segment
        count = max(2, math.ceil(float(np.linalg.norm(palm[1] - palm[0])) / step) + 1)
        along = np.linspace(0.0, 1.0, count)[:, None]
        return np.concatenate(cores), palm[0] + along * (palm[1] - palm[0])
    assert np.allclose(palm[:, 2], 0.0)  # the palm polygon lies in z = 0
    low, high = palm[:, :2].min(axis=0), palm[:, :2].max(axis=0)
    xs, ys = (np.arange(lo, hi + step, step) for lo, hi in zip(low, high, strict=True))
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    edges = np.roll(palm[:, :2], -1, axis=0) - palm[:, :2]
    cross = (edges[None, :, 0] * (grid[:, None, 1] - palm[None, :, 1])
             - edges[None, :, 1] * (grid[:, None, 0] - palm[None, :, 0]))
    inside = np.all(cross >= 0.0, axis=1) | np.all(cross <= 0.0, axis=1)
    flat = np.concatenate([grid[inside], np.zeros((int(inside.sum()), 1))], axis=1)
    return np.concatenate(cores), np.concatenate([flat, palm])


def path_is_free(mesh: trimesh.Trimesh, hand: Hand, theta: np.ndarray, positions: np.ndarray,
                 quaternions: np.ndarray, step: float = 0.003) -> bool:
    """The check of the module docstring for the mesh frame's poses (K, 3), (K, 4)."""
    query = trimesh.proximity.ProximityQuery(mesh)
    cores, palm = hand_points(hand, theta, step)
    reach = float(np.linalg.norm(mesh.vertices, axis=1).max())
    radius = float(hand.finger_radius)
    everything = np.concatenate([cores, palm])
    centre = 0.5 * (everything.min(axis=0) + everything.max(axis=0))
    far = float(np.linalg.norm(everything - centre, axis=1).max()) + radius + reach
    for k in range(len(positions) - 1):
        p0, p1 = positions[k], positions[k + 1]
        turns = Rotation.from_quat(quaternions[k:k + 2], scalar_first=True)
        angle = (turns[0].inv() * turns[1]).magnitude()
        motion = float(np.linalg.norm(p1 - p0)) + reach * angle
        s = np.linspace(0.0, 1.0, max(2, math.ceil(motion / step) + 1))
        rotations = Slerp([0.0, 1.0], turns)(s).as_matrix()
        for t, rotation in zip(s, rotations, strict=True):
            p = p0 + t * (p1 - p0)
            if np.linalg.norm(p - centre) > far:
                continue  # the mesh lies wholly outside the hand's ball
            near = np.linalg.norm(everything - p, axis=1) <= reach + radius
            if not near.any():
                continue
            local = (everything[near] - p) @ rotation
            depth = query.signed_distance(local)  # > 0 inside the solid
            limit = np.where(np.flatnonzero(near) < len(cores), -radius, 0.0)
            if np.any(depth >= limit):
                return False
    return True


def hand_path_is_free(mesh: trimesh.Trimesh, hand: Hand, pose_position: np.ndarray,
                      pose_quaternion: np.ndarray, path: np.ndarray, step: float = 0.004
                      ) -> bool:
    """Whether the hand moving along a (K, L) joint-space path (straight between its
    states) stays clear of the mesh at a fixed pose, by trimesh's own signed
    distances: hand states along each edge at most ``step`` of finger motion apart
    (our own bound on it: a joint turning by Δ moves the points beyond it by at
    most Δ times their distance from it, at most the rest of the finger's length),
    and at each the link-core points of :func:`hand_points` (those within the
    finger radius of the mesh's bounding ball), and the palm's points once (the
    palm does not move)."""
    query = trimesh.proximity.ProximityQuery(mesh)
    rotation = Rotation.from_quat(pose_quaternion, scalar_first=True).as_matrix()
    radius = float(hand.finger_radius)
    centre = pose_position + rotation @ np.asarray(mesh.bounding_sphere.center)
    ball = float(np.linalg.norm(np.asarray(mesh.vertices) - mesh.bounding_sphere.center,
                                axis=1).max())
    lever = np.cumsum(np.asarray(hand.link_lengths)[::-1])[::-1]
    path = np.asarray(path, dtype=float)
    _, palm = hand_points(hand, path[0], step)
    if np.any(query.signed_distance((palm - pose_position) @ rotation) >= 0.0):
        return False
    states = [path[0]]
    for a, b in itertools.pairwise(path):
        motion = float(np.abs(b - a) @ lever)
        count = max(1, math.ceil(motion / step))
        states += [a + (k / count) * (b - a) for k in range(1, count + 1)]
    for theta in states:
        cores, _ = hand_points(hand, theta, step)
        near = cores[np.linalg.norm(cores - centre, axis=1) <= ball + radius]
        if len(near) and np.any(query.signed_distance((near - pose_position) @ rotation)
                                >= -radius):
            return False
    return True


def trimesh_clearance(mesh: trimesh.Trimesh, hand: Hand, theta: np.ndarray,
                      pose_position: np.ndarray, pose_quaternion: np.ndarray,
                      step: float = 0.002, palm_step: float = 0.006
                      ) -> tuple[float, int, float]:
    """trimesh's own estimate of the distance [m] between the hand's bodies and the
    solid, the finger nearest it (−1: the palm), and how far below the estimate the
    true distance may lie [m]. Points on each link's core ``step`` apart (within
    ``step``/2 of every core point) and on the palm polygon ``palm_step`` apart
    (within ``palm_step``/√2 of every palm point): the true distance is never
    above the estimate (a point inside the solid gives a negative estimate)."""
    query = trimesh.proximity.ProximityQuery(mesh)
    rotation = Rotation.from_quat(pose_quaternion, scalar_first=True).as_matrix()
    radius = float(hand.finger_radius)
    joints = hand.joint_positions(theta)
    best, finger, slack = math.inf, -1, 0.0
    for k in range(len(joints)):
        cores = []
        for a, b in zip(joints[k, :-1], joints[k, 1:], strict=True):
            count = max(2, math.ceil(float(np.linalg.norm(b - a)) / step) + 1)
            cores.append(a + np.linspace(0.0, 1.0, count)[:, None] * (b - a))
        gap = -float(query.signed_distance((np.concatenate(cores) - pose_position)
                                           @ rotation).max()) - radius
        if gap < best:
            best, finger, slack = gap, k, 0.5 * step
    _, palm = hand_points(hand, theta, palm_step)
    gap = -float(query.signed_distance((palm - pose_position) @ rotation).max())
    if gap < best:
        best, finger, slack = gap, -1, palm_step / math.sqrt(2.0)
    return best, finger, slack
