"""Sound depth and distance bounds between a zero-thickness disk and the hand,
for the cells of :mod:`.centre_flood` and of :mod:`.bounds` (the arguments
are in :mod:`.centre_flood`).

Vectorised over M disks (centres (M, 3), unit normals (M, 3), one radius [m]);
the hand's bodies are link segments of radius ``finger_radius`` and the regular
palm polygon in z = 0 (N >= 3). Distances come from
:mod:`cageopt.geometry.distances`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from cageopt import kernels
from cageopt._validate import FloatArray
from cageopt.geometry.distances import paired_segment_disk_bounds, point_segment_distance
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.search import golden_section
from cageopt.geometry.tolerances import DEGENERATE, PARALLEL, SAFETY
from cageopt.hand import Hand

BoolArray = NDArray[np.bool_]
#: Golden-section steps for the disk–segment bounds (bracket 0.618^16 ≈ 5e-4 of a link).
STEPS = 16
#: Golden-section steps along the chord for the palm's depth bound.
CHORD_STEPS = 24


@dataclass(frozen=True)
class DiskBodies:
    """The hand's bodies as the proof sees them: (K, 3) link segments of
    ``finger_radius`` [m], and the regular palm polygon in z = 0 (outward
    unit edge normals (N, 3), apothem [m], edges as (N, 3) segment ends)."""

    starts: FloatArray
    ends: FloatArray
    finger_radius: float
    edge_normals: FloatArray
    apothem: float
    edge_starts: FloatArray
    edge_ends: FloatArray

    @classmethod
    def of(cls, hand: Hand, joints: FloatArray) -> DiskBodies:
        palm = PalmPolygon(np.asarray(hand.palm_vertices, dtype=float))
        return cls(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                   float(hand.finger_radius), -palm.inward, palm.apothem, palm.starts, palm.ends)


def pair_bounds(starts: FloatArray, ends: FloatArray, centres: FloatArray, normals: FloatArray,
                 radius: float, reach: float) -> tuple[FloatArray, FloatArray]:
    """(M, K) lower and upper bounds [m] on dist(disk m, segment k), computed
    by golden-section search (:func:`paired_segment_disk_bounds`) only for
    pairs whose segment comes within ``reach`` of the disk centre's ball of
    ``radius``; for the others the crude lower bound
    dist(centre, segment) − radius (> reach) and an infinite upper bound."""
    centre_dist = np.stack([point_segment_distance(centres, a, b)
                            for a, b in zip(starts, ends, strict=True)], axis=1)
    lower = centre_dist - radius
    upper = np.full_like(lower, np.inf)
    near = np.nonzero(lower <= reach)
    if near[0].size:
        lo, hi = paired_segment_disk_bounds(starts[near[1]], ends[near[1]], centres[near[0]],
                                            normals[near[0]], radius, STEPS)
        lower[near], upper[near] = lo, hi
    return lower, upper


def _spared(turn: FloatArray | float, count: int, radius: float) -> FloatArray:
    """(count,) w = ``turn`` / r: the motion per metre from the centre."""
    return np.broadcast_to(np.asarray(turn, dtype=float), (count,)) / radius


def pierce_depth(bodies: DiskBodies, centres: FloatArray, normals: FloatArray,
                 radius: float, turn: FloatArray | float = 0.0) -> FloatArray:
    """(M,) lower bound [m] on the depth by which the disk pierced by a link
    segment at an interior point penetrates that link's capsule (0 where no
    segment pierces the disk): r_f + min(ρ_D, ρ_s) |ŝ · n| (module docstring).

    With ``turn`` (M,) [m], the most a rim point of the cell's disks moves as
    their axis turns (2 r sin(α/2)), it is the depth of the best sub-disk
    about the crossing plus the motion its points are spared, to compare with
    Δ = ρ + ``turn`` as the whole disk's depth is: a point at distance d from
    the centre moves at most ρ + d w (w = ``turn`` / r), so the sub-disk of
    radius t about the crossing x* (|x* − q₀| = r − ρ_D) penetrates every
    disk of the cell's images when r_f + min(t, ρ_s) |ŝ · n| > ρ + (r − ρ_D
    + t) w; linear in t, best at t = min(ρ_D, ρ_s) or at t = 0 (x* itself,
    r_f deep): r_f + ρ_D w + min(ρ_D, ρ_s) max(|ŝ · n| − w, 0)."""
    axis = bodies.ends - bodies.starts  # (K, 3)
    length = np.linalg.norm(axis, axis=1)
    rise = normals @ axis.T  # (M, K): n · (b − a)
    offset = np.einsum("mk,mk->m", normals, centres)[:, None] - normals @ bodies.starts.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.abs(rise) > DEGENERATE, offset / rise, -1.0)
    inside = (t >= 0.0) & (t <= 1.0)
    crossing = bodies.starts[None] + np.clip(t, 0.0, 1.0)[..., None] * axis[None]
    in_disk = radius - np.linalg.norm(crossing - centres[:, None], axis=2)
    along = np.minimum(t, 1.0 - t) * length[None]
    spared = _spared(turn, len(centres), radius)[:, None]
    depth = bodies.finger_radius + in_disk * spared + np.minimum(in_disk, along) * np.maximum(
        np.abs(rise) / length[None] - spared, 0.0)
    return np.where(inside & (in_disk > 0.0), depth, 0.0).max(axis=1)


def palm_depth(bodies: DiskBodies, centres: FloatArray, normals: FloatArray,
               radius: float, turn: FloatArray | float = 0.0) -> FloatArray:
    """(M,) lower bound [m] on the depth by which each disk penetrates the
    (zero-thickness) palm: max over chord points x* of min(ρ_D, ρ_P)·|n × e_z|
    (module docstring); 0 where the disk does not cut the palm. With ``turn``
    (M,) [m], as in :func:`pierce_depth`: the sub-disk of radius
    t = min(ρ_D, ρ_P) > 0 about x* adds the motion it is spared, (ρ_D − t) w."""
    horizontal = normals[:, :2]
    tilt = np.linalg.norm(horizontal, axis=1)  # |n × e_z|
    ok = tilt > PARALLEL
    h2 = np.where(ok, tilt * tilt, 1.0)
    # The chord's foot: the point of plane(D) ∩ {z = 0} nearest the centre.
    foot = centres.copy()
    foot[:, 2] = 0.0
    foot[:, :2] += (normals[:, 2] * centres[:, 2] / h2)[:, None] * horizontal
    direction = np.zeros_like(centres)
    direction[:, 0], direction[:, 1] = -horizontal[:, 1] / np.where(ok, tilt, 1.0), \
        horizontal[:, 0] / np.where(ok, tilt, 1.0)
    foot_gap2 = np.sum((foot - centres) ** 2, axis=1)
    spared = _spared(turn, len(centres), radius)

    def margin(along: FloatArray) -> FloatArray:
        """The bound at the chord point ``along`` [m] from the foot: t |n × e_z|
        + (ρ_D − t) w with t = min(ρ_D, ρ_P) (no spared motion where t ≤ 0:
        no sub-disk lies in both); single-peaked where |n × e_z| ≥ w, and
        where it is not, at most ρ_D w ≤ r w < Δ: the palm cannot block."""
        point = foot + along[:, None] * direction
        in_disk = radius - np.sqrt(foot_gap2 + along * along)
        both = np.minimum(in_disk, bodies.apothem - (point @ bodies.edge_normals.T).max(axis=1))
        return both * tilt + np.where(both > 0.0, (in_disk - both) * spared, 0.0)

    # Golden-section search on [−r, r]: any chord point gives a valid bound,
    # the search only makes it tight.
    found = golden_section(margin, np.full(len(centres), -radius),
                           np.full(len(centres), radius), CHORD_STEPS, maximum=True)
    best = np.maximum(np.maximum(found.f1, found.f2), 0.0)
    return np.where(ok, best, 0.0)


def disk_depth(links: DiskBodies, palm: DiskBodies | None, centres: FloatArray,
               normals: FloatArray, radius: float) -> FloatArray:
    """(M,) the larger of :func:`pierce_depth` into ``links`` and
    :func:`palm_depth` into ``palm`` (None: no palm) [m]."""
    if kernels.compiled(len(centres)):
        depth = kernels.kernel("disk", "depth")
        normals_e = np.zeros((0, 3)) if palm is None else _rows3(palm.edge_normals)
        apothem = 0.0 if palm is None else palm.apothem
        return depth(_rows3(links.starts), _rows3(links.ends),
                     links.finger_radius,
                     normals_e, apothem, _rows3(centres), _rows3(normals), float(radius),
                     CHORD_STEPS)
    out = pierce_depth(links, centres, normals, radius)
    if palm is not None:
        out = np.maximum(out, palm_depth(palm, centres, normals, radius))
    return out


def _rows3(array: FloatArray) -> FloatArray:
    """A C-contiguous float64 (M, 3) view or copy (what the kernels take)."""
    return np.ascontiguousarray(array, dtype=np.float64).reshape(-1, 3)


def penetration(bodies: DiskBodies, centres: FloatArray, normals: FloatArray,
                radius: float, turn: FloatArray | float = 0.0
                ) -> tuple[FloatArray, FloatArray]:
    """(M,) lower bound [m] on how deep the disk at each cell centre penetrates
    a hand body (≤ 0: maybe not at all; with ``turn`` (M,) [m], the pierce and
    palm depths add the motion their sub-disks are spared), and (M,) a lower
    bound on its clearance from the links and the palm's edges [m] (> 0 there)."""
    lower, upper = pair_bounds(bodies.starts, bodies.ends, centres, normals, radius,
                                bodies.finger_radius)
    depth = np.maximum(bodies.finger_radius - upper.min(axis=1),
                       pierce_depth(bodies, centres, normals, radius, turn))
    depth = np.maximum(depth, palm_depth(bodies, centres, normals, radius, turn))
    edge_lower, _ = pair_bounds(bodies.edge_starts, bodies.edge_ends, centres, normals,
                                 radius, 0.0)
    gap = np.minimum(lower.min(axis=1) - bodies.finger_radius, edge_lower.min(axis=1))
    return depth, gap


