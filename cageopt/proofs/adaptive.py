"""Leak-directed refinement: cells refined only where the start's component leaks.

The cells are those of :mod:`.cells` (the grids of :func:`.cells.levels`, Δ
halving per level), but the decomposition is a tree: a cell is either a
*leaf* or *refined* into its children at the next level (its cube split
8-way, its orientation cell into the next level's cells inside it: 4 for the
axis lines, 8 for SO(3), one for a sphere; the children are read off the
protocol's ``coarsen``, so any orientation-cell type works). The flood
(:func:`.flood.flood`) runs over the leaves.

**Adjacency across levels (sound by over-approximation).** Leaves A (level
a) and B (level b ≥ a) are taken to be adjacent when B's ancestor at level a
is one of A's neighbours at level a (a position face neighbour, or an
orientation neighbour in the same cube, less the palm wall). Every true
adjacency is among these: a free path can be perturbed to cross leaf
boundaries only through codimension-1 pieces, either a position face with
overlapping orientation cells (B's orientation cell lies in A's, since the
orientation cells are nested, so B's ancestor is A's face neighbour cube at
A's orientation) or an orientation boundary with overlapping cubes (B's cube
lies in A's, and two nested orientation cells that share an edge have
ancestors that share it: B's ancestor is A's cube at a neighbouring
orientation cell). The palm wall bars a step only where the whole common
face lies strictly inside the palm polygon, so it bars no true crossing
either. Taking more pairs adjacent than touch only enlarges the component:
a cage proven with them is a cage; taking fewer could lose a path out, which
is why the rule errs on the side of more.

**Refinement.** The flood runs until it has found :data:`LEAKS` exit
cells (exit cells are not expanded) or the component is complete. When no
escape along a chain is proven, the mixed leaves on the chains to those exit
cells and their mixed neighbours in the component are refined (coarse
leaves first: only those of the coarsest level among them), and the flood is
*resumed* (:func:`reopen`): the refined cells and every cell whose chain of
parents passes through one leave the region; the open cells left that touch
a removed cell or a child of one (:meth:`Tree.adjacent`), with those not
expanded yet, are expanded again. Every leaf keeps its class (classified
once, memoised per level). The resumed flood ends with exactly the cells a
flood from the start over the same leaves visits (docs/prover.md, "The
resumed flood"). The verdict is that of the final tree: ``caged`` when the
component of leaves is complete with no exit cell (the argument of
:mod:`.cells`, with the adjacency above); ``escapes`` by a proven path;
``unknown`` when the leaking leaves are all of the finest level (reason
``resolution``), or the cells (visited over all floods) or the time ran out.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs.budget import clock
from cageopt.proofs.cells import BATCH, Grid, LevelSpace, chain_escape, levels, open_run
from cageopt.proofs.flood import BLOCKED, MIXED, Flood, Region, SortedRegion, flood, unique_keys
from cageopt.proofs.paths import Exits
from cageopt.proofs.result import Capture, Proof, Reason, Verdict

#: Bits of a key that hold the level's own cell key (the level sits above them).
_SHIFT = 56
#: Which leaves a leak refines: ``"coarse"`` the coarsest first (the default);
#: ``"fine"`` the finest first (another order, for tests: same verdicts).
ORDERS = ("coarse", "fine")
#: Which of the candidate leaves (sorted tagged keys) to refine: a non-empty part.
Order = str | Callable[[np.ndarray], np.ndarray]
#: Exit cells a flood finds before the leaves on their chains are refined.
LEAKS = 8
#: The eight octants of a cube split in two along each axis.
_OCTANTS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def level_of(keys: np.ndarray) -> np.ndarray:
    return keys >> _SHIFT


def tagged(level: int, keys: np.ndarray) -> np.ndarray:
    return (np.int64(level) << _SHIFT) | keys


def untagged(keys: np.ndarray) -> np.ndarray:
    return keys & ((np.int64(1) << _SHIFT) - 1)


class Tree:
    """The leaves of the decomposition over ``grids`` (coarse to fine): the
    refined cells per level, and the class of every leaf classified so far."""

    def __init__(self, grids: list[Grid], exits: Exits) -> None:
        self.grids, self.exits = grids, exits
        self.spaces = [LevelSpace(grid, exits, None) for grid in grids]
        self.refined = [np.zeros(0, dtype=np.int64) for _ in grids]  # sorted keys
        self.known = [SortedRegion(np.zeros(0, dtype=np.int64)) for _ in grids]
        self._child_table = [self._orientation_children(a) for a in range(len(grids) - 1)]
        self.evaluated = 0
        self._refinements: list[np.ndarray] = []  # the tagged leaves of each refine

    @property
    def mark(self) -> int:
        """The refinements so far, for :meth:`refined_since`."""
        return len(self._refinements)

    def refined_since(self, mark: int) -> np.ndarray:
        """Sorted tagged keys of the leaves refined since :attr:`mark` was ``mark``."""
        return unique_keys(np.concatenate([np.zeros(0, dtype=np.int64),
                                           *self._refinements[mark:]]))

    def is_refined(self, level: int, keys: np.ndarray) -> np.ndarray:
        """(M,) whether each level-``level`` cell key is refined."""
        done = self.refined[level]
        if done.size == 0:
            return np.zeros(len(keys), dtype=bool)
        at = np.minimum(np.searchsorted(done, keys), len(done) - 1)
        return done[at] == keys

    def _orientation_children(self, a: int) -> np.ndarray:
        """(n_o, widest) row o: the orientation cells of level a + 1 inside cell o
        of level a, padded with −1."""
        coarse, fine = self.grids[a].axes, self.grids[a + 1].axes
        parent = fine.coarsen(np.arange(fine.count), coarse.level)
        rows = [np.flatnonzero(parent == o) for o in range(coarse.count)]
        table = np.full((len(rows), max(len(row) for row in rows)), -1, dtype=np.int64)
        for o, row in enumerate(rows):
            table[o, :len(row)] = row
        return table

    # --- the tree ----------------------------------------------------------------------

    def ancestor(self, a: int, cells: np.ndarray, j: int) -> np.ndarray:
        """(M, 4) the level-j ancestors of (M, 4) level-a cells (j ≤ a)."""
        up = cells.copy()
        up[:, :3] >>= a - j
        up[:, 3] = self.grids[a].axes.coarsen(cells[:, 3], self.grids[j].axes.level)
        return up

    def resolve(self, a: int, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tagged keys of the leaves in or around (M, 4) level-a cells: the
        leaf that contains a cell, else every leaf inside it; and (K,) the index
        of the cell each leaf is for. Looked up from level a down: most cells
        the flood steps to are leaves of their own level or of the next coarser."""
        own = self.grids[a].key(cells)
        refined = self.is_refined(a, own)
        keys, source = [own[:0]], [np.flatnonzero(refined)]
        if refined.any():  # refined at level a: every leaf inside
            kids, of = self.descend(a, cells[refined])
            keys[0], source[0] = kids, source[0][of]
        left = np.flatnonzero(~refined)
        here, here_keys = cells[left], own[left]
        for j in range(a, 0, -1):
            if left.size == 0:
                break
            up = self.ancestor(j, here, j - 1)
            up_keys = self.grids[j - 1].key(up)
            leaf = self.is_refined(j - 1, up_keys)  # the parent refined: a leaf at level j
            keys.append(tagged(j, here_keys[leaf]))
            source.append(left[leaf])
            left, here, here_keys = left[~leaf], up[~leaf], up_keys[~leaf]
        keys.append(tagged(0, here_keys))
        source.append(left)
        return np.concatenate(keys), np.concatenate(source)

    def descend(self, a: int, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tagged leaves inside refined (M, 4) level-a cells, and the index
        of the cell each is inside."""
        kids, of = self.split(a, cells)
        grid = self.grids[a + 1]
        keys = grid.key(kids)
        leaf = ~self.is_refined(a + 1, keys)
        out, where = [tagged(a + 1, keys[leaf])], [of[leaf]]
        if (~leaf).any():
            deeper, at = self.descend(a + 1, kids[~leaf])
            out.append(deeper)
            where.append(of[~leaf][at])
        return np.concatenate(out), np.concatenate(where)

    def split(self, a: int, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 4) the level-(a + 1) children of (M, 4) level-a cells, and (K,)
        the index of each child's parent."""
        table = self._child_table[a][cells[:, 3]]  # (M, widest) orientation children, −1 pads
        real = table >= 0
        flat = table[real]
        of_o = np.repeat(np.arange(len(cells)), real.sum(axis=1))
        # Every (octant, orientation child) pair of each cell: octants outermost.
        octant = np.repeat(_OCTANTS, len(flat), axis=0)
        cubes = 2 * cells[np.tile(of_o, 8), :3] + octant
        rows = np.concatenate([cubes, np.tile(flat, 8)[:, None]], axis=1).astype(np.int64)
        of = np.tile(of_o, 8)
        order = np.argsort(of, kind="stable")
        return rows[order], of[order]

    def start_leaf(self, position: FloatArray, rotation: FloatArray) -> np.ndarray:
        """(1,) the tagged key of the leaf holding a pose, refined first until it
        is decided or of the finest level (refining it later would cut every
        chain of the flood)."""
        while True:
            leaf = self.leaf_at(position, rotation)
            if self.classify(leaf)[0] != MIXED or self.refine(leaf) == 0:
                return leaf

    def region_of(self, start: np.ndarray) -> SortedRegion:
        """A flood's region holding the (1,) tagged start leaf with its class
        (not taken as mixed: a free start is never refined)."""
        region = SortedRegion(start[:0])
        region.add(start, self.classify(start), start)
        return region

    def leaf_at(self, position: FloatArray, rotation: FloatArray) -> np.ndarray:
        """(1,) the tagged key of the leaf holding a pose."""
        finest = len(self.grids) - 1
        cell = self.grids[finest].locate(position, rotation)[None]
        keys, _ = self.resolve(finest, cell)
        return keys[:1]

    def finest_grid(self) -> Grid:
        """The grid of the finest leaves the tree has reached (its first grid
        before any refinement)."""
        finest = max((a for a in range(len(self.grids)) if self.refined[a].size),
                     default=-1) + 1
        return self.grids[finest]

    def refine(self, keys: np.ndarray) -> int:
        """Refine the tagged leaves ``keys`` (of levels below the finest); how many."""
        done = []
        for level, at in self._by_level(keys):
            if level < len(self.grids) - 1:
                self.refined[level] = unique_keys(np.concatenate([self.refined[level],
                                                                  untagged(keys[at])]))
                done.append(keys[at])
        self._refinements.extend(done)
        return sum(len(part) for part in done)

    # --- the flood's space ----------------------------------------------------------------

    def _by_level(self, keys: np.ndarray) -> list[tuple[int, np.ndarray]]:
        levels_ = level_of(keys)
        if levels_.size and levels_.min() == levels_.max():  # the common case: one level
            return [(int(levels_[0]), np.arange(len(keys)))]
        return [(int(a), np.flatnonzero(levels_ == a)) for a in np.unique(levels_)]

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out, source = [], []
        for a, at in self._by_level(keys):
            grid = self.grids[a]
            targets, of = grid.steps(grid.cells(untagged(keys[at])))
            leaves, index = self.resolve(a, targets)
            out.append(leaves)
            source.append(at[of[index]])
        return np.concatenate(out), np.concatenate(source)

    def is_leaf(self, level: int, keys: np.ndarray) -> np.ndarray:
        """(M,) whether each level-``level`` cell key is a leaf (not refined, its
        parent refined)."""
        leaf = ~self.is_refined(level, keys)
        if level > 0 and leaf.any():
            up = self.ancestor(level, self.grids[level].cells(keys[leaf]), level - 1)
            leaf[leaf] = self.is_refined(level - 1, self.grids[level - 1].key(up))
        return leaf

    def adjacent(self, keys: np.ndarray) -> np.ndarray:
        """Sorted tagged leaves adjacent to the tagged leaves ``keys`` either way:
        their own :meth:`neighbours`, and the coarser leaves A with one of them
        among A's (B is when B's ancestor at A's level a is a level-a neighbour
        of A; one level's neighbours are symmetric, palm wall included, so A is
        a level-a neighbour of B's ancestor)."""
        out = [self.neighbours(keys)[0]] if keys.size else []
        for a, at in self._by_level(keys):
            cells = self.grids[a].cells(untagged(keys[at]))
            for j in range(a):
                grid = self.grids[j]
                ancestors = unique_keys(grid.key(self.ancestor(a, cells, j)))  # many share one
                targets, _ = grid.steps(grid.cells(ancestors))
                found = unique_keys(grid.key(targets))
                out.append(tagged(j, found[self.is_leaf(j, found)]))
        return unique_keys(np.concatenate(out)) if out else keys[:0]

    def leaves_of(self, keys: np.ndarray) -> np.ndarray:
        """The tagged leaves inside refined tagged cells ``keys``."""
        out = [keys[:0]]
        for a, at in self._by_level(keys):
            out.append(self.descend(a, self.grids[a].cells(untagged(keys[at])))[0])
        return np.concatenate(out)

    def classify(self, keys: np.ndarray) -> np.ndarray:
        out = np.empty(len(keys), dtype=np.int8)
        for a, at in self._by_level(keys):
            own = untagged(keys[at])
            known = self.known[a].classes_of(own)
            new = known < 0
            if new.any():
                order = np.argsort(own[new])
                fresh_keys = own[new][order]
                fresh = self.spaces[a].classify(fresh_keys)
                self.known[a].add(fresh_keys, fresh, fresh_keys)
                self.evaluated += len(fresh_keys)
                known[np.flatnonzero(new)[order]] = fresh
            out[at] = known
        return out

    def exit_gap(self, keys: np.ndarray) -> FloatArray:
        out = np.empty(len(keys))
        for a, at in self._by_level(keys):
            out[at] = self.spaces[a].exit_gap(untagged(keys[at]))
        return out

    def centres(self, keys: np.ndarray) -> tuple[FloatArray, FloatArray]:
        positions, rotations = np.empty((len(keys), 3)), np.empty((len(keys), 3, 3))
        for a, at in self._by_level(keys):
            grid = self.grids[a]
            positions[at], rotations[at] = grid.centres(grid.cells(untagged(keys[at])))
        return positions, rotations

    def leaking(self, region: Region, chain: np.ndarray, order: Order) -> np.ndarray:
        """The sorted mixed leaves to refine after leaks along ``chain`` (the
        sorted leaves of their chains): of its mixed leaves and their mixed
        neighbours in the component, below the finest level, those ``order``
        chooses (one of :data:`ORDERS`, or a function of those candidates)."""
        ring, _ = self.neighbours(chain)
        near = unique_keys(np.concatenate([chain, ring]))
        near = near[region.classes_of(near) == MIXED]
        near = near[level_of(near) < len(self.grids) - 1]
        if near.size == 0:
            return near
        if callable(order):
            return unique_keys(order(near))
        pick = level_of(near).min() if order == "coarse" else level_of(near).max()
        return near[level_of(near) == pick]


def _capture(tree: Tree, region: Region, position: FloatArray, rotation: FloatArray) -> Capture:
    """An inner bound of the capture from the start's leaf (every pose of it is
    in the component), and outer bounds of the component's volume and solid
    angle through the start's pose."""
    start = tree.leaf_at(position, rotation)
    a = int(level_of(start)[0])
    grid = tree.grids[a]
    cell = grid.cells(untagged(start))[0]
    low = grid.origin + grid.edge * cell[:3]
    translation = float(np.min(np.concatenate([position - low, low + grid.edge - position])))
    keys = region.open_keys()
    finest = len(tree.grids) - 1
    at = tree.grids[finest].locate(position, rotation)
    volume, solid = 0.0, 0.0
    for level, where in tree._by_level(keys):
        g = tree.grids[level]
        cells = g.cells(untagged(keys[where]))
        here = tree.ancestor(finest, at[None], level)[0]
        volume += float(np.sum(cells[:, 3] == here[3])) * g.edge ** 3
        inside = np.all(cells[:, :3] == here[:3], axis=1)
        solid += float(g.axes.measure()[cells[inside, 3]].sum())
    if not tree.grids[0].bounds.oriented:
        return Capture(max(translation, 0.0), None, volume, None)
    return Capture(max(translation, 0.0), 0.0, volume, solid)


def reopen(tree: Tree, region: SortedRegion, refined: np.ndarray, pending: np.ndarray,
           start: np.ndarray) -> tuple[SortedRegion, np.ndarray]:
    """The region and frontier to resume a flood from after ``refined`` (sorted
    tagged leaves of the region) were refined in ``tree``: the refined cells
    and every cell reached through one of them leave the region; the open
    cells left that touch a removed cell or a child of one are expanded again,
    with the ``pending`` ones (``start``: (1,) the start's leaf now)."""
    gone = region.reached_through(refined)
    if np.isin(start, gone).any() or region.classes_of(start)[0] < 0:
        return tree.region_of(start), start
    region.remove(gone)
    kept = gone[~np.isin(gone, refined, assume_unique=True)]
    touched = tree.adjacent(np.concatenate([tree.leaves_of(refined), kept]))
    candidates = unique_keys(np.concatenate([touched, pending]))
    classes = region.classes_of(candidates)
    return region, candidates[(classes >= 0) & (classes != BLOCKED)]


@dataclass(frozen=True)
class Settled:
    """How :func:`settle` ended: its last flood, and the chains of tagged leaves
    from the start to that flood's exit cells."""

    flood: Flood
    chains: tuple[np.ndarray, ...]


#: A flood of a tree's leaves from (1,) the start's leaf, a region and its frontier;
#: the leaves to refine after a flood, given its chains to exits (None: stop).
FloodFrom = Callable[[np.ndarray, SortedRegion, np.ndarray], Flood]
Pick = Callable[[Flood, tuple[np.ndarray, ...]], "np.ndarray | None"]


def settle(tree: Tree, start_pose: tuple[FloatArray, FloatArray], flood_from: FloodFrom,
           pick: Pick, region: SortedRegion, frontier: np.ndarray,
           resume: bool = True) -> Settled:
    """Leak-directed refinement (module docstring): flood with ``flood_from``
    and, while ``pick`` names leaves to refine (sorted tagged leaves of the
    flood's region), refine them and resume the flood (:func:`reopen`;
    ``resume`` False: flood again from the start, to compare). ``start_pose``:
    the start's position (3,) [m] and rotation (3, 3)."""
    start = tree.leaf_at(*start_pose)
    while True:
        done = flood_from(start, region, frontier)
        chains = tuple(np.array(done.region.chain(int(key)), dtype=np.int64)
                       for key in done.exits)
        picks = pick(done, chains)
        if picks is None or tree.refine(picks) == 0:  # stopped, or all of the finest level
            return Settled(done, chains)
        start = tree.leaf_at(*start_pose)
        region, frontier = (reopen(tree, region, picks, done.pending, start) if resume
                            else (tree.region_of(start), start))


@dataclass
class _Spent:
    """Where a proof's time went [s]: floods, escape attempts along chains; its rounds."""

    flooding: float = 0.0
    escaping: float = 0.0
    rounds: int = 0


def _merged(run: Any) -> None:
    """One entry per finest level in the run's levels (the rounds at a level merged)."""
    if len(run.levels) > 1 and run.levels[-2].cell_size == run.levels[-1].cell_size:
        last = run.levels.pop()
        run.levels[-1] = last


def prove_adaptive(problem: Problem, theta: Any, pose: Pose, *, budget: int, resolution: float,
                   progress: Callable[[str], None] | None = None, deadline: float | None = None,
                   order: Order = "coarse", leaks: int = LEAKS, resume: bool = True) -> Proof:
    """Prove the object caged, or escaping, by leak-directed refinement (module
    docstring), visiting at most ``budget`` cells over all floods, down to
    cubes of ``resolution`` [m], until the ``deadline`` (:func:`~.budget.clock`
    [s]); ``order``: which leaves a leak refines (:meth:`Tree.leaking`);
    ``leaks``: the exit cells a flood finds before their chains are refined;
    ``resume``: resume the flood after a refinement (False: flood again from
    the start, to compare)."""

    run, exits, decided = open_run(problem, theta, pose, resolution)
    if decided is not None:
        return decided
    bounds, start_c = run.bounds, run.start_clearance
    position, rotation = np.asarray(pose.position, dtype=float), pose.rotation
    tree = Tree(list(levels(bounds, resolution)), exits)
    start = tree.start_leaf(position, rotation)
    spent = _Spent()
    ended: Proof | None = None  # the proof a round settled on

    def flood_from(start: np.ndarray, region: SortedRegion, frontier: np.ndarray) -> Flood:
        before, began = region.size, time.perf_counter()
        done = flood(tree, start, exit_gap=tree.exit_gap, batch=BATCH,
                     budget=before + budget - run.visited, deadline=deadline,
                     region=region, frontier=frontier, leaks=leaks)
        spent.flooding += time.perf_counter() - began
        done.region.evaluated = tree.evaluated
        run.record(tree.finest_grid(), done, progress if spent.rounds % 64 == 0 else None,
                   added=region.size - before)
        _merged(run)
        spent.rounds += 1
        return done

    def pick(done: Flood, chains: tuple[np.ndarray, ...]) -> np.ndarray | None:
        nonlocal ended
        ended = run.settled(done, partial(_capture, tree, done.region, position, rotation))
        if ended is not None:
            return None
        picks = tree.leaking(done.region, unique_keys(np.concatenate(chains)), order)
        if deadline is not None and clock() > deadline:
            ended = run.proof(Verdict.UNKNOWN, Reason.TIME)
            return None
        if picks.size == 0 or spent.escaping <= spent.flooding:
            began = time.perf_counter()
            escape = chain_escape(problem, bounds, exits, tree.centres, done, pose, start_c)
            spent.escaping += time.perf_counter() - began
            if escape is not None:
                ended = run.proof(Verdict.ESCAPES, escape=escape)
                return None
        return picks

    try:
        settle(tree, (position, rotation), flood_from, pick, tree.region_of(start), start,
               resume)
    except KeyboardInterrupt:
        return run.proof(Verdict.INTERRUPTED)
    return ended if ended is not None else run.proof(Verdict.UNKNOWN, Reason.RESOLUTION)


__all__ = ["LEAKS", "ORDERS", "FloodFrom", "Order", "Pick", "Settled", "Tree",
           "prove_adaptive", "reopen", "settle"]
