"""The zero-thickness disk's depth and clearance bounds, one disk at a time
(numba): the arguments and the numpy reference are in
:mod:`cageopt.proofs.disk_depth` (``pair_bounds``, ``pierce_depth``,
``palm_depth``, ``penetration``, ``provably_free``); the arithmetic here follows them step by
step, so the two agree to rounding (a few 1e-17 m, far inside the 1e-9 m
margin every comparison carries).

Arrays: link segments ``starts``, ``ends`` (K, 3) of radius ``finger_radius``
[m]; the palm polygon in z = 0 by its outward edge normals (E, 3), apothem [m]
and edges ``edge_starts``, ``edge_ends`` (E, 3); disks by centres and unit
normals (M, 3) and one radius [m].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: (√5 − 1) / 2, the golden-section ratio of :mod:`cageopt.geometry.search`.
_RATIO = 0.5 * (math.sqrt(5.0) - 1.0)
#: The tolerances of :mod:`cageopt.geometry.tolerances` (repeated as literals:
#: numba freezes globals at compile time; tests/test_kernels.py checks them).
DEGENERATE = 1e-12
PARALLEL = 1e-9
#: Far above the rounding of a bound [m], far below any ``need`` (which
#: carries the 1e-9 m safety): a bound that misses a threshold by more than
#: this cannot meet it once computed in full.
SLACK = 1e-12


@njit(cache=True, fastmath=False)
def _g(t: float, en: float, an: float, ee: float, ea: float, aa: float,
       radius: float) -> float:
    """Distance [m] from the segment point at parameter t to the disk."""
    height = en + t * an
    radial = math.sqrt(max(ee + t * (2.0 * ea + t * aa) - height * height, 0.0))
    outside = max(radial - radius, 0.0)
    return math.sqrt(height * height + outside * outside)


@njit(cache=True, fastmath=False)
def pair_terms(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray
               ) -> tuple[float, float, float, float, float]:
    """The five numbers of :func:`_g` for segment ``a[k]``–``b[k]`` and the disk
    (c, n): e·e, e·s, s·s, e·n, s·n with e = a − c, s = b − a."""
    ax, ay, az = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
    rx, ry, rz = a[k, 0] - c[0], a[k, 1] - c[1], a[k, 2] - c[2]
    return (rx * rx + ry * ry + rz * rz, rx * ax + ry * ay + rz * az,
            ax * ax + ay * ay + az * az, rx * n[0] + ry * n[1] + rz * n[2],
            ax * n[0] + ay * n[1] + az * n[2])


@njit(cache=True, fastmath=False)
def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray, k: int) -> float:
    """Distance [m] from ``p`` to segment ``a[k]``–``b[k]`` (rows read element by
    element: a row view costs numba two atomic reference counts)."""
    px, py, pz = p[0] - a[k, 0], p[1] - a[k, 1], p[2] - a[k, 2]
    dx, dy, dz = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
    length2 = dx * dx + dy * dy + dz * dz
    if length2 == 0.0:
        return math.sqrt(px * px + py * py + pz * pz)
    t = min(max((px * dx + py * dy + pz * dz) / length2, 0.0), 1.0)
    ex, ey, ez = px - t * dx, py - t * dy, pz - t * dz
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@njit(cache=True, fastmath=False)
def _pierce(starts: np.ndarray, ends: np.ndarray, finger_radius: float, c: np.ndarray,
            n: np.ndarray, radius: float, spared: float) -> float:
    """``pierce_depth`` of one disk, ``spared`` = ``turn`` / r."""
    best = 0.0
    nc = n[0] * c[0] + n[1] * c[1] + n[2] * c[2]
    for k in range(starts.shape[0]):
        a0, a1, a2 = starts[k, 0], starts[k, 1], starts[k, 2]
        ax, ay, az = ends[k, 0] - a0, ends[k, 1] - a1, ends[k, 2] - a2
        rise = n[0] * ax + n[1] * ay + n[2] * az
        if not abs(rise) > DEGENERATE:
            continue
        t = (nc - (n[0] * a0 + n[1] * a1 + n[2] * a2)) / rise
        if t < 0.0 or t > 1.0:
            continue
        qx, qy, qz = a0 + t * ax - c[0], a1 + t * ay - c[1], a2 + t * az - c[2]
        in_disk = radius - math.sqrt(qx * qx + qy * qy + qz * qz)
        if not in_disk > 0.0:
            continue
        length = math.sqrt(ax * ax + ay * ay + az * az)  # only for a link that pierces
        along = min(t, 1.0 - t) * length
        best = max(best, finger_radius + in_disk * spared
                   + min(in_disk, along) * max(abs(rise) / length - spared, 0.0))
    return best


@njit(cache=True, fastmath=False)
def _margin(s: float, fx: float, fy: float, dx: float, dy: float, foot_gap2: float,
            radius: float, edge_normals: np.ndarray, apothem: float, tilt: float,
            spared: float) -> float:
    """``palm_depth``'s bound at the chord point ``s`` [m] from the foot."""
    px, py = fx + s * dx, fy + s * dy
    in_disk = radius - math.sqrt(foot_gap2 + s * s)
    reach = -math.inf
    for e in range(edge_normals.shape[0]):
        reach = max(reach, px * edge_normals[e, 0] + py * edge_normals[e, 1])
    both = min(in_disk, apothem - reach)
    return both * tilt + ((in_disk - both) * spared if both > 0.0 else 0.0)