def provably_free(centres: FloatArray, normals: FloatArray, radius: float, gap: FloatArray
          ) -> BoolArray:
    """(M,) whether each disk is provably collision-free: ``gap`` bounds its
    clearance from the links and the palm's edges, and the rest of the palm is
    nearer than those only through a rim point off the edges (a closest pair of
    two interior points would make the planes parallel or the sets meet), no
    nearer than the rim's distance from the palm's plane when the rim lies on
    one side of it."""
    tilt = np.linalg.norm(normals[:, :2], axis=1)
    low, high = centres[:, 2] - radius * tilt, centres[:, 2] + radius * tilt
    return (gap > SAFETY) & ((low > SAFETY) | (high < -SAFETY))


#: Cell classes of :func:`classify_cells`.
BLOCKED, OPEN, FREE = np.int8(0), np.int8(1), np.int8(2)


def kernel_bodies(bodies: DiskBodies) -> tuple[FloatArray, FloatArray, float, FloatArray,
                                                float, FloatArray, FloatArray]:
    return (_rows3(bodies.starts), _rows3(bodies.ends), bodies.finger_radius,
            _rows3(bodies.edge_normals), bodies.apothem, _rows3(bodies.edge_starts),
            _rows3(bodies.edge_ends))


def classify_cells(bodies: DiskBodies, centres: FloatArray, normals: FloatArray, radius: float,
                   delta: FloatArray, turn: FloatArray | float = 0.0) -> np.ndarray:
    """(M,) int8 classes of the centre flood's cells (centre disks (M, 3) and
    (M, 3), Δ (M,) [m], of which ``turn`` (M,) [m] is the axis turn's part,
    default 0): FREE where :func:`provably_free`, else BLOCKED where the
    :func:`penetration` depth exceeds Δ + 10⁻⁹ m, else OPEN."""
    turn = np.broadcast_to(turn, (len(centres),))
    if kernels.compiled(len(centres)):
        classify = kernels.kernel("disk", "classify")
        starts, ends, fr, normals_e, apothem, edge_starts, edge_ends = kernel_bodies(bodies)
        return classify(starts, ends, fr, normals_e, apothem,
                        edge_starts, edge_ends, _rows3(centres), _rows3(normals),
                        float(radius), np.ascontiguousarray(delta, dtype=np.float64),
                        np.ascontiguousarray(turn, dtype=np.float64), STEPS, CHORD_STEPS, SAFETY)
    depth, gap = penetration(bodies, centres, normals, radius, turn)
    free = provably_free(centres, normals, radius, gap)
    return np.where(free, FREE, np.where(depth > delta + SAFETY, BLOCKED, OPEN)).astype(np.int8)


def any_free(bodies: DiskBodies, centres: FloatArray, normals: FloatArray, radius: float,
             group: int) -> BoolArray:
    """(M // group,) whether any of each ``group`` consecutive disks (centres,
    normals (M, 3)) is :func:`provably_free`."""
    if kernels.compiled(len(centres)):
        kernel = kernels.kernel("disk", "any_free")
        starts, ends, fr, _, _, edge_starts, edge_ends = kernel_bodies(bodies)
        return kernel(starts, ends, fr, edge_starts, edge_ends,
                      _rows3(centres), _rows3(normals), group, float(radius), STEPS, SAFETY)
    _, gap = penetration(bodies, centres, normals, radius)
    return np.asarray(provably_free(centres, normals, radius, gap).reshape(-1, group).any(axis=1))
