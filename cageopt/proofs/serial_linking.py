"""The torus' linking argument for any hand of capsules on a palm face: a hand
written finger by finger or read from an MJCF file (docs/prover.md, "A ring
on a loop of bodies").

**The loop.** For two fingers a and b, the closed polyline L runs from a
point of the palm face, along finger a's capsule axes base to tip, across to
finger b's tip, down finger b's axes and back to the face, and across the face
(a convex polygon: the segment stays on it). Each capsule is walked from its
end nearer the point before. Every vertex lies on a body (an axis end point in
its capsule of radius r, a face point in the face, r = 0); a segment between
two vertices of one body lies in that body, and a *bridge* between vertices x,
y of two bodies lies within t − δ of the bodies when

    |x − y| ≤ r_x + r_y + 2 (t − δ)                       (each half is near one end)

with t the tube radius and δ = R (1 − cos(π/n)) the distance of the core
circle's inscribed n-gon P from the circle (R the core radius).

**The argument.** Suppose the start is collision-free, every bridge holds and
the linking number lk(P, L) is not 0. Along a collision-free rigid motion the
core circle stays farther than t from every hand body, so P (within δ of it)
stays farther than t − δ from them, hence off L. The linking number of two
disjoint closed curves is constant under such a motion, and 0 once they lie
in disjoint balls: the ring cannot get away. It is caged, for the hand's
bodies as given (a chain-of-bodies hand's inner capsules: its real bodies,
which contain them, cage it too once they start clear).

*Capture.* With D a lower bound on the distance between P and L (the circle's
bound less δ and 10⁻⁹ m), a rigid motion moving every point of P by less than
D keeps P off L along the straight-line homotopy, so the linking number holds
and any collision-free pose so reached is caged: ``translation`` = D,
``rotation`` = 2 asin(D / 2R) (at most π/2), as for the paper's hand
(:mod:`.linking`).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.distances import (
    circle_samples,
    point_polygon_distance,
    segment_circle_bounds,
)
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.linking import linking_number
from cageopt.geometry.tolerances import CONTACT_ACCURACY, SAFETY
from cageopt.objects import Pose, Torus
from cageopt.problem import Problem
from cageopt.proofs.linking import start_clearance
from cageopt.proofs.result import Capture, Method, Proof, Reason, Verdict

#: Vertices of the core circle's inscribed polygon.
CORE_VERTICES = 256


@dataclass(frozen=True)
class LoopDetails:
    """The argument's numbers (None: not reached) and the hypothesis that
    failed (None when it holds): the loop's two fingers (0-based), its linking
    number, its widest bridge's gap |x − y| − r_x − r_y [m] and the limit
    2 (t − δ) [m] it must keep to."""

    failure: str | None = None
    start_clearance: float | None = None
    fingers: tuple[int, int] | None = None
    linking_number: int | None = None
    widest_gap: float | None = None
    gap_limit: float | None = None

    def summary(self, proof: Any) -> str:
        if self.failure is not None or self.fingers is None:
            return self.failure or "not reached"
        return (f"holds: fingers {self.fingers[0] + 1} and {self.fingers[1] + 1} and the palm "
                f"face, linking number {self.linking_number}, widest gap "
                f"{self.widest_gap:.6f} m <= {self.gap_limit:.6f} m")

    def to_json(self, proof: Any) -> dict[str, Any]:
        out = {name: getattr(self, name) for name in
               ("start_clearance", "linking_number", "widest_gap", "gap_limit")
               if getattr(self, name) is not None}
        if self.fingers is not None:
            out["fingers"] = [f + 1 for f in self.fingers]
        if self.failure is not None:
            out["reason"] = self.failure
        return out


def capsule_fingers(hand: Any) -> list[int]:
    """The finger (0-based, −1 for the palm) of every capsule of
    ``hand.segments``, in its order."""
    layout = getattr(hand, "layout", None)
    if layout is not None:
        return [finger for finger, _ in layout]
    return [i for i, finger in enumerate(hand.digits) for _ in range(len(finger.link_lengths))]


def _face_point(point: FloatArray, face: FloatArray) -> FloatArray:
    """A point of the convex face polygon (z = 0) near ``point`` [m]: its
    projection when inside, else the nearest vertex."""
    flat = np.array([point[0], point[1], 0.0])
    if point_polygon_distance(flat[None], face)[0] <= SAFETY:
        return flat
    return face[int(np.argmin(np.linalg.norm(face - point, axis=1)))]


def finger_loop(shape: HandShape, fingers: list[int], a: int, b: int
                ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """The loop through fingers ``a`` and ``b`` (module docstring): its vertices
    (n, 3) [m], each vertex's body radius (n,) [m] and body label (n,) (−1 the face)."""
    radii = shape.link_radii
    points: list[FloatArray] = []
    sizes: list[float] = []
    bodies: list[int] = []
    for finger, backwards in ((a, False), (b, True)):
        index = [k for k, f in enumerate(fingers) if f == finger]
        walk: list[tuple[FloatArray, float, int]] = []
        last = np.zeros(3)  # from the palm outwards
        for k in index:
            near, far = shape.starts[k], shape.ends[k]
            if np.linalg.norm(far - last) < np.linalg.norm(near - last):
                near, far = far, near
            walk += [(near, float(radii[k]), k), (far, float(radii[k]), k)]
            last = far
        face = _face_point(walk[0][0], shape.palm)
        walk.insert(0, (face, 0.0, -1))
        for point, size, body in (walk[::-1] if backwards else walk):
            points.append(point)
            sizes.append(size)
            bodies.append(body)
    return np.array(points), np.array(sizes), np.array(bodies)


