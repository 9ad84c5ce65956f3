"""Distances of our own, in numpy, for the second opinion of :mod:`cageopt.verify`.

Nothing here uses fcl or the condition code: the verifier must not share a bug
with what it checks. Every function is vectorised over query points, given as
an (M, 3) array [m]; bodies are a handful of segments and one convex polygon.

Exact distances: point–segment, point–convex planar polygon, point–disk.
Curves (the ring's core circle, the disk's rim) are handled by sampling with a
*proven* bound: a distance is 1-Lipschitz, so the distance from a set to the
circle is at least the smallest distance to its samples minus the largest
distance from any circle point to its nearest sample, ``2 R sin(π / 2K)`` for
K equally spaced samples on a circle of radius R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.hand import Hand


def dot(points: FloatArray, vector: FloatArray) -> FloatArray:
    """(M,) dot products of (M, 3) points with a (3,) vector (faster than ``@`` for M ≫ 3)."""
    return points[:, 0] * vector[0] + points[:, 1] * vector[1] + points[:, 2] * vector[2]


def point_segment_distance(points: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance [m] from (M, 3) points to the segment from ``a`` to ``b`` ((3,) each) → (M,)."""
    px, py, pz = points[:, 0] - a[0], points[:, 1] - a[1], points[:, 2] - a[2]
    d = b - a
    length2 = float(d @ d)
    if length2 == 0.0:
        return np.sqrt(px * px + py * py + pz * pz)
    t = np.clip((px * d[0] + py * d[1] + pz * d[2]) / length2, 0.0, 1.0)
    ex, ey, ez = px - t * d[0], py - t * d[1], pz - t * d[2]
    return np.sqrt(ex * ex + ey * ey + ez * ez)


def polygon_normal(vertices: FloatArray) -> FloatArray:
    """(3,) unit normal of a planar convex polygon, counter-clockwise about it."""
    centre = vertices.mean(axis=0)
    rolled = np.roll(vertices, -1, axis=0)
    normal = np.cross(vertices - centre, rolled - centre).sum(axis=0)
    return normal / np.linalg.norm(normal)


