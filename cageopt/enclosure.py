"""Enclosure, which the paper's face-covering argument assumes but never checks.

The conditions (11)–(17) cover the faces of a closed surface with C-obstacles;
that proves a cage only when the object is *inside* the surface
(docs/reference.md, "Enclosure"). Here, numerically:

* sphere, disk — the winding number of the object's centre with respect to the
  cage surface: the palm polygon, the trapezoids between adjacent fingers and
  the fingertip polygon (sum of signed solid angles / 4π);
* ring — the linking number of the closed hand loop (palm segment, both
  fingers, the segment between the fingertips) with the ring's core curve
  (the paper's "Hopf link"): by the Gauss integral evaluated exactly on
  polylines, or — the same integer, and what ``certify`` uses for a torus,
  whose core polygon is planar — by counting the loop's signed crossings of
  the flat core polygon (a Seifert surface).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt

from cageopt._validate import FloatArray

IntArray = npt.NDArray[np.int_]


def cage_surface(joints: FloatArray) -> FloatArray:
    """(T, 3, 3) triangles of the closed cage surface, consistently oriented
    with outward normals when the fingers curl over the palm.

    Args:
        joints: (N, L+1, 3) joint positions of every finger [m] (N >= 3).
    """
    fingers, count, _ = joints.shape
    # The points: every joint (finger-major), then the palm's and the tips' centres.
    points = np.concatenate([joints.reshape(-1, 3), joints[:, 0].mean(axis=0)[None],
                             joints[:, -1].mean(axis=0)[None]])
    return points[_surface_indices(fingers, count)]


@lru_cache(maxsize=64)
def _surface_indices(fingers: int, count: int) -> IntArray:
    """(T, 3) indices of :func:`cage_surface`'s triangles into its points."""
    def at(i: int, j: int) -> int:
        return (i % fingers) * count + j

    palm_centre, tip_centre = fingers * count, fingers * count + 1
    triangles = []
    for i in range(fingers):
        # Palm, seen from above clockwise: normal −z.
        triangles.append((palm_centre, at(i + 1, 0), at(i, 0)))
        for j in range(count - 1):
            p, q, r, s = at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)
            triangles += [(p, q, r), (p, r, s)]
    for i in range(fingers):
        triangles.append((tip_centre, at(i, count - 1), at(i + 1, count - 1)))
    indices = np.array(triangles, dtype=int)
    indices.flags.writeable = False  # shared by every caller
    return indices


def winding_number(point: FloatArray, triangles: FloatArray) -> float:
    """Winding number of a closed triangulated surface about ``point`` (3,):
    the sum of the triangles' signed solid angles (Van Oosterom & Strackee)
    over 4π; NaN when the point lies on the surface (where it is undefined).
    With outward normals (see :func:`cage_surface`) a point inside gets +1."""
    return float(winding_numbers(point, triangles)[0])


def hand_loop(joints: FloatArray) -> FloatArray:
    """(2(L+1), 3) vertices of the closed hand loop of a two-fingered hand:
    finger 1 from base to tip, then finger 2 from tip to base; the closing
    edges are the fingertip segment and the palm segment."""
    if joints.shape[0] != 2:
        raise ValueError("the hand loop is defined for two-fingered hands")
    return np.concatenate([joints[0], joints[1][::-1]], axis=0)


def winding_numbers(points: FloatArray, triangles: FloatArray, chunk: int = 64) -> FloatArray:
    """(P,) winding numbers of (P, 3) points (or one (3,) point) with respect
    to the closed (T, 3, 3) triangle surface: the triangles' signed solid
    angles (Van Oosterom & Strackee) summed over 4π, vectorised over chunks of
    ``chunk`` points. 1 inside an outward surface, 0 outside, NaN on the
    surface (so ``> 0.5`` and ``< 0.5`` are both False there): a point in a
    triangle's plane and inside it has numerator 0 and denominator < 0."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    # (3, T) coordinate rows of each corner: contiguous, for the per-chunk broadcasts.
    corners = [np.ascontiguousarray(np.asarray(triangles, dtype=float)[:, k].T) for k in range(3)]
    out = np.empty(len(points))
    for start in range(0, len(points), chunk):
        p = points[start:start + chunk, :, None]
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = (
            (d[:, 0], d[:, 1], d[:, 2]) for d in (corner[None] - p for corner in corners))
        la = np.sqrt(ax * ax + ay * ay + az * az)
        lb = np.sqrt(bx * bx + by * by + bz * bz)
        lc = np.sqrt(cx * cx + cy * cy + cz * cz)
        # Van Oosterom & Strackee, written out per component.
        num = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc
               + (ax * cx + ay * cy + az * cz) * lb + (bx * cx + by * cy + bz * cz) * la)
        number = np.arctan2(num, den).sum(axis=1) / (2.0 * np.pi)
        on_surface = np.any((np.abs(num) <= 1e-12 * la * lb * lc) & (den < 0.0), axis=1)
        out[start:start + chunk] = np.where(on_surface, np.nan, number)
    return out


def polygon_linking_numbers(loop: FloatArray, centres: FloatArray, rotation: FloatArray,
                            radius: float, sides: int) -> FloatArray:
    """(K,) linking numbers of the closed polyline ``loop`` (n, 3) [m] with the
    regular ``sides``-gon of circumradius ``radius`` [m] whose vertices are at
    angles 2πk/sides in the x–y plane of the frame (``rotation`` (3, 3),
    origin ``centres[k]`` (K, 3) [m]) — the polyline :meth:`Torus.core_polyline`
    gives — as the signed number of times the loop passes through the flat
    polygon (a Seifert surface of the core; orientation as
    :func:`cageopt.geometry.linking.linking_number`'s, which computes the same integer by the Gauss
    integral when the loop does not touch the core).

    An edge crosses the polygon's plane when one end is above it (z > 0) and
    the other not (z ≤ 0), so a vertex in the plane is counted once; the
    crossing point is inside when its distance along the normal of its sector's
    edge is below the apothem ``radius · cos(π / sides)``. NaN where the loop
    passes through the core itself (to 1e-12 · radius), where the linking
    number is undefined (and the Gauss sum is rounding noise).
    """
    centres = np.atleast_2d(np.asarray(centres, dtype=float))
    local = (loop[None, :, :] - centres[:, None, :]) @ rotation  # (K, n, 3): Rᵀ (p − c)
    a, b = local, np.roll(local, -1, axis=1)
    za, zb = a[..., 2], b[..., 2]
    up, down = (za <= 0.0) & (zb > 0.0), (za > 0.0) & (zb <= 0.0)
    crossing = up | down
    t = np.divide(za, za - zb, out=np.zeros_like(za), where=crossing)
    x = a[..., 0] + t * (b[..., 0] - a[..., 0])
    y = a[..., 1] + t * (b[..., 1] - a[..., 1])
    step = 2.0 * np.pi / sides
    middle = (np.floor(np.arctan2(y, x) / step) + 0.5) * step
    apothem = radius * np.cos(np.pi / sides)
    along = x * np.cos(middle) + y * np.sin(middle)
    inside = along < apothem
    number = (np.where(up & inside, 1.0, 0.0) - np.where(down & inside, 1.0, 0.0)).sum(axis=1)
    on_core = np.any(crossing & (np.abs(along - apothem) <= 1e-12 * radius), axis=1)
    return np.where(on_core, np.nan, number)
