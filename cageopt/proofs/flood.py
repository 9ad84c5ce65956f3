"""The one flood: the start's component of not-blocked cells.

Cells are keyed by int64 (each prover keys its own cells: the cell
decomposition's cube × orientation cell, the centre flood's cubes, the
sphere's voxels). From the start cells the flood classifies every cell it
reaches and expands the cells that are not blocked, through the steps a
:class:`Space` allows (its neighbours, less the walls). It stops

* when no cell is left to expand: the component is **complete** (every cell
  reachable from the start through not-blocked cells is in it, whatever the
  order of expansion);
* at the first not-blocked cell that may hold an exit pose (``exit_gap``
  given; or at the ``leaks``-th such cell: exit cells are not expanded);
* when the cells visited exceed the ``budget``, or the space's classification
  runs out of its own budget (:class:`OutOfCells`);
* when the ``deadline`` (a :func:`~.budget.clock` reading [s]) has passed,
  checked between expansions, or the classification runs out of time
  (:class:`OutOfTime`);
* on Ctrl-C, with the cells visited so far.

Expansion is breadth first (the whole frontier at once) or best first
(``batch`` cells at a time, the lowest ``order`` first: the cell decomposition
expands the cells nearest the exit region first, so that a leak is found
early). Every cell keeps the cell it was reached from (the first in key
order), so a chain of cells leads back from any cell to a start.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.tolerances import SAFETY
from cageopt.proofs.budget import clock

#: Cell classes: every pose collides, some may, none does.
BLOCKED, MIXED, FREE = np.int8(0), np.int8(1), np.int8(2)


class OutOfCells(Exception):
    """Raised by a classification whose own budget ran out."""


class OutOfTime(OutOfCells):
    """Raised by a classification whose deadline passed."""


class End(Enum):
    """Why a flood stopped."""

    COMPLETE = "complete"  #: no open cell is left: the component is complete
    EXIT = "exit"  #: an open cell may hold an exit pose
    BUDGET = "budget"  #: the cells ran out
    TIME = "time"  #: the deadline passed
    INTERRUPTED = "interrupted"  #: Ctrl-C


class Space(Protocol):
    """The cells a flood runs over."""

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The keys (K,) of the cells one allowed step from (F,) ``keys``, and
        (K,) the index in ``keys`` of the cell each step is from."""

    def classify(self, keys: np.ndarray) -> np.ndarray:
        """(M,) classes of (M,) sorted new keys (may raise :class:`OutOfCells`)."""


class Region:
    """The visited cells: their classes and the cell each was reached from
    (itself for a start); the flood's own accumulator. Two stores:
    :class:`SortedRegion` (sparse keys) and :class:`DenseRegion` (keys below a
    known count)."""

    evaluated: int = 0  #: cells classified (starts excluded)
    size: int = 0  #: cells visited

    def fresh(self, keys: np.ndarray) -> np.ndarray:
        """(M,) whether each key is not visited yet."""
        return self.classes_of(keys) < 0

    def classes_of(self, keys: np.ndarray) -> np.ndarray:
        """(M,) the classes of ``keys``, −1 where not visited."""
        raise NotImplementedError

    def add(self, keys: np.ndarray, classes: np.ndarray, parents: np.ndarray) -> None:
        raise NotImplementedError

    def parent(self, key: int) -> int:
        raise NotImplementedError

    @property
    def keys(self) -> np.ndarray:
        """Every visited key, sorted."""
        raise NotImplementedError

    @property
    def classes(self) -> np.ndarray:
        """The classes of :attr:`keys`."""
        raise NotImplementedError

    def counts(self) -> dict[str, int]:
        bins = np.bincount(self.classes.astype(np.int64), minlength=3)
        return {"blocked": int(bins[BLOCKED]), "mixed": int(bins[MIXED]),
                "free": int(bins[FREE])}

    def open_keys(self) -> np.ndarray:
        """The keys of the cells that are not blocked, sorted."""
        return self.keys[self.classes != BLOCKED]

    def chain(self, key: int) -> list[int]:
        """Keys from a start to ``key`` along the parents."""
        out = [key]
        while True:
            parent = self.parent(out[-1])
            if parent == out[-1]:
                return out[::-1]
            out.append(parent)