def widest_bridge(points: FloatArray, sizes: FloatArray, bodies: np.ndarray) -> float:
    """The largest |x − y| − r_x − r_y [m] over the loop's bridges (closing edge
    included; the face's own edge is on the face)."""
    following = np.roll(np.arange(len(points)), -1)
    bridge = bodies != bodies[following]
    gaps = (np.linalg.norm(points - points[following], axis=1) - sizes - sizes[following])
    return float(gaps[bridge].max(initial=-math.inf))


def prove_serial_linking(problem: Problem, theta: Any, pose: Pose) -> Proof:
    """The linking argument (module docstring) for a torus held by any two
    fingers of a hand of capsules on a palm face."""
    began = time.perf_counter()
    hand, ring = problem.hand, problem.object
    if not isinstance(ring, Torus):
        raise TypeError(f"the linking argument is for tori, not {type(ring).__name__}")
    found: dict[str, Any] = {}

    def done(failure: str | None, capture: Capture | None = None) -> Proof:
        return Proof(Verdict.CAGED if failure is None else Verdict.UNKNOWN, Method.LINKING,
                     0.0, LoopDetails(failure, **found), capture=capture,
                     reason=None if failure is None else Reason.HYPOTHESIS,
                     time_s=time.perf_counter() - began)

    shape = HandShape.of(hand, np.asarray(theta, dtype=float))
    if len(shape.palm) < 3:
        return done("the loop needs a palm face")
    found["start_clearance"] = start = start_clearance(shape, ring, pose)
    if not start > 0.0:
        return done("the start pose is not collision-free")
    tube, core = 0.5 * ring.tube_diameter, ring.core_radius
    limit = 2.0 * (tube - core * (1.0 - math.cos(math.pi / CORE_VERTICES))) - 2.0 * SAFETY
    rotation = pose.rotation
    polygon, _ = circle_samples(pose.position, rotation[:, 0], rotation[:, 1], core,
                                CORE_VERTICES)
    fingers = capsule_fingers(hand)
    best: tuple[float, int, tuple[int, int], FloatArray] | None = None
    for a, b in itertools.combinations(sorted(set(fingers) - {-1}), 2):
        loop = finger_loop(shape, fingers, a, b)
        gap, total = widest_bridge(*loop), linking_number(polygon, loop[0])
        number = round(total)
        # Two disjoint closed polylines link by an integer; far from one, they touch.
        if number and abs(total - number) < 0.25 and gap <= limit and (
                best is None or gap < best[0]):
            best = (gap, number, (a, b), loop[0])
    found["gap_limit"] = limit
    if best is None:
        return done("no loop of two fingers and the palm face links the core with every "
                    "gap narrower than the tube")
    found.update(widest_gap=best[0], linking_number=best[1], fingers=best[2])
    points = best[3]
    lower, _ = segment_circle_bounds(points, np.roll(points, -1, axis=0),
                                     np.asarray(pose.position, dtype=float)[None],
                                     rotation[:, 2][None], core, CONTACT_ACCURACY)
    # P is within δ of the circle: a motion moving P's points by less than D keeps it off L.
    distance = float(lower.min()) - core * (1.0 - math.cos(math.pi / CORE_VERTICES)) - SAFETY
    if not distance > 0.0:
        return done(None)
    rotation_bound = min(2.0 * math.asin(min(distance / (2.0 * core), 1.0)), 0.5 * math.pi)
    return done(None, Capture(distance, rotation_bound, None, None))


__all__ = ["CORE_VERTICES", "LoopDetails", "capsule_fingers", "finger_loop", "prove_serial_linking",
           "widest_bridge"]
