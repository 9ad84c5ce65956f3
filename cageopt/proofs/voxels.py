"""A sound voxel test of a sphere cage in the 3-D C-space of its centre.

The C-obstacle is the set of centres c whose clearance
``f(c) = min over bodies (dist(c, body core) − R_body)`` is ≤ 0, with
``R = r + r_f`` for a finger link (a capsule of radius r_f around its segment)
and ``R = r`` for the palm polygon (distances of :mod:`cageopt.geometry`, our own).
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
  of not-wholly-blocked voxels (the flood of :mod:`.flood`) has no boundary
  voxel, no motion leaves the box.
* **Escape proof.** Wholly free voxels are convex and free: the straight
  segment between the centres of two 26-adjacent ones lies in their union. A
  26-connected chain of them from the start to the boundary is an escape. The
  path returned runs from the start to the first voxel outside the hand's
  bounding ball grown by r, then straight away from the ball (where the sphere
  cannot touch the hand); it is shortcut, then re-checked with exact distances
  (:func:`.paths.recheck`). A bracket's tests, which need no path, take the
  chain of free voxel centres as it is: the voxel argument proves it.
* Otherwise **unknown**: halve the voxels, evaluating only the children of
  ambiguous voxels (children of decided voxels inherit: a part of a wholly
  blocked/free voxel is so too), until the resolution or the budget (voxels
  in the grid) is reached.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import CONTACT_ACCURACY, RELATIVE
from cageopt.objects import IDENTITY_QUATERNION, Pose, Sphere
from cageopt.proofs.flood import BLOCKED, FREE, MIXED, DenseRegion, End, flood, unique_keys
from cageopt.proofs.paths import State, recheck, retreat
from cageopt.proofs.result import Method, Proof, Reason, Verdict

AMBIGUOUS = MIXED
#: Voxels per axis of the coarsest grid along the box's longest side.
COARSE_VOXELS = 24
_CHUNK = 1 << 18
#: Voxels a best-first flood expands at a time.
_BATCH = 4096
_IDENTITY = np.array(IDENTITY_QUATERNION)


@dataclass(frozen=True)
class VoxelLevel:
    """One resolution of the voxel test: voxel edge [m], grid shape, voxel
    counts by class, voxels evaluated, wall time to build it [s]."""

    voxel: float
    shape: tuple[int, int, int]
    blocked: int
    free: int
    ambiguous: int
    evaluated: int
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {"voxel": self.voxel, "shape": list(self.shape), "blocked": self.blocked,
                "free": self.free, "ambiguous": self.ambiguous, "evaluated": self.evaluated,
                "time_s": self.time_s}


@dataclass(frozen=True)
class VoxelDetails:
    """The voxel test's numbers: the start's exact clearance [m], and per level."""

    start_clearance: float
    levels: tuple[VoxelLevel, ...] = ()

    def summary(self, proof: Proof) -> str:
        last = self.levels[-1] if self.levels else None
        return ("no voxels (the start collides)" if last is None else
                f"{len(self.levels)} grids, the last of {last.voxel:.5f} m voxels")

    def to_json(self, proof: Proof) -> dict[str, Any]:
        return {"start_clearance": self.start_clearance, "path_clearance": proof.path_clearance,
                "levels": [level.to_json() for level in self.levels]}


def clearances(shape: HandShape, radius: float, centres: FloatArray) -> FloatArray:
    """Exact clearance f [m] of spheres at (M, 3) ``centres``, in chunks."""
    out = np.empty(len(centres))
    for begin in range(0, len(centres), _CHUNK):
        out[begin:begin + _CHUNK] = shape.sphere_clearance(centres[begin:begin + _CHUNK], radius)
    return out


class _Grid:
    """A voxel grid over a fixed box: origin [m], voxel edge [m], classes. The
    flood keys a voxel by its flat index in the grid padded by one blocked
    layer (so a step never leaves the array; :meth:`pad`)."""

    def __init__(self, origin: FloatArray, voxel: float, classes: np.ndarray) -> None:
        self.origin, self.voxel, self.classes = origin, voxel, classes

    @property
    def half_diagonal(self) -> float:
        return 0.5 * math.sqrt(3.0) * self.voxel

    def centres(self, index: np.ndarray) -> FloatArray:
        return self.origin + self.voxel * (np.asarray(index, dtype=float) + 0.5)

    def classify_clearances(self, f: FloatArray) -> np.ndarray:
        h = self.half_diagonal
        return np.where(f <= -h, BLOCKED, np.where(f > h, FREE, AMBIGUOUS)).astype(np.int8)

    def index_of(self, point: FloatArray) -> tuple[int, int, int]:
        index = np.floor((point - self.origin) / self.voxel).astype(int)
        index = np.clip(index, 0, np.array(self.classes.shape) - 1)
        return (int(index[0]), int(index[1]), int(index[2]))

    def pad(self) -> None:
        """Set up the flood's keys for the current classes."""
        self.padded = np.pad(self.classes, 1, constant_values=BLOCKED).ravel()
        dims = np.array(self.classes.shape) + 2
        self.offsets = NEIGHBOURS @ np.array([dims[1] * dims[2], dims[2], 1])

    def key(self, index: np.ndarray) -> np.ndarray:
        return np.ravel_multi_index(tuple((np.asarray(index) + 1).T),
                                    tuple(np.array(self.classes.shape) + 2))

    def index(self, keys: np.ndarray) -> np.ndarray:
        dims = tuple(np.array(self.classes.shape) + 2)
        return np.stack(np.unravel_index(keys, dims), axis=1) - 1

    def to_boundary(self, keys: np.ndarray) -> FloatArray:
        """(M,) voxels to the grid's nearest side (0 on the boundary)."""
        index = self.index(keys)
        return np.minimum(index, np.array(self.classes.shape) - 1 - index).min(axis=1)

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        around = (keys[:, None] + self.offsets[None]).ravel()
        return around, np.repeat(np.arange(len(keys)), len(self.offsets))

    def region(self, starts: np.ndarray, parents: bool = False) -> DenseRegion:
        return DenseRegion(starts, len(self.padded), parents)


