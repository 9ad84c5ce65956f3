"""RRT-Connect in joint space between two configurations, with random
shortcutting, for approach paths to a given cage: the one RRT-Connect of
:mod:`cageopt.proofs.rrt_connect`, in the space of joint angles.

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
from cageopt.proofs.rrt_connect import rrt_connect as search
from cageopt.proofs.rrt_connect import shortcut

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


class _Joints:
    """Joint angles within [lower, upper] as the search's space: Euclidean
    distances, straight edges, no partial extensions."""

    partial: float | None = None

    def __init__(self, edge_free: EdgeFree, lower: FloatArray, upper: FloatArray,
                 step: float) -> None:
        self.edge_free, self.lower, self.upper, self.step = edge_free, lower, upper, step
        self.checks = 0

    def free(self, a: FloatArray, b: FloatArray) -> bool:
        self.checks += 1
        return self.edge_free(a, b)

    def sample(self, rng: np.random.Generator) -> FloatArray:
        return rng.uniform(self.lower, self.upper)

    def distances(self, state: FloatArray, states: FloatArray) -> FloatArray:
        return np.linalg.norm(states - state, axis=1)

    def interpolate(self, a: FloatArray, b: FloatArray, s: float) -> FloatArray:
        return a + s * (b - a)

    def free_part(self, a: FloatArray, b: FloatArray) -> float:
        return 1.0 if self.free(a, b) else 0.0


def rrt_connect(start: FloatArray, goal: FloatArray, edge_free: EdgeFree, lower: FloatArray,
                upper: FloatArray, *, rng: np.random.Generator, step_size: float = 0.1,
                max_iterations: int = 5000, time_limit: float = 30.0,
                shortcuts: int = 100,
                progress: Callable[[int, int, float], None] | None = None) -> ConnectResult:
    """A collision-free joint-space path start → goal (both (L,) [rad]).

    Each iteration draws a sample within [lower, upper], extends one tree a
    step (≤ ``step_size`` rad) toward it and then greedily connects the other
    tree to the new node; the trees swap roles every iteration. Once they
    meet, ``shortcuts`` random pairs of path states are tried as direct edges.
    ``progress(iterations, nodes of both trees, elapsed [s])``, as the paper's
    RRT reports, is called every few seconds of the search.
    """
    began = time.perf_counter()
    space = _Joints(edge_free, np.asarray(lower, float), np.asarray(upper, float), step_size)

    def shown(iterations: int, starts: int, goals: int) -> None:
        if progress is not None:
            progress(iterations, starts + goals, time.perf_counter() - began)

    found = search(space, [np.asarray(start, float)], [np.asarray(goal, float)], rng=rng,
                   max_iterations=max_iterations, time_limit=time_limit, progress=shown)
    if found.interrupted:  # the caller's Ctrl-C
        raise KeyboardInterrupt
    path = None
    if found.path is not None:
        path = np.array(shortcut(found.path, space.free, rng, shortcuts))
    return ConnectResult(path, found.iterations, sum(found.nodes), space.checks,
                         time.perf_counter() - began)


__all__ = ["ConnectResult", "EdgeFree", "rrt_connect"]
