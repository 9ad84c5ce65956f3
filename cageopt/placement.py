"""Where to put the object when the problem leaves its position free and a
configuration is checked (``certify`` without a pose).

The object is moved along the family the optimiser also uses — sphere and disk
centred on the palm axis, ring centre on the palm axis with the problem's
orientation — to the height of largest clearance among the heights where it is
enclosed (winding or linking number nonzero). A coarse scan, then a bounded
scalar refinement.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import Body, hand_bodies
from cageopt.collision.clearances import clearance_function
from cageopt.enclosure import (
    cage_surface,
    hand_loop,
    polygon_linking_numbers,
    winding_numbers,
)
from cageopt.geometry.linking import linking_number
from cageopt.objects import Pose, SweptCircleRing, Torus
from cageopt.problem import Problem

_SCAN = 48
#: Fewest sides of the polygon standing for a ring's core in the linking number.
_CORE_SIDES = 256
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
    if isinstance(obj, Torus):  # a planar regular polygon core: count crossings (exact)
        loop = hand_loop(joints)
        sides = core_sides(obj, problem.hand.finger_radius)
        return lambda centres: polygon_linking_numbers(loop, centres, rotation,
                                                       obj.core_radius, sides)
    if isinstance(obj, SweptCircleRing):
        loop = hand_loop(joints)
        core = obj.core_polyline(core_sides(obj, problem.hand.finger_radius))[0] @ rotation.T
        return lambda centres: np.array([linking_number(loop, core + c) for c in centres])
    surface = cage_surface(joints)
    return lambda centres: winding_numbers(centres, surface)


def core_sides(ring: SweptCircleRing, finger_radius: float) -> int:
    """Sides of the core polygon the linking number is counted on: at least 256,
    doubled until every core point lies within half of min(finger radius, tube
    radius) [m] of the polygon, which the linking proof needs (the polygon's
    sagitta below both; docs/ring-certificate.md, "Fine print")."""
    limit = 0.5 * min(finger_radius, ring.size)
    sides = _CORE_SIDES
    while ring.core_deviation(sides) >= limit:
        sides *= 2
    return sides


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
        return count(centres(heights))

    def is_enclosed(height: float) -> bool:
        return encloses(problem, float(numbers(np.array([height]))[0]))

    gaps = clearance_function(problem.hand, joints, problem.object, quaternion, bodies)

    def centres(heights: FloatArray) -> FloatArray:
        return np.column_stack([np.zeros((len(heights), 2)), heights])

    def gap(height: float) -> float:
        return float(gaps(centres(np.array([height])))[0])

    # Only enclosed heights compete, unless there are none (then all do).
    enclosed = [encloses(problem, float(n)) for n in numbers(heights)]
    must_enclose = any(enclosed)

    def score(height: float) -> float:
        if must_enclose and not is_enclosed(height):
            return _OUTSIDE  # finite: scipy's bounded search turns ±inf into NaN warnings
        return gap(height)

    competing = np.array(enclosed) | (not must_enclose)
    scores = np.full(_SCAN, _OUTSIDE)
    scores[competing] = gaps(centres(heights[competing]))
    best = int(np.argmax(scores))
    lo, hi = heights[max(best - 1, 0)], heights[min(best + 1, _SCAN - 1)]
    refined, value = bounded_minimum(lambda h: -score(h), float(lo), float(hi), xatol=1e-6)
    height = refined if -value >= scores[best] else float(heights[best])
    return pose_at(height)


def bounded_minimum(f: Callable[[float], float], low: float, high: float,
                    xatol: float = 1e-5, maxiter: int = 500) -> tuple[float, float]:
    """``(x, f(x))``: a local minimum of the scalar ``f`` on [low, high] by
    Brent's bounded method (golden section plus parabolic steps), to ``xatol``.

    The algorithm of scipy's ``minimize_scalar(method="bounded")`` (fminbound),
    step for step, so placements are unchanged; written out here because
    importing scipy.optimize costs more than a whole ``cageopt check``.
    """
    sqrt_eps, golden_mean = math.sqrt(2.2e-16), 0.5 * (3.0 - math.sqrt(5.0))
    a, b = low, high
    fulc = a + golden_mean * (b - a)
    nfc = xf = fulc
    rat = e = 0.0
    fx = f(xf)
    calls = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > tol2 - 0.5 * (b - a):
        golden = True
        if abs(e) > tol1:  # try a parabola through the three best points
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r, e = e, rat
            if abs(p) < abs(0.5 * q * r) and q * (a - xf) < p < q * (b - xf):
                rat = p / q
                x = xf + rat
                if x - a < tol2 or b - x < tol2:
                    rat = tol1 * (1.0 if xm >= xf else -1.0)
            else:
                golden = True
        if golden:
            e = a - xf if xf >= xm else b - xf
            rat = golden_mean * e
        x = xf + (1.0 if rat >= 0.0 else -1.0) * max(abs(rat), tol1)
        fu = f(x)
        calls += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if calls >= maxiter:
            break
    return xf, fx