class _Voxels:
    """The voxels of a grid whose class is in ``passable`` as a :class:`~.flood.Space`
    (the others count as blocked)."""

    def __init__(self, grid: _Grid, passable: tuple[np.int8, ...]) -> None:
        self.grid, self.passable = grid, passable
        self.neighbours = grid.neighbours

    def classify(self, keys: np.ndarray) -> np.ndarray:
        classes = self.grid.padded[keys]
        return np.where(np.isin(classes, self.passable), classes, BLOCKED).astype(np.int8)


def _reaches_boundary(grid: _Grid, start: FloatArray) -> bool:
    """Whether the start's 26-connected component of voxels not wholly blocked
    holds a boundary voxel (flooded best first towards the boundary; complete
    otherwise: then no motion leaves the box)."""
    first = grid.key(np.array([grid.index_of(start)]))
    done = flood(_Voxels(grid, (AMBIGUOUS, FREE)), first, exit_gap=grid.to_boundary,
                 batch=_BATCH, region=grid.region(first))
    if done.end is End.INTERRUPTED:
        raise KeyboardInterrupt
    return done.end is End.EXIT


def _segment(shape: HandShape, sphere: Sphere, a: FloatArray, b: FloatArray) -> float:
    """The re-check of the straight move a → b of the sphere's centre: its
    smallest clearance bound [m], or −inf when not proven free."""
    value, _ = recheck(shape, sphere, [State(a, _IDENTITY), State(b, _IDENTITY)], 0.0,
                        CONTACT_ACCURACY)
    return value


def _coarse_grid(shape: HandShape, radius: float, start: FloatArray,
                 resolution: float) -> _Grid:
    """The coarsest grid, every voxel classified: the hand's box grown by the
    radius plus the finger radius and two voxels, so its boundary is free."""
    grow = radius + shape.finger_radius
    points = np.concatenate([shape.vertices, start[None]])
    extent = float((points.max(axis=0) - points.min(axis=0)).max()) + 2.0 * grow
    voxel = max(extent / COARSE_VOXELS, resolution)
    low = points.min(axis=0) - grow - 2.0 * voxel
    counts = np.ceil((points.max(axis=0) + grow + 2.0 * voxel - low) / voxel).astype(int)
    grid = _Grid(low, voxel, np.empty(tuple(counts), dtype=np.int8))
    index = np.indices(grid.classes.shape).reshape(3, -1).T
    f = clearances(shape, radius, grid.centres(index))
    grid.classes = grid.classify_clearances(f).reshape(grid.classes.shape)
    return grid