@njit(cache=True, fastmath=False)
def _palm(edge_normals: np.ndarray, apothem: float, c: np.ndarray, n: np.ndarray,
          radius: float, steps: int, spared: float, need: float = math.inf) -> float:
    """``palm_depth`` of one disk (palm in z = 0, so the edge normals' z is 0;
    ``spared`` = ``turn`` / r), or, as soon as a chord point shows more than
    ``need`` [m], that point's value: the search keeps the larger of its two
    points at every step, so its result is the largest value it evaluates."""
    tilt = math.sqrt(n[0] * n[0] + n[1] * n[1])
    if not tilt > PARALLEL:
        return 0.0
    h2 = tilt * tilt
    scale = n[2] * c[2] / h2
    fx, fy = c[0] + scale * n[0], c[1] + scale * n[1]
    dx, dy = -n[1] / tilt, n[0] / tilt
    foot_gap2 = (fx - c[0]) ** 2 + (fy - c[1]) ** 2 + c[2] * c[2]
    lo, hi = -radius, radius
    x1, x2 = hi - _RATIO * (hi - lo), lo + _RATIO * (hi - lo)
    f1 = _margin(x1, fx, fy, dx, dy, foot_gap2, radius, edge_normals, apothem, tilt,
                 spared)
    f2 = _margin(x2, fx, fy, dx, dy, foot_gap2, radius, edge_normals, apothem, tilt,
                 spared)
    for _ in range(steps):
        if max(max(f1, f2), 0.0) > need:
            break
        if f1 >= f2:  # the maximum lies in [lo, x2]
            hi = x2
            new = hi - _RATIO * (hi - lo)
            x2, f2 = x1, f1
            x1 = new
            f1 = _margin(new, fx, fy, dx, dy, foot_gap2, radius, edge_normals, apothem,
                         tilt, spared)
        else:
            lo = x1
            new = lo + _RATIO * (hi - lo)
            x1, f1 = x2, f2
            x2 = new
            f2 = _margin(new, fx, fy, dx, dy, foot_gap2, radius, edge_normals, apothem,
                         tilt, spared)
    return max(max(f1, f2), 0.0)


@njit(cache=True, fastmath=False)
def depth(starts: np.ndarray, ends: np.ndarray, finger_radius: float, edge_normals: np.ndarray,
          apothem: float, centres: np.ndarray, normals: np.ndarray, radius: float,
          chord_steps: int) -> np.ndarray:
    """(M,) the larger of ``pierce_depth`` and ``palm_depth`` (no palm when
    ``edge_normals`` is empty) [m]."""
    out = np.empty(centres.shape[0])
    for m in range(centres.shape[0]):
        d = _pierce(starts, ends, finger_radius, centres[m], normals[m], radius, 0.0)
        if edge_normals.shape[0]:
            d = max(d, _palm(edge_normals, apothem, centres[m], normals[m], radius,
                             chord_steps, 0.0))
        out[m] = d
    return out


