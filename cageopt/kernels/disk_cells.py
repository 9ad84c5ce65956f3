"""The cell engine's disk bounds, one cell at a time (numba): the clearance
lower bound and the blocked test of :meth:`cageopt.proofs.bounds.DiskBounds._bounds`
(without its depth test, which :mod:`.disk` computes first), step by step in
the numpy code's order of operations, so the two agree to rounding (1e-16
to 1e-14 m, far inside the 1e-9 m margin every comparison carries). Where
the distance along a body is flat (a body parallel to the disk), the
rounding of a dot product decides which bracket the search keeps, and the
two may keep different ones: bounds up to the search's tolerance apart, each
of them sound. The arguments are in :mod:`cageopt.proofs.bounds` (segments
against the disk by golden-section search, the crossing test, the palm's
plane, edges and two separating directions).

Arrays: the bodies ``a``, ``b`` (K, 3) with radii (K,) [m] (the link capsules,
and a two-fingered hand's palm segment of radius 0); the palm polygon's
vertices (V, 3), edges ``edge_starts``, ``edge_ends`` (V, 3), inward edge
normals ``inward`` (V, 3) and offsets (V,), its unit normal (3,) and plane
offset [m] (V = 0: no polygon); disks by centres and unit normals (M, 3), one
radius [m].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cageopt.kernels.disk import _RATIO, DEGENERATE, PARALLEL, _g, heights, pair_terms


@njit(cache=True, fastmath=False)
def _point_disk(px: float, py: float, pz: float, c: np.ndarray, n: np.ndarray,
                radius: float) -> float:
    """Distance [m] from a point to the disk (``distances._disk_distance``)."""
    rx, ry, rz = px - c[0], py - c[1], pz - c[2]
    h = rx * n[0] + ry * n[1] + rz * n[2]
    radial = math.sqrt(max(rx * rx + ry * ry + rz * rz - h * h, 0.0))
    out = max(radial - radius, 0.0)
    return math.sqrt(h * h + out * out)


@njit(cache=True, fastmath=False)
def _searched(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray,
              radius: float, steps: int) -> tuple[float, float, float]:
    """``paired_segment_disk_bounds`` of segment k and the disk: (lower,
    upper [m], the final bracket's midpoint t)."""
    ee, ea, aa, en, an = pair_terms(a, b, k, c, n)
    lo, hi = 0.0, 1.0
    x1, x2 = hi - _RATIO * (hi - lo), lo + _RATIO * (hi - lo)
    f1, f2 = _g(x1, en, an, ee, ea, aa, radius), _g(x2, en, an, ee, ea, aa, radius)
    for _ in range(steps):
        if f1 <= f2:  # the minimum lies in [lo, x2]
            hi = x2
            new = hi - _RATIO * (hi - lo)
            x2, f2 = x1, f1
            x1, f1 = new, _g(new, en, an, ee, ea, aa, radius)
        else:
            lo = x1
            new = lo + _RATIO * (hi - lo)
            x1, f1 = x2, f2
            x2, f2 = new, _g(new, en, an, ee, ea, aa, radius)
    middle_t = 0.5 * (lo + hi)
    middle = _g(middle_t, en, an, ee, ea, aa, radius)
    ends_best = min(_g(0.0, en, an, ee, ea, aa, radius), _g(1.0, en, an, ee, ea, aa, radius))
    lower = max(min(middle - math.sqrt(aa) * (hi - lo), ends_best), 0.0)
    upper = min(min(middle, ends_best), min(f1, f2))
    return lower, upper, middle_t


@njit(cache=True, fastmath=False)
def _segment_disk(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray,
                  radius: float, steps: int, relevant: float, blocking: float
                  ) -> tuple[float, float, float]:
    """``segment_disk_bounds`` of segment k and the disk: the end points'
    bounds, searched only when the lower is at most ``relevant`` and the upper
    at least ``blocking`` [m]; (lower, upper [m], t: the nearer end point, or
    the search's final bracket's midpoint)."""
    g0 = _point_disk(a[k, 0], a[k, 1], a[k, 2], c, n, radius)
    g1 = _point_disk(b[k, 0], b[k, 1], b[k, 2], c, n, radius)
    dx, dy, dz = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    upper = min(g0, g1)
    lower = max(0.5 * (g0 + g1 - length), 0.0)
    at = 0.0 if g0 <= g1 else 1.0
    if lower <= relevant and upper >= blocking:
        return _searched(a, b, k, c, n, radius, steps)
    return lower, upper, at


@njit(cache=True, fastmath=False)
def _crosses(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray,
             radius: float, need: float) -> bool:
    """Whether segment k crosses the disk robustly, every height and the in-disk
    margin × sin β above ``need`` [m] (``_segments_cross_disk``)."""
    ha, hb = heights(a, b, k, c, n)
    if not ha * hb < 0.0 or not abs(ha) > need or not abs(hb) > need:
        return False
    s = ha / (ha - hb)
    dx, dy, dz = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
    qx, qy, qz = a[k, 0] + s * dx - c[0], a[k, 1] + s * dy - c[1], a[k, 2] + s * dz - c[2]
    m = radius - math.sqrt(qx * qx + qy * qy + qz * qz)
    sin_beta = abs(ha - hb) / math.sqrt(dx * dx + dy * dy + dz * dz)
    return m > 0.0 and m * sin_beta > need


@njit(cache=True, fastmath=False)
def _depth_in(x: float, y: float, z: float, inward: np.ndarray, offsets: np.ndarray) -> float:
    """``PalmPolygon.depth`` of one point [m]: its in-plane distance to the
    boundary, negative outside."""
    out = math.inf
    for e in range(inward.shape[0]):
        out = min(out, x * inward[e, 0] + y * inward[e, 1] + z * inward[e, 2] - offsets[e])
    return out


@njit(cache=True, fastmath=False)
def _nearest_offset(p: np.ndarray, edge_starts: np.ndarray, edge_ends: np.ndarray,
                    inward: np.ndarray, offsets: np.ndarray, out: np.ndarray) -> None:
    """``PalmPolygon.nearest_offset`` of one point in the palm's plane, into ``out`` (3,)."""
    out[0], out[1], out[2] = 0.0, 0.0, 0.0
    if _depth_in(p[0], p[1], p[2], inward, offsets) >= 0.0:
        return
    best = math.inf
    for e in range(edge_starts.shape[0]):
        dx = edge_ends[e, 0] - edge_starts[e, 0]
        dy = edge_ends[e, 1] - edge_starts[e, 1]
        dz = edge_ends[e, 2] - edge_starts[e, 2]
        t = ((p[0] - edge_starts[e, 0]) * dx + (p[1] - edge_starts[e, 1]) * dy
             + (p[2] - edge_starts[e, 2]) * dz) / (dx * dx + dy * dy + dz * dz)
        t = min(max(t, 0.0), 1.0)
        ox = p[0] - (edge_starts[e, 0] + t * dx)
        oy = p[1] - (edge_starts[e, 1] + t * dy)
        oz = p[2] - (edge_starts[e, 2] + t * dz)
        dist = math.sqrt(ox * ox + oy * oy + oz * oz)
        if dist < best:
            best = dist
            out[0], out[1], out[2] = ox, oy, oz


@njit(cache=True, fastmath=False)
def _separation(u: np.ndarray, c: np.ndarray, n: np.ndarray, radius: float,
                vertices: np.ndarray) -> float:
    """min over the disk of u · x − max over the palm of u · y [m], a lower
    bound on their distance, u (3,) normalised first (−inf when u is degenerate)."""
    norm = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    if not norm > DEGENERATE:
        return -math.inf
    ux, uy, uz = u[0] / norm, u[1] / norm, u[2] / norm
    un = ux * n[0] + uy * n[1] + uz * n[2]
    fx, fy, fz = ux - un * n[0], uy - un * n[1], uz - un * n[2]
    disk_min = (ux * c[0] + uy * c[1] + uz * c[2]) - radius * math.sqrt(fx * fx + fy * fy
                                                                         + fz * fz)
    palm_max = -math.inf
    for v in range(vertices.shape[0]):
        palm_max = max(palm_max, ux * vertices[v, 0] + uy * vertices[v, 1]
                       + uz * vertices[v, 2])
    return disk_min - palm_max


@njit(cache=True, fastmath=False)
def _palm_lower(palm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                normal: np.ndarray, offset: float, c: np.ndarray, n: np.ndarray,
                radius: float, steps: int, relevant: float, work: np.ndarray) -> float:
    """``_disk_palm_lower`` of one disk: the smaller of the edges' bound and
    the distance to the palm's plane, raised by two separating directions.
    ``palm``: vertices, edge starts, edge ends, inward normals, offsets;
    ``relevant`` [m]: the edges' searches as in :func:`_segment_disk`;
    ``work`` (3, 3) scratch. Returns [m]."""
    vertices, edge_starts, edge_ends, inward, offsets = palm
    edges, best, best_t = math.inf, 0, 0.0
    for e in range(edge_starts.shape[0]):
        lower, _, t = _segment_disk(edge_starts, edge_ends, e, c, n, radius, steps, relevant,
                                    -math.inf)
        if lower < edges:
            edges, best, best_t = lower, e, t
    height = c[0] * normal[0] + c[1] * normal[1] + c[2] * normal[2] - offset
    sx = n[1] * normal[2] - n[2] * normal[1]
    sy = n[2] * normal[0] - n[0] * normal[2]
    sz = n[0] * normal[1] - n[1] * normal[0]
    plane = max(abs(height) - radius * math.sqrt(sx * sx + sy * sy + sz * sz), 0.0)
    bound = min(edges, plane)
    # u1: horizontal, from the polygon towards the centre.
    foot, u = work[0], work[1]
    for i in range(3):
        foot[i] = c[i] - height * normal[i]
    _nearest_offset(foot, edge_starts, edge_ends, inward, offsets, u)
    bound = max(bound, _separation(u, c, n, radius, vertices))
    # u2: from the nearest edge point found to its nearest disk point.
    y = work[2]
    for i in range(3):
        y[i] = edge_starts[best, i] + best_t * (edge_ends[best, i] - edge_starts[best, i])
    rx, ry, rz = y[0] - c[0], y[1] - c[1], y[2] - c[2]
    rn = rx * n[0] + ry * n[1] + rz * n[2]
    fx, fy, fz = rx - rn * n[0], ry - rn * n[1], rz - rn * n[2]
    size = math.sqrt(fx * fx + fy * fy + fz * fz)
    scale = min(size, radius) / (size if size > 0.0 else 1.0)
    u[0], u[1], u[2] = c[0] + fx * scale - y[0], c[1] + fy * scale - y[1], c[2] + fz * scale - y[2]
    return max(bound, _separation(u, c, n, radius, vertices))


@njit(cache=True, fastmath=False)
def _crosses_palm(inward: np.ndarray, offsets: np.ndarray, normal: np.ndarray, offset: float,
                  c: np.ndarray, n: np.ndarray, radius: float, need: float) -> bool:
    """Whether the disk's steepest diameter crosses the palm robustly, its ends'
    heights and the in-palm margin × sin β beyond ``need`` [m]
    (``_disk_crosses_palm``)."""
    nn = n[0] * normal[0] + n[1] * normal[1] + n[2] * normal[2]
    wx, wy, wz = normal[0] - nn * n[0], normal[1] - nn * n[1], normal[2] - nn * n[2]
    sin_beta = math.sqrt(wx * wx + wy * wy + wz * wz)
    if not sin_beta > PARALLEL:
        return False
    wx, wy, wz = wx / sin_beta, wy / sin_beta, wz / sin_beta
    height = c[0] * normal[0] + c[1] * normal[1] + c[2] * normal[2] - offset
    if not (height + radius * sin_beta > need and height - radius * sin_beta < -need):
        return False
    tau = -height / sin_beta
    inside = _depth_in(c[0] + tau * wx, c[1] + tau * wy, c[2] + tau * wz, inward, offsets)
    return inside > 0.0 and inside * sin_beta > need


@njit(cache=True, fastmath=False)
def cell_bounds(a: np.ndarray, b: np.ndarray, radii: np.ndarray,
                palm: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                normal: np.ndarray, offset: float, centres: np.ndarray, normals: np.ndarray,
                radius: float, delta: np.ndarray, steps: int, palm_steps: int,
                safety: float) -> tuple[np.ndarray, np.ndarray]:
    """(M,) clearance lower bounds [m] and (M,) blocked flags of the disks
    (``DiskBounds._bounds`` without its depth test) whose points move by at most
    ``delta`` (M,) [m]; ``steps``, ``palm_steps``: the golden-section steps of
    the bodies and of the palm's edges; ``safety`` [m] the margin of every
    comparison."""
    count = centres.shape[0]
    lower_out, blocked_out = np.empty(count), np.zeros(count, dtype=np.bool_)
    work = np.empty((3, 3))
    for m in range(count):
        c, n, d = centres[m], normals[m], delta[m]
        lower, blocked = math.inf, False
        for k in range(a.shape[0]):
            low, up, _ = _segment_disk(a, b, k, c, n, radius, steps, d + radii[k] + safety,
                                       radii[k] - d - safety)
            lower = min(lower, low - radii[k])
            blocked = (blocked or up - radii[k] < -d - safety
                       or _crosses(a, b, k, c, n, radius, d + safety))
        if palm[0].shape[0]:
            lower = min(lower, _palm_lower(palm, normal, offset, c, n, radius, palm_steps,
                                           d + safety, work))
            blocked = blocked or _crosses_palm(palm[3], palm[4], normal, offset, c, n, radius,
                                               d + safety)
        lower_out[m], blocked_out[m] = lower, blocked
    return lower_out, blocked_out
