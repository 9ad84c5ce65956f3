"""RRT-Connect (Kuffner & LaValle, 2000), generic over the space it plans in,
with random shortcutting.

Two trees grow from the start states and from the goal states. Each
iteration draws a sample, extends one tree a step towards it, and then
greedily connects the other tree to the new state; the trees swap roles
every iteration, the start tree first. They meet when a connection reaches
the new state. A :class:`Space` says how to sample, how far states are
apart, how to interpolate, and how much of an edge is free; with
``partial`` it keeps the free part of a blocked edge (the tree creeps along
obstacles, which helps in narrow passages). A goal test on the start tree's
new states (the escape planner's "outside the hand") ends the search too.

Used by the SE(3) escape planner (:mod:`.se3_escape`: poses of the object)
and by the approach paths of :mod:`cageopt.planners` (joint angles).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np

from cageopt._validate import FloatArray

#: Progress lines come at most this often [s].
PROGRESS_EVERY = 2.0


class Space(Protocol):
    """The space a search runs in: states are (d,) arrays."""

    #: The longest extension of a tree towards a sample.
    step: float
    #: Keep the free part of a blocked extension longer than this (None: keep none).
    partial: float | None

    def sample(self, rng: np.random.Generator) -> FloatArray: ...

    def distances(self, state: FloatArray, states: FloatArray) -> FloatArray:
        """(n,) distances from ``state`` to (n, d) ``states``."""

    def interpolate(self, a: FloatArray, b: FloatArray, s: float) -> FloatArray: ...

    def free_part(self, a: FloatArray, b: FloatArray) -> float:
        """The largest s ∈ [0, 1] such that the edge from a to its point at s is
        free (1 for a free edge)."""


class Growth(Enum):
    """How an extension ended."""

    TRAPPED = 0  #: nothing added
    ADVANCED = 1  #: a step towards the target added
    REACHED = 2  #: the target itself added
    PARTIAL = 3  #: the free part of a blocked step added


class Tree:
    """A tree of states in a growing (capacity, d) array, with parent indices."""

    def __init__(self, roots: Sequence[FloatArray]) -> None:
        self.states = np.array([np.asarray(r, dtype=float) for r in roots])
        self.parent = [-1] * len(roots)
        self.size = len(roots)

    def add(self, state: FloatArray, parent: int) -> int:
        if self.size == len(self.states):
            self.states = np.concatenate([self.states, np.empty_like(self.states)])
        self.states[self.size] = state
        self.parent.append(parent)
        self.size += 1
        return self.size - 1

    def state(self, k: int) -> FloatArray:
        return self.states[k].copy()

    def nearest(self, space: Space, target: FloatArray) -> int:
        return int(np.argmin(space.distances(target, self.states[:self.size])))

    def branch(self, k: int) -> list[FloatArray]:
        """States from the root to node k."""
        chain = []
        while k >= 0:
            chain.append(self.state(k))
            k = self.parent[k]
        return chain[::-1]


def extend(space: Space, tree: Tree, target: FloatArray) -> tuple[Growth, int]:
    """One step of ``tree`` from its nearest state towards ``target``."""
    near = tree.nearest(space, target)
    start = tree.state(near)
    gap = float(space.distances(target, start[None])[0])
    growth = Growth.REACHED
    if gap > space.step:
        target, growth = space.interpolate(start, target, space.step / gap), Growth.ADVANCED
    part = space.free_part(start, target)
    if part == 1.0:
        return growth, tree.add(target, near)
    if space.partial is None or part * gap < space.partial:
        return Growth.TRAPPED, -1
    return Growth.PARTIAL, tree.add(space.interpolate(start, target, part), near)


def connect(space: Space, tree: Tree, target: FloatArray) -> tuple[Growth, int]:
    """Extend ``tree`` towards ``target`` until it is reached or the tree is blocked."""
    while True:
        growth, node = extend(space, tree, target)
        if growth is not Growth.ADVANCED:
            return growth, node


@dataclass(frozen=True)
class Search:
    """Outcome of :func:`rrt_connect`.

    Attributes:
        path: the states from a start to a goal (or to a state the goal test
            accepts), or None.
        iterations: samples drawn.
        nodes: (start tree, goal tree) sizes.
        interrupted: stopped by Ctrl-C.
        time_s: wall time [s].
    """

    path: list[FloatArray] | None
    iterations: int
    nodes: tuple[int, int]
    interrupted: bool
    time_s: float


def rrt_connect(space: Space, starts: Sequence[FloatArray], goals: Sequence[FloatArray], *,
                rng: np.random.Generator, max_iterations: int,
                time_limit: float = float("inf"),
                reached: Callable[[FloatArray], bool] | None = None,
                progress: Callable[[int, int, int], None] | None = None) -> Search:
    """Search a path from ``starts`` to ``goals`` (module docstring), at most
    ``max_iterations`` samples and ``time_limit`` [s]; ``reached`` is the goal
    test on the start tree's states; ``progress(iterations, start nodes, goal
    nodes)`` is called every :data:`PROGRESS_EVERY` seconds. Ctrl-C ends it
    with what it has (``interrupted``)."""
    began = time.perf_counter()
    trees = (Tree(starts), Tree(goals))
    iterations, shown = 0, began
    path: list[FloatArray] | None = None

    def result(interrupted: bool) -> Search:
        return Search(path, iterations, (trees[0].size, trees[1].size), interrupted,
                      time.perf_counter() - began)

    try:
        if reached is not None and reached(trees[0].states[0]):
            path = [trees[0].state(0)]
        while path is None and iterations < max_iterations:
            if time.perf_counter() - began >= time_limit:
                break
            iterations += 1
            grow, other = trees if iterations % 2 else trees[::-1]
            growth, node = extend(space, grow, space.sample(rng))
            if growth is Growth.TRAPPED:
                continue
            new = grow.state(node)
            if grow is trees[0] and reached is not None and reached(new):
                path = trees[0].branch(node)
                break
            growth, joint = connect(space, other, new)
            if growth is Growth.REACHED:
                head, tail = (node, joint) if grow is trees[0] else (joint, node)
                path = trees[0].branch(head) + trees[1].branch(tail)[::-1][1:]
            if progress is not None and time.perf_counter() - shown >= PROGRESS_EVERY:
                shown = time.perf_counter()
                progress(iterations, trees[0].size, trees[1].size)
    except KeyboardInterrupt:
        return result(True)
    return result(False)


def shortcut(path: list[FloatArray], edge_free: Callable[[FloatArray, FloatArray], bool],
             rng: np.random.Generator, attempts: int) -> list[FloatArray]:
    """Random shortcutting: replace the states between two path states by the
    direct edge whenever it is free."""
    states = list(path)
    for _ in range(attempts):
        if len(states) <= 2:
            break
        i, j = sorted(rng.choice(len(states), size=2, replace=False))
        if j - i >= 2 and edge_free(states[i], states[j]):
            del states[i + 1:j]
    return states


__all__ = ["PROGRESS_EVERY", "Growth", "Search", "Space", "Tree", "connect", "extend",
           "rrt_connect", "shortcut"]
