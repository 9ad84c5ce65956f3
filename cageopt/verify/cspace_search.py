"""The cell grid and its lazy flood fill for the configuration-space prover
(:mod:`.cspace` holds the method and its soundness argument).

A cell is (ix, iy, iz, o): a cube of edge h in position times orientation
cell o of :func:`.orientation.axis_cells` at one level. Cells are keyed by one
int64, ``((ix · ny + iy) · nz + iz) · n_o + o``; the visited cells live in a
sorted key array with parallel class and parent arrays (sorted merges with
``searchsorted``; no hashing, no ``np.unique``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cageopt._validate import FloatArray
from cageopt.verify.cspace_bounds import SAFETY, ObjectModel, PoseBounds
from cageopt.verify.orientation import AxisCells, cap_motion

BLOCKED, MIXED, FREE = np.int8(0), np.int8(1), np.int8(2)
#: Cells classified per call of the bounds (memory of the temporaries).
CHUNK = 4096
_FACES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


@dataclass(frozen=True)
class Grid:
    """One level: the position grid (origin (3,) [m], cube edge h [m], counts (3,))
    and the orientation cells, with Δ [m] (the motion bound) of each orientation
    cell, and the palm wall (:mod:`.cspace`) when ``palm`` is given."""

    origin: FloatArray
    edge: float
    counts: np.ndarray
    axes: AxisCells
    model: ObjectModel
    palm: FloatArray | None = None  # the palm polygon in the plane z = 0, for the wall
    palm_plane: int = 0  # index of the grid plane z = 0
    neighbours: np.ndarray = field(init=False)
    delta: FloatArray = field(init=False)
    wall: np.ndarray | None = field(init=False)

    def __post_init__(self) -> None:
        n = self.axes.count
        table = [[] for _ in range(n)]  # type: list[list[int]]
        for i, j in self.axes.edges:
            table[int(i)].append(int(j))
            table[int(j)].append(int(i))
        width = max((len(t) for t in table), default=0)
        neighbours = np.array([t + [t[0]] * (width - len(t)) for t in table]
                              if width else np.zeros((n, 0)), dtype=np.int64)
        # Δ (docs/prover.md): half the cube's diagonal + ρ × the cap radius.
        delta = 0.5 * math.sqrt(3.0) * self.edge + cap_motion(self.model.rho, self.axes.radius)
        origin = np.array(self.origin, dtype=float)
        counts = np.array(self.counts, dtype=np.int64)
        wall = None
        if self.palm is not None and np.allclose(self.palm[:, 2], 0.0):
            # (nx, ny): the squares of the plane z = 0 wholly inside the convex palm.
            xs = origin[0] + self.edge * np.arange(int(counts[0]) + 1)
            ys = origin[1] + self.edge * np.arange(int(counts[1]) + 1)
            gx, gy = np.meshgrid(xs, ys, indexing="ij")
            corner = np.ones(gx.shape, dtype=bool)
            rolled = np.roll(self.palm, -1, axis=0)
            area = np.sum(self.palm[:, 0] * rolled[:, 1] - rolled[:, 0] * self.palm[:, 1])
            for p, q in zip(self.palm, rolled, strict=True):
                cross = (q[0] - p[0]) * (gy - p[1]) - (q[1] - p[1]) * (gx - p[0])
                corner &= (cross * np.sign(area)) > 1e-12
            wall = corner[:-1, :-1] & corner[1:, :-1] & corner[:-1, 1:] & corner[1:, 1:]
        for name, value in (("origin", origin), ("counts", counts), ("neighbours", neighbours),
                            ("delta", delta), ("wall", wall)):
            if value is not None:
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def orientations(self) -> int:
        return self.axes.count

    def key(self, cells: np.ndarray) -> np.ndarray:
        """int64 keys of (M, 4) cells."""
        c = cells.astype(np.int64)
        ny, nz = int(self.counts[1]), int(self.counts[2])
        return ((c[:, 0] * ny + c[:, 1]) * nz + c[:, 2]) * self.orientations + c[:, 3]

    def cells(self, keys: np.ndarray) -> np.ndarray:
        """(M, 4) cells of int64 keys."""
        ny, nz, no = int(self.counts[1]), int(self.counts[2]), self.orientations
        o = keys % no
        rest = keys // no
        iz = rest % nz
        rest //= nz
        return np.stack([rest // ny, rest % ny, iz, o], axis=1)

    def centres(self, cells: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """(M, 3) positions [m] and (M, 3) axes of the cells' centres."""
        return (self.origin + self.edge * (cells[:, :3] + 0.5),
                self.axes.centres[cells[:, 3]])

    def locate(self, position: FloatArray, axis: FloatArray) -> np.ndarray:
        """(4,) the cell holding a pose."""
        index = np.floor((position - self.origin) / self.edge).astype(np.int64)
        index = np.clip(index, 0, self.counts - 1)
        return np.array([*index, self.axes.locate(axis)], dtype=np.int64)

    def neighbours_of(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 4) face neighbours in position and edge neighbours in orientation
        (some outside the grid: dropped by the caller), and (K,) the index of the
        cell each is a neighbour of."""
        moved = (cells[:, None, :3] + _FACES[None]).reshape(-1, 3)
        o = np.repeat(cells[:, 3], 6)
        out = [np.concatenate([moved, o[:, None]], axis=1)]
        index = [np.repeat(np.arange(len(cells)), 6)]
        width = self.neighbours.shape[1]
        if width:
            turned = self.neighbours[cells[:, 3]].reshape(-1)
            out.append(np.concatenate([np.repeat(cells[:, :3], width, axis=0),
                                       turned[:, None]], axis=1))
            index.append(np.repeat(np.arange(len(cells)), width))
        return np.concatenate(out), np.concatenate(index)

    def inside(self, cells: np.ndarray) -> np.ndarray:
        return np.all((cells[:, :3] >= 0) & (cells[:, :3] < self.counts), axis=1)

    def crosses_wall(self, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Whether the moves from (M, 4) ``sources`` to face neighbours ``targets``
        pass through the palm wall (see :mod:`.cspace`)."""
        if self.wall is None:
            return np.zeros(len(sources), dtype=bool)
        up = (targets[:, 2] == self.palm_plane) & (sources[:, 2] == self.palm_plane - 1)
        down = (targets[:, 2] == self.palm_plane - 1) & (sources[:, 2] == self.palm_plane)
        vertical = (up | down) & np.all(targets[:, :2] == sources[:, :2], axis=1)
        ix = np.clip(sources[:, 0], 0, self.wall.shape[0] - 1)
        iy = np.clip(sources[:, 1], 0, self.wall.shape[1] - 1)
        return vertical & self.wall[ix, iy]


