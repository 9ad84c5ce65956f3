"""A sound voxel test of a sphere cage in the 3-D C-space of its centre.

The C-obstacle is the set of centres c whose clearance
``f(c) = min over bodies (dist(c, body core) − R_body)`` is ≤ 0, with
``R = r + r_f`` for a finger link (a capsule of radius r_f around its segment)
and ``R = r`` for the palm polygon (distances from :mod:`.geometry`, our own).
``f`` is 1-Lipschitz, so a voxel with centre c and half-diagonal h is

* wholly blocked when ``f(c) ≤ −h`` — every centre in it collides;
* wholly free when ``f(c) > h`` — no centre in it collides;
* ambiguous otherwise.

The box is the hand's bounding box grown by ``R`` plus two coarse voxels, so
every boundary voxel is wholly free and everything beyond the box is free
(points there are farther than R from the convex hull of the bodies).

* **Cage proof.** A free motion of the centre visits a chain of closed voxels,
  each containing a free point (so not wholly blocked), consecutive ones
  sharing a point: a 26-connected chain. If the start's 26-connected component
  of not-wholly-blocked voxels has no boundary voxel, no motion leaves the box.
* **Escape proof.** Wholly free voxels are convex and free: the straight
  segment between the centres of two 26-adjacent ones lies in their union. A
  26-connected chain of them from the start to the boundary is an escape. The
  path returned runs from the start to the first voxel outside the hand's
  bounding ball grown by r, then straight away from the ball (where the sphere
  cannot touch the hand); it is shortcut, then re-checked with exact distances
  (:func:`segment_clearance`).
* Otherwise **unknown**: halve the voxels, evaluating only the children of
  ambiguous voxels in the start's component (children of decided voxels
  inherit: a part of a wholly blocked/free voxel is so too), until the
  resolution or the budget (voxels in the grid) is reached.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage

from cageopt._validate import FloatArray
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import RELATIVE, SAFETY
from cageopt.verify.report import Verdict

BLOCKED, AMBIGUOUS, FREE = np.int8(0), np.int8(1), np.int8(2)
_STRUCTURE = np.ones((3, 3, 3), dtype=bool)  # 26-connectivity
#: Voxels per axis of the coarsest grid along the box's longest side.
COARSE_VOXELS = 24
_CHUNK = 1 << 18


@dataclass(frozen=True)
class Level:
    """One resolution of the voxel test.

    Attributes:
        voxel: voxel edge [m].
        shape: grid shape.
        blocked, free, ambiguous: voxel counts by class.
        evaluated: voxels whose clearance was computed at this level.
        time_s: wall time to build (evaluate) the level [s].
    """

    voxel: float
    shape: tuple[int, int, int]
    blocked: int
    free: int
    ambiguous: int
    evaluated: int
    time_s: float


@dataclass(frozen=True)
class VoxelResult:
    """Outcome of :func:`voxel_verdict`.

    Attributes:
        verdict: caged / escapes (both proofs) or unknown.
        voxel: edge of the last voxel grid used [m].
        path: (P, 3) sphere centres from the start to outside [m] (empty
            unless the sphere escapes); consecutive centres are joined by
            straight, re-checked collision-free segments.
        path_clearance: smallest exact clearance along the path [m] (> 0), or None.
        start_clearance: exact clearance of the start [m].
        levels: per-resolution statistics.
    """

    verdict: Verdict
    voxel: float
    path: FloatArray
    path_clearance: float | None
    start_clearance: float
    levels: tuple[Level, ...]

    def __post_init__(self) -> None:
        path = np.array(self.path, dtype=float).reshape(-1, 3)
        path.setflags(write=False)
        object.__setattr__(self, "path", path)

    def stats(self) -> dict[str, Any]:
        return {
            "start_clearance": self.start_clearance,
            "path_clearance": self.path_clearance,
            "levels": [
                {"voxel": lv.voxel, "shape": list(lv.shape), "blocked": lv.blocked,
                 "free": lv.free, "ambiguous": lv.ambiguous, "evaluated": lv.evaluated,
                 "time_s": lv.time_s}
                for lv in self.levels
            ],
        }


def clearances(shape: HandShape, radius: float, centres: FloatArray) -> FloatArray:
    """Exact clearance f [m] of spheres at (M, 3) ``centres``, in chunks."""
    out = np.empty(len(centres))
    for begin in range(0, len(centres), _CHUNK):
        out[begin:begin + _CHUNK] = shape.sphere_clearance(centres[begin:begin + _CHUNK], radius)
    return out


def segment_clearance(shape: HandShape, radius: float, a: FloatArray, b: FloatArray,
                      spacing: float, max_samples: int = 4096) -> float:
    """A proven lower bound... or −inf: the smallest exact clearance [m] at samples
    along the segment a–b when the samples prove the whole segment free.

    With samples at spacing δ and clearances f_i, f_{i+1} at the ends of a
    piece, every point of the piece is within δ of one end by a split δ_a + δ_b
    = δ, so ``f_i + f_{i+1} > δ`` (and f > 0) makes the piece free (f is
    1-Lipschitz). The sampling is refined fourfold until that holds everywhere
    or ``max_samples`` is exceeded (then −inf: not proven).
    """
    length = float(np.linalg.norm(b - a))
    count = max(1, math.ceil(length / max(spacing, SAFETY)))
    while count <= max_samples:
        s = np.linspace(0.0, 1.0, count + 1)[:, None]
        f = clearances(shape, radius, a + s * (b - a))
        step = length / count
        if np.all(f > 0.0) and np.all(f[:-1] + f[1:] > step):
            return float(f.min())
        if np.any(f <= 0.0):
            return -np.inf
        count *= 4
    return -np.inf


class _Grid:
    """A voxel grid over a fixed box: origin [m], voxel edge [m], classes."""

    def __init__(self, origin: FloatArray, voxel: float, classes: np.ndarray) -> None:
        self.origin, self.voxel, self.classes = origin, voxel, classes

    @property
    def half_diagonal(self) -> float:
        return 0.5 * math.sqrt(3.0) * self.voxel

    def centres(self, index: np.ndarray) -> FloatArray:
        return self.origin + self.voxel * (np.asarray(index, dtype=float) + 0.5)

    def classify(self, f: FloatArray) -> np.ndarray:
        h = self.half_diagonal
        return np.where(f <= -h, BLOCKED, np.where(f > h, FREE, AMBIGUOUS)).astype(np.int8)

    def index_of(self, point: FloatArray) -> tuple[int, int, int]:
        index = np.floor((point - self.origin) / self.voxel).astype(int)
        index = np.clip(index, 0, np.array(self.classes.shape) - 1)
        return (int(index[0]), int(index[1]), int(index[2]))

    def boundary(self) -> np.ndarray:
        mask = np.zeros(self.classes.shape, dtype=bool)
        mask[[0, -1], :, :] = True
        mask[:, [0, -1], :] = True
        mask[:, :, [0, -1]] = True
        return mask


def voxel_verdict(shape: HandShape, radius: float, start: FloatArray, *, resolution: float,
                  budget: int, want_path: bool = True,
                  progress: Callable[[str], None] | None = None) -> VoxelResult:
    """Prove the sphere of ``radius`` [m] at centre ``start`` (3,) caged or escaping.

    Args:
        shape: the hand's geometry at the configuration.
        radius: sphere radius [m].
        start: (3,) the sphere's centre [m].
        resolution: the finest voxel edge to refine to [m].
        budget: the most voxels a grid may have (memory and time bound).
        want_path: whether to construct (and re-check) the escape path; without
            it an escape is still proven by the labelling alone.
        progress: called with a line of text after each level (or None).
    """
    start = np.asarray(start, dtype=float)
    start_f = float(clearances(shape, radius, start[None])[0])
    if start_f <= 0.0:  # the start pose itself collides: nothing to prove
        return VoxelResult(Verdict.UNKNOWN, resolution, np.zeros((0, 3)), None, start_f, ())
    began = time.perf_counter()
    # Near contact no free voxel is in sight of the start: back off first.
    retreat = _retreat(shape, radius, start, start_f, 2.0 * resolution)
    grow = radius + shape.finger_radius
    points = np.concatenate([shape.vertices, start[None]])
    extent = float((points.max(axis=0) - points.min(axis=0)).max()) + 2.0 * grow
    voxel = max(extent / COARSE_VOXELS, resolution)
    low = points.min(axis=0) - grow - 2.0 * voxel
    counts = np.ceil((points.max(axis=0) + grow + 2.0 * voxel - low) / voxel).astype(int)
    grid = _Grid(low, voxel, np.empty(tuple(counts), dtype=np.int8))
    index = np.indices(grid.classes.shape).reshape(3, -1).T
    f = clearances(shape, radius, grid.centres(index))
    grid.classes = grid.classify(f).reshape(grid.classes.shape)
    evaluated = f.size
    levels: list[Level] = []
    while True:
        levels.append(_level_stats(grid, evaluated, time.perf_counter() - began))
        if progress is not None:
            lv = levels[-1]
            progress(f"voxel {lv.voxel:.5f} m: {lv.blocked} blocked, {lv.free} free, "
                     f"{lv.ambiguous} ambiguous")
        labels, _ = ndimage.label(grid.classes != BLOCKED, structure=_STRUCTURE)
        start_label = labels[grid.index_of(start)]
        boundary = grid.boundary()
        if start_label == 0 or start_label not in np.unique(labels[boundary]):
            # A voxel holding the (free) start is never wholly blocked, so 0 cannot happen;
            # kept as a guard. Not reaching the boundary: a proof.
            return VoxelResult(Verdict.CAGED, grid.voxel, np.zeros((0, 3)), None, start_f,
                               tuple(levels))
        component = labels == start_label
        del labels
        escape = _escape(shape, radius, retreat, grid, boundary, want_path)
        if escape is not None:
            path, path_f = escape
            return VoxelResult(Verdict.ESCAPES, grid.voxel, path, path_f, start_f, tuple(levels))
        if grid.voxel / 2.0 < resolution * (1.0 - RELATIVE) or grid.classes.size * 8 > budget:
            return VoxelResult(Verdict.UNKNOWN, grid.voxel, np.zeros((0, 3)), None, start_f,
                               tuple(levels))
        began = time.perf_counter()
        grid, evaluated = _refine(shape, radius, grid, component)


def _level_stats(grid: _Grid, evaluated: int, elapsed: float) -> Level:
    counts = np.bincount(grid.classes.ravel(), minlength=3)
    shape = grid.classes.shape
    return Level(grid.voxel, (int(shape[0]), int(shape[1]), int(shape[2])), int(counts[0]),
                 int(counts[2]), int(counts[1]), int(evaluated), elapsed)


def _refine(shape: HandShape, radius: float, grid: _Grid, component: np.ndarray
            ) -> tuple[_Grid, int]:
    """Halve the voxels; only children of ambiguous voxels in the start's component
    are evaluated (the others cannot be reached, or inherit their class)."""
    def up(array: np.ndarray) -> np.ndarray:
        return array.repeat(2, axis=0).repeat(2, axis=1).repeat(2, axis=2)

    children = _Grid(grid.origin, 0.5 * grid.voxel, up(grid.classes))
    todo = np.nonzero(up((grid.classes == AMBIGUOUS) & component))
    index = np.stack(todo, axis=1)
    f = clearances(shape, radius, children.centres(index))
    children.classes[todo] = children.classify(f)
    return children, int(f.size)


def _retreat(shape: HandShape, radius: float, start: FloatArray, start_f: float, target: float
             ) -> FloatArray:
    """(P, 3) proven-free straight moves from the start up the clearance's
    gradient until the clearance reaches ``target`` [m] (at most 8 moves; fewer
    when no move helps). The first point is the start."""
    points, f = [start], start_f
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    for _ in range(8):
        if f >= target:
            break
        p = points[-1]
        step = 0.25 * target
        around = clearances(shape, radius, p + step * axes)
        gradient = (around[:3] - around[3:]) / (2.0 * step)
        if np.linalg.norm(gradient) < 1e-3:
            break
        direction = gradient / np.linalg.norm(gradient)
        for length in (target, 0.5 * target, 0.25 * target):
            q = p + length * direction
            fq = float(clearances(shape, radius, q[None])[0])
            if fq > f and segment_clearance(shape, radius, p, q, length / 16.0) > 0.0:
                points.append(q)
                f = fq
                break
        else:
            break
    return np.array(points)


def _escape(shape: HandShape, radius: float, retreat: FloatArray, grid: _Grid,
            boundary: np.ndarray, want_path: bool) -> tuple[FloatArray, float] | None:
    """An escape through wholly free voxels (its path and smallest clearance, or
    an empty path when not wanted), or None. ``retreat`` are the start and the
    proven-free moves away from contact that lead to the point the voxels are
    entered from."""
    start = retreat[-1]
    start_f = float(clearances(shape, radius, start[None])[0])
    free = grid.classes == FREE
    # Seeds: free voxels whose centre the start sees within its clearance ball
    # (the segment start → centre stays within start_f of the start: free).
    reach = max(1, min(3, math.ceil(start_f / grid.voxel)))
    centre_index = np.array(grid.index_of(start))
    offsets = np.indices((2 * reach + 1,) * 3).reshape(3, -1).T - reach
    near = centre_index + offsets
    near = near[np.all((near >= 0) & (near < np.array(free.shape)), axis=1)]
    near = near[free[tuple(near.T)]]
    near = near[np.linalg.norm(grid.centres(near) - start, axis=1) < start_f]
    if near.size == 0:
        return None
    labels, _ = ndimage.label(free, structure=_STRUCTURE)
    outside = set(np.unique(labels[boundary & free]).tolist())
    if not outside & set(labels[tuple(near.T)].tolist()):
        return None
    del labels
    if not want_path:
        return np.zeros((0, 3)), float("nan")
    # Target: a free voxel whose centre lies outside the hand's bounding ball grown
    # by the radius (or on the box boundary): from there straight away from the
    # ball's centre the sphere never touches the hand.
    hub, reach_radius = shape.bounding_sphere()
    axes = [grid.origin[k] + grid.voxel * (np.arange(free.shape[k]) + 0.5) - hub[k]
            for k in range(3)]
    squared = (axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2
               + axes[2][None, None, :] ** 2)
    targets = boundary | (squared > (reach_radius + radius) ** 2)
    cells = _bfs(free, near, targets)
    centres = grid.centres(cells)
    away = centres[-1] - hub
    away /= np.linalg.norm(away)
    far = centres[-1] + away * (reach_radius + 2.0 * radius)
    path = np.concatenate([start[None], centres, far[None]])
    path = np.concatenate([retreat[:-1], _shortcut(shape, radius, path, grid.voxel)])
    path_f = min(segment_clearance(shape, radius, a, b, grid.voxel)
                 for a, b in itertools.pairwise(path))
    if not path_f > 0.0:
        # The voxel argument already proves the chain; the dense re-check is a
        # second, independent one and must agree (it can only fail by needing
        # more samples than allowed, e.g. through a barely free voxel corner).
        return None
    return path, path_f


def _bfs(free: np.ndarray, seeds: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """(P, 3) voxel indices of a shortest 26-connected free chain from a seed to a
    target, by a vectorised breadth-first search (frontier by frontier)."""
    padded = np.pad(free, 1)
    goal = np.pad(targets & free, 1).ravel()
    dims = padded.shape
    strides = np.array([dims[1] * dims[2], dims[2], 1])
    offsets = NEIGHBOURS @ strides
    passable = padded.ravel()
    parent = np.full(passable.size, -1, dtype=np.int64)
    stamp = np.zeros(passable.size, dtype=np.int64)
    frontier = np.ravel_multi_index(tuple((seeds + 1).T), dims)
    parent[frontier] = frontier
    found = -1
    while frontier.size:
        hits = frontier[goal[frontier]]
        if hits.size:
            found = int(hits[0])
            break
        candidates = (frontier[:, None] + offsets[None, :]).ravel()
        origins = np.repeat(frontier, offsets.size)
        keep = passable[candidates] & (parent[candidates] < 0)
        candidates, origins = candidates[keep], origins[keep]
        # Deduplicate in O(k): the last write of each candidate's position wins.
        order = np.arange(candidates.size)
        stamp[candidates] = order
        unique = stamp[candidates] == order
        frontier = candidates[unique]
        parent[frontier] = origins[unique]
    if found < 0:
        raise AssertionError("labelled as connected but no chain found")
    chain = [found]
    while parent[chain[-1]] != chain[-1]:
        chain.append(int(parent[chain[-1]]))
    cells = np.stack(np.unravel_index(np.array(chain[::-1]), dims), axis=1) - 1
    return cells


def _shortcut(shape: HandShape, radius: float, path: FloatArray, spacing: float,
              lookahead: int = 48) -> FloatArray:
    """Greedy shortcutting: from each kept point, jump to the farthest of the
    next ``lookahead`` points joined by a proven-free straight segment."""
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        for j in range(min(len(path) - 1, i + lookahead), i, -1):
            if j == i + 1 or segment_clearance(shape, radius, path[i], path[j], spacing) > 0.0:
                kept.append(j)
                break
    return path[kept]
