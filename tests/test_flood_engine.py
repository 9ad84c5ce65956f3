"""The flood's own contract (cageopt.proofs.flood), on spaces whose answers are
written down here: a chain of cells, a grid of squares searched by the test's
own breadth-first search, and the two region stores.

What each test pins: when the cell budget stops a flood (the region holds more
cells than the budget, never fewer), that a stopped flood hands back its
region and the cells it did not expand (so a resumed flood finishes the same
component), the typed ending of a deadline and of Ctrl-C, the parents that
chain a cell back to its start, and the classes a region reports.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reach import counter, require
from square_grid import SIDE, Squares

from cageopt.proofs.flood import (
    BLOCKED,
    FREE,
    MIXED,
    DenseRegion,
    End,
    OutOfCells,
    OutOfTime,
    SortedRegion,
    flood,
    unique_first,
    unique_keys,
)

LENGTH = 10


class Chain:
    """Cells 0 … LENGTH − 1 in a row, each a step from the next; none blocked."""

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = np.concatenate([keys - 1, keys + 1])
        source = np.concatenate([np.arange(len(keys))] * 2)
        inside = (steps >= 0) & (steps < LENGTH)
        return steps[inside].astype(np.int64), source[inside]

    def classify(self, keys: np.ndarray) -> np.ndarray:
        return np.full(len(keys), MIXED, dtype=np.int8)


class Failing(Chain):
    """A chain whose classification raises ``error`` at its first call."""

    def __init__(self, error: BaseException) -> None:
        self.error = error

    def classify(self, keys: np.ndarray) -> np.ndarray:
        raise self.error


def test_the_budget_stops_a_flood_once_the_region_exceeds_it() -> None:
    # One cell more per round from the chain's end: the region holds 1, 2, 3, …
    done = flood(Chain(), np.array([0]), budget=5)
    assert done.end is End.BUDGET
    assert done.region.size == 6  # more cells than the budget, the first time
    assert done.pending.tolist() == [5]  # the cell reached last, not expanded yet
    assert done.region.evaluated == 5  # every cell classified once, the start not at all


def test_a_budget_equal_to_the_component_still_completes_it() -> None:
    done = flood(Chain(), np.array([0]), budget=LENGTH)
    assert done.end is End.COMPLETE and done.region.size == LENGTH


def test_a_resumed_region_larger_than_the_budget_is_expanded_once() -> None:
    region = SortedRegion(np.array([3, 4, 5]))
    done = flood(Chain(), np.array([3, 4, 5]), region=region, budget=1)
    assert done.end is End.BUDGET and done.region is region
    assert region.keys.tolist() == [2, 3, 4, 5, 6]


def test_a_flood_stopped_by_the_budget_resumes_to_the_full_component() -> None:
    for seed in range(4):
        space = Squares(seed)
        stopped = flood(space, np.array([space.start]), batch=3, budget=20)
        assert stopped.end is End.BUDGET and len(stopped.pending) > 0
        resumed = flood(space, np.array([space.start]), batch=3, region=stopped.region,
                        frontier=stopped.pending)
        assert resumed.end is End.COMPLETE
        assert set(resumed.region.keys.tolist()) == space.visited_by_search(exits_stop=False)


def test_the_priority_orders_the_first_cells_too() -> None:
    # Two starts, one cell expanded per round, the larger key first: the flood
    # stops (budget) after expanding 7 alone, before it reaches 2's neighbours.
    done = flood(Chain(), np.array([2, 7]), batch=1, budget=2,
                 priority=lambda keys: -keys.astype(float))
    assert done.end is End.BUDGET
    assert done.region.keys.tolist() == [2, 6, 7, 8]


@pytest.mark.parametrize(("error", "end"), [(OutOfTime(), End.TIME),
                                            (OutOfCells(), End.BUDGET)])
def test_a_classification_that_runs_out_names_the_cells_it_left(error: Exception,
                                                                end: End) -> None:
    region = SortedRegion(np.array([4]))
    done = flood(Failing(error), np.array([4]), region=region)
    assert done.end is end and done.region is region
    assert done.unclassified.tolist() == [3, 5]


def test_ctrl_c_returns_the_region_so_far() -> None:
    region = SortedRegion(np.array([4]))
    done = flood(Failing(KeyboardInterrupt()), np.array([4]), region=region)
    assert done.end is End.INTERRUPTED and done.region is region


def test_a_passed_deadline_ends_the_flood_with_its_open_cells() -> None:
    done = flood(Chain(), np.array([4]), deadline=-1.0)
    assert done.end is End.TIME and done.unclassified.tolist() == [4]


@pytest.mark.parametrize("dense", [False, True])
def test_chains_lead_from_the_start_through_neighbours(dense: bool) -> None:
    space = Squares(7)
    start = np.array([space.start])
    region = DenseRegion(start, SIDE * SIDE, parents=True) if dense else None
    done = flood(space, start, region=region)
    assert done.end is End.COMPLETE
    keys = done.region.keys.tolist()
    assert set(keys) == space.visited_by_search(exits_stop=False)
    far = max(keys, key=lambda k: abs(k % SIDE - SIDE // 2) + abs(k // SIDE - SIDE // 2))
    chain = done.region.chain(far)
    assert chain[0] == space.start and chain[-1] == far and len(chain) > 3
    assert all(b in space.steps(a) for a, b in itertools.pairwise(chain))
    assert done.region.parent(space.start) == space.start


def test_a_dense_region_counts_every_cell_it_adds_and_keeps_no_parents_by_default() -> None:
    region = DenseRegion(np.array([2]), 8)
    region.add(np.array([0, 5]), np.array([BLOCKED, FREE], dtype=np.int8), np.array([2, 2]))
    assert region.size == 3
    assert region.keys.tolist() == [0, 2, 5]
    assert region.classes.tolist() == [BLOCKED, MIXED, FREE]
    assert region.classes.dtype == np.int8  # one byte per cube of a dense grid
    assert region.classes_of(np.array([1, 5])).tolist() == [-1, FREE]
    assert region.counts() == {"blocked": 1, "mixed": 1, "free": 1}
    with pytest.raises(ValueError, match="no parents"):
        region.parent(5)


def test_a_sorted_region_of_one_cell_finds_it() -> None:
    region = SortedRegion(np.array([7]))
    assert region.classes_of(np.array([7, 8])).tolist() == [MIXED, -1]
    assert region.classes_of(np.array([7])).dtype == np.int8
    assert region.parent(7) == 7
    assert region.fresh(np.array([6, 7])).tolist() == [True, False]


def test_an_empty_sorted_region_knows_no_cell() -> None:
    region = SortedRegion(np.zeros(0, dtype=np.int64))
    assert region.classes_of(np.array([3])).tolist() == [-1]
    assert region.classes_of(np.array([3])).dtype == np.int8
    with pytest.raises(KeyError):
        region.parent(3)


def test_a_sorted_region_forgets_only_the_removed_cells() -> None:
    region = SortedRegion(np.array([1, 4, 9]))
    region.remove(np.array([4]))
    assert region.keys.tolist() == [1, 9] and region.size == 2
    assert region.parent(9) == 9


def test_unique_first_keeps_each_keys_first_companion() -> None:
    """Random keys with repeats; a quarter of the draws at least are long arrays
    with repeats, where an unstable sort would reorder the companions."""
    reached = counter("test_flood_engine: unique_first")

    @settings(max_examples=60, deadline=None)
    @given(st.integers(1, 400), st.integers(0, 2 ** 32 - 1))
    def check(length: int, seed: int) -> None:
        keys = np.random.default_rng(seed).integers(0, 41, length).tolist()
        companions = np.arange(len(keys))
        unique, first = unique_first(np.array(keys, dtype=np.int64), companions)
        assert unique.tolist() == sorted(set(keys))
        assert first.tolist() == [keys.index(k) for k in unique.tolist()]
        reached["cases"] += 1
        reached["long with repeats"] += len(keys) > 32 and len(set(keys)) < len(keys)

    check()
    require(reached, "long with repeats")


def test_unique_keys_are_the_sorted_set_of_the_keys() -> None:
    """Random int64 keys, some with repeats, some across 2⁴⁰ (the cells' tagged
    keys are that wide), some empty: the sorted set, computed by Python."""
    reached = counter("test_flood_engine: unique_keys")

    @settings(max_examples=60, deadline=None)
    @given(st.integers(0, 400), st.integers(0, 2 ** 32 - 1), st.sampled_from([41, 2 ** 40]))
    def check(length: int, seed: int, span: int) -> None:
        keys = np.random.default_rng(seed).integers(0, span, length)
        got = unique_keys(keys)
        assert got.tolist() == sorted(set(keys.tolist())) and got.dtype == np.int64
        reached["cases"] += 1
        reached["repeats"] += len(set(keys.tolist())) < length
        reached["empty"] += length == 0

    check()
    require(reached, "repeats")
