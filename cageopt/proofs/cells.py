"""The cell engine: a sound decomposition of the object's configuration space.

Configuration = position × orientation. The C-space is cut into cells: cubes
of edge h in position times orientation cells of angular radius α
(:class:`~cageopt.geometry.orientations.OrientationCells`: the axis lines of
a disk or a torus, the single cell of a sphere).

**Δ.** Moving from a cell's centre pose to any pose of the cell (translation
by at most half the cube's diagonal, then the smallest rotation tilting the
axis by at most α) moves no object point farther than ``Δ = (√3 / 2) h + ρ α``,
ρ the object's reach (a rotation by α moves a point at distance ρ by
2 ρ sin(α/2) ≤ ρ α). Distances between the object and a fixed body therefore
change by at most Δ over the cell.

**Classes** (:mod:`.bounds`, sound bounds, 1e-9 m margins):
*free* when a lower bound on the centre pose's clearance exceeds Δ (no pose
of the cell collides); *blocked* when every pose of the cell collides (a
body's core within its radius minus Δ of the object; or a robust transversal
crossing of a zero-thickness body, the degree argument of
:mod:`.bounds`); else *mixed*.

**Exit region** E: poses where the object lies wholly beyond the hand's
bounding box on some side (then a straight translation away from that side
never touches the hand). Every path to infinity enters E. A cell *may exit*
unless no pose of it is in E (:class:`.paths.Exits`); the position
grid covers every pose outside E.

**Caged — the proof.** Free poses form an open set, so a free path from the
start can be perturbed, staying free, to cross cell boundaries only through
their codimension-1 faces: a position face (same orientation cell) or an
orientation cell's neighbour (same cube). Every cell it visits holds a free
pose, hence is not blocked. So it stays within the start's component of
not-blocked cells under those adjacencies, which the flood (:func:`.flood.flood`)
computes lazily from the cell holding the start; when it is complete and holds
no cell that may exit, no free path reaches E: the object is caged.

**Escapes — the proof.** A chain of cells from the start to an exit cell (or
a straight slide) becomes a path of poses (positions linear, axes turned by
the smallest rotation), screened with the bounds here and then re-checked
with the independent code of :func:`.paths.recheck_poses`: consecutive
poses whose clearance bounds sum to more than the largest point motion
between them. The path ends in E.

**The palm wall** (:class:`~cageopt.geometry.grids.PalmWall`). A sphere or a
disk contains its centre, so a free path never takes its centre through the
palm polygon. The palm's plane is a grid plane; the face between two cubes
that lies in it strictly inside the polygon is no adjacency. This keeps a
zero-thickness disk from tunnelling through a zero-thickness palm in the cell
graph, which no distance test can block (a cell holding such a crossing also
holds free poses just above it).

**Refinement.** When the component leaks at one level but no escape is
proven, every cell is split (cube 8-way, orientation cells to the next level,
so Δ halves) and the flood starts over; cells whose parent was blocked or free inherit the
class without evaluation, so walls cost nothing twice. Refinement stops at
``resolution`` (the finest cube edge) or when the cells visited exceed the
budget: the verdict is then **unknown**, with the reason.

**Capture region** (an inner bound): ``translation`` is the distance from
the start position to the nearest cube, at the start's orientation cell, not
in the component; every pose within it is inside the proven component (any
free one is caged). ``rotation`` is, at the start's cube, the smallest angle
from the start axis to an orientation cell not in the component (angle to
the cell's centre minus its cap radius). ``position_volume`` [m³] and
``orientation_solid_angle`` [sr] are the sizes of the component at the
start's orientation cell and cube (outer bounds of the reachable poses).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.grids import FACE_AXES, FACES, PalmWall
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import OrientationCells, cap_motion
from cageopt.geometry.tolerances import RELATIVE, SAFETY, START_ACCURACY
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs.bounds import ObjectBounds, bounds_for
from cageopt.proofs.flood import BLOCKED, FREE, MIXED, End, Flood, Region, flood
from cageopt.proofs.paths import (
    Escape,
    Exits,
    poses_along,
    prove_path,
    shortcut,
    slide_directions,
    straight_slide,
)
from cageopt.proofs.result import Capture, Method, Proof, Reason, Verdict

#: Bytes a visited cell costs (key, parent, class, and the flood's temporaries).
BYTES_PER_CELL = 64
#: The first level's Δ as a multiple of the thinnest wall the object meets.
COARSEST = 1.0
#: Cells classified per call of the bounds (memory of the temporaries).
CHUNK = 4096
#: Cells a best-first flood expands at a time.
BATCH = 2048
#: The same for a disk: its bounds cost milliseconds a call whatever its size,
#: and 2,048 expanded cells bring only about 200 new ones.
DISK_BATCH = 8192


@dataclass(frozen=True)
class CellLevel:
    """One level of the decomposition: its cells' size, what the flood visited."""

    cell_size: float
    cell_angle: float
    cells: int
    evaluated: int
    blocked: int
    mixed: int
    free: int
    leaks: bool
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {"cell_size": self.cell_size, "cell_angle": self.cell_angle, "cells": self.cells,
                "evaluated": self.evaluated, "blocked": self.blocked, "mixed": self.mixed,
                "free": self.free, "leaks": self.leaks, "time_s": self.time_s}