class Exits:
    """Which cells may hold a pose in the exit region E (the object wholly
    beyond the hand's bounding box on some side), and which centres are in E."""

    def __init__(self, bounds: PoseBounds, model: ObjectModel) -> None:
        self.lo, self.hi, self.model = bounds.box_lo, bounds.box_hi, model

    def gap(self, positions: FloatArray, axes: FloatArray) -> FloatArray:
        """(M,) how far [m] the object at each pose is from the exit region E: the
        least, over the box's six sides, of how much it still overlaps the slab
        beyond (≤ 0: in E). Every object point moves at most Δ within a cell, so a
        cell whose centre has ``gap − Δ ≥ 0`` holds no pose in E."""
        extent = self.model.half_extent(axes)
        beyond_hi = self.hi - (positions - extent)
        beyond_lo = (positions + extent) - self.lo
        return np.minimum(beyond_hi, beyond_lo).min(axis=1)

    def exit_direction(self, position: FloatArray, axis: FloatArray) -> FloatArray | None:
        """(3,) a unit axis along which the object at this pose moves off to
        infinity without touching the hand's box, or None when not in E."""
        extent = self.model.half_extent(axis[None])[0]
        gap_hi = position - extent - self.hi
        gap_lo = self.lo - (position + extent)
        k_hi, k_lo = int(np.argmax(gap_hi)), int(np.argmax(gap_lo))
        if max(gap_hi[k_hi], gap_lo[k_lo]) <= SAFETY:
            return None
        direction = np.zeros(3)
        if gap_hi[k_hi] >= gap_lo[k_lo]:
            direction[k_hi] = 1.0
        else:
            direction[k_lo] = -1.0
        return direction


@dataclass
class Flood:
    """The visited cells of one level, sorted by key (mutable: the flood's own
    accumulator, filled by :func:`flood`)."""

    keys: np.ndarray
    classes: np.ndarray
    parents: np.ndarray  # key of the cell the flood came from (itself for the start)
    evaluated: int = 0
    exit_key: int | None = None
    exhausted: bool = False  # the frontier ran empty: the component is complete
    over_budget: bool = False

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Indices of ``keys`` in the flood, −1 where absent."""
        where = np.searchsorted(self.keys, keys)
        where = np.minimum(where, len(self.keys) - 1)
        return np.where(self.keys[where] == keys, where, -1)

    def counts(self) -> dict[str, int]:
        bins = np.bincount(self.classes.astype(np.int64), minlength=3)
        return {"blocked": int(bins[BLOCKED]), "mixed": int(bins[MIXED]),
                "free": int(bins[FREE])}

    def chain(self, key: int) -> list[int]:
        """Keys from the start to ``key`` along the flood's parents."""
        out = [key]
        while True:
            at = int(self.lookup(np.array([out[-1]]))[0])
            parent = int(self.parents[at])
            if parent == out[-1]:
                return out[::-1]
            out.append(parent)


