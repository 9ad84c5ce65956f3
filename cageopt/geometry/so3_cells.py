"""A sound, multi-resolution cover of SO(3) by cells: the cubed 3-sphere.

Rotations are unit quaternions q = [w, x, y, z] with q ≡ −q (SO(3) = S³/±1).

**Cells.** The tesseract [−1, 1]⁴ has eight facets {x : x_f = ±1}; q ↦ −q
takes facet +f onto −f, so the four facets x_f = +1 (f = w, x, y, z) cover
SO(3) once. Radial projection x ↦ x / |x| takes facet f's cube (its other
three coordinates u ∈ [−1, 1]³) onto the rotations whose quaternion has its
largest |component| at f (sign chosen so that it is positive). At level ℓ each
cube is split into 2^ℓ equal intervals per axis: 4 · 8^ℓ cells, each the radial
projection of an axis-aligned cube. Cell index = facet · 8^ℓ + the Morton code
of its three interval indices, so the children of cell k at level ℓ are cells
8k … 8k + 7 at level ℓ + 1: the eight halves of its cube, which tile it exactly
(the projection is one-to-one on each facet).

**Angular radius (proven).** Let c be a cell's centre (its cube's centre,
projected) and α the largest angle between c and the cube's eight corners v_k.
For α < π/2 the set K = {x : c · x ≥ |x| cos α} is a convex cone (a
second-order cone); it holds every v_k, hence their convex hull — the cube —
and every positive multiple of a cube point: the cell lies in the cap of S³ of
angle α about c. For q in that cap the rotation from c to q turns by
2 arccos |c · q| ≤ 2 arccos(c · q) ≤ 2α. So ``radius = 2α`` (plus 1e-12 rad
for rounding; angles are computed as atan2(|v − (c·v) c|, c · v), accurate near
0) bounds the rotation angle between a cell's centre and any rotation in it,
and a point at distance ρ from the rotation's fixed point then moves by at most
``2 ρ sin(radius / 2)`` (:func:`point_motion`). Level 0 has α = 60°.

**Neighbours.** Two cells are joined when they share a 2-dimensional face.
Inside a facet: cubes whose interval indices differ by one on one axis. Across
facets: the face u_j = +1 of facet f (where x_f = x_j = 1) is the face u_f = +1
of facet j, the other two coordinates unchanged; the face u_j = −1 (x_f = 1,
x_j = −1) is, after q ↦ −q, the face u_f = −1 of facet j with the other two
coordinates negated — the antipodal wrap. The grid is symmetric under
u ↦ −u, so these faces match cell for cell. Every cell has six faces, hence
six neighbours (three at level 0, where the four cells are pairwise joined,
each pair by two faces). A *generic* path — one that avoids the cells'
1-dimensional edges, which any path in an open set can be perturbed to — leaves
a cell only through the interior of a face, hence only to a neighbour.

**Measure.** A cell's share of SO(3) is ∫ (1 + |u|²)⁻² du over its cube
(the density of the radial projection from a hyperplane at distance 1 onto
S³), divided by π² (the four facets together cover half of S³, of volume
2π²); evaluated by Gauss–Legendre quadrature.

**Why this grid** rather than the Hopf-fibration grid of Yershova, Jain,
LaValle and Mitchell (2010), which is more uniform: every property the
prover relies on holds by construction — exact nesting and tiling, location
in O(1), face adjacency from integer indices, and the cap argument for
projected convex polytopes. The price is non-uniformity: a cube's corner cells
have 1/16 the measure of its centre cells, and smaller angular radii.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import numpy.typing as npt

from cageopt._validate import FloatArray, frozen_array
from cageopt.geometry.rotations import matrix_quaternions

IntArray = npt.NDArray[np.int64]

#: The finest level built (4 · 8⁶ ≈ 1.05 M cells).
MAX_LEVEL = 6
#: Added to every angular radius [rad]: rounding of the corner angles.
RADIUS_HAIR = 1e-12
#: The axes of each facet's cube, in order: facet f's cube has the other three.
_OTHERS = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])
#: The corners of the unit cube, as 0/1 offsets (Morton order of the children).
_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def point_motion(rho: float, radius: FloatArray | float) -> FloatArray:
    """The largest motion [m] of a point at distance ``rho`` [m] from the fixed
    point of a rotation by at most ``radius`` [rad]: the chord 2 ρ sin(radius / 2)."""
    return 2.0 * rho * np.sin(0.5 * np.minimum(np.asarray(radius, dtype=float), math.pi))


def quaternion_matrices(quaternions: FloatArray) -> FloatArray:
    """(M, 3, 3) rotation matrices of (M, 4) quaternions [w, x, y, z] (normalised
    here; Hamilton convention, ``R v`` rotates v as q v q*)."""
    q = np.atleast_2d(np.asarray(quaternions, dtype=float))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
    ], axis=1)


def rotation_angles(q: FloatArray, qs: FloatArray) -> FloatArray:
    """(n,) rotation angles [rad] between the unit quaternion ``q`` (4,) and each of
    (n, 4) unit quaternions ``qs`` (q ≡ −q), computed as 2 atan2(|p − (p·q) q|, |p·q|)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    dots = qs @ np.asarray(q, dtype=float)
    sideways = np.linalg.norm(qs - dots[:, None] * np.asarray(q, dtype=float)[None], axis=1)
    return 2.0 * np.arctan2(sideways, np.abs(dots))