def _level(grid: _Grid, evaluated: int, elapsed: float) -> VoxelLevel:
    counts = np.bincount(grid.classes.ravel(), minlength=3)
    shape = grid.classes.shape
    return VoxelLevel(grid.voxel, (int(shape[0]), int(shape[1]), int(shape[2])),
                      int(counts[BLOCKED]), int(counts[FREE]), int(counts[AMBIGUOUS]),
                      int(evaluated), elapsed)


def _refine(shape: HandShape, radius: float, grid: _Grid) -> tuple[_Grid, int]:
    """Halve the voxels; only children of ambiguous voxels are evaluated (the
    others inherit their class: a part of a wholly blocked or free voxel is so
    too). The children's component from the start lies within their parents'
    (a path of children is one of their parents), so evaluating children
    outside it changes no verdict."""
    def up(array: np.ndarray) -> np.ndarray:
        return array.repeat(2, axis=0).repeat(2, axis=1).repeat(2, axis=2)

    children = _Grid(grid.origin, 0.5 * grid.voxel, up(grid.classes))
    todo = np.nonzero(up(grid.classes == AMBIGUOUS))
    index = np.stack(todo, axis=1)
    f = clearances(shape, radius, children.centres(index))
    children.classes[todo] = children.classify_clearances(f)
    return children, int(f.size)


def prove_voxels(problem: Any, theta: Any, pose: Pose, *, resolution: float, budget: int,
                 want_path: bool = True,
                 progress: Callable[[str], None] | None = None) -> Proof:
    """Prove the sphere of ``problem`` at ``pose`` caged or escaping at θ̄ (L,)
    [rad], refining the voxels to ``resolution`` [m] while a grid has at most
    ``budget`` voxels. ``want_path``: shortcut and re-check the escape path
    (without, the chain of free voxels is the path)."""
    began = time.perf_counter()
    shape = HandShape.of(problem.hand, problem.hand.check_theta(theta))
    sphere, radius = problem.object, float(problem.object.reach)
    start = np.asarray(pose.position, dtype=float)
    start_f = float(clearances(shape, radius, start[None])[0])
    levels: list[VoxelLevel] = []

    def proof(verdict: Verdict, voxel: float, reason: Reason | None = None,
              path: FloatArray | None = None, path_f: float | None = None) -> Proof:
        poses = () if path is None else tuple(Pose(p, pose.quaternion) for p in path)
        return Proof(verdict, Method.SPHERE_VOXELS, voxel, VoxelDetails(start_f, tuple(levels)),
                     poses, path_f, reason=reason, time_s=time.perf_counter() - began)

    if start_f <= 0.0:  # the start pose itself collides: nothing to prove
        return proof(Verdict.UNKNOWN, resolution, Reason.START_COLLIDES)
    voxel = resolution
    try:
        # Near contact no free voxel is in sight of the start: back off first.
        moves, _ = retreat(lambda points, _: clearances(shape, radius, points),
                           lambda p, q, _: _segment(shape, sphere, p, q) > 0.0,
                           start, start_f, 2.0 * resolution, lambda c: 0.0, 0.0)
        level_began = time.perf_counter()
        grid = _coarse_grid(shape, radius, start, resolution)
        evaluated = grid.classes.size
        while True:
            voxel = grid.voxel
            levels.append(_level(grid, evaluated, time.perf_counter() - level_began))
            if progress is not None:
                lv = levels[-1]
                progress(f"voxel {lv.voxel:.5f} m: {lv.blocked} blocked, {lv.free} free, "
                         f"{lv.ambiguous} ambiguous")
            grid.pad()
            if not _reaches_boundary(grid, start):  # a proof
                return proof(Verdict.CAGED, voxel)
            escape = _escape(shape, sphere, moves, grid, want_path)
            if escape is not None:
                return proof(Verdict.ESCAPES, voxel, path=escape[0], path_f=escape[1])
            if grid.voxel / 2.0 < resolution * (1.0 - RELATIVE):
                return proof(Verdict.UNKNOWN, voxel, Reason.RESOLUTION)
            if grid.classes.size * 8 > budget:
                return proof(Verdict.UNKNOWN, voxel, Reason.BUDGET)
            level_began = time.perf_counter()
            grid, evaluated = _refine(shape, radius, grid)
    except KeyboardInterrupt:
        return proof(Verdict.INTERRUPTED, voxel)


