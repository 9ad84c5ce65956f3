"""Orientation cells of the configuration-space prover (:mod:`.cspace`).

Disks and tori are symmetric about their axis, and flipping the axis maps
them onto themselves, so their orientation is an axis *line*: a point of the
projective plane RP², represented by the closed upper hemisphere with
antipodal points of the equator identified.

Cells: the four upper faces of the octahedron (vertices ±e_x, ±e_y, e_z),
projected to the sphere, each split four-way per level at its edges'
normalised midpoints (great-circle arcs are split on themselves, so the four
children tile the parent's geodesic triangle exactly). A cell's *cap radius*
is its largest centre-to-vertex angle: a cap of radius < π/2 is geodesically
convex and holds the three vertices, hence the whole triangle.

Neighbours: two cells sharing an edge; an edge on the equator is shared with
the cell holding its antipodal copy (the wrap of RP²). A path of axis lines
that avoids cell vertices (a generic path, see :mod:`.cspace`) only ever
passes from a cell to such an edge neighbour. Children of cell k at level
ℓ are cells 4k … 4k + 3 at level ℓ + 1.

A sphere has no orientation: one cell of cap radius 0 and no neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cageopt._validate import FloatArray

_EQUATOR = 1e-12


@dataclass(frozen=True)
class AxisCells:
    """The orientation cells of one level.

    Attributes:
        level: subdivision level (0: the four octahedron faces; −1: the single
            cell of an object without orientation).
        centres: (n, 3) unit axis directions at the cells' centres.
        vertices: (n, 3, 3) the triangles' unit vertices.
        radius: (n,) cap radii [rad].
        edges: (E, 2) index pairs of neighbouring cells (each pair once).
    """

    level: int
    centres: FloatArray
    vertices: FloatArray
    radius: FloatArray
    edges: np.ndarray

    def __post_init__(self) -> None:
        for name in ("centres", "vertices", "radius", "edges"):
            value = np.array(getattr(self, name))
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def count(self) -> int:
        return len(self.centres)

    def locate(self, axis: FloatArray) -> int:
        """The index of a cell holding the axis line of ``axis`` (3,)."""
        axis = np.asarray(axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        if self.level < 0:
            return 0
        if axis[2] < 0.0:
            axis = -axis
        v = self.vertices
        # Inside a geodesic triangle (A, B, C), counter-clockwise seen from outside:
        # det(A, B, x), det(B, C, x), det(C, A, x) are all ≥ 0.
        dets = np.stack([np.cross(v[:, i], v[:, (i + 1) % 3]) @ axis for i in range(3)], axis=1)
        worst = dets.min(axis=1)
        return int(np.argmax(worst))  # inside ⇔ worst ≥ 0; the best cell on edges/rounding

    def angle_to(self, axis: FloatArray) -> FloatArray:
        """(n,) angles [rad] between the line of ``axis`` (3,) and the cells' centre lines."""
        axis = np.asarray(axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        return np.arccos(np.clip(np.abs(self.centres @ axis), 0.0, 1.0))

    def solid_angle(self) -> FloatArray:
        """(n,) solid angles [sr] of the geodesic triangles (Van Oosterom–Strackee)."""
        a, b, c = self.vertices[:, 0], self.vertices[:, 1], self.vertices[:, 2]
        triple = np.abs(np.einsum("ij,ij->i", a, np.cross(b, c)))
        denominator = (1.0 + np.einsum("ij,ij->i", a, b) + np.einsum("ij,ij->i", b, c)
                       + np.einsum("ij,ij->i", c, a))
        return 2.0 * np.arctan2(triple, denominator)


def single_orientation() -> AxisCells:
    """The one cell of an object without orientation (a sphere)."""
    e = np.array([[0.0, 0.0, 1.0]])
    return AxisCells(-1, e, np.repeat(e[:, None, :], 3, axis=1), np.zeros(1),
                     np.zeros((0, 2), dtype=np.int64))


def _edges_of(vertices: FloatArray) -> np.ndarray:
    """(E, 2) pairs of triangles sharing an edge, the equator wrapped antipodally."""
    n = len(vertices)
    flat = vertices.reshape(-1, 3)
    both = np.concatenate([flat, -flat])
    _, ids = np.unique(np.round(both * 1e9).astype(np.int64), axis=0, return_inverse=True)
    raw, opposite = ids[:len(flat)].reshape(n, 3), ids[len(flat):].reshape(n, 3)
    equator = (np.abs(flat[:, 2]) <= _EQUATOR).reshape(n, 3)
    pairs = []
    for i in range(3):
        j = (i + 1) % 3
        lo, hi = np.minimum(raw[:, i], raw[:, j]), np.maximum(raw[:, i], raw[:, j])
        # An edge on the equator is one with its antipodal copy: key it by the
        # smaller of the two (sorted) id pairs.
        olo = np.minimum(opposite[:, i], opposite[:, j])
        ohi = np.maximum(opposite[:, i], opposite[:, j])
        swap = equator[:, i] & equator[:, j] & ((olo < lo) | ((olo == lo) & (ohi < hi)))
        pairs.append(np.stack([np.where(swap, olo, lo), np.where(swap, ohi, hi),
                               np.arange(n)], axis=1))
    table = np.concatenate(pairs)
    order = np.lexsort((table[:, 2], table[:, 1], table[:, 0]))
    table = table[order]
    same = np.all(table[1:, :2] == table[:-1, :2], axis=1)
    edges = np.stack([table[:-1, 2][same], table[1:, 2][same]], axis=1)
    if len(edges) * 2 != len(table):  # every edge of the closed surface RP² is shared once
        raise AssertionError("orientation mesh is not closed")
    return edges.astype(np.int64)


@lru_cache(maxsize=16)
def axis_cells(level: int) -> AxisCells:
    """The orientation cells at ``level`` ≥ 0 (4 · 4^level cells)."""
    if level < 0:
        raise ValueError("level must be >= 0")
    if level == 0:
        ring = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
        top = np.array([0.0, 0.0, 1.0])
        tri = np.stack([np.stack([top, ring[k], ring[(k + 1) % 4]]) for k in range(4)])
    else:
        parent = axis_cells(level - 1).vertices
        a, b, c = parent[:, 0], parent[:, 1], parent[:, 2]

        def mid(p: FloatArray, q: FloatArray) -> FloatArray:
            m = p + q
            return m / np.linalg.norm(m, axis=1, keepdims=True)

        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        # Children keep the parent's orientation (counter-clockwise from outside).
        tri = np.stack([np.stack([a, ab, ca], axis=1), np.stack([ab, b, bc], axis=1),
                        np.stack([ca, bc, c], axis=1), np.stack([ab, bc, ca], axis=1)],
                       axis=1).reshape(-1, 3, 3)
    centres = tri.sum(axis=1)
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    radius = np.arccos(np.clip(np.einsum("ijk,ik->ij", tri, centres), -1.0, 1.0)).max(axis=1)
    # Rounding: grow the cap by a hair so it surely holds the triangle.
    return AxisCells(level, centres, tri, radius + 1e-12, _edges_of(tri))


def level_for(angle: float) -> int:
    """The coarsest level whose cap radii are all at most ``angle`` [rad]."""
    level = 0
    while float(axis_cells(level).radius.max()) > angle and level < 12:
        level += 1
    return level


def rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """(4,) the unit quaternion [w, x, y, z] of the smallest rotation taking unit
    vector ``a`` to unit vector ``b`` (3,) each (a ≠ −b)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cross = np.cross(a, b)
    q = np.array([1.0 + float(a @ b), *cross])
    norm = float(np.linalg.norm(q))
    if norm < 1e-12:  # opposite: any perpendicular axis, half a turn
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        perp = np.cross(a, helper)
        return np.array([0.0, *(perp / np.linalg.norm(perp))])
    return q / norm


def quaternion_multiply(p: FloatArray, q: FloatArray) -> FloatArray:
    """Hamilton product p q of quaternions [w, x, y, z]."""
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def cap_motion(rho: float, radius: FloatArray) -> FloatArray:
    """The largest motion [m] of an object point at most ``rho`` [m] from the centre
    when its axis tilts by at most ``radius`` [rad] (smallest rotation): the chord
    2 ρ sin(α/2) ≤ ρ α; the arc is used (simpler, and an upper bound)."""
    return rho * np.asarray(radius, dtype=float)


__all__ = ["AxisCells", "axis_cells", "cap_motion", "level_for", "quaternion_multiply",
           "rotation_between", "single_orientation"]
