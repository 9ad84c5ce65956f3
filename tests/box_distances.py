"""Exact distances between a solid box and the paper's hand, computed here for
the tests of the mesh bounds (convex minimisation, no fcl, no trimesh)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cageopt.collision.bodies import THIN
from cageopt.hand import Hand


def box_distance(points: np.ndarray, half: np.ndarray) -> np.ndarray:
    """(P,) exact distances [m] from points to the solid box |x_i| ≤ half_i."""
    return np.linalg.norm(points - np.clip(points, -half, half), axis=-1)


def golden_minimum(f: Callable[[np.ndarray], np.ndarray], count: int) -> np.ndarray:
    """(count,) minima over t ∈ [0, 1] of ``count`` convex functions ``f(t)`` (t (count,)),
    by golden-section search (and the ends)."""
    lo, hi = np.zeros(count), np.ones(count)
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    for _ in range(60):  # 0.618^60 ≈ 3e-13 of the parameter range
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