def point_polygon_distance(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Distance [m] from (M, 3) points to a planar convex polygon (filled), given
    by its (n, 3) vertices in order (n >= 3; n = 2 is a segment) → (M,).

    Inside the polygon's prism the distance is the height above its plane;
    outside it is the distance to the nearest edge.
    """
    if len(vertices) == 2:
        return point_segment_distance(points, vertices[0], vertices[1])
    normal = polygon_normal(vertices)
    height = dot(points, normal) - float(vertices[0] @ normal)
    projected = points - height[:, None] * normal
    inside = np.ones(len(points), dtype=bool)
    edges = np.full(len(points), np.inf)
    for i in range(len(vertices)):
        a, b = vertices[i], vertices[(i + 1) % len(vertices)]
        inward = np.cross(normal, b - a)
        inside &= dot(projected, inward) >= float(a @ inward)
        edges = np.minimum(edges, point_segment_distance(points, a, b))
    return np.where(inside, np.abs(height), edges)


def circle_samples(centre: FloatArray, axis_x: FloatArray, axis_y: FloatArray, radius: float,
                   count: int) -> tuple[FloatArray, float]:
    """(count, 3) equally spaced points on a circle and the covering bound [m]:
    every circle point is within that distance of a sample."""
    angles = 2.0 * np.pi * np.arange(count) / count
    points = centre + radius * (np.cos(angles)[:, None] * axis_x + np.sin(angles)[:, None] * axis_y)
    return points, 2.0 * radius * math.sin(math.pi / (2 * count))


def samples_for(radius: float, tolerance: float) -> int:
    """How many circle samples keep the covering bound at most ``tolerance`` [m]."""
    if radius <= 0.0:
        return 1
    return max(16, math.ceil(math.pi * radius / max(tolerance, 1e-9)))


#: Golden-section steps of :func:`segments_disk_distance`: the bracket shrinks to
#: 0.618^40 ≈ 4e-9 of the segment.
GOLDEN_STEPS = 40


def segments_disk_distance(starts: FloatArray, ends: FloatArray, centre: FloatArray,
                           normal: FloatArray, radius: float) -> FloatArray:
    """Lower bounds [m] on the distances between (K, 3) segments and a filled disk
    → (K,), within about 4e-9 of their length (:func:`paired_segment_disk_bounds`)."""
    starts, ends = np.atleast_2d(starts), np.atleast_2d(ends)
    shape = starts.shape
    lower, _ = paired_segment_disk_bounds(starts, ends, np.broadcast_to(centre, shape),
                                          np.broadcast_to(normal, shape), radius)
    return lower


def paired_segment_disk_bounds(starts: FloatArray, ends: FloatArray, centres: FloatArray,
                               normals: FloatArray, radius: float, steps: int = GOLDEN_STEPS,
                               where: list[FloatArray] | None = None
                               ) -> tuple[FloatArray, FloatArray]:
    """Lower and upper bounds [m] on the distance between segment k ((P, 3)
    starts and ends) and disk k ((P, 3) centres and unit normals, ``radius``
    [m]) → two (P,) arrays. ``where``, if given, receives the (P,) segment
    parameters t of the final bracket's midpoints.

    The distance to a convex set is a convex function, so along a segment
    ``g(t) = dist(a + t (b − a), disk)`` is convex in t ∈ [0, 1] and
    |b − a|-Lipschitz: golden-section search keeps its minimiser in a bracket
    of width w, and ``g(t_mid) − |b − a| · w`` bounds the minimum from below
    (w = 0.618^steps); the smallest g evaluated is the distance of an actual
    segment point, so it bounds the minimum from above.
    """
    axis = ends - starts
    rel = starts - centres
    # g(t)² from five numbers per pair: |e + t a|² and its height (e + t a)·n,
    # e = start − centre, a = end − start (one pass over the arrays per step).
    ee, ea, aa = (np.einsum("pk,pk->p", u, v) for u, v in ((rel, rel), (rel, axis), (axis, axis)))
    en, an = np.einsum("pk,pk->p", rel, normals), np.einsum("pk,pk->p", axis, normals)
    length = np.sqrt(aa)
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    lo, hi = np.zeros(len(starts)), np.ones(len(starts))

    def g(t: FloatArray) -> FloatArray:
        height = en + t * an
        radial = np.sqrt(np.maximum(ee + t * (2.0 * ea + t * aa) - height * height, 0.0))
        outside = np.maximum(radial - radius, 0.0)
        return np.sqrt(height * height + outside * outside)

    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    g1, g2 = g(x1), g(x2)
    for _ in range(steps):
        left = g1 <= g2  # the minimiser lies in [lo, x2] (convexity)
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new = np.where(left, hi - ratio * (hi - lo), lo + ratio * (hi - lo))
        gn = g(new)
        x1, x2, g1, g2 = (np.where(left, new, x2), np.where(left, x1, new),
                          np.where(left, gn, g2), np.where(left, g1, gn))
    if where is not None:
        where.append(0.5 * (lo + hi))
    middle = g(0.5 * (lo + hi))
    # The endpoints are candidates too (the minimiser may sit at t = 0 or 1).
    ends_best = np.minimum(g(np.zeros_like(lo)), g(np.ones_like(lo)))
    lower = np.maximum(np.minimum(middle - length * (hi - lo), ends_best), 0.0)
    upper = np.minimum(np.minimum(middle, ends_best), np.minimum(g1, g2))
    return lower, upper


@dataclass(frozen=True)
class HandShape:
    """A hand at one configuration as plain geometry (our own, not fcl's).

    Attributes:
        starts: (K, 3) link segment starts [m].
        ends: (K, 3) link segment ends [m].
        finger_radius: radius of the capsules around the link segments [m].
        palm: (N, 3) palm polygon vertices in order (a segment for N = 2) [m].
    """

    starts: FloatArray
    ends: FloatArray
    finger_radius: float
    palm: FloatArray

    @classmethod
    def of(cls, hand: Hand, theta: FloatArray) -> HandShape:
        joints = hand.joint_positions(theta)
        return cls(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                   float(hand.finger_radius), np.asarray(hand.palm_vertices, dtype=float))

    @property
    def vertices(self) -> FloatArray:
        """(n, 3) every vertex of every body: their convex hull contains the hand bodies'
        axes and polygon (the capsules stick out by ``finger_radius``)."""
        return np.concatenate([self.starts, self.ends, self.palm])

    def bounding_sphere(self) -> tuple[FloatArray, float]:
        """Centre (3,) and radius [m] of a ball containing every hand body."""
        points = self.vertices
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        radius = float(np.linalg.norm(points - centre, axis=1).max()) + self.finger_radius
        return centre, radius

    def palm_edges(self) -> list[tuple[FloatArray, FloatArray]]:
        """The palm's edges (its one segment for N = 2)."""
        if len(self.palm) == 2:
            return [(self.palm[0], self.palm[1])]
        return [(self.palm[i], self.palm[(i + 1) % len(self.palm)])
                for i in range(len(self.palm))]

    def sphere_clearance(self, centres: FloatArray, radius: float) -> FloatArray:
        """Signed clearance [m] of spheres of ``radius`` at (M, 3) ``centres``:
        min over bodies of (distance to the body's core − radius − body thickness).
        > 0 free, ≤ 0 touching or penetrating; 1-Lipschitz in the centre."""
        out = point_polygon_distance(centres, self.palm) - radius
        grown = radius + self.finger_radius
        for a, b in zip(self.starts, self.ends, strict=True):
            np.minimum(out, point_segment_distance(centres, a, b) - grown, out=out)
        return out

    def curve_clearance(self, samples: FloatArray, cover: float, thickness: float) -> float:
        """Lower bound [m] on the clearance of a tube of radius ``thickness`` around
        a curve known by (M, 3) ``samples`` with covering bound ``cover``."""
        return float(self.sphere_clearance(samples, thickness).min()) - cover

    def _palm_within(self, centre: FloatArray, normal: FloatArray, radius: float,
                     distance: float) -> bool:
        """Whether the palm could be nearer than ``distance`` to the disk: no disk
        point is nearer to the palm's plane than the centre's height less
        ``radius · sin(tilt)``, nor nearer to the palm than the centre's
        distance less ``radius``."""
        palm_normal = polygon_normal(self.palm)
        height = abs(float((centre - self.palm[0]) @ palm_normal))
        tilt = float(np.linalg.norm(np.cross(normal, palm_normal)))
        bound = max(height - radius * tilt,
                    float(point_polygon_distance(centre[None], self.palm)[0]) - radius)
        return bound < distance

    def disk_clearance(self, centre: FloatArray, normal: FloatArray, radius: float,
                       tolerance: float) -> float:
        """Lower bound [m] on the clearance of a zero-thickness disk (centre (3,),
        unit normal (3,), ``radius`` [m]); at most ``tolerance`` [m] below the truth.

        Links: :func:`segments_disk_distance` minus the finger radius. Palm: the
        closest pair of two planar convex sets has a palm edge point or a rim
        point (if both were interior the planes would be parallel and the same
        distance is reached on a boundary), so its edges (exact, as segments)
        and the rim sampled within ``tolerance`` suffice.
        """
        links = segments_disk_distance(self.starts, self.ends, centre, normal, radius)
        best = float(links.min()) - self.finger_radius
        edges = self.palm_edges()
        palm = segments_disk_distance(np.array([a for a, _ in edges]),
                                      np.array([b for _, b in edges]), centre, normal, radius)
        best = min(best, float(palm.min()))
        if len(self.palm) > 2 and self._palm_within(centre, normal, radius, best):
            helper = (np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9
                      else np.array([0.0, 1.0, 0.0]))
            axis_x = np.cross(normal, helper)
            axis_x /= np.linalg.norm(axis_x)
            axis_y = np.cross(normal, axis_x)
            rim, cover = circle_samples(centre, axis_x, axis_y, radius,
                                        samples_for(radius, tolerance))
            best = min(best, float(point_polygon_distance(rim, self.palm).min()) - cover)
        return float(best)
