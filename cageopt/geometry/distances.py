"""Distances of our own, in numpy, vectorised over many query points or poses.

Nothing here uses fcl or the condition code: the prover must not share a bug
with what it checks. Points are (M, 3) arrays [m]; bodies are segments, a
convex planar polygon, disks and circles.

* Exact: point–segment, point–convex planar polygon.
* Sampled curves (a circle, a disk's rim): a distance is 1-Lipschitz, so the
  distance from a set to the circle is at least the smallest distance to its
  samples minus the largest distance from any circle point to its nearest
  sample, ``2 R sin(π / 2K)`` for K equally spaced samples of a circle of radius R.
* **Segment–disk** bounds: ``g(t) = dist(a + t (b − a), disk)`` is convex and
  |b − a|-Lipschitz in t ∈ [0, 1]; golden-section search keeps its minimiser in
  a bracket of width w, and ``g(t_mid) − |b − a| w`` is a lower bound; the
  smallest value evaluated is an upper bound (a distance actually attained).
* **Segment–circle** bounds: ``dist(y(τ), circle)`` along a segment is
  |b − a|-Lipschitz in τ: K samples bound its minimum from below by the
  smallest sample minus the Lipschitz constant × half the spacing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.geometry.search import RATIO, golden_section
from cageopt.geometry.tolerances import DEGENERATE, SAFETY

#: Golden-section steps of :func:`segments_disk_distance`: the bracket shrinks to
#: 0.618^40 ≈ 4e-9 of the segment.
GOLDEN_STEPS = 40


def dot(points: FloatArray, vector: FloatArray) -> FloatArray:
    """(M,) dot products of (M, 3) points with a (3,) vector (faster than ``@`` for M ≫ 3)."""
    return points[:, 0] * vector[0] + points[:, 1] * vector[1] + points[:, 2] * vector[2]


def rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot products of two arrays of (…, 3) vectors."""
    return np.einsum("...k,...k->...", a, b)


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


#: Points per block of :func:`nearest_segment_distance`: its (K, block) arrays
#: stay in the cache.
BLOCK = 4096


def nearest_segment_distance(points: FloatArray, a: FloatArray, b: FloatArray,
                             thickness: FloatArray | float = 0.0) -> FloatArray:
    """min over K segments a_k–b_k ((K, 3) each) of (distance [m] from each of
    (M, 3) points to segment k − ``thickness`` k ((K,) or a scalar [m])) → (M,);
    a segment of length 0 is its point."""
    d = b - a
    length2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2]
    dx, dy, dz = (d[:, j, None] for j in range(3))
    scale = (1.0 / np.where(length2 > 0.0, length2, 1.0))[:, None]
    less = np.broadcast_to(np.asarray(thickness, dtype=float), (len(a),))[:, None]
    out = np.empty(len(points))
    for lo in range(0, len(points), BLOCK):
        block = points[lo:lo + BLOCK].T
        px, py, pz = (block[j][None] - a[:, j, None] for j in range(3))  # (K, block) each
        t = np.clip((px * dx + py * dy + pz * dz) * scale, 0.0, 1.0)
        px -= t * dx
        py -= t * dy
        pz -= t * dz
        out[lo:lo + BLOCK] = (np.sqrt(px * px + py * py + pz * pz) - less).min(axis=0)
    return out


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
    outside it is the distance to the nearest edge. All edges at once: (M, n)
    arrays, no loop over the edges.
    """
    if len(vertices) == 2:
        return point_segment_distance(points, vertices[0], vertices[1])
    normal = polygon_normal(vertices)
    ends = np.roll(vertices, -1, axis=0)
    height = dot(points, normal) - float(vertices[0] @ normal)
    projected = points - height[:, None] * normal
    inward = np.cross(normal, ends - vertices)  # (n, 3), not normalised: only signs matter
    side = (projected[:, 0, None] * inward[None, :, 0] + projected[:, 1, None] * inward[None, :, 1]
            + projected[:, 2, None] * inward[None, :, 2])
    inside = np.all(side >= rows(vertices, inward)[None], axis=1)
    edges = nearest_segment_distance(points, vertices, ends)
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
    return max(16, math.ceil(math.pi * radius / max(tolerance, SAFETY)))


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
    [m]) → two (P,) arrays, by ``steps`` of golden-section search (module
    docstring). ``where``, if given, receives the (P,) segment parameters t of
    the final bracket's midpoints."""
    ax, ay, az = (ends - starts).T
    rx, ry, rz = (starts - centres).T
    nx, ny, nz = normals.T
    # g(t)² from five numbers per pair: |e + t a|² and its height (e + t a)·n,
    # e = start − centre, a = end − start (one pass over the arrays per step).
    # Summed term by term, as the compiled kernels do: along a segment parallel
    # to the disk g is flat, and the rounding of a·n picks the bracket.
    ee, ea = rx * rx + ry * ry + rz * rz, rx * ax + ry * ay + rz * az
    aa = ax * ax + ay * ay + az * az
    en, an = rx * nx + ry * ny + rz * nz, ax * nx + ay * ny + az * nz
    length = np.sqrt(aa)

    def g(t: FloatArray) -> FloatArray:
        height = en + t * an
        radial = np.sqrt(np.maximum(ee + t * (2.0 * ea + t * aa) - height * height, 0.0))
        outside = np.maximum(radial - radius, 0.0)
        return np.sqrt(height * height + outside * outside)

    found = golden_section(g, np.zeros(len(starts)), np.ones(len(starts)), steps)
    lo, hi = found.lo, found.hi
    if where is not None:
        where.append(0.5 * (lo + hi))
    middle = g(0.5 * (lo + hi))
    # The endpoints are candidates too (the minimiser may sit at t = 0 or 1).
    ends_best = np.minimum(g(np.zeros_like(lo)), g(np.ones_like(lo)))
    lower = np.maximum(np.minimum(middle - length * (hi - lo), ends_best), 0.0)
    upper = np.minimum(np.minimum(middle, ends_best), np.minimum(found.f1, found.f2))
    return lower, upper