class SortedRegion(Region):
    """Visited cells in sorted key arrays (merges by ``searchsorted``; no hashing)."""

    def __init__(self, starts: np.ndarray) -> None:
        self._keys = starts.copy()
        self._classes = np.full(len(starts), MIXED, dtype=np.int8)
        self._parents = starts.copy()
        self.size = len(starts)

    def _lookup(self, keys: np.ndarray) -> np.ndarray:
        if len(self._keys) == 0:
            return np.full(len(keys), -1, dtype=np.int64)
        where = np.minimum(np.searchsorted(self._keys, keys), len(self._keys) - 1)
        return np.where(self._keys[where] == keys, where, -1)

    def classes_of(self, keys: np.ndarray) -> np.ndarray:
        if len(self._keys) == 0:
            return np.full(len(keys), -1, dtype=np.int8)
        at = self._lookup(keys)
        return np.where(at >= 0, self._classes[np.maximum(at, 0)], -1).astype(np.int8)

    def add(self, keys: np.ndarray, classes: np.ndarray, parents: np.ndarray) -> None:
        at = np.searchsorted(self._keys, keys)
        self._keys, self._classes, self._parents = (np.insert(self._keys, at, keys),
                                                    np.insert(self._classes, at, classes),
                                                    np.insert(self._parents, at, parents))
        self.size = len(self._keys)

    def parent(self, key: int) -> int:
        at = int(self._lookup(np.array([key]))[0])
        if at < 0:
            raise KeyError(f"cell {key} is not visited")
        return int(self._parents[at])

    @property
    def parents(self) -> np.ndarray:
        """The cell each of :attr:`keys` was reached from (itself for a start)."""
        return self._parents

    def reached_through(self, gone: np.ndarray) -> np.ndarray:
        """Sorted keys of the cells whose chain of parents to a start passes
        through a cell of sorted ``gone`` (those included): pointer jumping,
        each round doubling the stretch of ancestors looked at."""
        up = np.searchsorted(self._keys, self._parents)  # a parent is always in the region
        marked = np.isin(self._keys, gone, assume_unique=True)
        while True:
            marked |= marked[up]
            higher = up[up]
            if np.array_equal(higher, up):
                return self._keys[marked]
            up = higher

    def copy(self) -> SortedRegion:
        """Another region with the same visited cells (its changes leave this one as it is)."""
        twin = SortedRegion(self._keys[:0])
        twin._keys, twin._classes, twin._parents = self._keys, self._classes, self._parents
        twin.size, twin.evaluated = self.size, self.evaluated
        return twin

    def remove(self, keys: np.ndarray) -> None:
        """Forget the visited cells of sorted ``keys`` (the others stay as they were)."""
        keep = ~np.isin(self._keys, keys, assume_unique=True)
        self._keys, self._classes, self._parents = (self._keys[keep], self._classes[keep],
                                                    self._parents[keep])
        self.size = len(self._keys)

    @property
    def keys(self) -> np.ndarray:
        return self._keys

    @property
    def classes(self) -> np.ndarray:
        return self._classes


class DenseRegion(Region):
    """Visited cells of keys 0 … ``count`` − 1 in dense arrays (a cube grid
    whose every cell may be reached); ``parents``: keep the cells reached from."""

    def __init__(self, starts: np.ndarray, count: int, parents: bool = False) -> None:
        self._state = np.full(count, -1, dtype=np.int8)
        self._parents = np.full(count, -1, dtype=np.int64) if parents else None
        self.add(starts, np.full(len(starts), MIXED, dtype=np.int8), starts)

    def classes_of(self, keys: np.ndarray) -> np.ndarray:
        return self._state[keys]

    def add(self, keys: np.ndarray, classes: np.ndarray, parents: np.ndarray) -> None:
        self._state[keys] = classes
        if self._parents is not None:
            self._parents[keys] = parents
        self.size += len(keys)

    def parent(self, key: int) -> int:
        if self._parents is None:
            raise ValueError("this region keeps no parents")
        return int(self._parents[key])

    @property
    def keys(self) -> np.ndarray:
        return np.flatnonzero(self._state >= 0)

    @property
    def classes(self) -> np.ndarray:
        return self._state[self._state >= 0]


@dataclass
class Flood:
    """The outcome of :func:`flood`: the region, why it stopped, the exit cell
    reached (``EXIT``), the keys whose classification ran out of cells, and
    the open cells of the region not expanded yet (``pending``: a flood over
    the same region resumed from them, with ``frontier``, goes on where this
    one stopped), and every exit cell found (``exits``, ``exit_key`` the first)."""

    region: Region
    end: End
    exit_key: int | None = None
    unclassified: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pending: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    exits: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def complete(self) -> bool:
        return self.end is End.COMPLETE


def unique_keys(keys: np.ndarray) -> np.ndarray:
    """The sorted distinct values of (M,) ``keys``, as :func:`numpy.unique` gives
    them, by a sort and a mask: numpy 2.4's ``unique`` hashes first, 20–60×
    slower on 10⁴–3·10⁶ int64 keys (measured on these machines)."""
    keys = np.sort(np.asarray(keys).ravel())
    return keys[_run_starts(keys)]


