"""Where to put the object when the problem leaves its position free and a
configuration is checked (``certify`` without a pose).

The object is moved along the family the optimiser also uses — sphere and disk
centred on the palm axis, ring centre on the palm axis with the problem's
orientation — to the height of largest clearance among the heights where it is
enclosed (winding or linking number nonzero). A coarse scan, then a bounded
scalar refinement.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from cageopt._validate import FloatArray
from cageopt.collision import clearance, hand_bodies
from cageopt.enclosure import cage_surface, hand_loop, linking_number, winding_number
from cageopt.objects import Pose, SweptCircleRing, Torus
from cageopt.problem import Problem

_SCAN = 48


def enclosure_number(problem: Problem, joints: FloatArray, pose: Pose) -> float:
    """Winding number of the object's centre (sphere, disk) or linking number of
    the hand loop with the ring's core, at (N, L+1, 3) joints and ``pose``."""
    obj = problem.object
    if isinstance(obj, SweptCircleRing):
        core, _ = obj.core_polyline(256)
        return linking_number(hand_loop(joints), pose.apply(core))
    return winding_number(pose.position, cage_surface(joints))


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


def place_object(problem: Problem, joints: FloatArray) -> Pose:
    """The pose of largest clearance on the palm axis among enclosed ones
    (the highest-clearance pose overall when none is enclosed)."""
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

    bodies = hand_bodies(problem.hand, joints)  # the hand does not move: build once

    def is_enclosed(height: float) -> bool:
        return encloses(problem, enclosure_number(problem, joints, pose_at(height)))

    def gap(height: float) -> float:
        return clearance(problem.hand, joints, problem.object, pose_at(height), bodies)[0]

    # Only enclosed heights compete, unless there are none (then all do).
    enclosed = [is_enclosed(h) for h in heights]
    must_enclose = any(enclosed)

    def score(height: float) -> float:
        if must_enclose and not is_enclosed(height):
            return -np.inf
        return gap(height)

    scores = np.array([gap(h) if ok or not must_enclose else -np.inf
                       for h, ok in zip(heights, enclosed, strict=True)])
    best = int(np.argmax(scores))
    lo, hi = heights[max(best - 1, 0)], heights[min(best + 1, _SCAN - 1)]
    refined = minimize_scalar(lambda h: -score(h), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-6})
    height = float(refined.x) if -refined.fun >= scores[best] else float(heights[best])
    return pose_at(height)
