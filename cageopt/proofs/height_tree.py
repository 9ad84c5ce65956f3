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
from cageopt.proofs.adaptive import Tree, level_of, reopen, settle
from cageopt.proofs.flood import (
    BLOCKED,
    FREE,
    End,
    Flood,
    Region,
    SortedRegion,
    flood,
    unique_keys,
)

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


@dataclass(frozen=True)
class Complete:
    """The start's complete component under a ``ceiling`` [m] (a flood's
    region), and the tree's :attr:`~.adaptive.Tree.mark` when it was: a flood
    under a higher ceiling rises from it (:func:`raised`)."""

    region: SortedRegion
    ceiling: float
    mark: int


def refine_until_settled(space: TreeCeiling, start_pose: tuple[FloatArray, FloatArray], *,
                         budget: int, below: Complete | None = None) -> Leak:
    """Flood the start's component under ``space``'s ceiling, refining the
    mixed leaves on the leak chains and resuming (module docstring,
    :func:`.adaptive.settle`), until it is complete, leaks with nothing left to
    refine on its chains, or the tree has classified ``budget`` leaves.
    ``below``: the complete component under a lower ceiling to rise from;
    ``start_pose``: the start's position (3,) [m] and rotation (3, 3)."""
    tree = space.tree
    start = tree.leaf_at(*start_pose)
    region, frontier = ((tree.region_of(start), start) if below is None
                        else raised(space, below, start))

    def flood_from(start: np.ndarray, region: SortedRegion, frontier: np.ndarray) -> Flood:
        return lowest_first(space, start, budget=region.size + budget, region=region,
                            frontier=frontier, leaks=LEAKS)

    def pick(done: Flood, chains: tuple[np.ndarray, ...]) -> np.ndarray | None:
        if done.end is not End.EXIT or tree.evaluated >= budget:
            return None
        return tree.leaking(done.region, unique_keys(np.concatenate(chains)), _every_level)

    settled = settle(tree, start_pose, flood_from, pick, region, frontier)
    done = settled.flood
    if done.end is not End.EXIT:
        return Leak(done.end, done.region, start[:0], math.inf)
    tops = [float(space.low(chain).max()) for chain in settled.chains]
    best = int(np.argmin(tops))
    return Leak(End.EXIT if tree.evaluated < budget else End.BUDGET, done.region,
                settled.chains[best], tops[best])


def raised(space: TreeCeiling, below: Complete, start: np.ndarray) -> tuple[SortedRegion,
                                                                             np.ndarray]:
    """The region and frontier of a flood under ``space``'s ceiling resumed from
    the complete component ``below`` (under a ceiling no higher), ``start``
    (1,) the start's leaf now: the leaves of it refined since are taken out as
    a refinement takes them out (:func:`.adaptive.reopen`); the leaves walled
    off by the lower ceiling alone (open leaves whose low is above it) are
    taken out too, and the leaves they were reached from expanded again. Every
    other leaf keeps its class (a ceiling walls off a leaf by its low only), so
    the flood resumed ends with the cells a flood from the start visits."""
    assert space.ceiling >= below.ceiling, "a flood rises from a lower ceiling"
    tree = space.tree
    region = below.region.copy()
    refined = tree.refined_since(below.mark)
    refined = refined[region.classes_of(refined) >= 0]
    resumed, frontier = reopen(tree, region, refined, start[:0], start)
    assert isinstance(resumed, SortedRegion)
    walled = resumed.keys[resumed.classes == BLOCKED]
    lifted = walled[space.classify(walled) != BLOCKED]
    if lifted.size == 0:
        return resumed, frontier
    from_ = resumed.parents[np.isin(resumed.keys, lifted, assume_unique=True)]
    resumed.remove(lifted)
    return resumed, unique_keys(np.concatenate([frontier, from_[resumed.classes_of(from_) >= 0]]))


def _every_level(candidates: np.ndarray) -> np.ndarray:
    """Refine every candidate leaf at once, whatever its level."""
    return candidates


__all__ = ["LEAKS", "LOWEST_FIRST_BATCH", "Complete", "Leak", "TreeCeiling", "lowest_first",
           "raised", "refine_until_settled"]
