"""A sound cell-decomposition prover in configuration space (docs/prover.md).

Configuration = position × orientation. A sphere has no orientation; a disk
and a torus are symmetric about their axis and under flipping it, so their
orientation is an axis line (:mod:`.orientation`). The C-space is cut into
cells: cubes of edge h in position times orientation patches of cap radius α.

**Δ.** Moving from a cell's centre pose to any pose of the cell (translation
by at most half the cube's diagonal, then the smallest rotation tilting the
axis by at most α) moves no object point farther than
``Δ = (√3 / 2) h + ρ α``, ρ the object's largest distance from its centre
(a rotation by α moves a point at distance ρ by 2 ρ sin(α/2) ≤ ρ α).
Distances between the object and a fixed body therefore change by at most Δ
over the cell.

**Classes** (:mod:`.cspace_bounds`, sound bounds, 1e-9 m margins):
*free* when a lower bound on the centre pose's clearance exceeds Δ (no pose
of the cell collides); *blocked* when every pose of the cell collides (a
body's core within its radius minus Δ of the object; or a robust transversal
crossing of a zero-thickness body, the degree argument of
:mod:`.cspace_bounds`); else *mixed*.

**Exit region** E: poses where the object lies wholly beyond the hand's
bounding box on some side (then a straight translation away from that side
never touches the hand). Every path to infinity enters E. A cell *may exit*
unless no pose of it is in E (:class:`.cspace_search.Exits`); the position
grid covers every pose outside E.

**Caged — the proof.** Free poses form an open set, so a free path from the
start can be perturbed, staying free, to cross cell boundaries only through
their codimension-1 faces: a position face (same orientation cell) or an
orientation edge (same cube; :mod:`.orientation` for the wrap at the
equator). Every cell it visits holds a free pose, hence is not blocked. So it
stays within the start's component of not-blocked cells under those
adjacencies. The flood (:func:`.cspace_search.flood`) computes that component
lazily from the cell holding the start; when it is complete and holds no cell
that may exit, no free path reaches E: the object is caged.

**Escapes — the proof.** A chain of cells from the start to an exit cell (or
a straight slide) becomes a path of poses (positions linear, axes turned by
the smallest rotation), screened with the bounds here and then re-checked
with the independent code of :func:`.se3_escape.recheck_poses`: consecutive
poses whose clearance bounds sum to more than the largest point motion
between them. The path ends in E.

**The palm wall.** A sphere or a disk contains its centre, so a free path
never takes its centre through the palm polygon (the object would meet the
palm there). The palm's plane is a grid plane; the face between two cubes
that lies in it inside the polygon (all four corners inside a convex
polygon) is no adjacency. This is what keeps a zero-thickness disk from
tunnelling through a zero-thickness palm in the cell graph, which no
distance test can block (a cell holding such a crossing also holds free
poses just above it).

**Refinement.** When the component leaks at one level but no escape is
proven, every cell is split (cube 8-way, orientation 4-way, so Δ halves) and
the flood starts over; cells whose parent was blocked or free inherit the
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
from enum import Enum
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.verify.cspace_bounds import ObjectModel, PoseBounds
from cageopt.verify.cspace_search import BLOCKED, Exits, Flood, Grid, flood
from cageopt.verify.geometry import HandShape
from cageopt.verify.orientation import (
    axis_cells,
    level_for,
    quaternion_multiply,
    rotation_between,
    single_orientation,
)
from cageopt.verify.report import Verdict
from cageopt.verify.se3_escape import recheck_poses

#: Default budget: cells visited over all levels.
DEFAULT_CELL_BUDGET = 1_000_000
#: Bytes a visited cell costs (key, parent, class, and the flood's temporaries).
BYTES_PER_CELL = 64
#: The first level's Δ as a multiple of the thinnest wall the object meets.
COARSEST = 1.0


class UnknownReason(Enum):
    """Why a proof was not reached."""

    BUDGET = "budget"  # the cells visited exceeded the budget
    RESOLUTION = "resolution"  # the finest cells still leak, and no escape was proven
    START_COLLIDES = "start-collides"  # the start pose is not collision-free
    INTERRUPTED = "interrupted"  # Ctrl-C


@dataclass(frozen=True)
class Capture:
    """The proven capture region (see the module docstring; inner bounds).

    Attributes:
        translation: [m] every displacement of the object up to this, at its
            orientation, stays in the proven component.
        rotation: [rad] likewise for tilts of its axis at its position (None
            for a sphere).
        position_volume: [m³] the component's cubes at the start's orientation cell
            (None when the proof gives no component: :mod:`.second_proofs`' linking).
        orientation_solid_angle: [sr] the component's orientation cells at the
            start's cube (None for a sphere, or without a component).
    """

    translation: float
    rotation: float | None
    position_volume: float | None
    orientation_solid_angle: float | None

    def to_json(self) -> dict[str, float | None]:
        return {"translation": self.translation, "rotation": self.rotation,
                "position_volume": self.position_volume,
                "orientation_solid_angle": self.orientation_solid_angle}


@dataclass(frozen=True)
class CSpaceProof:
    """The result of :func:`prove`.

    Attributes:
        verdict: caged (proof), escapes (proof) or unknown.
        reason: why unknown (None otherwise).
        cells_visited: cells classified over all levels (evaluated or inherited).
        cells_blocked, cells_free, cells_mixed: the last level's visited cells by class.
        cell_size: the last level's cube edge [m].
        cell_angle: the last level's largest orientation cap radius [rad] (0 for a sphere).
        memory_bytes: an estimate of the peak memory of the cells.
        time_s: wall time [s].
        path: object poses from the start into the exit region (escapes only).
        path_clearance: the smallest clearance bound along the re-checked path [m].
        capture: the capture region (caged only).
        start_clearance: a lower bound on the start's clearance [m].
        levels: per-level statistics.
    """

    verdict: Verdict
    reason: UnknownReason | None
    cells_visited: int
    cells_blocked: int
    cells_free: int
    cells_mixed: int
    cell_size: float
    cell_angle: float
    memory_bytes: int
    time_s: float
    path: tuple[Pose, ...] = ()
    path_clearance: float | None = None
    capture: Capture | None = None
    start_clearance: float = math.nan
    levels: tuple[dict[str, Any], ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not isinstance(self.verdict, Verdict):
            raise ProblemError("verdict", f"expected a Verdict, got {self.verdict!r}")
        object.__setattr__(self, "path", tuple(self.path))
        object.__setattr__(self, "levels", tuple(dict(lv) for lv in self.levels))
        if self.verdict is Verdict.ESCAPES and not self.path:
            raise ProblemError("path", "an escape needs its path")
        if (self.verdict is Verdict.UNKNOWN) != (self.reason is not None):
            raise ProblemError("reason", "a reason is given exactly when the verdict is unknown")

    def stats(self) -> dict[str, Any]:
        return {"reason": None if self.reason is None else self.reason.value,
                "cells_visited": self.cells_visited, "cells_blocked": self.cells_blocked,
                "cells_free": self.cells_free, "cells_mixed": self.cells_mixed,
                "cell_size": self.cell_size, "cell_angle": self.cell_angle,
                "memory_bytes": self.memory_bytes, "start_clearance": self.start_clearance,
                "path_clearance": self.path_clearance, "levels": [dict(v) for v in self.levels]}


def default_resolution(problem: Problem) -> float:
    """The finest cube edge [m] refined to by default."""
    model = ObjectModel.of(problem.object)
    if model.kind == "sphere":
        return model.radius / 40.0
    return 0.125 * float(problem.hand.finger_radius)


def prove(problem: Problem, theta: Any, pose: Pose, *, budget: int | None = None,
          resolution: float | None = None,
          progress: Callable[[str], None] | None = None) -> CSpaceProof:
    """Prove the object caged, or escaping, at joint angles θ̄ (L,) [rad] and ``pose``.

    Args:
        problem: the hand and the object (sphere, disk or torus).
        theta: (L,) joint angles [rad].
        pose: the object's start pose.
        budget: the most cells to visit over all levels (default
            :data:`DEFAULT_CELL_BUDGET`).
        resolution: the finest cube edge [m] (default :func:`default_resolution`).
        progress: called with a line of text per level, or None.
    """
    began = time.perf_counter()
    hand = problem.hand
    theta = hand.check_theta(theta)
    model = ObjectModel.of(problem.object)
    shape = HandShape.of(hand, theta)
    bounds = PoseBounds(shape, model)
    budget = DEFAULT_CELL_BUDGET if budget is None else int(budget)
    resolution = default_resolution(problem) if resolution is None else float(resolution)
    position = np.asarray(pose.position, dtype=float)
    axis = pose.rotation[:, 2].copy()
    tight = 1e-7
    start_c = float(bounds.lower(position[None], axis[None], tight)[0])
    proof: dict[str, Any] = {"cells_visited": 0, "levels": [], "start_clearance": start_c}

    def finish(verdict: Verdict, reason: UnknownReason | None, last: tuple[Grid, Flood] | None,
               path: tuple[Pose, ...] = (), path_c: float | None = None,
               capture: Capture | None = None) -> CSpaceProof:
        counts = last[1].counts() if last else {"blocked": 0, "free": 0, "mixed": 0}
        grid = last[0] if last else None
        peak = max((lv["cells"] for lv in proof["levels"]), default=0)
        return CSpaceProof(verdict, reason, proof["cells_visited"], counts["blocked"],
                           counts["free"], counts["mixed"], grid.edge if grid else 0.0,
                           float(grid.axes.radius.max()) if grid and model.oriented else 0.0,
                           2 * peak * BYTES_PER_CELL, time.perf_counter() - began, path, path_c,
                           capture, start_c, tuple(proof["levels"]))

    if not start_c > 0.0:
        return finish(Verdict.UNKNOWN, UnknownReason.START_COLLIDES, None)
    exits = Exits(bounds, model)
    try:
        slide = straight_slide(problem, shape, bounds, exits, pose, start_c)
        if slide is not None:
            return finish(Verdict.ESCAPES, None, None, slide[0], slide[1])
        last: tuple[Grid, Flood] | None = None
        for grid in levels(bounds, model, resolution):
            visited = flood(grid, bounds, exits, grid.locate(position, axis),
                            budget=budget - proof["cells_visited"], parent=last)
            proof["cells_visited"] += len(visited.keys)
            counts = visited.counts()
            proof["levels"].append({"cell_size": grid.edge,
                                    "cell_angle": float(grid.axes.radius.max()),
                                    "cells": len(visited.keys), "evaluated": visited.evaluated,
                                    **counts, "leaks": visited.exit_key is not None,
                                    "time_s": time.perf_counter() - began})
            if progress is not None:
                angle = math.degrees(float(grid.axes.radius.max()))
                progress(f"cells {grid.edge * 1e3:.2f} mm x {angle:.2f} deg: "
                         f"{len(visited.keys)} visited ({counts['blocked']} blocked, "
                         f"{counts['mixed']} mixed, {counts['free']} free)"
                         + (", leaks" if visited.exit_key is not None else ""))
            last = (grid, visited)
            if visited.exhausted:
                return finish(Verdict.CAGED, None, last,
                              capture=capture_of(grid, visited, position, axis, model))
            if visited.over_budget:
                return finish(Verdict.UNKNOWN, UnknownReason.BUDGET, last)
            assert visited.exit_key is not None
            escape = chain_escape(problem, shape, bounds, exits, grid, visited, pose, start_c)
            if escape is not None:
                return finish(Verdict.ESCAPES, None, last, escape[0], escape[1])
        return finish(Verdict.UNKNOWN, UnknownReason.RESOLUTION, last)
    except KeyboardInterrupt:
        return finish(Verdict.UNKNOWN, UnknownReason.INTERRUPTED, None)


def levels(bounds: PoseBounds, model: ObjectModel, resolution: float) -> Iterator[Grid]:
    """The grids from coarse to fine: Δ halves per level; the first level's Δ is
    half the thinnest wall the object meets (or 1/16 of the box)."""
    rho = model.rho
    lo = bounds.box_lo - rho
    hi = bounds.box_hi + rho
    finger = bounds.shape.finger_radius
    wall = {"sphere": model.radius + finger, "disk": finger,
            "torus": model.tube + finger}[model.kind]
    delta = min(COARSEST * wall, float((hi - lo).max()) / 16.0)
    if model.oriented:
        edge = delta / math.sqrt(3.0)  # half of Δ from the cube, half from the cap
        first = level_for(0.5 * delta / rho)
    else:
        edge, first = 2.0 * delta / math.sqrt(3.0), -1
    pad = edge
    origin = lo - pad
    # The palm's plane z = 0 is a grid plane at every level (for the palm wall).
    below = math.ceil(-float(origin[2]) / edge) if origin[2] < 0.0 else 0
    origin[2] = -below * edge
    counts = np.ceil((hi + pad - origin) / edge).astype(np.int64)
    palm = bounds.polygon if model.kind in ("sphere", "disk") and below > 0 else None
    level = 0
    while True:
        axes = axis_cells(first + level) if model.oriented else single_orientation()
        yield Grid(origin, edge / 2 ** level, counts * 2 ** level, axes, model,
                   palm=palm, palm_plane=below * 2 ** level)
        if edge / 2 ** (level + 1) < resolution * (1.0 - 1e-9):
            return
        level += 1


# --- escape paths ------------------------------------------------------------------------

def _poses_along(start: Pose, positions: FloatArray, axes: FloatArray) -> list[Pose]:
    """Poses through (P, 3) positions whose axes follow (P, 3) axis lines, each
    turned from the previous by the smallest rotation (the sign of each line chosen
    nearest the previous axis)."""
    out = [start]
    q = np.array(start.quaternion, dtype=float)
    current = start.rotation[:, 2].copy()
    for p, n in zip(positions, axes, strict=True):
        n = n if float(n @ current) >= 0.0 else -n
        q = quaternion_multiply(rotation_between(current, n), q)
        q /= np.linalg.norm(q)
        current = n
        out.append(Pose(p, q))
    return out


def screen(bounds: PoseBounds, model: ObjectModel, poses: list[Pose], tolerance: float,
           max_points: int = 200_000) -> bool:
    """Vectorised pre-check of a path with the bounds here (the proof is the
    independent re-check after it): consecutive poses whose clearance lower bounds
    sum to more than the largest point motion between them; failing pieces are
    bisected."""
    positions = np.array([p.position for p in poses], dtype=float)
    axes = np.array([p.rotation[:, 2] for p in poses], dtype=float)
    lower = bounds.lower(positions, axes, tolerance)
    # Each round bounds only the new midpoints. A piece still failing once it is
    # shorter than 1e-9 m grazes the hand: no proof (a path touching the hand
    # would otherwise be bisected towards the contact point for ever).
    while len(positions) <= max_points:
        if np.any(lower <= 0.0):
            return False
        cosine = np.abs(np.einsum("ij,ij->i", axes[:-1], axes[1:]))
        motion = (np.linalg.norm(np.diff(positions, axis=0), axis=1)
                  + model.rho * np.arccos(np.clip(cosine, 0.0, 1.0)))
        bad = np.nonzero(lower[:-1] + lower[1:] <= motion)[0]
        if bad.size == 0:
            return True
        if float(motion[bad].min()) < 1e-9:
            return False
        sign = np.where(np.einsum("ij,ij->i", axes[bad], axes[bad + 1]) >= 0.0, 1.0, -1.0)
        mid_axes = axes[bad] + sign[:, None] * axes[bad + 1]
        mid_axes /= np.linalg.norm(mid_axes, axis=1, keepdims=True)
        mid = 0.5 * (positions[bad] + positions[bad + 1])
        positions = np.insert(positions, bad + 1, mid, axis=0)
        axes = np.insert(axes, bad + 1, mid_axes, axis=0)
        lower = np.insert(lower, bad + 1, bounds.lower(mid, mid_axes, tolerance))
    return False


def _prove_path(problem: Problem, shape: HandShape, bounds: PoseBounds, poses: list[Pose],
                start_c: float) -> tuple[tuple[Pose, ...], float] | None:
    tolerance = max(min(0.25 * start_c, 1e-4), 1e-8)
    if not screen(bounds, bounds.model, poses, tolerance):
        return None
    clearance, _ = recheck_poses(shape, problem.object, np.array([p.position for p in poses]),
                                 np.array([p.quaternion for p in poses]), tolerance)
    if not clearance > 0.0:
        return None
    return tuple(poses), clearance


def _exit_tail(exits: Exits, bounds: PoseBounds, pose: Pose) -> list[Pose]:
    """From a pose in the exit region, one straight move well clear of the hand."""
    direction = exits.exit_direction(np.asarray(pose.position), pose.rotation[:, 2])
    if direction is None:
        return []
    far = float(np.linalg.norm(bounds.box_hi - bounds.box_lo)) + 2.0 * exits.model.rho
    return [Pose(np.asarray(pose.position) + far * direction, pose.quaternion)]


def straight_slide(problem: Problem, shape: HandShape, bounds: PoseBounds, exits: Exits,
                   pose: Pose, start_c: float) -> tuple[tuple[Pose, ...], float] | None:
    """The cheap first try: straight translations out of the hand (26 grid
    directions, away from the hand's centre, and through the hand's mirror planes:
    between adjacent fingers and over each finger, level and 45° up or down),
    each ending in the exit region."""
    position = np.asarray(pose.position, dtype=float)
    grid = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                     if (i, j, k) != (0, 0, 0)], dtype=float)
    hub = 0.5 * (bounds.box_lo + bounds.box_hi)
    away = position - hub
    directions = [away] if np.linalg.norm(away) > 1e-9 else []
    directions += list(grid)
    bases = np.asarray(problem.hand.base_angles, dtype=float)
    for angle in np.concatenate([bases, bases + np.pi / problem.hand.fingers]):
        for rise in (0.0, 1.0, -1.0):
            directions.append(np.array([math.cos(angle), math.sin(angle), rise]))
    far = float(np.linalg.norm(bounds.box_hi - bounds.box_lo)) + 2.0 * exits.model.rho
    unit = np.array([d / np.linalg.norm(d) for d in directions])
    # Cheap rejection, all slides at once: a slide with a sample whose clearance bound
    # is not positive cannot be proven free.
    s = np.linspace(0.0, 1.0, 65)[1:]
    samples = position + far * s[None, :, None] * unit[:, None, :]
    axis = pose.rotation[:, 2]
    tolerance = max(min(0.25 * start_c, 1e-4), 1e-8)
    lower = bounds.lower(samples.reshape(-1, 3), np.tile(axis, (samples.size // 3, 1)),
                         tolerance).reshape(len(unit), -1)
    candidates = []
    for d in unit[np.all(lower > 0.0, axis=1)]:
        end = Pose(position + far * d, pose.quaternion)
        if exits.exit_direction(np.asarray(end.position), end.rotation[:, 2]) is not None:
            candidates.append([pose, end])
    for path in candidates:
        proven = _prove_path(problem, shape, bounds, path, start_c)
        if proven is not None:
            return proven
    return None


def chain_escape(problem: Problem, shape: HandShape, bounds: PoseBounds, exits: Exits,
                 grid: Grid, visited: Flood, pose: Pose, start_c: float
                 ) -> tuple[tuple[Pose, ...], float] | None:
    """An escape along the flood's chain of cells from the start to the exit cell
    it reached: through the cells' centres, shortcut greedily, then re-checked."""
    assert visited.exit_key is not None
    keys = np.array(visited.chain(visited.exit_key)[1:], dtype=np.int64)
    if keys.size == 0:
        return None
    cells = grid.cells(keys)
    positions, axes = grid.centres(cells)
    poses = _poses_along(pose, positions, axes)
    tail = _exit_tail(exits, bounds, poses[-1])
    if not tail:
        # The exit cell's centre is not itself in E: leave along the box side it is nearest.
        far = float(np.linalg.norm(bounds.box_hi - bounds.box_lo)) + 2.0 * exits.model.rho
        last = np.asarray(poses[-1].position)
        gaps = np.concatenate([bounds.box_hi - last, last - bounds.box_lo])
        k = int(np.argmin(gaps))
        direction = np.zeros(3)
        direction[k % 3] = 1.0 if k < 3 else -1.0
        tail = [Pose(last + far * direction, poses[-1].quaternion)]
    path = _shortcut(bounds, poses + tail, start_c)
    return _prove_path(problem, shape, bounds, path, start_c)


def _shortcut(bounds: PoseBounds, poses: list[Pose], start_c: float) -> list[Pose]:
    """Greedy: from each kept pose jump to the farthest later pose that screens."""
    tolerance = max(min(0.25 * start_c, 1e-4), 1e-8)
    kept = [0]
    while kept[-1] < len(poses) - 1:
        i = kept[-1]
        for j in range(len(poses) - 1, i, -1):
            if j == i + 1 or screen(bounds, bounds.model, [poses[i], poses[j]], tolerance,
                                    max_points=4096):
                kept.append(j)
                break
    return [poses[k] for k in kept]


# --- the capture region ------------------------------------------------------------------

def capture_of(grid: Grid, visited: Flood, position: FloatArray, axis: FloatArray,
               model: ObjectModel) -> Capture:
    """The capture region of a complete component (module docstring)."""
    start = grid.locate(position, axis)
    cells = grid.cells(visited.keys)
    open_ = visited.classes != BLOCKED
    same_o = open_ & (cells[:, 3] == start[3])
    cubes = cells[same_o, :3]
    low, high = cubes.min(axis=0) - 1, cubes.max(axis=0) + 1
    dense = np.zeros(tuple(high - low + 1), dtype=bool)
    dense[tuple((cubes - low).T)] = True
    missing = np.argwhere(~dense) + low
    box_lo = grid.origin + grid.edge * missing
    gap = np.maximum(np.maximum(box_lo - position, position - (box_lo + grid.edge)), 0.0)
    translation = float(np.linalg.norm(gap, axis=1).min())
    volume = float(len(cubes)) * grid.edge ** 3
    if not model.oriented:
        return Capture(translation, None, volume, None)
    same_t = open_ & np.all(cells[:, :3] == start[:3], axis=1)
    inside = np.zeros(grid.axes.count, dtype=bool)
    inside[cells[same_t, 3]] = True
    angles = grid.axes.angle_to(axis) - grid.axes.radius
    rotation = float(np.maximum(angles[~inside], 0.0).min()) if (~inside).any() else 0.5 * math.pi
    solid = float(grid.axes.solid_angle()[inside].sum())
    return Capture(translation, rotation, volume, solid)


__all__ = ["DEFAULT_CELL_BUDGET", "CSpaceProof", "Capture", "UnknownReason", "default_resolution",
           "prove"]
