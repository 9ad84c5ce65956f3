"""The one derivative-free search over θ̄: a compass (pattern) search.

From the best of the seeds, each joint is moved by ± a step within its
limits; a move whose score is better is kept, and the step is halved when no
move of a sweep over the joints is. θ̄ has at most a handful of coordinates,
so a sweep costs 2 L scores. Ctrl-C ends the search with the best so far.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from cageopt._validate import FloatArray

Score = TypeVar("Score")


@dataclass(frozen=True)
class Searched(Generic[Score]):
    """The best posture θ̄ (L,) [rad] found, its score, the postures scored,
    and whether Ctrl-C ended the search."""

    theta: FloatArray
    score: Score
    evaluations: int
    interrupted: bool


def compass_search(score: Callable[[FloatArray], Score],
                   better: Callable[[Score, Score], bool], seeds: Sequence[Any],
                   limits: FloatArray, *, first_step: float, last_step: float,
                   evaluations: int, settled: Callable[[Score], bool] | None = None,
                   report: Callable[[int, Score], None] | None = None) -> Searched[Score]:
    """The compass search (module docstring) of ``score`` over θ̄ within
    ``limits`` (L, 2) [rad], from ``seeds`` ((L,) each, clipped to the limits),
    with steps from ``first_step`` down to ``last_step`` [rad] and at most
    ``evaluations`` scores; ``better(a, b)``: a beats b; ``settled(best)``:
    nothing can beat it (stop); ``report(count, best)`` after every sweep.
    Ctrl-C with no seed scored is raised again."""
    count, interrupted = 0, False
    best: tuple[FloatArray, Score] | None = None
    try:
        for seed in seeds:
            theta = np.clip(np.asarray(seed, dtype=float), limits[:, 0], limits[:, 1])
            value = score(theta)
            count += 1
            if best is None or better(value, best[1]):
                best = (theta, value)
        assert best is not None, "at least one seed"
        step = first_step
        while (step >= last_step and count < evaluations
               and not (settled is not None and settled(best[1]))):
            moved = False
            for joint in range(len(best[0])):
                for sign in (1.0, -1.0):
                    theta = best[0].copy()
                    theta[joint] = np.clip(theta[joint] + sign * step, *limits[joint])
                    if count >= evaluations or np.array_equal(theta, best[0]):
                        continue
                    value = score(theta)
                    count += 1
                    if better(value, best[1]):
                        best, moved = (theta, value), True
            if report is not None:
                report(count, best[1])
            if not moved:
                step *= 0.5
    except KeyboardInterrupt:
        interrupted = True
    if best is None:
        raise KeyboardInterrupt
    return Searched(best[0], best[1], count, interrupted)


__all__ = ["Searched", "compass_search"]
