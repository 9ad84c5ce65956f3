"""Orientation cells: a cover of an object's orientations by cells of known
angular radius, with a neighbour graph and children for refinement.

:class:`OrientationCells` is what the prover's cell engine uses. A cell has a
*centre rotation* R_c (3 × 3) and an *angular radius* α: every orientation
of the cell is reached from R_c by a rotation of at most α, which moves an
object point at distance ρ from the centre by at most 2 ρ sin(α/2) ≤ ρ α
(:func:`cap_motion`). Two implementations:

* :class:`AxisCells` — disks and tori are symmetric about their axis, and
  flipping the axis maps them onto themselves, so their orientation is an
  axis *line*: a point of the projective plane RP², represented by the closed
  upper hemisphere with antipodal points of the equator identified. Cells:
  the four upper faces of the octahedron (vertices ±e_x, ±e_y, e_z),
  projected to the sphere, each split four-way per level at its edges'
  normalised midpoints (great-circle arcs are split on themselves, so the
  four children tile the parent's geodesic triangle exactly). A cell's cap
  radius is its largest centre-to-vertex angle: a cap of radius < π/2 is
  geodesically convex and holds the three vertices, hence the whole triangle.
  Neighbours share an edge; an edge on the equator is shared with the cell
  holding its antipodal copy (the wrap of RP²). A path of axis lines that
  avoids cell vertices only ever passes from a cell to such an edge
  neighbour. Children of cell k at level ℓ are cells 4k … 4k + 3 at ℓ + 1.
  The centre rotation of a cell turns e_z onto its centre axis.
* :func:`single_orientation` — a sphere has no orientation: one cell of
  radius 0 and no neighbours.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Protocol

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.rotations import frames
from cageopt.geometry.tolerances import DEGENERATE


class OrientationCells(Protocol):
    """The orientation cells of one level, as the cell engine uses them."""

    @property
    def level(self) -> int:
        """Subdivision level (−1: the one cell of an object without orientation)."""

    @property
    def count(self) -> int:
        """Number of cells."""

    @property
    def oriented(self) -> bool:
        """False for the single cell of an object without orientation."""

    @property
    def radius(self) -> FloatArray:
        """(n,) angular radii [rad]."""

    @property
    def rotations(self) -> FloatArray:
        """(n, 3, 3) centre rotations."""

    @property
    def neighbours(self) -> np.ndarray:
        """(n, w) indices of each cell's neighbours (rows padded by repeating one)."""

    def locate(self, rotation: FloatArray) -> int:
        """The index of a cell holding the orientation ``rotation`` (3, 3)."""

    def coarsen(self, cells: np.ndarray, level: int) -> np.ndarray:
        """The cells of the coarser ``level`` that hold the (M,) ``cells``."""

    def finer(self) -> OrientationCells:
        """The next level (every cell split)."""

    def angle_to(self, rotation: FloatArray) -> FloatArray:
        """(n,) the angles [rad] from each centre to the orientation ``rotation``."""

    def measure(self) -> FloatArray:
        """(n,) each cell's size (solid angle [sr] for axis lines)."""


def cap_motion(rho: float, radius: FloatArray) -> FloatArray:
    """The largest motion [m] of an object point at most ``rho`` [m] from the centre
    when its orientation turns by at most ``radius`` [rad]: the chord
    2 ρ sin(α/2) ≤ ρ α; the arc is used (simpler, and an upper bound)."""
    return rho * np.asarray(radius, dtype=float)


def octahedron_faces() -> FloatArray:
    """(4, 3, 3) the octahedron's four upper faces (e_z first, then the equator's
    vertices counter-clockwise seen from outside): every axis line has a unit
    representative in one of them."""
    ring = np.array([[1.0, 0, 0], [0, 1.0, 0], [-1.0, 0, 0], [0, -1.0, 0]])
    top = np.array([0.0, 0.0, 1.0])
    return np.stack([np.stack([top, ring[k], ring[(k + 1) % 4]]) for k in range(4)])


