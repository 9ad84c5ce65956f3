"""Blocked cubes of the disk's centre flood (:mod:`.centre_flood` has the
argument): a cube of disk centres is blocked when every disk centred in it
collides, whatever its axis, shown by cells (the cube × an axis triangle)
whose centre disk penetrates a body deeper than the cell's Δ."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cageopt import kernels
from cageopt._validate import FloatArray
from cageopt.geometry.grids import NEIGHBOURS, OCTANTS, PalmWall
from cageopt.geometry.orientations import octahedron_faces, split_triangles
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.geometry.tolerances import DEGENERATE, SAFETY
from cageopt.hand import Hand
from cageopt.proofs.budget import clock
from cageopt.proofs.disk_depth import (
    CHORD_STEPS,
    FREE,
    OPEN,
    STEPS,
    BoolArray,
    DiskBodies,
    any_free,
    classify_cells,
    kernel_bodies,
)
from cageopt.proofs.flood import OutOfCells, OutOfTime

IntArray = NDArray[np.int64]

#: Most cells one cube may take before it is called passable.
PER_CUBE = 2000
#: A cell splits its cube (into 8, halving ρ) rather than its axis triangle
#: (into 4, about halving the turn) when ρ ≥ CUBE_SPLIT × turn: the split that
#: takes more off Δ = ρ + turn per doubling of the cells, ρ/2 over 3
#: doublings against turn/2 over 2. Measured on 27 disk proofs: factors
#: 1.25–2 take within 1 % of each other's cells; a factor 1 takes 6 % more
#: (29 % more on the paper's θ̄).
CUBE_SPLIT = 1.5
_SQRT3 = math.sqrt(3.0)
#: (9, 3) probe points of a cube, in units of a quarter side: centre and octant centres.
_PROBE_POINTS = np.vstack([np.zeros((1, 3)), OCTANTS])
#: Probe disks of a cube: its probe points times the 13 :func:`probe_axes`.
PROBES = len(_PROBE_POINTS) * 13
#: The root axis cells: the octahedron's upper faces, with each triangle's
#: vertices listed from the equator (the order decides which sub-cells are
#: tried first, hence the cells a proof spends).
_ROOTS = np.roll(octahedron_faces(), -1, axis=1)


class CellBudget:
    """The cells a flood may still classify, and its deadline (a
    :func:`~.budget.clock` reading [s], or None); :meth:`spend` raises
    :class:`~.flood.OutOfCells` once the cells are exhausted,
    :class:`~.flood.OutOfTime` once the deadline has passed."""

    def __init__(self, cells: int, deadline: float | None = None) -> None:
        self.total = self.left = cells
        self.deadline = math.inf if deadline is None else deadline

    def spend(self, cells: int, check: bool = True) -> None:
        self.left -= cells
        if check and self.left < 0:
            raise OutOfCells
        if check and clock() > self.deadline:
            raise OutOfTime

    @property
    def spent(self) -> int:
        return self.total - max(self.left, 0)


def probe_axes(start_axis: FloatArray) -> FloatArray:
    """(13, 3) axes tried first in every cube: the start's, and tilted from it
    by 15° and 30° at six azimuths each."""
    u, v = perpendicular_basis(start_axis)
    axes = [start_axis]
    for tilt in (math.radians(15.0), math.radians(30.0)):
        for azimuth in np.arange(6) * math.pi / 3.0:
            axes.append(math.cos(tilt) * start_axis
                        + math.sin(tilt) * (math.cos(azimuth) * u + math.sin(azimuth) * v))
    return np.array(axes)


def _axis_geometry(axes: FloatArray, radius: float) -> tuple[FloatArray, FloatArray]:
    """Centre axes (M, 3) of (M, 3, 3) axis triangles and the largest motion of
    a disk point when its axis turns within them, 2 r sin(α/2) (M,) [m]
    (each sum of three terms taken in order, as the kernel takes it)."""
    total = axes[:, 0] + axes[:, 1] + axes[:, 2]
    normals = total / np.sqrt(np.sum(total * total, axis=1))[:, None]
    cosines = np.sum(axes * normals[:, None, :], axis=2).min(axis=1)
    cosines = np.clip(cosines, -1.0, 1.0)
    return normals, radius * np.sqrt(np.maximum(2.0 - 2.0 * cosines, 0.0))


def _probed(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
            start_axis: FloatArray) -> BoolArray:
    """(C,) whether a probe pose of each cube is provably free: a cheap search
    for a free pose first, since most cubes the flood reaches hold one."""
    points = (centres[:, None] + (0.25 * side) * _PROBE_POINTS[None]).reshape(-1, 3)
    axes = probe_axes(start_axis)
    where = np.repeat(points, len(axes), axis=0)
    normals = np.tile(axes, (len(points), 1))
    return any_free(bodies, where, normals, radius, len(_PROBE_POINTS) * len(axes))


#: A generation of cells: cube ids (ascending), centres (M, 3), half
#: diagonals (M,), axis triangles (M, 3, 3).
_Cells = tuple[np.ndarray, FloatArray, FloatArray, FloatArray]


def _take(cells: _Cells, keep: np.ndarray) -> _Cells:
    ids, where, rho, axes = cells
    return ids[keep], where[keep], rho[keep], axes[keep]


def _children(cells: _Cells, turn: FloatArray, split: np.ndarray) -> _Cells:
    """The children of the cells ``split`` (ascending indices), each cell's
    together and in the parent's order: the cube into 8 where its half
    diagonal ρ is at least :data:`CUBE_SPLIT` times the axis turn, else the
    axis triangle into 4."""
    ids, where, rho, axes = cells
    by_cube = rho[split] >= CUBE_SPLIT * turn[split]
    sizes = np.where(by_cube, 8, 4)
    parent = np.repeat(split, sizes)
    child = np.arange(len(parent)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    of_cube = np.repeat(by_cube, sizes)
    new_where, new_rho, new_axes = where[parent], rho[parent], axes[parent]
    moved = parent[of_cube]
    new_where[of_cube] = where[moved] + (rho[moved] / (2.0 * _SQRT3))[:, None] * OCTANTS[
        child[of_cube]]
    new_rho[of_cube] = 0.5 * rho[moved]
    new_axes[~of_cube] = split_triangles(axes[split[~by_cube]])
    return ids[parent], new_where, new_rho, new_axes


def cube_search(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
                start_axis: FloatArray, finest: float, per_cube: int = PER_CUBE
                ) -> tuple[BoolArray, IntArray, BoolArray]:
    """(C,) whether each cube (centres (C, 3), ``side`` [m]) is blocked, (C,)
    the cells it took, and (C,) whether it was called passable for want of
    cells (``per_cube``, default :data:`PER_CUBE`); each cube on its own, so
    that the compiled :func:`cageopt.kernels.cubes.blocked_cubes` (one cube at
    a time) gives the same of all three:

    1. the :data:`PROBES` probe disks (:func:`probe_axes` at the cube's centre
       and octant centres): one provably free makes the cube passable;
    2. generations of cells, from the root axis triangles: the cells of a
       generation are classified in order until one decides the cube
       passable (its centre disk provably free, or open at Δ ≤ ``finest``
       [m]); the open cells' children (:func:`_children`) make the next
       generation. The cube is blocked when a generation is empty, passable
       when a generation would take it past ``per_cube`` cells.
    """
    count = len(centres)
    spent = np.full(count, PROBES, dtype=np.int64)
    passable = _probed(bodies, centres, side, radius, start_axis)
    blocked, capped = np.zeros(count, dtype=bool), np.zeros(count, dtype=bool)
    ids = np.repeat(np.flatnonzero(~passable), len(_ROOTS))
    cells: _Cells = (ids, centres[ids], np.full(len(ids), 0.5 * side * _SQRT3),
                     np.tile(_ROOTS, (len(ids) // len(_ROOTS), 1, 1)))
    while len(cells[0]):
        size = np.bincount(cells[0], minlength=count)
        over = ~passable & (spent - PROBES + size > per_cube)
        capped |= over
        passable |= over
        cells = _take(cells, ~passable[cells[0]])
        ids, where, rho, axes = cells
        normals, turn = _axis_geometry(axes, radius)
        delta = rho + turn
        classes = classify_cells(bodies, where, normals, radius, delta, turn)
        deciding = (classes == FREE) | ((classes == OPEN) & (delta <= finest))
        # A cube counts its cells up to its first deciding one.
        taken = np.bincount(ids, minlength=count)
        order = np.arange(len(ids)) - np.searchsorted(ids, ids)
        np.minimum.at(taken, ids[deciding], order[deciding] + 1)
        spent += taken
        passable[ids[deciding]] = True
        cells = _children(cells, turn, np.flatnonzero((classes == OPEN) & ~passable[ids]))
        # A cube whose generation had cells and left no children: all blocked.
        ended = np.bincount(cells[0], minlength=count) == 0
        blocked |= ended & (taken > 0) & ~passable
    return blocked, spent, capped


#: Cubes searched per call (the budget and the deadline are checked between calls).
CHUNK = 16


@dataclass(frozen=True)
class CubeClasses:
    """:func:`search_cubes`' answer for C cubes: ``blocked`` (C,) every disk
    centred in the cube collides; ``capped`` (C,) the cube was called passable
    because its search needed more than its cells (a search with more cells
    may still show it blocked); the others hold a free or a smallest-Δ open
    cell: passable at any number of cells."""

    blocked: BoolArray
    capped: BoolArray


def search_cubes(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
                 start_axis: FloatArray, finest: float, budget: CellBudget,
                 per_cube: int = PER_CUBE) -> CubeClasses:
    """Whether each cube (centres (C, 3), ``side`` [m]) is blocked: every disk
    centred in it collides, whatever its axis (:mod:`.centre_flood`). A cube is
    passable as soon as a cell's centre disk is provably free, a cell stays
    open at Δ ≤ ``finest`` [m], or it needs more than ``per_cube`` cells
    (default :data:`PER_CUBE`; calling a cube passable is always sound: the
    flood only grows). The search is :func:`cube_search`, compiled when
    :func:`cageopt.kernels.compiled` says so (both give the same cubes and cells)."""
    blocked, capped = np.zeros(len(centres), dtype=bool), np.zeros(len(centres), dtype=bool)
    for first in range(0, len(centres), CHUNK):
        chunk = np.ascontiguousarray(centres[first:first + CHUNK], dtype=np.float64)
        search = _compiled if kernels.compiled(0) else cube_search
        # (cube_search's classify_cells and any_free count their cells towards the kernels' switch)
        found, spent, over = search(bodies, chunk, side, radius, start_axis, finest, per_cube)
        budget.spend(int(spent.sum()))
        blocked[first:first + CHUNK], capped[first:first + CHUNK] = found, over
    return CubeClasses(blocked, capped)


def _compiled(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
              start_axis: FloatArray, finest: float, per_cube: int = PER_CUBE
              ) -> tuple[BoolArray, IntArray, BoolArray]:
    kernel = kernels.kernel("cubes", "blocked_cubes")
    return kernel(*kernel_bodies(bodies), centres, float(side), float(radius),
                  (0.25 * side) * _PROBE_POINTS, probe_axes(start_axis), _ROOTS, OCTANTS,
                  float(finest), per_cube, CUBE_SPLIT, STEPS, CHORD_STEPS, SAFETY)


class CubeSearches:
    """Which cubes are blocked, for a flood of :attr:`per_cube` cells a cube
    (:mod:`.centre_flood`, "Rungs"): one search per orbit of the hand's
    symmetries, kept across rungs; a cube's search that ran out of fewer
    cells runs again with these.
    ``search(orbits, per_cube, budget)``: the :class:`CubeClasses` of
    canonical cubes by their (C,) keys;
    ``orbit``: grid indices (C, 3) → (C,) their canonical cubes' keys."""

    def __init__(self, search: Any, orbit: Any, budget: CellBudget) -> None:
        self.search, self.orbit, self.budget = search, orbit, budget
        self.per_cube = PER_CUBE
        #: Cubes that ran out of cells count as blocked (the rungs' exit test).
        self.walls = False
        self.blocked: dict[int, bool] = {}  # canonical key → blocked
        self.capped: dict[int, int] = {}  # canonical key → the cells it ran out of

    def __call__(self, index: IntArray) -> BoolArray:
        """(C,) whether each cube (grid indices (C, 3)) is blocked (or, with
        :attr:`walls`, ran out of cells)."""
        orbits = self.orbit(index)
        stale = np.unique(orbits[[self.capped.get(o, self.per_cube) < self.per_cube
                                  or o not in self.blocked for o in orbits.tolist()]])
        if stale.size:
            found = self.search(stale, self.per_cube, self.budget)
            for orbit, blocked, capped in zip(stale.tolist(), found.blocked, found.capped,
                                              strict=True):
                self.blocked[orbit] = bool(blocked)
                if capped:
                    self.capped[orbit] = self.per_cube
                else:
                    self.capped.pop(orbit, None)
        return np.array([self.blocked[o] or (self.walls and o in self.capped)
                         for o in orbits.tolist()], dtype=bool)

    def ran_out(self, index: IntArray) -> bool:
        """Whether a cube of ``index`` (C, 3) ran out of its cells (those of
        this rung or, when it was not searched again, of an earlier one)."""
        return any(o in self.capped for o in self.orbit(index).tolist())


