"""The escape height's cells: the leak-directed tree of :mod:`.adaptive`
under a ceiling, refined where the lowest-first floods leak.

A leaf's *low* is the lowest height its centre can have,
``u·c − (e/2) Σ|u_k|`` (c the leaf's cube centre, e its edge, u up). Under a
ceiling H [m] a leaf whose low is above H counts as blocked: a path whose
centre never rises above H visits only leaves that are not blocked and whose
low is at most H, through the tree's adjacencies (sound by
over-approximation, :mod:`.adaptive`). So when the start's component under H
is complete with no leaf that may exit, every escape path rises above H.

A flood that leaks may leak only through mixed leaves (a wall thinner than
the leaves there): the mixed leaves on the chains to the exit leaves found
are refined (:meth:`.adaptive.Tree.leaking`) and the flood resumed
(:func:`.adaptive.reopen`), until the component is complete or the chains
hold no leaf left to refine (*a leak*: then the chain's highest low is a
ceiling that leaks on these leaves).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.tolerances import SAFETY
from cageopt.proofs.adaptive import Tree, level_of, reopen, untagged
from cageopt.proofs.flood import BLOCKED, FREE, End, Flood, Region, SortedRegion, flood

#: Cells a lowest-first flood expands at a time (fewer: closer to the exact order).
LOWEST_FIRST_BATCH = 256
#: Exit leaves a flood finds before the leaves on their chains are refined (more:
#: fewer resumptions, each of which costs a pass over the leaves it touches).
LEAKS = 4


class TreeCeiling:
    """The leaves of a :class:`~.adaptive.Tree` as a :class:`~.flood.Space`
    under a ``ceiling`` [m]: a leaf whose low is above it, or (``free_only``)
    a leaf that is not free, counts as blocked. ``up``: (3,) unit vector."""

    def __init__(self, tree: Tree, up: FloatArray, ceiling: float = math.inf,
                 free_only: bool = False) -> None:
        self.tree, self.up, self.ceiling, self.free_only = tree, up, ceiling, free_only
        self.edges = np.array([grid.edge for grid in tree.grids])

    def under(self, ceiling: float, free_only: bool = False) -> TreeCeiling:
        """The same tree under another ceiling [m]."""
        return TreeCeiling(self.tree, self.up, ceiling, free_only)

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.tree.neighbours(keys)

    def classify(self, keys: np.ndarray) -> np.ndarray:
        classes = self.tree.classify(keys)
        open_ = classes == FREE if self.free_only else classes != BLOCKED
        return np.where(open_ & (self.low(keys) <= self.ceiling), classes, BLOCKED)

    def low(self, keys: np.ndarray) -> FloatArray:
        """(M,) the lowest height [m] of a centre in each tagged leaf."""
        positions, _ = self.tree.centres(keys)
        edges = self.edges[level_of(keys)]
        return positions @ self.up - 0.5 * edges * float(np.abs(self.up).sum())

    def centre_exit_gap(self, keys: np.ndarray) -> FloatArray:
        """(M,) below :data:`SAFETY` exactly when the leaf's centre pose lies in E."""
        positions, rotations = self.tree.centres(keys)
        return self.tree.exits.gap(positions, rotations) + 2.0 * SAFETY


@dataclass
class Leak:
    """A flood that ended over the tree: how (``End``), its region, and for a
    leak its best chain of tagged leaves from the start to an exit leaf (the
    one whose highest low is least) with that highest low [m]."""

    end: End
    region: Region
    chain: np.ndarray
    top: float


def lowest_first(space: TreeCeiling, start: np.ndarray, *, budget: int,
                 region: Region | None = None, frontier: np.ndarray | None = None,
                 centre_in_e: bool = False, leaks: int = 1) -> Flood:
    """One flood of ``space`` from ``start``, lowest leaves first, until
    ``leaks`` leaves that may hold an exit pose (``centre_in_e``: whose centre
    pose is in E). Ctrl-C in it is passed on."""
    gap = space.centre_exit_gap if centre_in_e else space.tree.exit_gap
    visited = flood(space, start, exit_gap=gap, batch=LOWEST_FIRST_BATCH,
                    budget=max(budget, 1), region=region, frontier=frontier,
                    priority=space.low, leaks=leaks)
    if visited.end is End.INTERRUPTED:
        raise KeyboardInterrupt
    return visited


def refine_until_settled(space: TreeCeiling, start: np.ndarray, start_pose: tuple[
        FloatArray, FloatArray], *, budget: int, inside: np.ndarray | None = None) -> Leak:
    """Flood the start's component under ``space``'s ceiling, refining the
    mixed leaves on the leak chains and resuming (module docstring), until it
    is complete, leaks with nothing left to refine on its chains, or the tree
    has classified ``budget`` leaves. ``inside``: sorted open leaves known to
    be in the component (from a complete flood under a lower ceiling on the
    same tree, or one refined since: a larger region only errs towards a
    leak); ``start_pose``: the start's position (3,) [m] and rotation (3, 3)."""
    tree = space.tree
    seeds = start if inside is None else np.union1d(current_leaves(tree, inside), start)
    classes = space.classify(seeds)
    seeds = seeds[(classes != BLOCKED) | np.isin(seeds, start)]
    region = SortedRegion(seeds[:0])
    region.add(seeds, tree.classify(seeds), seeds)
    frontier = seeds
    while True:
        # The region's new cells: those classified before (revisited) and new ones.
        done = lowest_first(space, start, budget=region.size + budget, region=region,
                            frontier=frontier, leaks=LEAKS)
        if done.end is not End.EXIT:
            return Leak(done.end, done.region, start[:0], math.inf)
        chains = [np.array(done.region.chain(int(key)), dtype=np.int64) for key in done.exits]
        picks = tree.leaking(done.region, np.unique(np.concatenate(chains)), _every_level)
        if picks.size == 0 or tree.evaluated >= budget or tree.refine(picks) == 0:
            tops = [float(space.low(chain).max()) for chain in chains]
            best = int(np.argmin(tops))
            return Leak(End.EXIT if tree.evaluated < budget else End.BUDGET, done.region,
                        chains[best], tops[best])
        start = tree.leaf_at(*start_pose)
        region, frontier = reopen(tree, region, picks, done.pending, start)
        assert isinstance(region, SortedRegion)


def current_leaves(tree: Tree, keys: np.ndarray) -> np.ndarray:
    """Sorted tagged leaves now in or equal to the tagged ``keys`` (each a leaf
    once: refined since, it stands for the leaves inside it)."""
    out = [keys[:0]]
    for level in np.unique(level_of(keys)):
        at = keys[level_of(keys) == level]
        refined = tree.is_refined(int(level), untagged(at))
        out.append(at[~refined])
        if refined.any():
            out.append(tree.leaves_of(at[refined]))
    return np.unique(np.concatenate(out))


def _every_level(candidates: np.ndarray) -> np.ndarray:
    """Refine every candidate leaf at once, whatever its level."""
    return candidates


__all__ = ["LEAKS", "LOWEST_FIRST_BATCH", "Leak", "TreeCeiling", "current_leaves", "lowest_first",
           "refine_until_settled"]
