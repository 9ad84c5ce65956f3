"""Blocked cubes of the disk's centre flood (:mod:`.centre_flood` has the
argument): a cube of disk centres is blocked when every disk centred in it
collides, whatever its axis, shown by cells (the cube × an axis triangle)
whose centre disk penetrates a body deeper than the cell's Δ."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cageopt._validate import FloatArray
from cageopt.geometry.grids import NEIGHBOURS, OCTANTS, PalmWall
from cageopt.geometry.orientations import octahedron_faces, split_triangles, triangle_caps
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.geometry.tolerances import DEGENERATE
from cageopt.hand import Hand
from cageopt.proofs.disk_depth import FREE, OPEN, BoolArray, DiskBodies, any_free, classify_cells
from cageopt.proofs.flood import OutOfCells, OutOfTime

IntArray = NDArray[np.int64]

#: Cells classified per numpy batch.
_BATCH = 8192
#: Most cells one cube may take before it is called passable.
PER_CUBE = 2000
_SQRT3 = math.sqrt(3.0)
#: (9, 3) probe points of a cube, in units of a quarter side: centre and octant centres.
_PROBE_POINTS = np.vstack([np.zeros((1, 3)), OCTANTS])
#: The root axis cells: the octahedron's upper faces, with each triangle's
#: vertices listed from the equator (the order decides which sub-cells are
#: tried first, hence the cells a proof spends).
_ROOTS = np.roll(octahedron_faces(), -1, axis=1)


class CellBudget:
    """The cells a flood may still classify, and its deadline (a
    :func:`time.monotonic` reading [s], or None); :meth:`spend` raises
    :class:`~.flood.OutOfCells` once the cells are exhausted,
    :class:`~.flood.OutOfTime` once the deadline has passed."""

    def __init__(self, cells: int, deadline: float | None = None) -> None:
        self.total = self.left = cells
        self.deadline = math.inf if deadline is None else deadline

    def spend(self, cells: int, check: bool = True) -> None:
        self.left -= cells
        if check and self.left < 0:
            raise OutOfCells
        if check and time.monotonic() > self.deadline:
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
    a disk point when its axis turns within them, 2 r sin(α/2) (M,) [m]."""
    normals, cosines = triangle_caps(axes)
    cosines = np.clip(cosines, -1.0, 1.0)
    return normals, radius * np.sqrt(np.maximum(2.0 - 2.0 * cosines, 0.0))


def _probed(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
            start_axis: FloatArray, budget: CellBudget) -> BoolArray:
    """(C,) whether a probe pose of each cube is provably free: a cheap search
    for a free pose first, since most cubes the flood reaches hold one."""
    points = (centres[:, None] + (0.25 * side) * _PROBE_POINTS[None]).reshape(-1, 3)
    axes = probe_axes(start_axis)
    where = np.repeat(points, len(axes), axis=0)
    normals = np.tile(axes, (len(points), 1))
    budget.spend(len(where), check=False)
    return any_free(bodies, where, normals, radius, len(_PROBE_POINTS) * len(axes))


#: A batch of cells: cube ids, centres (M, 3), half diagonals (M,), axis triangles (M, 3, 3).
_Cells = tuple[np.ndarray, FloatArray, FloatArray, FloatArray]


def _split(cells: _Cells, turn: FloatArray, split: np.ndarray) -> list[_Cells]:
    """The children of the cells ``split``: the cube into 8 where its half
    diagonal ρ dominates the axis turn, else the axis triangle into 4."""
    ids, where, rho, axes = cells
    by_cube = rho[split] >= turn[split]
    cube, axis = split[by_cube], split[~by_cube]
    out = []
    if cube.size:
        offsets = (rho[cube] / (2.0 * _SQRT3))[:, None, None] * OCTANTS[None]
        children = (where[cube][:, None] + offsets).reshape(-1, 3)
        out.append((np.repeat(ids[cube], 8), children, np.repeat(0.5 * rho[cube], 8),
                    np.repeat(axes[cube], 8, axis=0)))
    if axis.size:
        out.append((np.repeat(ids[axis], 4), np.repeat(where[axis], 4, axis=0),
                    np.repeat(rho[axis], 4), split_triangles(axes[axis])))
    return out


def blocked_cubes(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
                  start_axis: FloatArray, finest: float, budget: CellBudget) -> BoolArray:
    """(C,) whether each cube (centres (C, 3), ``side`` [m]) is blocked: every
    disk centred in it collides, whatever its axis (:mod:`.centre_flood`). A
    cube is passable as soon as a cell's centre disk is provably free, a cell
    stays open at Δ ≤ ``finest`` [m], or it needs more than :data:`PER_CUBE`
    cells (calling a cube passable is always sound: the flood only grows)."""
    count = len(centres)
    passable = _probed(bodies, centres, side, radius, start_axis, budget)
    spent = np.zeros(count, dtype=np.int64)
    ids = np.repeat(np.arange(count), len(_ROOTS))
    pending: list[_Cells] = [(ids, centres[ids], np.full(len(ids), 0.5 * side * _SQRT3),
                              np.tile(_ROOTS, (count, 1, 1)))]
    while pending:
        ids, where, rho, axes = pending.pop()
        keep = ~passable[ids]
        ids, where, rho, axes = ids[keep], where[keep], rho[keep], axes[keep]
        if len(ids) > _BATCH:
            pending.append((ids[_BATCH:], where[_BATCH:], rho[_BATCH:], axes[_BATCH:]))
            ids, where, rho, axes = ids[:_BATCH], where[:_BATCH], rho[:_BATCH], axes[:_BATCH]
        if not len(ids):
            continue
        budget.spend(len(ids))
        spent += np.bincount(ids, minlength=count)
        passable |= spent > PER_CUBE  # its cells are better spent further out
        keep = ~passable[ids]
        ids, where, rho, axes = ids[keep], where[keep], rho[keep], axes[keep]
        normals, turn = _axis_geometry(axes, radius)
        delta = rho + turn
        classes = classify_cells(bodies, where, normals, radius, delta)
        free, open_ = classes == FREE, classes == OPEN
        passable[ids[free]] = True
        stuck = open_ & (delta <= finest)
        passable[ids[stuck]] = True
        split = np.flatnonzero(open_ & ~stuck & ~passable[ids])
        if split.size:
            pending += _split((ids, where, rho, axes), turn, split)
    return ~passable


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


__all__ = ["PER_CUBE", "CellBudget", "blocked_cubes", "palm_wall", "probe_axes", "symmetry"]
