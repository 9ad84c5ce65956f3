"""Where to put the object when the problem leaves its position free and a
configuration is checked (``certify`` without a pose).

The object is moved along the family the optimiser also uses — sphere and disk
centred on the palm axis, ring centre on the palm axis with the problem's
orientation — to the height of largest clearance among the heights where it is
enclosed (winding or linking number nonzero). A coarse scan, then a bounded
scalar refinement.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize_scalar

from cageopt._validate import FloatArray
from cageopt.collision import Body, clearance, hand_bodies
from cageopt.enclosure import (
    cage_surface,
    hand_loop,
    linking_number,
    winding_numbers,
)
from cageopt.objects import Pose, SweptCircleRing, Torus
from cageopt.problem import Problem

_SCAN = 48
#: Score of a height where the object is not enclosed [m]: below any gap.
_OUTSIDE = -1e6


def _enclosure_counter(problem: Problem, joints: FloatArray, rotation: FloatArray
                       ) -> Callable[[FloatArray], FloatArray]:
    """``numbers(centres)``: the enclosure numbers of the object centred at (K, 3)
    ``centres`` with (3, 3) ``rotation``, at (N, L+1, 3) joints — the winding
    number of the cage surface about the centre (sphere, disk) or the linking
    number of the hand loop with the ring's core. The surface (or the loop and
    the rotated core) is built once for every centre asked."""
    obj = problem.object
    if isinstance(obj, SweptCircleRing):
        loop = hand_loop(joints)
        core = obj.core_polyline(256)[0] @ rotation.T
        return lambda centres: np.array([linking_number(loop, core + c) for c in centres])
    surface = cage_surface(joints)
    return lambda centres: winding_numbers(centres, surface)


def enclosure_number(problem: Problem, joints: FloatArray, pose: Pose) -> float:
    """Winding number of the object's centre (sphere, disk) or linking number of
    the hand loop with the ring's core, at (N, L+1, 3) joints and ``pose``."""
    return float(_enclosure_counter(problem, joints, pose.rotation)(pose.position[None])[0])


def encloses(problem: Problem, number: float) -> bool:
    """Whether an enclosure number certifies enclosure: a nonzero integer for
    sphere and disk, ±1 for a ring. A number far from an integer means the
    centre (core) lies on the surface (loop): not enclosed."""
    if not np.isfinite(number):
        return False
    nearest = round(number)
    if abs(number - nearest) > 1e-3:
        return False
    if isinstance(problem.object, SweptCircleRing):
        return abs(nearest) == 1
    return nearest != 0


def place_object(problem: Problem, joints: FloatArray, bodies: list[Body] | None = None
                 ) -> Pose:
    """The pose of largest clearance on the palm axis among enclosed ones
    (the highest-clearance pose overall when none is enclosed); ``bodies``:
    the hand's, when the caller has them already."""
    quaternion = problem.orientation
    top = float(joints[..., 2].max()) + 2.0 * problem.object.size
    if isinstance(problem.object, SweptCircleRing):
        top += 2.0 * problem.object.size + problem.object.tube_diameter * 2.0
    # A ring's lowest start puts its core's inner crossing on the palm plane, so
    # that it is not hung around the (segment) palm from below.
    bottom = problem.object.core_radius if isinstance(problem.object, Torus) else 0.0
    heights = np.linspace(bottom, max(top, bottom + 1e-3), _SCAN)

    def pose_at(height: float) -> Pose:
        return Pose(np.array([0.0, 0.0, height]), quaternion)

    if bodies is None:
        bodies = hand_bodies(problem.hand, joints)  # the hand does not move: build once
    count = _enclosure_counter(problem, joints, Pose(np.zeros(3), quaternion).rotation)

    def numbers(heights: FloatArray) -> FloatArray:
        return count(np.column_stack([np.zeros((len(heights), 2)), heights]))

    def is_enclosed(height: float) -> bool:
        return encloses(problem, float(numbers(np.array([height]))[0]))

    def gap(height: float) -> float:
        return clearance(problem.hand, joints, problem.object, pose_at(height), bodies)[0]

    # Only enclosed heights compete, unless there are none (then all do).
    enclosed = [encloses(problem, float(n)) for n in numbers(heights)]
    must_enclose = any(enclosed)

    def score(height: float) -> float:
        if must_enclose and not is_enclosed(height):
            return _OUTSIDE  # finite: scipy's bounded search turns ±inf into NaN warnings
        return gap(height)

    scores = np.array([gap(h) if ok or not must_enclose else _OUTSIDE
                       for h, ok in zip(heights, enclosed, strict=True)])
    best = int(np.argmax(scores))
    lo, hi = heights[max(best - 1, 0)], heights[min(best + 1, _SCAN - 1)]
    refined = minimize_scalar(lambda h: -score(h), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-6})
    height = float(refined.x) if -refined.fun >= scores[best] else float(heights[best])
    return pose_at(height)
