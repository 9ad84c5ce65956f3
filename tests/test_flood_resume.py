"""The flood gathering several exit cells, and resumed from where it stopped
(cageopt.proofs.flood), on a grid of squares whose component is computed here
by a plain breadth-first search.

The space: 24 × 24 squares keyed y · 24 + x, 4-neighbours, a random third of
them blocked; the squares of the outer ring may exit. Exit squares are sinks:
reached, never expanded.
"""

from __future__ import annotations

import numpy as np
import pytest
from square_grid import Squares

from cageopt.proofs.flood import End, flood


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
