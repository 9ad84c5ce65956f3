"""The escape height under gravity, bracketed by two proofs on the cells of
:mod:`.cells`, refined where the floods leak (:mod:`.height_tree`).

Let u = −g/|g| (up) and z(p) = u·p the height of the object's centre. The
escape height h is the least, over collision-free paths from the start pose
into the exit region E (:class:`.paths.Exits`), of the path's largest
``z − z₀``. From E the object moves off without rising (below, the tail), so
this is the energy barrier ``m |g| h`` of energy-bounded caging.

**Lower bound.** Give each cell the lowest height its centre can have,
``low = u·c − (e/2) Σ|u_k|`` (c the cube's centre, e its edge). A free path
visits only cells that are not blocked, through the adjacencies of the cage
proof's tree of leaves (:mod:`.adaptive`), and at each leaf it visits its
height is at least the leaf's ``low``. Flood the start's component with the
leaves of ``low > H`` treated as walls (a *ceiling* H): when the component is
complete and holds no leaf that may exit, every escape path visits a leaf
above the ceiling, so ``h > H − z₀``. A first flood, lowest leaves first and
with no ceiling, refines the mixed leaves where it leaks (with no ceiling a
complete component is the cage proof: h = ∞); the largest complete ceiling
below its leak is then found by bisection, each flood refining where it
leaks within :data:`BISECT_CELLS` and rising from the component of the last
complete one.

**Upper bound.** A path proven collision-free: first straight slides that
never rise (h = 0: the object falls out); else the chains of leaves of the
leaks, and the floods of the *free* leaves (of the tree, then of one uniform
level) under a ceiling, from the start into cells whose centre pose lies in
E, through the cell centres, re-checked with exact distances
(:func:`.paths.prove_path`); the kept path's highest poses are then pushed
down (:func:`lower_path`). Positions are linear between poses, so the
path's highest point is one of its poses. The tail from E moves along the
exit side's outward axis with its upward part removed: it stays beyond that
side of the hand's box, so it never touches the hand, and never rises.

The tree refines down to the resolution (by default the cell
decomposition's over 2^:data:`FINER_LEVELS`) or until the cells run out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import SAFETY, START_ACCURACY
from cageopt.objects import CageObject, Pose
from cageopt.problem import Problem
from cageopt.proofs.adaptive import Tree
from cageopt.proofs.bounds import ObjectBounds, bounds_for
from cageopt.proofs.cells import default_resolution, levels
from cageopt.proofs.flood import End, SortedRegion
from cageopt.proofs.height_result import EscapeHeight, HeightLevel, Hold
from cageopt.proofs.height_tree import (
    Complete,
    TreeCeiling,
    lowest_first,
    raised,
    refine_until_settled,
)
from cageopt.proofs.paths import (
    Exits,
    poses_along,
    prove_path,
    slide_directions,
    straight_slide,
)

#: Levels of cells below the cell decomposition's resolution that the tree refines
#: to by default, where the floods leak only (a wall the object's centre meets
#: is seen only by cells smaller than its depth).
FINER_LEVELS = 3
#: Ceilings over the lowest leaking one, in cube edges, under which the free
#: cells of one level are flooded for a path (a flood stops at the first exit leaf it
#: classifies, however high: the ceiling keeps the high ones out).
FREE_STEPS = (1.0, 2.0, 4.0, 8.0, math.inf)
#: Cells each flood of the bisection may classify while refining its leaks: one
#: that has not settled by then counts as leaking (the bound stays proven, only
#: less tight; a ceiling above a pass would refine the leaves along all of it).
BISECT_CELLS = 50_000
#: Times the bisection tries again a ceiling that ran out of cells.
RETRIES = 1
#: Tries of :func:`lower_path` (each proves two segments).
LOWERING_TRIES = 240


@dataclass
class _Search:
    """The bracket so far (heights above the start [m]), whatever ends it."""

    began: float
    up: FloatArray
    z0: float
    lower: float = 0.0
    upper: float = math.inf
    path: tuple[Pose, ...] = ()
    clearance: float | None = None
    cells: int = 0
    floods: int = 0
    cell_size: float = 0.0
    levels: list[HeightLevel] = field(default_factory=list)

    def offer(self, path: tuple[Pose, ...], clearance: float) -> None:
        """Keep a proven escape path when it rises less than the best so far."""
        rise = max(0.0, max(float(p.position @ self.up) for p in path) - self.z0)
        if rise < self.upper:
            self.upper, self.path, self.clearance = rise, path, clearance

    def result(self, gravity: FloatArray, mass: float | None, hold: Hold | None = None,
               note: str | None = None) -> EscapeHeight:
        if hold is None:
            hold = (Hold.CAGED if self.lower == math.inf else Hold.FALLS_OUT
                    if self.upper == 0.0 else Hold.HELD if self.lower > 0.0 else Hold.UNDECIDED)
        highest = (int(np.argmax([float(p.position @ self.up) for p in self.path]))
                   if self.path else None)
        return EscapeHeight(hold, self.lower, self.upper, self.path, highest, self.clearance,
                            gravity, self.z0, mass, self.cells, self.cell_size,
                            tuple(self.levels), time.perf_counter() - self.began, note)


def escape_height(problem: Problem, theta: Any, pose: Pose, gravity: FloatArray, *,
                  mass: float | None = None, budget: int = 1_000_000,
                  resolution: float | None = None, tolerance: float | None = None,
                  progress: Callable[[str], None] | None = None) -> EscapeHeight:
    """The escape height bracket (module docstring) of the object at ``pose``
    with the hand at θ̄ (L,) [rad] under ``gravity`` (3,) [m/s²] (palm frame).

    Refines the cells where the floods leak, down to cubes of ``resolution``
    [m] (default that of the cell decomposition over 2^:data:`FINER_LEVELS`),
    classifying at most ``budget`` cells; the lower bound is bisected to a
    quarter of ``tolerance`` [m] (default: the finest cube edge)."""
    began = time.perf_counter()
    gravity = np.asarray(gravity, dtype=float)
    up = -gravity / float(np.linalg.norm(gravity))
    theta = problem.hand.check_theta(theta)
    bounds = bounds_for(HandShape.of(problem.hand, theta), problem.object)
    search = _Search(began, up, float(np.asarray(pose.position) @ up))
    position, rotation = np.asarray(pose.position, dtype=float), pose.rotation
    start_c = float(bounds.lower(position[None], rotation[None], START_ACCURACY)[0])
    if not start_c > 0.0:
        return search.result(gravity, mass, Hold.UNDECIDED, "the start pose collides")
    resolution = (default_resolution(problem) / 2 ** FINER_LEVELS if resolution is None
                  else resolution)
    exits = Exits(bounds)
    try:
        slide = straight_slide(problem.object, bounds, exits, pose, start_c,
                               _level_directions(pose, bounds, problem, up))
        if slide is not None:
            search.offer(*slide[1])
            return search.result(gravity, mass)
        note = _refine(problem, bounds, exits, pose, start_c, search, budget, resolution,
                       tolerance, progress)
    except KeyboardInterrupt:
        return search.result(gravity, mass, Hold.INTERRUPTED)
    return search.result(gravity, mass, note=note)


def _level_directions(pose: Pose, bounds: ObjectBounds, problem: Problem,
                      up: FloatArray) -> FloatArray:
    """(D, 3) slide directions that never rise: the cell decomposition's,
    straight down, and eight level ones."""
    directions = slide_directions(pose, bounds, problem.hand.base_angles)
    x = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(up, x)
    angles = np.arange(8) * np.pi / 4.0
    level = np.cos(angles)[:, None] * x + np.sin(angles)[:, None] * y
    candidates = np.concatenate([-up[None], level, directions])
    return candidates[candidates @ up <= 0.0]


def _refine(problem: Problem, bounds: ObjectBounds, exits: Exits, pose: Pose, start_c: float,
            search: _Search, budget: int, resolution: float, tolerance: float | None,
            progress: Callable[[str], None] | None) -> str | None:
    """The lowest-first flood over the tree refined where it leaks (the cage
    proof when it is complete), the proven ceiling just below its route, the
    paths. Returns why it stopped early (None: the tolerance, the resolution or
    a cage)."""
    start_pose = (np.asarray(pose.position, dtype=float), pose.rotation)
    tree = Tree(list(levels(bounds, resolution)), exits)
    width = tree.grids[-1].edge if tolerance is None else tolerance
    tree.start_leaf(*start_pose)  # its leaf refined until decided, before any flood
    space = TreeCeiling(tree, search.up)
    search.floods += 1
    leak = refine_until_settled(space, start_pose, budget=budget)
    _record(search, tree, progress)
    if leak.end is End.COMPLETE:
        search.lower = search.upper = math.inf
        search.path, search.clearance = (), None
        return None
    if leak.chain.size == 0:
        return "the cells ran out"
    _offer_chain(problem, bounds, search, tree.centres, leak.chain, pose, start_c,
                 centre_in_e=False)
    # A ceiling over the path kept leaks.
    top = min(leak.top, search.z0 + search.upper)

    def offer(route: np.ndarray) -> None:
        if search.upper - search.lower > width:
            _offer_chain(problem, bounds, search, tree.centres, route, pose, start_c,
                         centre_in_e=False)

    leaking = _bisect(search, space, start_pose, top, width, budget, offer)
    # The free leaves of the tree (fine where it leaked), then those of one uniform
    # level of the cell decomposition's resolution (the tree's are coarse elsewhere).
    coarse = [g for g in tree.grids if g.edge >= default_resolution(problem) * 0.999]
    for cells, edge in ((tree, width), (Tree([(coarse or tree.grids)[-1]], exits), 0.0)):
        if search.upper - search.lower > width:
            _free_path(problem, bounds, search, cells, edge or cells.grids[0].edge, pose,
                       start_c, leaking, budget)
    _lower(problem, bounds, search, start_c)
    _record(search, tree, progress)
    if leak.end is End.BUDGET or tree.evaluated >= budget:
        return "the cells ran out"
    return None


def _lower(problem: Problem, bounds: ObjectBounds, search: _Search, start_c: float) -> None:
    """Offer the kept path with its highest poses pushed down (:func:`lower_path`)."""
    if search.path and 0.0 < search.upper < math.inf:
        lowered = prove_path(problem.object, bounds,
                             lower_path(problem.object, bounds, list(search.path), search.up,
                                        start_c, search.cell_size), start_c)
        if lowered is not None:
            search.offer(*lowered)


def _record(search: _Search, tree: Tree, progress: Callable[[str], None] | None) -> None:
    """The bracket after a stage, with the finest leaves the tree has reached."""
    search.cells, search.cell_size = tree.evaluated, tree.finest_grid().edge
    search.levels.append(HeightLevel(search.cell_size, search.lower, search.upper,
                                     search.cells, search.floods,
                                     time.perf_counter() - search.began))
    if progress is not None:
        progress(f"escape height: cells down to {search.cell_size * 1e3:.2f} mm: "
                 f"[{search.lower * 1e3:.1f}, {search.upper * 1e3:.1f}] mm")


def _bisect(search: _Search, space: TreeCeiling,
            start_pose: tuple[FloatArray, FloatArray], top: float, width: float,
            budget: int, offer: Callable[[np.ndarray], None]) -> float:
    """The lowest ceiling [m] found to leak, after raising the search's lower
    bound: the highest ceiling under which the
    start's component is complete (refining the tree where it leaks), between
    the one proven and ``top`` [m] (a ceiling whose component leaks), to within
    a quarter of ``width`` [m]: a ceiling just below ``top`` would refine the
    leaves along every pass under it. The chain of each settled leak goes to
    ``offer``. A ceiling that ran out of cells is tried again, up to
    :data:`RETRIES` times, once the bisection has closed on it (the leaves
    refined since may settle it)."""
    proven, leaks = search.z0 + search.lower, top  # leaks: the lowest settled leak
    below: Complete | None = None
    ceiling, retries = 0.5 * (proven + top), RETRIES
    while top - proven > 0.25 * width or (top < leaks and retries > 0):
        if top - proven <= 0.25 * width:
            ceiling, retries = top, retries - 1
        search.floods += 1
        allowance = min(budget, space.tree.evaluated + BISECT_CELLS)
        leak = refine_until_settled(space.under(ceiling), start_pose, budget=allowance,
                                    below=below)
        if leak.end is End.COMPLETE:
            assert isinstance(leak.region, SortedRegion)
            proven, below = ceiling, Complete(leak.region, ceiling, space.tree.mark)
            search.lower = max(search.lower, ceiling - search.z0)
            if ceiling >= top:  # a retried ceiling settled: reopen up to the lowest leak
                top = leaks
        elif leak.end is End.EXIT:
            top = leaks = ceiling
            offer(leak.chain)
        elif leak.end is End.BUDGET and allowance < budget:
            top = ceiling
        else:
            break
        ceiling = 0.5 * (proven + top)
    return top


def _free_path(problem: Problem, bounds: ObjectBounds, search: _Search, tree: Tree,
               edge: float, pose: Pose, start_c: float, leaking: float, budget: int) -> None:
    """Offer the search the route of the lowest-first flood of the free leaves
    of ``tree`` into leaves whose centre pose lies in E, as a path, under the
    first ceiling of :data:`FREE_STEPS` times ``edge`` [m] over ``leaking`` [m]
    that has one (each flood rising from the complete one before it)."""
    space = TreeCeiling(tree, search.up)
    start = tree.leaf_at(np.asarray(pose.position, dtype=float), pose.rotation)
    below: Complete | None = None
    for step in FREE_STEPS:
        ceiling = leaking + step * edge
        if search.z0 + search.upper <= ceiling - edge:
            return  # a path under this ceiling cannot rise less than the one kept
        search.floods += 1
        under = space.under(ceiling, free_only=True)
        region, frontier = (None, None) if below is None else raised(under, below, start)
        visited = lowest_first(under, start, budget=budget, region=region, frontier=frontier,
                               centre_in_e=True)
        if visited.end is End.COMPLETE:
            assert isinstance(visited.region, SortedRegion)
            below = Complete(visited.region, ceiling, tree.mark)
        if visited.end is End.EXIT:
            assert visited.exit_key is not None
            route = np.array(visited.region.chain(visited.exit_key), dtype=np.int64)
            if _offer_chain(problem, bounds, search, tree.centres, route, pose, start_c,
                            centre_in_e=True):
                return


def _offer_chain(problem: Problem, bounds: ObjectBounds, search: _Search,
                 centres: Callable[[np.ndarray], tuple[FloatArray, FloatArray]],
                 route: np.ndarray, pose: Pose, start_c: float, centre_in_e: bool) -> bool:
    """A chain of leaves from the start's (``route``, tagged keys; ``centres``
    their (K, 3) positions and (K, 3, 3) rotations) as a path through their
    centres and a tail that does not rise from E (the last centre is in E
    when ``centre_in_e``, else :func:`_into_exits` takes it there), offered
    when the re-check proves it. No shortcut: its greedy screens cost more
    than the floods on long chains."""
    keys = route[1:]
    if keys.size == 0:
        return False
    positions, rotations = centres(keys)
    poses = poses_along(pose, positions, rotations)
    exits = Exits(bounds)
    if not centre_in_e:  # the last leaf may exit: a short move takes its centre into E
        poses.append(_into_exits(exits, poses[-1]))
    poses.append(_level_tail(exits, poses[-1], search.up))
    proven = prove_path(problem.object, bounds, poses, start_c)
    if proven is not None:
        search.offer(*proven)
    return proven is not None


def lower_path(obj: CageObject, bounds: ObjectBounds, poses: list[Pose], up: FloatArray,
               start_c: float, step: float) -> list[Pose]:
    """A proven path with its highest inner poses pushed down along −``up``
    while the two segments at the pose stay proven (:func:`.paths.prove_path`),
    by ``step`` [m] halved on each failure down to ``step`` / 16, at most
    :data:`LOWERING_TRIES` tries: the cells' path through cell centres, brought
    nearer the pass it crosses. The caller re-checks the whole path."""
    poses = list(poses)
    steps = np.full(len(poses), step)
    for _ in range(LOWERING_TRIES):
        heights = np.array([float(p.position @ up) for p in poses])
        if len(poses) < 3:
            break
        i = 1 + int(np.argmax(heights[1:-1]))
        if heights[i] <= max(heights[0], heights[-1]) or steps[i] < step / 16.0:
            break
        moved = Pose(np.asarray(poses[i].position) - steps[i] * up, poses[i].quaternion)
        if prove_path(obj, bounds, [poses[i - 1], moved, poses[i + 1]], start_c) is not None:
            poses[i] = moved
        else:
            steps[i] *= 0.5
    return poses


def _into_exits(exits: Exits, pose: Pose) -> Pose:
    """The pose moved straight out through the side of the hand's box it
    overlaps least, just far enough to lie in E."""
    position = np.asarray(pose.position, dtype=float)
    extent = exits.bounds.half_extent(pose.rotation[None])[0]
    overlap = np.concatenate([exits.hi - (position - extent), (position + extent) - exits.lo])
    side = int(np.argmin(overlap))
    direction = np.zeros(3)
    direction[side % 3] = 1.0 if side < 3 else -1.0
    return Pose(position + (max(float(overlap[side]), 0.0) + 4.0 * SAFETY) * direction,
                pose.quaternion)


def _level_tail(exits: Exits, pose: Pose, up: FloatArray) -> Pose:
    """From a pose in E, one straight move far off that stays beyond the same
    side of the hand's box and never rises (module docstring)."""
    outward = exits.exit_direction(pose)
    assert outward is not None, "the tail starts in the exit region"
    along = outward if float(outward @ up) <= 0.0 else outward - float(outward @ up) * up
    if float(np.linalg.norm(along)) < 1e-6:  # the top side: any level direction
        along = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    along = along / float(np.linalg.norm(along))
    return Pose(np.asarray(pose.position) + exits.far * along, pose.quaternion)


__all__ = ["BISECT_CELLS", "FINER_LEVELS", "FREE_STEPS", "LOWERING_TRIES", "escape_height",
           "lower_path"]
