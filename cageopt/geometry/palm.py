"""The palm polygon: its plane and its half-planes.

A convex planar polygon with vertices in counter-clockwise order about its
normal ν. Edge k runs from vertex k to vertex k + 1; its *inward* unit normal
u_k lies in the palm's plane, and the polygon is {x in the plane :
u_k · x ≥ a_k for every k} with a_k = u_k · vertex k. The in-plane distance
of a point inside the polygon to its boundary is min_k (u_k · x − a_k).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.distances import polygon_normal
from cageopt.geometry.tolerances import SAFETY


@dataclass(frozen=True)
class PalmPolygon:
    """A convex planar polygon (n ≥ 3 vertices (n, 3) [m], counter-clockwise
    about its normal).

    Attributes:
        vertices: (n, 3) [m].
        normal: (3,) the unit normal ν; ``offset`` = ν · vertex 0 [m].
        inward: (n, 3) the edges' inward unit normals u_k; ``offsets`` (n,) [m] a_k.
        starts, ends: (n, 3) the edges' end points [m].
    """

    vertices: FloatArray
    normal: FloatArray = field(init=False)
    offset: float = field(init=False)
    inward: FloatArray = field(init=False)
    offsets: FloatArray = field(init=False)
    starts: FloatArray = field(init=False)
    ends: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        vertices = np.asarray(self.vertices, dtype=float)
        if len(vertices) < 3:
            raise ValueError("a palm polygon needs three vertices (two make a segment)")
        normal = polygon_normal(vertices)
        ends = np.roll(vertices, -1, axis=0)
        inward = np.cross(normal, ends - vertices)
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        values = {"vertices": vertices, "normal": normal, "offset": float(vertices[0] @ normal),
                  "inward": inward, "offsets": np.einsum("ij,ij->i", inward, vertices),
                  "starts": vertices, "ends": ends}
        for name, value in values.items():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def apothem(self) -> float:
        """The smallest distance [m] from the palm frame's origin to an edge's
        line: {x : −u_k · x ≤ apothem} is a sub-polygon of the palm (itself,
        for a regular palm about the origin)."""
        return float(np.min(-self.offsets))

    def depth(self, points: FloatArray) -> FloatArray:
        """(M,) min_k (u_k · x − a_k) of (M, 3) points: the in-plane distance [m]
        to the boundary of points in the plane inside, negative outside."""
        return (points @ self.inward.T - self.offsets[None]).min(axis=1)

    def strictly_inside(self, xy: FloatArray) -> np.ndarray:
        """Whether points (…, 2) of a palm in the plane z = 0 (x, y [m]) are inside
        by more than :data:`SAFETY` from every edge."""
        depth = xy @ self.inward[:, :2].T - self.offsets
        return np.all(depth > SAFETY, axis=-1)

    def nearest_offset(self, points: FloatArray) -> FloatArray:
        """(M, 3) ``points − nearest polygon point`` for (M, 3) points in its plane."""
        inside = self.depth(points) >= 0.0
        best = np.full(len(points), np.inf)
        nearest = points.copy()
        for a, b in zip(self.starts, self.ends, strict=True):
            d = b - a
            t = np.clip(((points - a) @ d) / float(d @ d), 0.0, 1.0)
            foot = a + t[:, None] * d
            dist = np.linalg.norm(points - foot, axis=1)
            better = dist < best
            best = np.where(better, dist, best)
            nearest = np.where(better[:, None], foot, nearest)
        nearest = np.where(inside[:, None], points, nearest)
        return points - nearest


__all__ = ["PalmPolygon"]