def _morton(coords: IntArray, level: int) -> IntArray:
    """(n,) Morton codes of (n, 3) interval indices (the first axis is the high bit)."""
    code = np.zeros(len(coords), dtype=np.int64)
    for bit in range(level):
        for axis in range(3):
            code |= ((coords[:, axis] >> bit) & 1) << (3 * bit + 2 - axis)
    return code


def _demorton(codes: IntArray, level: int) -> IntArray:
    """(n, 3) interval indices of (n,) Morton codes (the inverse of :func:`_morton`)."""
    coords = np.zeros((len(codes), 3), dtype=np.int64)
    for bit in range(level):
        for axis in range(3):
            coords[:, axis] |= ((codes >> (3 * bit + 2 - axis)) & 1) << bit
    return coords


def _chart_points(facets: IntArray, u: FloatArray) -> FloatArray:
    """(n, 4) the points with coordinate 1 at ``facets`` (n,) and ``u`` (n, 3) on the
    facet's other axes (not normalised)."""
    points = np.ones((len(facets), 4))
    rows = np.arange(len(facets))[:, None]
    points[rows, _OTHERS[facets]] = u
    return points


def _angles_from(centres: FloatArray, points: FloatArray) -> FloatArray:
    """(n,) angles [rad] between unit ``centres`` (n, 4) and ``points`` (n, 4)."""
    along = np.einsum("ij,ij->i", centres, points)
    sideways = np.linalg.norm(points - along[:, None] * centres, axis=1)
    return np.arctan2(sideways, along)


@dataclass(frozen=True)
class So3Cells:
    """The cells of one level (module docstring).

    Attributes:
        level: subdivision level ℓ ≥ 0 (2^ℓ intervals per cube axis).
        centres: (n, 4) unit quaternions [w, x, y, z] of the cells' centres.
        radius: (n,) [rad] a proven bound on the rotation angle between a cell's
            centre and any rotation in the cell.
        edges: (E, 2) index pairs (i < j, each once) of cells sharing a
            2-dimensional face, the antipodal wrap included.
    """

    level: int
    centres: FloatArray
    radius: FloatArray
    edges: IntArray

    def __post_init__(self) -> None:
        object.__setattr__(self, "centres", frozen_array("centres", self.centres, (None, 4)))
        object.__setattr__(self, "radius",
                           frozen_array("radius", self.radius, (len(self.centres),)))
        edges = np.array(self.edges, dtype=np.int64).reshape(-1, 2)
        edges.setflags(write=False)
        object.__setattr__(self, "edges", edges)

    @property
    def count(self) -> int:
        """n = 4 · 8^level."""
        return len(self.centres)

    @property
    def intervals(self) -> int:
        """2^level, the intervals per cube axis."""
        return 1 << self.level

    def locate_all(self, quaternions: FloatArray) -> IntArray:
        """(M,) the index of a cell holding each of (M, 4) quaternions (any norm > 0,
        either sign); on a face shared by cells, one of them."""
        q = np.atleast_2d(np.asarray(quaternions, dtype=float))
        facets = np.argmax(np.abs(q), axis=1)
        rows = np.arange(len(q))
        u = q[rows[:, None], _OTHERS[facets]] / q[rows, facets][:, None]  # the sign cancels
        n = self.intervals
        coords = np.clip(np.floor((u + 1.0) * (0.5 * n)), 0, n - 1).astype(np.int64)
        return facets.astype(np.int64) * n ** 3 + _morton(coords, self.level)

    def locate(self, quaternion: FloatArray) -> int:
        """The index of a cell holding the rotation of ``quaternion`` (4,)."""
        return int(self.locate_all(np.asarray(quaternion, dtype=float)[None])[0])

    def children(self, k: int) -> IntArray:
        """(8,) the indices at level + 1 of the cells that tile cell ``k``."""
        if not 0 <= k < self.count:
            raise IndexError(f"cell {k} is not in level {self.level}")
        return np.arange(8 * k, 8 * k + 8, dtype=np.int64)

    def parent(self, k: int) -> int:
        """The index at level − 1 of the cell holding cell ``k`` (level ≥ 1)."""
        if self.level < 1:
            raise ValueError("level 0 has no parents")
        return k // 8

    def corners(self, k: int) -> FloatArray:
        """(8, 4) unit quaternions of the corners of cell ``k``'s cube, projected."""
        facets, low, high = _cubes(np.array([k]), self.level)
        u = low[0] + _CORNERS * (high[0] - low[0])
        points = _chart_points(np.repeat(facets, 8), u)
        return points / np.linalg.norm(points, axis=1, keepdims=True)

    def angle_to(self, quaternion: FloatArray) -> FloatArray:
        """(n,) rotation angles [rad] between ``quaternion`` (4,) and the cells' centres."""
        q = np.asarray(quaternion, dtype=float)
        return rotation_angles(q / np.linalg.norm(q), self.centres)

    def measure(self) -> FloatArray:
        """(n,) each cell's share of SO(3) (they sum to 1)."""
        return _measure(self.level)

    def neighbours(self) -> list[IntArray]:
        """Per cell, the indices of the cells joined to it by an edge."""
        both = np.concatenate([self.edges, self.edges[:, ::-1]])
        both = both[np.argsort(both[:, 0], kind="stable")]
        return np.split(both[:, 1], np.cumsum(np.bincount(both[:, 0], minlength=self.count))[:-1])