def split_triangles(triangles: FloatArray) -> FloatArray:
    """(4M, 3, 3) the children of (M, 3, 3) geodesic triangles, by their
    normalised edge midpoints, keeping each parent's orientation; children of
    triangle k are 4k … 4k + 3."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, bc, ca = (v / np.linalg.norm(v, axis=1, keepdims=True) for v in (a + b, b + c, c + a))
    children = np.stack([np.stack(t, axis=1) for t in
                         ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))], axis=1)
    return children.reshape(-1, 3, 3)


def triangle_caps(triangles: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(M, 3) unit centres of (M, 3, 3) geodesic triangles and (M,) the smallest
    cosine between a centre and its vertices (the cap radius is its arccos)."""
    centres = triangles.sum(axis=1)
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    return centres, np.einsum("ijk,ik->ij", triangles, centres).min(axis=1)


@dataclass(frozen=True)
class AxisCells:
    """The axis-line cells of one level (module docstring).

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

    @property
    def oriented(self) -> bool:
        return self.level >= 0

    @cached_property
    def rotations(self) -> FloatArray:
        """(n, 3, 3) rotations whose third columns are the centre axes, exactly."""
        out = frames(self.centres)
        out.setflags(write=False)
        return out

    @cached_property
    def neighbours(self) -> np.ndarray:
        table: list[list[int]] = [[] for _ in range(self.count)]
        for i, j in self.edges:
            table[int(i)].append(int(j))
            table[int(j)].append(int(i))
        width = max((len(t) for t in table), default=0)
        out = np.array([t + [t[0]] * (width - len(t)) for t in table]
                       if width else np.zeros((self.count, 0)), dtype=np.int64)
        out.setflags(write=False)
        return out

    def locate(self, rotation: FloatArray) -> int:
        """The index of a cell holding the axis line of ``rotation``'s third column."""
        if self.level < 0:
            return 0
        axis = np.asarray(rotation, dtype=float)[:, 2]
        axis = axis / np.linalg.norm(axis)
        if axis[2] < 0.0:
            axis = -axis
        v = self.vertices
        # Inside a geodesic triangle (A, B, C), counter-clockwise seen from outside:
        # det(A, B, x), det(B, C, x), det(C, A, x) are all ≥ 0.
        dets = np.stack([np.cross(v[:, i], v[:, (i + 1) % 3]) @ axis for i in range(3)], axis=1)
        worst = dets.min(axis=1)
        return int(np.argmax(worst))  # inside ⇔ worst ≥ 0; the best cell on edges/rounding

    def coarsen(self, cells: np.ndarray, level: int) -> np.ndarray:
        if self.level < 0:
            return cells
        return cells >> (2 * (self.level - level))

    def finer(self) -> AxisCells:
        return self if self.level < 0 else axis_cells(self.level + 1)

    def angle_to(self, rotation: FloatArray) -> FloatArray:
        """(n,) angles [rad] between the line of ``rotation``'s third column and the
        cells' centre lines."""
        axis = np.asarray(rotation, dtype=float)[:, 2]
        axis = axis / np.linalg.norm(axis)
        return np.arccos(np.clip(np.abs(self.centres @ axis), 0.0, 1.0))

    def measure(self) -> FloatArray:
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
    equator = (np.abs(flat[:, 2]) <= DEGENERATE).reshape(n, 3)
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
    """The axis-line cells at ``level`` ≥ 0 (4 · 4^level cells)."""
    if level < 0:
        raise ValueError("level must be >= 0")
    tri = octahedron_faces() if level == 0 else split_triangles(axis_cells(level - 1).vertices)
    centres, cosines = triangle_caps(tri)
    radius = np.arccos(np.clip(cosines, -1.0, 1.0))
    # Rounding: grow the cap by a hair so it surely holds the triangle.
    return AxisCells(level, centres, tri, radius + DEGENERATE, _edges_of(tri))


def level_for(angle: float) -> int:
    """The coarsest level whose cap radii are all at most ``angle`` [rad]."""
    level = 0
    while float(axis_cells(level).radius.max()) > angle and level < 12:
        level += 1
    return level


__all__ = ["AxisCells", "OrientationCells", "axis_cells", "cap_motion", "level_for",
           "octahedron_faces", "single_orientation", "split_triangles", "triangle_caps"]
