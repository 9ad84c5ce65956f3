"""A test space for the flood: SIDE × SIDE squares keyed y · SIDE + x,
4-neighbours, a random third of them blocked, the squares of the outer ring
exits; its component computed by a plain breadth-first search."""

from __future__ import annotations

from collections import deque

import numpy as np

from cageopt.proofs.flood import BLOCKED, MIXED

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

    def visited_by_search(self, exits_stop: bool = True) -> set[int]:
        """Every square a breadth-first search from the start reaches, exit
        squares and blocked ones included, expanding only the open ones (and
        not the exits, when ``exits_stop``)."""
        seen, queue = {self.start}, deque([self.start])
        while queue:
            for n in self.steps(queue.popleft()):
                if n not in seen:
                    seen.add(n)
                    if not self.blocked[n] and not (exits_stop and self.exits(n)):
                        queue.append(n)
        return seen