#: Cell classes of :func:`classify` (those of :mod:`cageopt.proofs.flood`).
BLOCKED, OPEN, FREE = 0, 1, 2


@njit(cache=True, fastmath=False)
def _link_gap(starts: np.ndarray, ends: np.ndarray, finger_radius: float, c: np.ndarray,
              n: np.ndarray, radius: float, steps: int, safety: float) -> bool:
    """Whether every link's clearance lower bound of ``penetration`` exceeds
    ``safety`` (stops at the first that does not)."""
    for k in range(starts.shape[0]):
        lower = _point_segment(c, starts, ends, k) - radius
        if lower <= finger_radius:
            lower, _ = _touches(starts, ends, k, c, n, radius, steps, -math.inf)
        if not lower - finger_radius > safety:
            return False
    return True


@njit(cache=True, fastmath=False)
def _edge_gap(edge_starts: np.ndarray, edge_ends: np.ndarray, c: np.ndarray, n: np.ndarray,
              radius: float, steps: int, safety: float) -> bool:
    for e in range(edge_starts.shape[0]):
        lower = _point_segment(c, edge_starts, edge_ends, e) - radius
        if lower <= 0.0:
            lower, _ = _touches(edge_starts, edge_ends, e, c, n, radius, steps, -math.inf)
        if not lower > safety:
            return False
    return True


@njit(cache=True, fastmath=False)
def _free(starts: np.ndarray, ends: np.ndarray, finger_radius: float, edge_starts: np.ndarray,
          edge_ends: np.ndarray, c: np.ndarray, n: np.ndarray, radius: float, steps: int,
          safety: float) -> bool:
    """``provably_free`` of one disk, its cheapest test first."""
    tilt = math.sqrt(n[0] * n[0] + n[1] * n[1])
    low, high = c[2] - radius * tilt, c[2] + radius * tilt
    if not (low > safety or high < -safety):
        return False
    return (_link_gap(starts, ends, finger_radius, c, n, radius, steps, safety)
            and _edge_gap(edge_starts, edge_ends, c, n, radius, steps, safety))


@njit(cache=True, fastmath=False)
def _touches(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray,
             radius: float, steps: int, below: float) -> tuple[float, bool]:
    """:func:`segment_disk`'s lower bound for segment ``a[k]``–``b[k]``, or
    True as soon as a distance it evaluates (a point of its upper bound) is
    below ``below`` [m]: then its upper bound is too, whatever the
    evaluations left (:func:`_link_class` with FREE never excluded: the
    search runs in full)."""
    return _link_class(a, b, k, c, n, radius, steps, below, -math.inf)


@njit(cache=True, fastmath=False)
def _link_class(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray,
                radius: float, steps: int, below: float, free_above: float
                ) -> tuple[float, bool]:
    """:func:`_touches` for a cell's class: whether an evaluated distance is
    below ``below`` [m] (then BLOCKED), and the lower bound, or −inf as soon as
    an evaluated distance is at most ``free_above`` [m] − :data:`SLACK` (the
    lower bound is at most every evaluated distance: FREE is excluded). With
    FREE excluded, the search stops once no point left in its bracket can be
    below ``below``: the distance moves at most the segment's length per unit
    of its parameter, so it stays above the best point's minus length × width."""
    ee, ea, aa, en, an = pair_terms(a, b, k, c, n)
    length = math.sqrt(aa)
    ends_best = min(_g(0.0, en, an, ee, ea, aa, radius), _g(1.0, en, an, ee, ea, aa, radius))
    if ends_best < below:
        return 0.0, True
    lo, hi = 0.0, 1.0
    x1, x2 = hi - _RATIO * (hi - lo), lo + _RATIO * (hi - lo)
    f1, f2 = _g(x1, en, an, ee, ea, aa, radius), _g(x2, en, an, ee, ea, aa, radius)
    if min(f1, f2) < below:
        return 0.0, True
    free = min(ends_best, min(f1, f2)) > free_above - SLACK
    for _ in range(steps):
        if not free and min(f1, f2) - length * (hi - lo) >= below + SLACK:
            return -math.inf, False
        if f1 <= f2:
            hi = x2
            new = hi - _RATIO * (hi - lo)
            x2, f2 = x1, f1
            x1, f1 = new, _g(new, en, an, ee, ea, aa, radius)
            if f1 < below:
                return 0.0, True
        else:
            lo = x1
            new = lo + _RATIO * (hi - lo)
            x1, f1 = x2, f2
            x2, f2 = new, _g(new, en, an, ee, ea, aa, radius)
            if f2 < below:
                return 0.0, True
        free = free and min(f1, f2) > free_above - SLACK
    middle = _g(0.5 * (lo + hi), en, an, ee, ea, aa, radius)
    if middle < below:
        return 0.0, True
    if not free:
        return -math.inf, False
    return max(min(middle - length * (hi - lo), ends_best), 0.0), False


