"""The flood gathering several exit cells, and resumed from where it stopped
(cageopt.proofs.flood), on a grid of squares whose component is computed here
by a plain breadth-first search.

The space: 24 × 24 squares keyed y · 24 + x, 4-neighbours, a random third of
them blocked; the squares of the outer ring may exit. Exit squares are sinks:
reached, never expanded.
"""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from cageopt.proofs.flood import BLOCKED, MIXED, End, flood

SIDE = 24


class Squares:
    def __init__(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        self.blocked = rng.random(SIDE * SIDE) < 0.33
        self.blocked[self.start] = False

    start = (SIDE // 2) * SIDE + SIDE // 2

    @staticmethod
    def steps(key: int) -> list[int]:
        y, x = divmod(key, SIDE)
        return [(y + dy) * SIDE + x + dx for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1))
                if 0 <= y + dy < SIDE and 0 <= x + dx < SIDE]

    @staticmethod
    def exits(key: int) -> bool:
        y, x = divmod(key, SIDE)
        return min(x, y) == 0 or max(x, y) == SIDE - 1

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pairs = [(n, i) for i, k in enumerate(keys.tolist()) for n in self.steps(k)]
        return (np.array([p[0] for p in pairs], dtype=np.int64),
                np.array([p[1] for p in pairs], dtype=np.int64))

    def classify(self, keys: np.ndarray) -> np.ndarray:
        return np.where(self.blocked[keys], BLOCKED, MIXED).astype(np.int8)

    def exit_gap(self, keys: np.ndarray) -> np.ndarray:
        return np.array([-1.0 if self.exits(k) else 1.0 for k in keys.tolist()])

    def visited_by_search(self) -> set[int]:
        """Every square a breadth-first search from the start reaches, exit
        squares and blocked ones included, expanding only open non-exit ones."""
        seen, queue = {self.start}, deque([self.start])
        while queue:
            for n in self.steps(queue.popleft()):
                if n not in seen:
                    seen.add(n)
                    if not self.blocked[n] and not self.exits(n):
                        queue.append(n)
        return seen


@pytest.mark.parametrize("seed", range(6))
def test_gathered_and_resumed_floods_visit_what_the_search_visits(seed: int) -> None:
    space = Squares(seed)
    start = np.array([space.start])
    expected = space.visited_by_search()
    exits = sorted(k for k in expected if space.exits(k) and not space.blocked[k])
    assert len(exits) >= 3  # the random grids leak in several places
    first = flood(space, start, exit_gap=space.exit_gap, batch=5, leaks=2)
    assert first.end is End.EXIT and 2 <= len(first.exits) < len(exits)
    assert set(first.exits.tolist()) <= set(exits)
    # Exit squares are never expanded: none is the parent of another square.
    parents = {first.region.parent(k) for k in first.region.keys.tolist()}
    assert not parents & set(exits)
    everything = 10 ** 6
    resumed = flood(space, start, exit_gap=space.exit_gap, batch=5, region=first.region,
                    frontier=first.pending, leaks=everything)
    whole = flood(space, start, exit_gap=space.exit_gap, batch=5, leaks=everything)
    for done in (resumed, whole):
        assert done.end is End.EXIT
        assert set(done.region.keys.tolist()) == expected
        assert sorted(done.exits.tolist()) == exits