def _disk_distance(px: FloatArray, py: FloatArray, pz: FloatArray, c: FloatArray,
                   n: FloatArray, radius: float) -> FloatArray:
    """Distances [m] of points given by coordinates (P,) each to disks (c, n (P, 3)),
    without (P, 3) temporaries (1.8× faster on the prover's end-point pass)."""
    rx, ry, rz = px - c[:, 0], py - c[:, 1], pz - c[:, 2]
    h = rx * n[:, 0] + ry * n[:, 1] + rz * n[:, 2]
    # radial² = |rel|² − h²: its rounding (~1e-18 m²) matters only far inside the rim.
    radial = np.sqrt(np.maximum(rx * rx + ry * ry + rz * rz - h * h, 0.0))
    out = np.maximum(radial - radius, 0.0)
    return np.sqrt(h * h + out * out)


def golden_steps(longest: float, tolerance: float) -> int:
    """The golden-section steps that shrink the brackets of segments up to
    ``longest`` [m] until their Lipschitz slack is below ``tolerance`` [m]."""
    return max(1, math.ceil(math.log(max(longest, DEGENERATE) / tolerance) / -math.log(RATIO)))


def segment_disk_bounds(a: FloatArray, b: FloatArray, centres: FloatArray, normals: FloatArray,
                        radius: float, tolerance: float, relevant: Any = math.inf,
                        blocking: Any = -math.inf, where: list[FloatArray] | None = None
                        ) -> tuple[FloatArray, FloatArray]:
    """(lower, upper) (M, K) on the distances between K segments a–b ((K, 3) each)
    and M disks (centres, normals (M, 3)); lower is within ``tolerance`` [m] of the
    truth unless it exceeds ``relevant`` or upper is below ``blocking`` ((M, K) or
    scalars [m]: beyond them more precision decides nothing). ``where``, if given,
    receives (M, K) segment parameters t: the nearer end, or the search's final
    bracket's midpoint."""
    m, k = len(centres), len(a)
    pair_m = np.repeat(np.arange(m), k)
    pair_k = np.tile(np.arange(k), m)
    c, n = centres[pair_m], normals[pair_m]
    starts, ends = a[pair_k], b[pair_k]
    length = np.linalg.norm(b - a, axis=1)[pair_k]
    g0 = _disk_distance(starts[:, 0], starts[:, 1], starts[:, 2], c, n, radius)
    g1 = _disk_distance(ends[:, 0], ends[:, 1], ends[:, 2], c, n, radius)
    upper = np.minimum(g0, g1)
    at = np.where(g0 <= g1, 0.0, 1.0)
    # A convex, |b − a|-Lipschitz g has min g ≥ (g(0) + g(1) − |b − a|) / 2.
    lower = np.maximum(0.5 * (g0 + g1 - length), 0.0)
    relevant = np.broadcast_to(relevant, (m, k)).reshape(-1)
    blocking = np.broadcast_to(blocking, (m, k)).reshape(-1)
    near = np.nonzero((lower <= relevant) & (upper >= blocking))[0]
    if near.size:
        steps = golden_steps(float(length.max()), tolerance)
        mids: list[FloatArray] = []
        lower[near], upper[near] = paired_segment_disk_bounds(
            starts[near], ends[near], c[near], n[near], radius, steps, mids)
        at[near] = mids[0]
    if where is not None:
        where.append(at.reshape(m, k))
    return lower.reshape(m, k), upper.reshape(m, k)