@dataclass(frozen=True)
class CellDetails:
    """The cell decomposition's numbers.

    Attributes:
        visited: cells classified over all levels (evaluated or inherited).
        blocked, free, mixed: the last level's visited cells by class.
        cell_size: the last level's cube edge [m] (0 when no level ran).
        cell_angle: the last level's largest orientation radius [rad] (0 for a sphere).
        memory_bytes: an estimate of the peak memory of the cells.
        start_clearance: a lower bound on the start's clearance [m].
        levels: per level.
    """

    visited: int
    blocked: int
    free: int
    mixed: int
    cell_size: float
    cell_angle: float
    memory_bytes: int
    start_clearance: float
    levels: tuple[CellLevel, ...] = ()

    def summary(self, proof: Proof) -> str:
        why = "" if proof.reason is None else f", stopped by the {proof.reason.value}"
        return (f"{self.visited} cells visited ({self.blocked} blocked, {self.mixed} mixed, "
                f"{self.free} free){why}")

    def to_json(self, proof: Proof) -> dict[str, Any]:
        return {"cells_visited": self.visited, "cells_blocked": self.blocked,
                "cells_free": self.free, "cells_mixed": self.mixed,
                "cell_size": self.cell_size, "cell_angle": self.cell_angle,
                "memory_bytes": self.memory_bytes, "start_clearance": self.start_clearance,
                "levels": [level.to_json() for level in self.levels]}