@njit(cache=True, fastmath=False)
def heights(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray
            ) -> tuple[float, float]:
    """The heights [m] of segment ``a[k]``–``b[k]``'s ends over the plane of
    the disk of centre ``c`` and unit normal ``n``."""
    return ((a[k, 0] - c[0]) * n[0] + (a[k, 1] - c[1]) * n[1] + (a[k, 2] - c[2]) * n[2],
            (b[k, 0] - c[0]) * n[0] + (b[k, 1] - c[1]) * n[1] + (b[k, 2] - c[2]) * n[2])


@njit(cache=True, fastmath=False)
def _height_gap(a: np.ndarray, b: np.ndarray, k: int, c: np.ndarray, n: np.ndarray) -> float:
    """A lower bound [m] on the distance between the segment a–b and the disk
    of centre ``c`` and unit normal ``n`` (any radius): the segment's least
    height over the disk's plane when it lies on one side, else 0. Every disk
    point x has n · (x − c) = 0, so |y − x| ≥ |n · (y − c)| for every
    segment point y, and the height is linear along the segment."""
    height_a, height_b = heights(a, b, k, c, n)
    if height_a > 0.0 and height_b > 0.0:
        return min(height_a, height_b)
    if height_a < 0.0 and height_b < 0.0:
        return min(-height_a, -height_b)
    return 0.0


@njit(cache=True, fastmath=False)
def _to_front(order: np.ndarray, at: int) -> None:
    """Moves ``order[at]`` to the front, keeping the others' order."""
    first = order[at]
    for j in range(at, 0, -1):
        order[j] = order[j - 1]
    order[0] = first