def unique_first(keys: np.ndarray, companions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique ``keys`` with the companion of each key's first occurrence."""
    order = np.argsort(keys, kind="stable")
    keys, companions = keys[order], companions[order]
    first = _run_starts(keys)
    return keys[first], companions[first]


def _run_starts(keys: np.ndarray) -> np.ndarray:
    """(M,) whether each of the sorted ``keys`` is the first of its value."""
    first = np.ones(len(keys), dtype=bool)
    first[1:] = keys[1:] != keys[:-1]
    return first


#: How near the exit region a cell is (< SAFETY: it may hold an exit pose), for
#: (M,) keys: the order of a best-first flood.
ExitGap = Callable[[np.ndarray], FloatArray]


def flood(space: Space, starts: np.ndarray, *, exit_gap: ExitGap | None = None,
          batch: int | None = None, budget: int | None = None,
          region: Region | None = None, deadline: float | None = None,
          priority: ExitGap | None = None, frontier: np.ndarray | None = None,
          leaks: int = 1) -> Flood:
    """Flood the component of ``starts`` ((S,) sorted keys of open cells) in
    ``space`` (module docstring): breadth first, or best first by ``exit_gap``
    ``batch`` cells at a time; a cell with ``exit_gap`` below the safety margin
    ends it (``EXIT``). ``region``: where the visited cells go, holding the
    starts (default a :class:`SortedRegion`); ``deadline``: a
    :func:`~.budget.clock` reading [s] (``TIME`` once it has passed);
    ``priority``: the best-first order instead of ``exit_gap`` (smallest
    first; the exit test stays ``exit_gap``'s); ``frontier``: the region's
    cells to expand first (default every cell of the region: its starts);
    ``leaks``: the exit cells to find (at least) before it ends ``EXIT`` (it
    ends so, too, when every other open cell is expanded)."""
    starts = np.asarray(starts, dtype=np.int64)
    region = SortedRegion(starts) if region is None else region
    pending = region.keys if frontier is None else np.asarray(frontier, dtype=np.int64)
    try:
        return _expand(space, region, pending, exit_gap, batch, budget,
                       math.inf if deadline is None else deadline, leaks, priority)
    except KeyboardInterrupt:
        return Flood(region, End.INTERRUPTED)


def _expand(space: Space, region: Region, pending: np.ndarray, exit_gap: ExitGap | None,
            batch: int | None, budget: int | None, deadline: float, leaks: int,
            order: ExitGap | None = None) -> Flood:
    def gap_of(keys: np.ndarray) -> FloatArray:
        return exit_gap(keys) if exit_gap is not None else np.full(len(keys), np.inf)

    gap = gap_of(pending)
    out = gap < SAFETY  # a start's own cell may hold an exit pose
    found, pending = [pending[out]], pending[~out]
    priority = gap[~out] if order is None else order(pending)
    expanded = False
    while True:
        exits = np.concatenate(found)
        if len(exits) >= leaks or (exits.size and pending.size == 0):
            # Exit cells are never expanded; a resumed flood sees them first.
            return Flood(region, End.EXIT, int(exits[0]), exits=exits,
                         pending=np.concatenate([pending, exits]))
        if expanded and budget is not None and region.size > budget:
            return Flood(region, End.BUDGET, pending=pending)
        if pending.size == 0:
            return Flood(region, End.COMPLETE)
        if clock() > deadline:
            return Flood(region, End.TIME, unclassified=pending)
        if batch is not None and len(pending) > batch:
            pick = np.argpartition(priority, batch)[:batch]
            rest = np.ones(len(pending), dtype=bool)
            rest[pick] = False
            frontier, pending, priority = pending[pick], pending[rest], priority[rest]
        else:
            frontier, pending, priority = pending, pending[:0], priority[:0]
        candidates, source = space.neighbours(frontier)
        new_keys, origins = unique_first(candidates, frontier[source])
        fresh = region.fresh(new_keys)
        new_keys, origins = new_keys[fresh], origins[fresh]
        if new_keys.size == 0:
            continue
        try:
            classes = space.classify(new_keys)
        except OutOfTime:
            return Flood(region, End.TIME, unclassified=new_keys)
        except OutOfCells:
            return Flood(region, End.BUDGET, unclassified=new_keys)
        region.evaluated += int(new_keys.size)
        region.add(new_keys, classes, origins)
        opened = new_keys[classes != BLOCKED]
        gap = gap_of(opened)
        out = gap < SAFETY
        found.append(opened[out])
        pending = np.concatenate([pending, opened[~out]])
        priority = np.concatenate([priority, gap[~out] if order is None
                                   else order(opened[~out])])
        expanded = True


__all__ = ["BLOCKED", "FREE", "MIXED", "DenseRegion", "End", "ExitGap", "Flood", "OutOfCells",
           "OutOfTime",
           "Region", "SortedRegion", "Space", "flood", "unique_first", "unique_keys"]