def symmetry(fingers: int, centre: FloatArray) -> Any:
    """``canonical(offsets)``: (C, 3) integer grid offsets from the start's cube
    mapped to one representative of their orbit under the hand's symmetries
    that fix the start centre and map the grid to itself — the reflection
    y → −y (every hand), x → −x (N even), x ↔ y (N divisible by 4). The hand's
    bodies are invariant under them, so a cube is blocked exactly when its
    images are."""
    tol = DEGENERATE
    flip_y = abs(centre[1]) <= tol
    flip_x = fingers % 2 == 0 and abs(centre[0]) <= tol
    swap = fingers % 4 == 0 and flip_x and flip_y

    def canonical(offsets: IntArray) -> IntArray:
        out = offsets.copy()
        if flip_x:
            out[:, 0] = np.abs(out[:, 0])
        if flip_y:
            out[:, 1] = np.abs(out[:, 1])
        if swap:
            out[:, :2] = np.sort(out[:, :2], axis=1)
        return out

    return canonical


def palm_wall(hand: Hand, origin: FloatArray, side: float, span: int) -> Any:
    """``steps(frontier)``: (F, 26) whether the flood may step from each cube of
    ``frontier`` (F, 3) to each of its 26 neighbours
    (:data:`~cageopt.geometry.grids.NEIGHBOURS`): False across the palm wall
    (:class:`~cageopt.geometry.grids.PalmWall`) of the grid whose cube (i, j, k)
    is centred at ``origin + side ((i, j, k) − span)``. A palm segment (N = 2)
    has no inside: every step is allowed."""
    if hand.fingers < 3:
        return lambda frontier: np.ones((len(frontier), len(NEIGHBOURS)), dtype=bool)
    corners = np.arange(2 * span + 2) - 0.5  # corner c lies between cubes c − 1 and c
    xs, ys = (origin[k] + side * (corners - span) for k in (0, 1))
    level = (0.0 - float(origin[2])) / side + span  # the plane's index, a half-integer
    wall = PalmWall(PalmPolygon(np.asarray(hand.palm_vertices, dtype=float)), xs, ys,
                    round(level + 0.5))

    def steps(frontier: IntArray) -> BoolArray:
        return ~wall.barred(frontier[:, None, :], frontier[:, None, :] + NEIGHBOURS[None])

    return steps


__all__ = ["CHUNK", "CUBE_SPLIT", "PER_CUBE", "PROBES", "CellBudget", "CubeClasses", "CubeSearches",
           "cube_search", "palm_wall", "probe_axes", "search_cubes", "symmetry"]
