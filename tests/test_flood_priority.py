"""``flood(..., priority=…)``: the best-first order apart from the exit test.

A line of open cells 0 … 40 whose two ends may exit; the start is cell 25,
nearer the right end. Best first by the exit gap (the distance to the nearer
end, computed here), one cell at a time, the flood leaves at the right end;
with the priority "lowest key first" it must leave at the left end, and
"highest first" at the right, while the exit test stays the exit gap's.
"""

from __future__ import annotations

import numpy as np
import pytest

from cageopt.geometry.tolerances import SAFETY
from cageopt.proofs.flood import MIXED, End, flood

CELLS, START = 41, 25


class Line:
    """Cells 0 … CELLS − 1, each a neighbour of the next; every cell open."""

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        steps = np.concatenate([keys - 1, keys + 1])
        source = np.concatenate([np.arange(len(keys))] * 2)
        inside = (steps >= 0) & (steps < CELLS)
        return steps[inside], source[inside]

    def classify(self, keys: np.ndarray) -> np.ndarray:
        return np.full(len(keys), MIXED, dtype=np.int8)


def exit_gap(keys: np.ndarray) -> np.ndarray:
    """The distance to the nearer end [cells], below the safety margin at the ends."""
    return np.minimum(keys, CELLS - 1 - keys).astype(float) * (1.0 + SAFETY) - 0.5 * SAFETY


@pytest.mark.parametrize(("priority", "leaves_at"), [
    (None, CELLS - 1), (lambda keys: keys.astype(float), 0),
    (lambda keys: -keys.astype(float), CELLS - 1)])
def test_the_priority_orders_the_flood_and_the_gap_ends_it(priority, leaves_at) -> None:
    found = flood(Line(), np.array([START]), exit_gap=exit_gap, batch=1, priority=priority)
    assert found.end is End.EXIT and found.exit_key == leaves_at
    visited = found.region.size
    # One cell at a time from 25, straight to the end it leaves at: the cells
    # on the way and the start's other neighbour (27 to the left, 17 to the right).
    assert visited == (START + 2 if leaves_at == 0 else CELLS - START + 1)


def test_without_an_exit_the_component_is_the_same_in_any_order() -> None:
    sizes = {flood(Line(), np.array([START]), batch=3, priority=order).region.size
             for order in (None, lambda k: k.astype(float), lambda k: -k.astype(float))}
    assert sizes == {CELLS}