@njit(cache=True, fastmath=False)
def _classify_one(starts: np.ndarray, ends: np.ndarray, finger_radius: float,
                  edge_normals: np.ndarray, apothem: float, edge_starts: np.ndarray,
                  edge_ends: np.ndarray, c: np.ndarray, n: np.ndarray, radius: float,
                  need: float, turn: float, steps: int, chord_steps: int, safety: float,
                  order: np.ndarray, hit: np.ndarray) -> int:
    """The class of one cell (:func:`classify`), its cheapest tests first.
    Each early BLOCKED also excludes FREE, so the order decides nothing: a
    segment piercing the disk (the pierce depth) is at distance 0 from it, a
    disk cutting the palm (the palm depth) has rim points on both sides of
    z = 0, and a link whose upper bound is below r_f − ``need`` has its lower
    bound below r_f.

    The links are tried in ``order`` (K,), a permutation of their indices;
    the link whose search showed BLOCKED moves to its front, to be tried
    first on the next cell (neighbouring cells are mostly blocked by the same
    link), and ``hit`` (1,) is set to the place it had, else −1. The order
    decides nothing either: whether a link's search shows BLOCKED does not
    depend on whether FREE is still possible (with FREE excluded, the search
    stops only where no point left in its bracket can be below r_f −
    ``need``), and FREE needs every link's clearance."""
    hit[0] = -1
    spared = turn / radius
    if _pierce(starts, ends, finger_radius, c, n, radius, spared) > need:
        return BLOCKED
    tilt = math.sqrt(n[0] * n[0] + n[1] * n[1])
    maybe_free = c[2] - radius * tilt > safety or c[2] + radius * tilt < -safety
    below = finger_radius - need
    for at in range(order.shape[0]):
        k = order[at]
        # Once FREE is excluded, a link no nearer the disk than ``below`` + SLACK
        # cannot show BLOCKED either (every point its search evaluates is at
        # least that far), and its search is skipped: by the link's height
        # over the disk's plane (:func:`_height_gap`, the cheaper bound), or
        # by its centre's distance (the disk lies within r of its centre).
        if not maybe_free and _height_gap(starts, ends, k, c, n) >= below + SLACK:
            continue
        lower = _point_segment(c, starts, ends, k) - radius
        if lower <= finger_radius and (maybe_free or lower < below + SLACK):
            lower, touching = _link_class(starts, ends, k, c, n, radius, steps, below,
                                          finger_radius + safety if maybe_free else math.inf)
            if touching:
                hit[0] = at
                _to_front(order, at)
                return BLOCKED
        maybe_free = maybe_free and lower - finger_radius > safety
    if maybe_free and _edge_gap(edge_starts, edge_ends, c, n, radius, steps, safety):
        return FREE
    # The palm's depth is at most ρ_D M, M = max(|n × e_z|, w), with
    # ρ_D ≤ r − |c_z| / |n × e_z| (the chord's foot is that far from the centre),
    # so at most r M − |c_z| M / |n × e_z| ≤ r M − |c_z|: below ``need`` by more
    # than rounding, it cannot exceed it.
    if (edge_normals.shape[0] and radius * max(tilt, spared) - abs(c[2]) > need - SLACK
            and _palm(edge_normals, apothem, c, n, radius, chord_steps, spared, need) > need):
        return BLOCKED
    return OPEN


@njit(cache=True, fastmath=False)
def classify(starts: np.ndarray, ends: np.ndarray, finger_radius: float,
             edge_normals: np.ndarray, apothem: float, edge_starts: np.ndarray,
             edge_ends: np.ndarray, centres: np.ndarray, normals: np.ndarray, radius: float,
             delta: np.ndarray, turn: np.ndarray, steps: int, chord_steps: int,
             safety: float) -> np.ndarray:
    """(M,) the class of each cell of the centre flood (``disk_cubes``):
    FREE when ``provably_free`` holds at its centre disk, else BLOCKED when
    ``penetration``'s depth there (with ``turn`` (M,) [m]) exceeds its Δ
    ``delta`` (M,) [m] + ``safety``, else OPEN — the numbers of
    ``penetration``, each computed only until it decides."""
    out = np.empty(centres.shape[0], dtype=np.int8)
    order, hit = np.arange(starts.shape[0]), np.empty(1, dtype=np.int64)
    for m in range(centres.shape[0]):
        out[m] = _classify_one(starts, ends, finger_radius, edge_normals, apothem,
                               edge_starts, edge_ends, centres[m], normals[m], radius,
                               delta[m] + safety, turn[m], steps, chord_steps, safety, order,
                               hit)
    return out


@njit(cache=True, fastmath=False)
def any_free(starts: np.ndarray, ends: np.ndarray, finger_radius: float,
             edge_starts: np.ndarray, edge_ends: np.ndarray, centres: np.ndarray,
             normals: np.ndarray, group: int, radius: float, steps: int,
             safety: float) -> np.ndarray:
    """(M // group,) whether any of each ``group`` consecutive disks is
    provably free (``provably_free``), stopping at the first that is."""
    count = centres.shape[0] // group
    out = np.zeros(count, dtype=np.bool_)
    for g in range(count):
        for m in range(g * group, (g + 1) * group):
            if _free(starts, ends, finger_radius, edge_starts, edge_ends, centres[m],
                     normals[m], radius, steps, safety):
                out[g] = True
                break
    return out