def _circle_distance(px: FloatArray, py: FloatArray, pz: FloatArray, c: FloatArray,
                     n: FloatArray, radius: float) -> FloatArray:
    """Distances [m] of points given by coordinates (P, S) to circles (c, n (P, 3))."""
    rx, ry, rz = px - c[:, 0, None], py - c[:, 1, None], pz - c[:, 2, None]
    h = rx * n[:, 0, None] + ry * n[:, 1, None] + rz * n[:, 2, None]
    radial = np.sqrt(np.maximum(rx * rx + ry * ry + rz * rz - h * h, 0.0))
    return np.sqrt(h * h + (radial - radius) ** 2)


def segment_circle_bounds(a: FloatArray, b: FloatArray, centres: FloatArray, normals: FloatArray,
                          radius: float, tolerance: float, relevant: Any = math.inf,
                          blocking: Any = -math.inf) -> tuple[FloatArray, FloatArray]:
    """(lower, upper) (M, K) on the distances between K segments and M circles;
    lower within ``tolerance`` [m] of the truth unless beyond ``relevant`` or
    ``blocking`` (as in :func:`segment_disk_bounds`).

    ``f(τ) = dist(a + τ (b − a), circle)`` is |b − a|-Lipschitz: from its end
    values, min f ≥ (f(0) + f(1) − |b − a|) / 2; from S equally spaced samples,
    min f ≥ min of the samples − |b − a| / (2 (S − 1)).
    """
    m, k = len(centres), len(a)
    pair_m = np.repeat(np.arange(m), k)
    pair_k = np.tile(np.arange(k), m)
    c, n = centres[pair_m], normals[pair_m]
    d = (b - a)[pair_k]
    start = a[pair_k]
    length = np.linalg.norm(b - a, axis=1)[pair_k]
    ends = np.array([0.0, 1.0])
    f = _circle_distance(start[:, 0, None] + ends * d[:, 0, None],
                         start[:, 1, None] + ends * d[:, 1, None],
                         start[:, 2, None] + ends * d[:, 2, None], c, n, radius)
    upper = f.min(axis=1)
    lower = np.maximum(0.5 * (f[:, 0] + f[:, 1] - length), 0.0)
    relevant = np.broadcast_to(relevant, (m, k)).reshape(-1)
    blocking = np.broadcast_to(blocking, (m, k)).reshape(-1)
    todo = np.nonzero((lower <= relevant) & (upper >= blocking))[0]
    for samples in (5, max(5, math.ceil(float(length.max()) / (2.0 * tolerance)) + 1)):
        if todo.size == 0:
            break
        t = np.linspace(0.0, 1.0, samples)
        s, dd = start[todo], d[todo]
        values = _circle_distance(s[:, 0, None] + t * dd[:, 0, None],
                                  s[:, 1, None] + t * dd[:, 1, None],
                                  s[:, 2, None] + t * dd[:, 2, None], c[todo], n[todo], radius)
        best = values.min(axis=1)
        upper[todo] = np.minimum(upper[todo], best)
        lower[todo] = np.maximum(lower[todo], best - length[todo] / (2.0 * (samples - 1)))
        todo = todo[(lower[todo] <= relevant[todo]) & (upper[todo] >= blocking[todo])]
    return lower.reshape(m, k), upper.reshape(m, k)


def circle_polygon_bounds(polygon: FloatArray, centres: FloatArray, normals: FloatArray,
                          radius: float, samples: int) -> tuple[FloatArray, FloatArray]:
    """(lower, upper) (M,) on the distances between M circles and a filled polygon."""
    u, v = perpendicular_basis(normals)
    phi = 2.0 * np.pi * np.arange(samples) / samples
    points = (centres[:, None, :] + radius * (np.cos(phi)[None, :, None] * u[:, None, :]
                                              + np.sin(phi)[None, :, None] * v[:, None, :]))
    values = point_polygon_distance(points.reshape(-1, 3), polygon).reshape(len(centres), -1)
    upper = values.min(axis=1)
    return upper - radius * math.pi / samples, upper


__all__ = ["BLOCK", "GOLDEN_STEPS", "circle_polygon_bounds", "circle_samples", "dot",
           "golden_steps", "nearest_segment_distance",
           "paired_segment_disk_bounds", "point_polygon_distance", "point_segment_distance",
           "polygon_normal", "rows", "samples_for",
           "segment_circle_bounds", "segment_disk_bounds", "segments_disk_distance"]