def _cubes(cells: IntArray, level: int) -> tuple[IntArray, FloatArray, FloatArray]:
    """Facets (n,) and the cubes' low and high corners (n, 3) in the facet's chart."""
    per_facet = 8 ** level
    facets = cells // per_facet
    coords = _demorton(cells % per_facet, level)
    width = 2.0 / (1 << level)
    low = np.asarray(-1.0 + coords * width, dtype=np.float64)
    return facets.astype(np.int64), low, low + width


def _face_neighbours(level: int) -> IntArray:
    """(n, 6) the cell across each face of each cell (−axis, +axis per cube axis)."""
    n = 1 << level
    count = 4 * 8 ** level
    cells = np.arange(count, dtype=np.int64)
    facets = cells // n ** 3
    coords = _demorton(cells % n ** 3, level)
    # Indices by absolute axis (the facet's own axis unused), for the wraps.
    absolute = np.zeros((count, 4), dtype=np.int64)
    absolute[np.arange(count)[:, None], _OTHERS[facets]] = coords
    out = np.empty((count, 6), dtype=np.int64)
    for p in range(3):
        axis = _OTHERS[facets, p]
        for side, step in enumerate((-1, 1)):
            moved = coords.copy()
            moved[:, p] += step
            inside = (moved[:, p] >= 0) & (moved[:, p] < n)
            target = facets * n ** 3 + _morton(np.clip(moved, 0, n - 1), level)
            # Across the face u_axis = ±1: facet `axis`, own facet's index at the same end.
            wrapped = absolute.copy()
            wrapped[np.arange(count), facets] = 0 if step < 0 else n - 1
            if step < 0:  # the antipodal wrap negates the two remaining coordinates
                rest = np.ones((count, 4), dtype=bool)
                rest[np.arange(count), facets] = False
                rest[np.arange(count), axis] = False
                wrapped = np.where(rest, n - 1 - wrapped, wrapped)
            chart = wrapped[np.arange(count)[:, None], _OTHERS[axis]]
            across = axis * n ** 3 + _morton(chart, level)
            out[:, 2 * p + side] = np.where(inside, target, across)
    return out