def _seeds(grid: _Grid, start: FloatArray, start_f: float) -> np.ndarray:
    """(S, 3) free voxels whose centre the start sees within its clearance ball
    (the segment start → centre stays within start_f of the start: free)."""
    free = grid.classes == FREE
    reach = max(1, min(3, math.ceil(start_f / grid.voxel)))
    centre_index = np.array(grid.index_of(start))
    offsets = np.indices((2 * reach + 1,) * 3).reshape(3, -1).T - reach
    near = centre_index + offsets
    near = near[np.all((near >= 0) & (near < np.array(free.shape)), axis=1)]
    near = near[free[tuple(near.T)]]
    return near[np.linalg.norm(grid.centres(near) - start, axis=1) < start_f]


def _escape(shape: HandShape, sphere: Sphere, moves: FloatArray, grid: _Grid,
            want_path: bool) -> tuple[FloatArray, float | None] | None:
    """An escape through wholly free voxels (its path and smallest clearance), or
    None. ``moves`` are the start and the proven-free moves away from contact
    that lead to the point the voxels are entered from."""
    radius = float(sphere.radius)
    start = moves[-1]
    near = _seeds(grid, start, float(clearances(shape, radius, start[None])[0]))
    if near.size == 0:
        return None
    # Targets: free voxels whose centre lies outside the hand's bounding ball grown
    # by the radius, or on the box boundary: from there straight away from the
    # ball's centre the sphere never touches the hand.
    hub, reach_radius = shape.bounding_sphere()

    def target_gap(keys: np.ndarray) -> FloatArray:
        """Voxels to the boundary, −inf on a target (best first towards the boundary)."""
        beyond = (np.sum((grid.centres(grid.index(keys)) - hub) ** 2, axis=1)
                  > (reach_radius + radius) ** 2)
        gap = grid.to_boundary(keys)
        return np.where(beyond | (gap == 0), -np.inf, gap)

    seeds = unique_keys(grid.key(near))
    done = flood(_Voxels(grid, (FREE,)), seeds, exit_gap=target_gap, batch=_BATCH,
                 region=grid.region(seeds, parents=True))
    if done.end is End.INTERRUPTED:
        raise KeyboardInterrupt
    if done.end is not End.EXIT or done.exit_key is None:
        return None
    chain = grid.centres(grid.index(np.array(done.region.chain(done.exit_key))))
    away = chain[-1] - hub
    away /= np.linalg.norm(away)
    far = chain[-1] + away * (reach_radius + 2.0 * radius)
    path = np.concatenate([start[None], chain, far[None]])
    if not want_path:  # the voxel argument proves the chain as it is
        return np.concatenate([moves[:-1], path]), None
    path = np.concatenate([moves[:-1], _shortcut(shape, sphere, path)])
    path_f = min(_segment(shape, sphere, a, b) for a, b in itertools.pairwise(path))
    if not path_f > 0.0:
        # The voxel argument already proves the chain; the dense re-check is a
        # second, independent one and must agree (it can only fail by needing
        # more pieces than allowed, e.g. through a barely free voxel corner).
        return None
    return path, path_f


def _shortcut(shape: HandShape, sphere: Sphere, path: FloatArray,
              lookahead: int = 48) -> FloatArray:
    """Greedy shortcutting: from each kept point, jump to the farthest of the
    next ``lookahead`` points joined by a proven-free straight segment."""
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        for j in range(min(len(path) - 1, i + lookahead), i, -1):
            if j == i + 1 or _segment(shape, sphere, path[i], path[j]) > 0.0:
                kept.append(j)
                break
    return path[kept]


__all__ = ["COARSE_VOXELS", "VoxelDetails", "VoxelLevel", "clearances", "prove_voxels"]
