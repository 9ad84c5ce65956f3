"""Holding under gravity with the hand's joint angles: the best held posture
when there is no cage, and where along an approach path the object becomes
held and caged (the escape height bracket of :mod:`cageopt.proofs.escape_height`
at each state).

**Best held posture**: the joint angles θ̄ whose proven escape height (the
lower end of the bracket) is largest.

The compass search of :mod:`cageopt.compass` over θ̄, from the best of the
seeds (the optimiser's best candidate, the midpoint of the joint limits, the
problem's open hand): a move that raises the proven height (ties: lowers the
upper end) is kept. Every posture is
scored with coarse cells; the winner's bracket is then computed at the
requested resolution. The object is placed as ``certify`` places it
(:func:`cageopt.placement.place_object`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.compass import compass_search
from cageopt.objects import Pose
from cageopt.placement import place_object
from cageopt.problem import Problem
from cageopt.proofs.escape_height import escape_height
from cageopt.proofs.height_result import EscapeHeight, Hold

#: The compass search's first step [rad] and the step it stops below [rad].
FIRST_STEP, LAST_STEP = 0.2, 0.025
#: Postures scored at most.
EVALUATIONS = 40
#: Cells per score, and the score's finest cube edge as a fraction of the object's reach.
SCORE_CELLS, SCORE_RESOLUTION = 100_000, 1.0 / 8.0


@dataclass(frozen=True)
class HeldPosture:
    """The best posture found: θ̄ (L,) [rad], the object's pose, its escape
    height bracket, the postures scored, the wall time [s], and whether Ctrl-C
    ended the search (the best so far is kept)."""

    theta: FloatArray
    object_pose: Pose
    height: EscapeHeight
    evaluations: int
    time_s: float
    interrupted: bool = False

    @property
    def held(self) -> bool:
        """Proven held (or caged): every escape rises more than 0."""
        return self.height.lower > 0.0

    def to_json(self) -> dict[str, Any]:
        return {"theta": [float(v) for v in self.theta],
                "object_pose": self.object_pose.to_json(),
                "escape_height": self.height.to_json(), "evaluations": self.evaluations,
                "time_s": self.time_s, "interrupted": self.interrupted}


def coarse_height(problem: Problem, theta: FloatArray, pose: Pose, gravity: FloatArray,
                  mass: float | None = None) -> EscapeHeight:
    """The escape height bracket with coarse cells (:data:`SCORE_CELLS`, cubes down
    to :data:`SCORE_RESOLUTION` × the object's reach): the score of a posture."""
    return escape_height(problem, theta, pose, gravity, mass=mass, budget=SCORE_CELLS,
                         resolution=SCORE_RESOLUTION * problem.object.reach)


def _score(height: EscapeHeight) -> tuple[float, float]:
    return (height.lower, -height.upper)


def held_posture(problem: Problem, gravity: FloatArray, seeds: Sequence[Any], *,
                 mass: float | None = None, resolution: float | None = None,
                 evaluations: int = EVALUATIONS,
                 progress: Callable[[str], None] | None = None) -> HeldPosture:
    """The posture of largest proven escape height (module docstring) under
    ``gravity`` (3,) [m/s²], searched from ``seeds`` ((L,) θ̄ [rad] each)."""
    began = time.perf_counter()
    hand = problem.hand
    limits = np.asarray(hand.joint_limits, dtype=float)
    coarse = SCORE_RESOLUTION * problem.object.reach

    def score(theta: FloatArray) -> tuple[EscapeHeight, Pose]:
        pose = place_object(problem, hand.joint_positions(theta))
        height = coarse_height(problem, theta, pose, gravity, mass)
        if height.hold is Hold.INTERRUPTED:
            raise KeyboardInterrupt
        return height, pose

    def report(count: int, best: tuple[EscapeHeight, Pose]) -> None:
        if progress is not None:
            progress(f"held posture: {count} postures, proven height "
                     f"{best[0].lower * 1e3:.1f} mm")

    found = compass_search(score, lambda a, b: _score(a[0]) > _score(b[0]), seeds, limits,
                           first_step=FIRST_STEP, last_step=LAST_STEP,
                           evaluations=evaluations,
                           settled=lambda best: not math.isfinite(best[0].lower),
                           report=report)
    theta, (height, pose), count, interrupted = (found.theta, found.score, found.evaluations,
                                                 found.interrupted)
    if not interrupted and resolution != coarse:
        final = escape_height(problem, theta, pose, gravity, mass=mass, resolution=resolution)
        interrupted = final.hold is Hold.INTERRUPTED
        height = height if interrupted else final
    return HeldPosture(theta, pose, height, count, time.perf_counter() - began, interrupted)


@dataclass(frozen=True)
class PathHeights:
    """The escape height at states of a joint path.

    Attributes:
        indices: the path states annotated (every state, or an even sample of
            at most :data:`PATH_STATES` with the last).
        heights: their brackets, in the same order.
        min_height: [m] the rise above which a state counts as held.
        first_held: the first annotated state proven to need a rise above
            ``min_height`` to escape (or caged), or None.
        first_caged: the first annotated state proven caged, or None.
        interrupted: Ctrl-C ended the annotation (the states before are kept).
    """

    indices: tuple[int, ...]
    heights: tuple[EscapeHeight, ...]
    min_height: float
    first_held: int | None
    first_caged: int | None
    interrupted: bool = False

    def to_json(self) -> dict[str, Any]:
        return {"min_height": self.min_height, "first_held": self.first_held,
                "first_caged": self.first_caged, "interrupted": self.interrupted,
                "states": [{"index": k, **h.to_json()} | {"path": [], "levels": []}
                           for k, h in zip(self.indices, self.heights, strict=True)]}


#: States of a path annotated at most.
PATH_STATES = 40


def path_heights(problem: Problem, path: FloatArray, pose: Pose, gravity: FloatArray, *,
                 min_height: float = 0.0, mass: float | None = None,
                 progress: Callable[[str], None] | None = None) -> PathHeights:
    """The escape height of the object at ``pose`` (fixed in the palm frame) at
    the states of ``path`` (K, L) [rad] under ``gravity`` (3,) [m/s²], scored
    with the coarse cells of the held-posture search."""
    path = np.asarray(path, dtype=float)
    count = len(path)
    indices = (list(range(count)) if count <= PATH_STATES else
               sorted({*np.linspace(0, count - 1, PATH_STATES).round().astype(int).tolist()}))
    heights: list[EscapeHeight] = []
    interrupted = False
    for k in indices:
        height = coarse_height(problem, path[k], pose, gravity, mass)
        if height.hold is Hold.INTERRUPTED:
            interrupted = True
            break
        heights.append(height)
        if progress is not None:
            progress(f"escape height: state {k + 1}/{count}")
    done = indices[:len(heights)]
    held = [k for k, h in zip(done, heights, strict=True) if h.lower > min_height]
    caged = [k for k, h in zip(done, heights, strict=True) if h.hold is Hold.CAGED]
    return PathHeights(tuple(done), tuple(heights), min_height, held[0] if held else None,
                       caged[0] if caged else None, interrupted)


__all__ = ["EVALUATIONS", "PATH_STATES", "HeldPosture", "PathHeights", "coarse_height",
           "held_posture", "path_heights"]
