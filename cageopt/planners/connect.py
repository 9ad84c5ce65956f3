"""RRT-Connect in joint space between two configurations (Kuffner & LaValle,
2000), with random shortcutting, for approach paths to a given cage.

The planner is generic over ``edge_free(a, b) -> bool``, which must decide
whether the whole straight segment a→b is collision-free (the approach path
uses :func:`cageopt.planners.motion.certified_segment`, so every returned
edge is proven free).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray

EdgeFree = Callable[[FloatArray, FloatArray], bool]


@dataclass(frozen=True)
class ConnectResult:
    """Outcome of :func:`rrt_connect`.

    Attributes:
        path: (K, L) from start to goal [rad], or None when the budget ran out.
        iterations: samples drawn; nodes: configurations in both trees;
        edge_checks: calls of ``edge_free``; time_s: wall time [s].
    """

    path: FloatArray | None
    iterations: int
    nodes: int
    edge_checks: int
    time_s: float


class _Tree:
    def __init__(self, root: FloatArray) -> None:
        self.nodes = [np.asarray(root, dtype=float)]
        self.parents = [-1]

    def nearest(self, target: FloatArray) -> int:
        return int(np.argmin(np.linalg.norm(np.asarray(self.nodes) - target, axis=1)))

    def add(self, state: FloatArray, parent: int) -> int:
        self.nodes.append(state)
        self.parents.append(parent)
        return len(self.nodes) - 1

    def branch(self, index: int) -> list[FloatArray]:
        """Root → node ``index``."""
        out = []
        while index >= 0:
            out.append(self.nodes[index])
            index = self.parents[index]
        return out[::-1]


def rrt_connect(start: FloatArray, goal: FloatArray, edge_free: EdgeFree, lower: FloatArray,
                upper: FloatArray, *, rng: np.random.Generator, step_size: float = 0.1,
                max_iterations: int = 5000, time_limit: float = 30.0,
                shortcuts: int = 100) -> ConnectResult:
    """A collision-free joint-space path start → goal (both (L,) [rad]).

    Each iteration draws a sample within [lower, upper], extends one tree a
    step (≤ ``step_size`` rad) toward it and then greedily connects the other
    tree to the new node; the trees swap roles every iteration. Once they
    meet, ``shortcuts`` random pairs of path states are tried as direct edges.
    """
    started = time.perf_counter()
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    checks = 0

    def free(a: FloatArray, b: FloatArray) -> bool:
        nonlocal checks
        checks += 1
        return edge_free(a, b)

    def steer(tree: _Tree, target: FloatArray) -> tuple[int, bool] | None:
        """One step from the nearest node toward ``target``: (new index,
        reached) or None when blocked."""
        near = tree.nearest(target)
        gap = target - tree.nodes[near]
        dist = float(np.linalg.norm(gap))
        reached = dist <= step_size
        new = target.copy() if reached else tree.nodes[near] + (step_size / dist) * gap
        if not free(tree.nodes[near], new):
            return None
        return tree.add(new, near), reached

    trees = (_Tree(start), _Tree(goal))
    iterations = 0
    while iterations < max_iterations and time.perf_counter() - started < time_limit:
        grow, other = (trees[0], trees[1]) if iterations % 2 == 0 else (trees[1], trees[0])
        iterations += 1
        extended = steer(grow, rng.uniform(lower, upper))
        if extended is None:
            continue
        target = grow.nodes[extended[0]]
        while True:  # connect: extend the other tree toward the new node until blocked
            step = steer(other, target)
            if step is None:
                break
            if step[1]:
                head, tail = (grow, other) if grow is trees[0] else (other, grow)
                head_end = extended[0] if head is grow else step[0]
                tail_end = step[0] if head is grow else extended[0]
                path = np.array(head.branch(head_end) + tail.branch(tail_end)[::-1][1:])
                path = _shortcut(path, free, rng, shortcuts)
                return ConnectResult(path, iterations, len(trees[0].nodes) + len(trees[1].nodes),
                                     checks, time.perf_counter() - started)
    return ConnectResult(None, iterations, len(trees[0].nodes) + len(trees[1].nodes), checks,
                         time.perf_counter() - started)


def _shortcut(path: FloatArray, free: EdgeFree, rng: np.random.Generator, attempts: int
              ) -> FloatArray:
    """Random shortcutting: replace the states between two path states by the
    direct edge whenever it is free."""
    states = list(path)
    for _ in range(attempts):
        if len(states) <= 2:
            break
        i, j = sorted(rng.choice(len(states), size=2, replace=False))
        if j - i >= 2 and free(states[i], states[j]):
            del states[i + 1:j]
    return np.array(states)