def _edges(level: int) -> IntArray:
    """(E, 2) unique pairs i < j of face neighbours."""
    across = _face_neighbours(level).ravel()
    first = np.repeat(np.arange(len(across) // 6, dtype=np.int64), 6)
    count = len(across) // 6
    keep = first < across  # each pair is seen from both of its cells
    keys = np.sort(first[keep] * count + across[keep])
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]  # level 0: two faces a pair
    return np.stack([keys // count, keys % count], axis=1)


@lru_cache(maxsize=MAX_LEVEL + 1)
def _measure(level: int) -> FloatArray:
    """(n,) the cells' shares of SO(3), by Gauss–Legendre quadrature per cube."""
    n = 1 << level
    order = max(6, 40 >> level)  # relative error below 1e-13 at every level
    nodes, weights = np.polynomial.legendre.leggauss(order)
    width = 2.0 / n
    x = (-1.0 + width * (np.arange(n)[:, None] + 0.5 * (nodes[None] + 1.0))).ravel()
    w = np.tile(0.5 * width * weights, n)
    per_cube = np.empty((n, n, n))
    for i in range(n):  # one slab of the first axis at a time (memory)
        xi = x[i * order:(i + 1) * order]
        density = (1.0 + xi[:, None, None] ** 2 + x[None, :, None] ** 2
                   + x[None, None, :] ** 2) ** -2.0
        weighted = np.einsum("a,abc,b,c->bc", w[i * order:(i + 1) * order], density, w, w)
        per_cube[i] = weighted.reshape(n, order, n, order).sum(axis=(1, 3))
    coords = _demorton(np.arange(n ** 3, dtype=np.int64), level)
    share = per_cube[coords[:, 0], coords[:, 1], coords[:, 2]] / math.pi ** 2
    out = np.tile(share, 4)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=MAX_LEVEL + 1)
def so3_cells(level: int) -> So3Cells:
    """The cells at ``level`` (0 ≤ level ≤ :data:`MAX_LEVEL`; 4 · 8^level cells)."""
    if not isinstance(level, int) or not 0 <= level <= MAX_LEVEL:
        raise ValueError(f"level must be an integer in [0, {MAX_LEVEL}], got {level!r}")
    cells = np.arange(4 * 8 ** level, dtype=np.int64)
    facets, low, high = _cubes(cells, level)
    centres = _chart_points(facets, 0.5 * (low + high))
    centres /= np.linalg.norm(centres, axis=1, keepdims=True)
    # The four facets' charts are alike (the same cubes, coordinates permuted): the
    # radii of facet 0's cells serve all four.
    first = slice(0, 8 ** level)
    alpha = np.zeros(8 ** level)
    for corner in _CORNERS:
        point = _chart_points(facets[first], low[first] + corner * (high - low)[first])
        np.maximum(alpha, _angles_from(centres[first], point), out=alpha)
    return So3Cells(level, centres, np.tile(2.0 * alpha + RADIUS_HAIR, 4), _edges(level))


def level_for(angle: float) -> int:
    """The coarsest level whose angular radii are all at most ``angle`` [rad]
    (:data:`MAX_LEVEL` when none is)."""
    level = 0
    while level < MAX_LEVEL and float(so3_cells(level).radius.max()) > angle:
        level += 1
    return level


@dataclass(frozen=True)
class So3Orientations:
    """The cells of one level as the cell engine's orientation cells
    (:class:`cageopt.geometry.orientations.OrientationCells`): an object
    without symmetry, whose orientation is a whole rotation.

    A cell's radius bounds the rotation angle from its centre to any rotation
    in it, so an object point at distance ρ from the reference moves by at
    most 2 ρ sin(radius/2) ≤ ρ · radius (the engine's Δ uses the arc). The
    neighbours are the six face neighbours (the antipodal wrap included); a
    generic path of rotations passes only between them. Refinement halves
    every cube axis (children 8k … 8k + 7); at :data:`MAX_LEVEL` the cells stop
    refining and :meth:`finer` returns the same level.
    """

    cells: So3Cells

    @property
    def level(self) -> int:
        return self.cells.level

    @property
    def count(self) -> int:
        return self.cells.count

    @property
    def oriented(self) -> bool:
        return True

    @property
    def radius(self) -> FloatArray:
        return self.cells.radius

    @cached_property
    def rotations(self) -> FloatArray:
        """(n, 3, 3) the centres' rotation matrices."""
        out = quaternion_matrices(self.cells.centres)
        out.setflags(write=False)
        return out

    @cached_property
    def neighbours(self) -> IntArray:
        """(n, 6) the cell across each face (level 0: each pair twice)."""
        out = _face_neighbours(self.level)
        out.setflags(write=False)
        return out

    def locate(self, rotation: FloatArray) -> int:
        return self.cells.locate(matrix_quaternions(rotation)[0])

    def coarsen(self, cells: np.ndarray, level: int) -> np.ndarray:
        return cells >> (3 * (self.level - level))

    def finer(self) -> So3Orientations:
        return self if self.level >= MAX_LEVEL else so3_orientations(self.level + 1)

    def angle_to(self, rotation: FloatArray) -> FloatArray:
        """(n,) rotation angles [rad] from each centre to ``rotation`` (3, 3)."""
        return self.cells.angle_to(matrix_quaternions(rotation)[0])

    def measure(self) -> FloatArray:
        """(n,) each cell's share of SO(3)."""
        return self.cells.measure()


@lru_cache(maxsize=MAX_LEVEL + 1)
def so3_orientations(level: int) -> So3Orientations:
    """The engine's orientation cells of SO(3) at ``level``."""
    return So3Orientations(so3_cells(level))


def orientations_for(angle: float) -> So3Orientations:
    """The coarsest level whose angular radii are all at most ``angle`` [rad]
    (the finest level when none is), as the engine's orientation cells."""
    return so3_orientations(level_for(angle))


__all__ = ["MAX_LEVEL", "RADIUS_HAIR", "So3Cells", "So3Orientations", "level_for",
           "orientations_for", "point_motion", "quaternion_matrices", "rotation_angles",
           "so3_cells", "so3_orientations"]