def _unique_sorted(keys: np.ndarray, companions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(keys, kind="stable")
    keys, companions = keys[order], companions[order]
    first = np.ones(len(keys), dtype=bool)
    first[1:] = keys[1:] != keys[:-1]
    return keys[first], companions[first]


def flood(grid: Grid, bounds: PoseBounds, exits: Exits, start: np.ndarray, *,
          budget: int, parent: tuple[Grid, Flood] | None = None, batch: int = 2048) -> Flood:
    """Flood the start's component of not-blocked cells, classifying cells as they
    are reached; stop at the first cell that may hold an exit pose, when no open
    cell is left to expand (the component is complete), or beyond ``budget`` cells.

    Open cells are expanded best first, ``batch`` at a time, nearest the exit
    region first (:meth:`Exits.gap`): a leak is found early, and a bounded
    component is visited whole whatever the order. Children of a blocked or free
    cell of the coarser ``parent`` level inherit its class without evaluation (a
    part of such a cell is so too)."""
    keys = grid.key(start[None])
    result = Flood(keys, np.array([MIXED], dtype=np.int8), keys.copy())
    pending = start[None]
    position, axis = grid.centres(pending)
    priority = exits.gap(position, axis) - grid.delta[start[3]]
    if priority[0] < SAFETY:  # the start's own cell may hold an exit pose
        result.exit_key = int(keys[0])
        return result
    while True:
        if pending.size == 0:
            result.exhausted = True
            return result
        if len(pending) > batch:
            pick = np.argpartition(priority, batch)[:batch]
            rest = np.ones(len(pending), dtype=bool)
            rest[pick] = False
            frontier, pending, priority = pending[pick], pending[rest], priority[rest]
        else:
            frontier, pending, priority = pending, pending[:0], priority[:0]
        candidates, source = grid.neighbours_of(frontier)
        origins = grid.key(frontier)[source]
        keep = grid.inside(candidates) & ~grid.crosses_wall(frontier[source], candidates)
        candidates, origins = candidates[keep], origins[keep]
        new_keys, origins = _unique_sorted(grid.key(candidates), origins)
        fresh = result.lookup(new_keys) < 0
        new_keys, origins = new_keys[fresh], origins[fresh]
        if new_keys.size == 0:
            continue
        cells = grid.cells(new_keys)
        new_classes = classify(grid, bounds, cells, parent)
        result.evaluated += int(new_keys.size)
        at = np.searchsorted(result.keys, new_keys)
        result.keys = np.insert(result.keys, at, new_keys)
        result.classes = np.insert(result.classes, at, new_classes)
        result.parents = np.insert(result.parents, at, origins)
        opened = cells[new_classes != BLOCKED]
        if opened.size:
            positions, axes = grid.centres(opened)
            gap = exits.gap(positions, axes) - grid.delta[opened[:, 3]]
            leaving = gap < SAFETY
            if leaving.any():
                result.exit_key = int(grid.key(opened[leaving][:1])[0])
                return result
            pending = np.concatenate([pending, opened])
            priority = np.concatenate([priority, gap])
        if len(result.keys) > budget:
            result.over_budget = True
            return result


def classify(grid: Grid, bounds: PoseBounds, cells: np.ndarray,
             parent: tuple[Grid, Flood] | None) -> np.ndarray:
    """(M,) classes of (M, 4) cells: inherited from a decided parent, else from the bounds."""
    out = np.full(len(cells), MIXED, dtype=np.int8)
    todo = np.arange(len(cells))
    if parent is not None:
        coarse, previous = parent
        shift = round(math.log2(coarse.edge / grid.edge))
        split = (grid.axes.level - coarse.axes.level) if grid.axes.level >= 0 else 0
        up = np.concatenate([cells[:, :3] >> shift, (cells[:, 3:] >> (2 * split))], axis=1)
        at = previous.lookup(coarse.key(up))
        known = np.where(at >= 0, previous.classes[np.maximum(at, 0)], MIXED)
        decided = known != MIXED
        out[decided] = known[decided]
        todo = todo[~decided]
    for begin in range(0, len(todo), CHUNK):
        part = todo[begin:begin + CHUNK]
        positions, axes = grid.centres(cells[part])
        delta = grid.delta[cells[part, 3]]
        lower, blocked = bounds.classify(positions, axes, delta)
        out[part] = np.where(blocked, BLOCKED, np.where(lower > delta + SAFETY, FREE, MIXED))
    return out