@dataclass(frozen=True)
class Grid:
    """One level: the position grid (origin (3,) [m], cube edge h [m], counts (3,)),
    the orientation cells, Δ [m] of each orientation cell, and the palm wall."""

    origin: FloatArray
    edge: float
    counts: np.ndarray
    axes: OrientationCells
    bounds: ObjectBounds
    wall: PalmWall | None = None
    delta: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        # Δ: half the cube's diagonal + ρ × the orientation cell's radius.
        delta = 0.5 * math.sqrt(3.0) * self.edge + cap_motion(self.bounds.reach, self.axes.radius)
        for name, value in (("origin", np.array(self.origin, dtype=float)),
                            ("counts", np.array(self.counts, dtype=np.int64)), ("delta", delta)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def key(self, cells: np.ndarray) -> np.ndarray:
        """int64 keys ``((ix · ny + iy) · nz + iz) · n_o + o`` of (M, 4) cells."""
        c = cells.astype(np.int64)
        ny, nz = int(self.counts[1]), int(self.counts[2])
        return ((c[:, 0] * ny + c[:, 1]) * nz + c[:, 2]) * self.axes.count + c[:, 3]

    def cells(self, keys: np.ndarray) -> np.ndarray:
        """(M, 4) cells of int64 keys."""
        ny, nz, no = int(self.counts[1]), int(self.counts[2]), self.axes.count
        o = keys % no
        rest = keys // no
        iz = rest % nz
        rest //= nz
        return np.stack([rest // ny, rest % ny, iz, o], axis=1)

    def centres(self, cells: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """(M, 3) positions [m] and (M, 3, 3) rotations of the cells' centres."""
        return (self.origin + self.edge * (cells[:, :3] + 0.5),
                self.axes.rotations[cells[:, 3]])

    def key_centres(self, keys: np.ndarray) -> tuple[FloatArray, FloatArray]:
        """:meth:`centres` of the cells of (M,) int64 keys."""
        return self.centres(self.cells(keys))

    def locate(self, position: FloatArray, rotation: FloatArray) -> np.ndarray:
        """(4,) the cell holding a pose."""
        index = np.floor((position - self.origin) / self.edge).astype(np.int64)
        index = np.clip(index, 0, self.counts - 1)
        return np.array([*index, self.axes.locate(rotation)], dtype=np.int64)

    def steps(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 4) the face neighbours of (M, 4) cells in the grid and not across the
        palm wall, cell by cell in the order of FACES (+x, −x, +y, −y, +z, −z), then
        their orientation neighbours, cell by cell in the order of the table's row;
        and (K,) the index of the cell each is a neighbour of."""
        m = len(cells)
        moved = np.repeat(cells.astype(np.int64), 6, axis=0)
        moved[:, :3] += np.tile(FACES, (m, 1))
        source = np.repeat(np.arange(m), 6)
        along = moved.reshape(m, 6, 4)[:, np.arange(6), FACE_AXES]  # the index a step moves
        keep = ((along >= 0) & (along < self.counts[FACE_AXES])).reshape(-1)
        if self.wall is not None:
            keep &= ~self.wall.barred(cells[source, :3], moved[:, :3])
        targets, source = moved[keep], source[keep]
        width = self.axes.neighbours.shape[1]
        if width:  # orientation steps stay in the cube: in the grid, never across the wall
            turned = np.repeat(cells.astype(np.int64), width, axis=0)
            turned[:, 3] = self.axes.neighbours[cells[:, 3]].reshape(-1)
            targets = np.concatenate([targets, turned])
            source = np.concatenate([source, np.repeat(np.arange(m), width)])
        return targets, source


class LevelSpace:
    """One level as a :class:`~.flood.Space`: its cells' steps and classes
    (inherited from a decided cell of the coarser ``parent`` level, else from
    the bounds), and how near the exit region each is."""

    def __init__(self, grid: Grid, exits: Exits, parent: tuple[Grid, Region] | None) -> None:
        self.grid, self.exits, self.parent = grid, exits, parent

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        targets, source = self.grid.steps(self.grid.cells(keys))
        return self.grid.key(targets), source

    def exit_gap(self, keys: np.ndarray) -> FloatArray:
        cells = self.grid.cells(keys)
        positions, rotations = self.grid.centres(cells)
        return self.exits.gap(positions, rotations) - self.grid.delta[cells[:, 3]]

    def classify(self, keys: np.ndarray) -> np.ndarray:
        grid = self.grid
        cells = grid.cells(keys)
        out = np.full(len(cells), MIXED, dtype=np.int8)
        todo = np.arange(len(cells))
        if self.parent is not None:  # a part of a blocked or free cell is so too
            coarse, previous = self.parent
            shift = round(math.log2(coarse.edge / grid.edge))
            up = np.concatenate([cells[:, :3] >> shift,
                                 grid.axes.coarsen(cells[:, 3], coarse.axes.level)[:, None]],
                                axis=1)
            known = previous.classes_of(coarse.key(up))
            decided = (known >= 0) & (known != MIXED)
            out[decided] = known[decided]
            todo = todo[~decided]
        for begin in range(0, len(todo), CHUNK):
            part = todo[begin:begin + CHUNK]
            positions, rotations = grid.centres(cells[part])
            delta = grid.delta[cells[part, 3]]
            lower, blocked = grid.bounds.classify(positions, rotations, delta,
                                                  turn=grid.axes.radius[cells[part, 3]])
            out[part] = np.where(blocked, BLOCKED, np.where(lower > delta + SAFETY, FREE, MIXED))
        return out


def levels(bounds: ObjectBounds, resolution: float) -> Iterator[Grid]:
    """The grids from coarse to fine: Δ halves per level; the first level's Δ is
    the thinnest wall the object meets (or 1/16 of the box)."""
    rho = bounds.reach
    lo = bounds.box_lo - rho
    hi = bounds.box_hi + rho
    delta = min(COARSEST * bounds.wall, float((hi - lo).max()) / 16.0)
    if bounds.oriented:
        edge = delta / math.sqrt(3.0)  # half of Δ from the cube, half from the cell
        axes = bounds.orientations(0.5 * delta / rho)
    else:
        edge, axes = 2.0 * delta / math.sqrt(3.0), bounds.orientations(math.inf)
    pad = edge
    origin = lo - pad
    # The palm's plane z = 0 is a grid plane at every level (for the palm wall).
    below = math.ceil(-float(origin[2]) / edge) if origin[2] < 0.0 else 0
    origin[2] = -below * edge
    counts = np.ceil((hi + pad - origin) / edge).astype(np.int64)
    palm = bounds.shape.polygon
    walled = (bounds.contains_centre and below > 0 and palm is not None
              and np.allclose(palm.vertices[:, 2], 0.0))
    level = 0
    while True:
        size, scaled = edge / 2 ** level, counts * 2 ** level
        wall = None
        if walled:
            assert palm is not None
            corners = [origin[k] + size * np.arange(int(scaled[k]) + 1) for k in (0, 1)]
            wall = PalmWall(palm, corners[0], corners[1], below * 2 ** level)
        yield Grid(origin, size, scaled, axes, bounds, wall)
        if edge / 2 ** (level + 1) < resolution * (1.0 - RELATIVE):
            return
        level += 1
        axes = axes.finer()


def default_resolution(problem: Problem) -> float:
    """The finest cube edge [m] refined to by default: r / 40 for a sphere, an
    eighth of the finger radius for the other objects."""
    obj = problem.object
    if obj.shape == "sphere":
        return obj.reach / 40.0
    return 0.125 * float(problem.hand.finger_radius)


@dataclass
class _Run:
    """What a proof by cells has done so far (for its result, however it ends)."""

    began: float
    bounds: ObjectBounds
    resolution: float
    start_clearance: float
    visited: int = 0
    levels: list[CellLevel] = field(default_factory=list)
    last: tuple[Grid, Flood] | None = None

    def record(self, grid: Grid, visited: Flood, progress: Callable[[str], None] | None,
               added: int | None = None) -> None:
        """Count a flood's cells (``added``: those it visited, default its
        region's size; a resumed flood's region holds cells counted before)."""
        region = visited.region
        self.visited += region.size if added is None else added
        counts = region.counts()
        angle = float(grid.axes.radius.max())
        self.levels.append(CellLevel(grid.edge, angle, region.size, region.evaluated,
                                     counts["blocked"], counts["mixed"], counts["free"],
                                     visited.end is End.EXIT, time.perf_counter() - self.began))
        self.last = (grid, visited)
        if progress is not None:
            progress(f"cells {grid.edge * 1e3:.2f} mm x {math.degrees(angle):.2f} deg: "
                     f"{region.size} visited ({counts['blocked']} blocked, "
                     f"{counts['mixed']} mixed, {counts['free']} free)"
                     + (", leaks" if visited.end is End.EXIT else ""))

    def settled(self, visited: Flood, capture: Callable[[], Capture]) -> Proof | None:
        """The proof when a flood's end decides it (interrupted, complete, or out
        of cells or time), else None (it leaked)."""
        if visited.end is End.INTERRUPTED:
            return self.proof(Verdict.INTERRUPTED)
        if visited.complete:
            return self.proof(Verdict.CAGED, capture=capture())
        if visited.end in (End.BUDGET, End.TIME):
            return self.proof(Verdict.UNKNOWN, Reason.BUDGET if visited.end is End.BUDGET
                              else Reason.TIME)
        return None

    def proof(self, verdict: Verdict, reason: Reason | None = None,
              escape: Escape | None = None, capture: Capture | None = None) -> Proof:
        counts = self.last[1].region.counts() if self.last else {"blocked": 0, "free": 0,
                                                                    "mixed": 0}
        grid = self.last[0] if self.last else None
        peak = max((level.cells for level in self.levels), default=0)
        details = CellDetails(
            self.visited, counts["blocked"], counts["free"], counts["mixed"],
            grid.edge if grid else 0.0,
            float(grid.axes.radius.max()) if grid and self.bounds.oriented else 0.0,
            2 * peak * BYTES_PER_CELL, self.start_clearance, tuple(self.levels))
        path, clearance = escape if escape is not None else ((), None)
        return Proof(verdict, Method.CSPACE_CELLS, grid.edge if grid else self.resolution, details,
                     path, clearance, capture, reason, time.perf_counter() - self.began)


def open_run(problem: Problem, theta: Any, pose: Pose, resolution: float
             ) -> tuple[_Run, Exits, Proof | None]:
    """The start of a proof by cells at θ̄ (L,) [rad] and ``pose``: the object's
    bounds, the start's clearance, the exit region and the straight slides; the
    proof already, when these decide (the start collides, a slide escapes,
    Ctrl-C), else None."""
    began = time.perf_counter()
    hand = problem.hand
    bounds = bounds_for(HandShape.of(hand, hand.check_theta(theta)), problem.object)
    position, rotation = np.asarray(pose.position, dtype=float), pose.rotation
    start_c = float(bounds.lower(position[None], rotation[None], START_ACCURACY)[0])
    run, exits = _Run(began, bounds, resolution, start_c), Exits(bounds)
    if not start_c > 0.0:
        return run, exits, run.proof(Verdict.UNKNOWN, Reason.START_COLLIDES)
    try:
        slide = straight_slide(problem.object, bounds, exits, pose, start_c,
                               slide_directions(pose, bounds, hand.base_angles))
    except KeyboardInterrupt:
        return run, exits, run.proof(Verdict.INTERRUPTED)
    return run, exits, None if slide is None else run.proof(Verdict.ESCAPES, escape=slide[1])


def prove_cells(problem: Problem, theta: Any, pose: Pose, *, budget: int, resolution: float,
                progress: Callable[[str], None] | None = None,
                deadline: float | None = None) -> Proof:
    """Prove the object caged, or escaping, at joint angles θ̄ (L,) [rad] and
    ``pose`` by cells (module docstring), visiting at most ``budget`` cells over
    all levels and refining down to cubes of ``resolution`` [m], until the
    ``deadline`` (a :func:`~.budget.clock` reading [s]; then ``unknown``,
    reason ``time``)."""
    run, exits, decided = open_run(problem, theta, pose, resolution)
    if decided is not None:
        return decided
    bounds, start_c = run.bounds, run.start_clearance
    position, rotation = np.asarray(pose.position, dtype=float), pose.rotation
    try:
        for grid in levels(bounds, resolution):
            space = LevelSpace(grid, exits, None if run.last is None
                               else (run.last[0], run.last[1].region))
            start = grid.key(grid.locate(position, rotation)[None])
            visited = flood(space, start, exit_gap=space.exit_gap,
                            batch=DISK_BATCH if bounds.kind == "disk" else BATCH,
                            budget=budget - run.visited, deadline=deadline)
            run.record(grid, visited, progress)
            ended = run.settled(visited, partial(capture_of, grid, visited.region, position,
                                                 rotation))
            if ended is not None:
                return ended
            escape = chain_escape(problem, bounds, exits, grid.key_centres, visited, pose, start_c)
            if escape is not None:
                return run.proof(Verdict.ESCAPES, escape=escape)
        return run.proof(Verdict.UNKNOWN, Reason.RESOLUTION)
    except KeyboardInterrupt:
        return run.proof(Verdict.INTERRUPTED)


def chain_escape(problem: Problem, bounds: ObjectBounds, exits: Exits,
                 centres: Callable[[np.ndarray], tuple[FloatArray, FloatArray]],
                 visited: Flood, pose: Pose, start_c: float) -> Escape | None:
    """An escape along the flood's chain of cells from the start to the exit cell
    it reached: through the cells' centres (``centres(keys)``: (K, 3) positions
    [m] and (K, 3, 3) rotations), shortcut greedily, then re-checked."""
    assert visited.exit_key is not None
    keys = np.array(visited.region.chain(visited.exit_key)[1:], dtype=np.int64)
    if keys.size == 0:
        return None
    positions, rotations = centres(keys)
    poses = poses_along(pose, positions, rotations, whole=bounds.full_rotation)
    path = shortcut(bounds, poses + exits.tail(poses[-1]), start_c)
    return prove_path(problem.object, bounds, path, start_c)


def cube_gap(position: FloatArray, corners: FloatArray, edge: float) -> float:
    """The distance [m] from ``position`` (3,) to the nearest of the closed cubes
    of ``edge`` [m] with lower corners (C, 3): a capture's translation."""
    gap = np.maximum(np.maximum(corners - position, position - (corners + edge)), 0.0)
    return float(np.linalg.norm(gap, axis=1).min())


def missing_cubes(cubes: np.ndarray) -> np.ndarray:
    """(K, 3) the integer cubes of the bounding box of (C, 3) ``cubes``, grown by
    one layer, that are not among them (every cube outside that box is farther
    from the inside than a cube of its outer layer)."""
    low, high = cubes.min(axis=0) - 1, cubes.max(axis=0) + 1
    dense = np.zeros(tuple(high - low + 1), dtype=bool)
    dense[tuple((cubes - low).T)] = True
    return np.argwhere(~dense) + low


def capture_of(grid: Grid, region: Region, position: FloatArray,
               rotation: FloatArray) -> Capture:
    """The capture region of a complete component (module docstring)."""
    start = grid.locate(position, rotation)
    cells = grid.cells(region.keys)
    open_ = region.classes != BLOCKED
    same_o = open_ & (cells[:, 3] == start[3])
    cubes = cells[same_o, :3]
    translation = cube_gap(position, grid.origin + grid.edge * missing_cubes(cubes), grid.edge)
    volume = float(len(cubes)) * grid.edge ** 3
    if not grid.bounds.oriented:
        return Capture(translation, None, volume, None)
    same_t = open_ & np.all(cells[:, :3] == start[:3], axis=1)
    inside = np.zeros(grid.axes.count, dtype=bool)
    inside[cells[same_t, 3]] = True
    angles = grid.axes.angle_to(rotation) - grid.axes.radius
    rotation_ = float(np.maximum(angles[~inside], 0.0).min()) if (~inside).any() else 0.5 * math.pi
    solid = float(grid.axes.measure()[inside].sum())
    return Capture(translation, rotation_, volume, solid)


__all__ = ["CellDetails", "CellLevel", "Grid", "LevelSpace", "capture_of", "cube_gap",
           "default_resolution", "levels", "missing_cubes", "prove_cells"]
