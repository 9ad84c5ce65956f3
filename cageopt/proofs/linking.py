"""The ring's linking number with the hand loop, by counting crossings.

Independent of :mod:`cageopt.enclosure` (which integrates Gauss's formula):
the two-fingered hand's loop — finger 1 from base to tip, finger 2 from tip to
base, closed by the fingertip segment and the palm segment — lies in the plane
spanned by ``u_1`` and ``e_z``. For a planar loop the linking number with a
closed curve is the signed count of the curve's crossings of that plane,
each weighted by the loop's winding number about the crossing point:

    lk = Σ_k  w(x_k) · sign(t_k · m),      m = u_1 × e_z,

with w measured counter-clockwise about m and t_k the curve's tangent. For a
torus the core circle meets the plane where ``C + A cos α + B sin α = 0``,
solved in closed form; other swept-circle rings use their core polyline, whose
edges cross the plane at most once each.

**Torus — the linking argument.** For a two-fingered hand the hand loop is
finger 1's link segments from base to tip, the *virtual tip segment* from
tip 1 to tip 2, finger 2's links back to its base and the palm segment b₂b₁
(a body: the palm of a two-fingered hand is that segment). Suppose (checked
here, with verify's own code)

1. the start pose is collision-free (:func:`.paths.clearance_bound` > 0);
2. the linking number lk of the core circle with the hand loop is not 0
   (:func:`ring_linking_number`, counted by plane crossings, not
   :mod:`cageopt.enclosure`'s Gauss integral);
3. the tip gap g (between the tip centres) satisfies g/2 ≤ a + r_f − 10⁻⁹ m
   (a the tube radius, r_f the finger radius).

The linking number of two disjoint closed curves is constant under a motion
that keeps them disjoint, and 0 once they lie in disjoint balls. So if the
ring escaped, its core would at some moment meet a point x of the loop. On a
link or the palm segment, x is a hand-body point inside the tube: a
collision. On the virtual tip segment, the nearer tip centre t is within g/2
of x, hence within a + r_f of the core: the tip's ball of radius r_f and the
solid torus meet: a collision. So no collision-free motion frees the ring: it
is caged (docs/ring-certificate.md gives the same argument for ``certify``,
with the paper's stricter g ≤ 2a).

*Capture.* Let D be a lower bound on the distance between the core circle and
the hand loop (all its segments, the virtual one included), less 10⁻⁹ m. A
rigid motion that moves every core point by less than D is joined to the
identity by the straight-line homotopy p ↦ p + s (g(p) − p), s ∈ [0, 1],
whose curves all stay farther than 0 from the loop; so lk is unchanged, and
any collision-free pose so reached is caged by the same argument. A
translation by t moves every core point by t: ``translation`` = D. A rotation
by φ about an axis through the ring's centre moves a core point (at most R
from that axis) by at most 2 R sin(φ/2), below D when
φ < 2 asin(D / (2R)): ``rotation`` = that angle (at most π/2, the largest tilt
of an axis line), and a tilt of the axis by φ is such a rotation. Motions
combining both are covered when t + 2 R sin(φ/2) < D. The argument gives no
component, so ``position_volume`` and ``orientation_solid_angle`` are None.
D comes from :func:`~cageopt.geometry.distances.segment_circle_bounds`: the distance along
a segment to a circle is |b − a|-Lipschitz, so samples bound it from below.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.distances import segment_circle_bounds
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import (
    CONTACT_ACCURACY,
    DEGENERATE,
    FINEST,
    PATH_ACCURACY,
    SAFETY,
)
from cageopt.hand import Hand
from cageopt.objects import Pose, SweptCircleRing, Torus
from cageopt.problem import Problem
from cageopt.proofs.paths import clearance_bound
from cageopt.proofs.result import Capture, Method, Proof, Reason, Verdict


def hand_loop_2d(hand: Hand, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The hand loop of a two-fingered hand as a planar polygon in the plane
    through the palm centre spanned by u_1 and e_z.

    Returns ``(polygon, basis)``: (n, 2) vertices in the coordinates
    (s, z) = (x·u_1, x·e_z) and the plane's (2, 3) basis.
    """
    if hand.fingers != 2:
        raise ValueError("the hand loop is defined for two-fingered hands")
    joints = hand.joint_positions(theta)
    loop = np.concatenate([joints[0], joints[1][::-1]])
    basis = np.stack([hand.finger_directions[0], np.array([0.0, 0.0, 1.0])])
    normal = np.cross(basis[0], basis[1])
    if np.abs(loop @ normal).max() > SAFETY:  # by construction; guards a changed hand model
        raise ValueError("the hand loop is not planar")
    return loop @ basis.T, basis


def winding_2d(point: FloatArray, polygon: FloatArray) -> int | None:
    """Winding number of a closed (n, 2) polygon about a 2-D point (Sunday's
    crossing rule, exact), or None when the point lies on the polygon."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    ab, ap = b - a, point - a
    t = np.clip(np.einsum("ij,ij->i", ap, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab),
                                                             np.finfo(float).tiny), 0.0, 1.0)
    if np.linalg.norm(ap - t[:, None] * ab, axis=1).min() <= SAFETY:  # on the loop: undefined
        return None
    left = ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0]
    up = (a[:, 1] <= point[1]) & (b[:, 1] > point[1]) & (left > 0)
    down = (a[:, 1] > point[1]) & (b[:, 1] <= point[1]) & (left < 0)
    return int(up.sum() - down.sum())


def _circle_crossings(centre: FloatArray, e1: FloatArray, e2: FloatArray, radius: float,
                      normal: FloatArray) -> list[tuple[FloatArray, int]]:
    """Points where the circle centre + radius (cos α e1 + sin α e2) crosses the
    plane x·normal = 0 transversally, with the sign of the crossing."""
    c0, a, b = float(centre @ normal), radius * float(e1 @ normal), radius * float(e2 @ normal)
    amplitude = math.hypot(a, b)
    if amplitude <= abs(c0):  # no crossing, or a tangency (contributes nothing)
        return []
    base, spread = math.atan2(b, a), math.acos(-c0 / amplitude)
    crossings = []
    for alpha in (base + spread, base - spread):
        point = centre + radius * (math.cos(alpha) * e1 + math.sin(alpha) * e2)
        slope = -a * math.sin(alpha) + b * math.cos(alpha)  # d/dα of the height
        crossings.append((point, 1 if slope > 0 else -1))
    return crossings


def _polyline_crossings(points: FloatArray, normal: FloatArray) -> list[tuple[FloatArray, int]]:
    heights = points @ normal
    nxt = np.roll(np.arange(len(points)), -1)
    crossings = []
    for i, j in zip(range(len(points)), nxt, strict=True):
        hi, hj = heights[i], heights[j]
        if (hi < 0.0 <= hj) or (hj < 0.0 <= hi):
            point = points[i] + (hi / (hi - hj)) * (points[j] - points[i])
            crossings.append((point, 1 if hj > hi else -1))
    return crossings


def ring_linking_number(hand: Hand, theta: FloatArray, ring: SweptCircleRing, pose: Pose
                        ) -> int | None:
    """Linking number of the hand loop at θ̄ (L,) [rad] with the ring's core at
    ``pose``, or None when the core passes through the loop (undefined)."""
    polygon, basis = hand_loop_2d(hand, np.asarray(theta, dtype=float))
    normal = np.cross(basis[0], basis[1])
    rotation = pose.rotation
    if isinstance(ring, Torus):
        crossings = _circle_crossings(pose.position, rotation[:, 0], rotation[:, 1],
                                      ring.core_radius, normal)
    else:
        core, _ = ring.core_polyline(512)
        crossings = _polyline_crossings(pose.apply(core), normal)
    total = 0
    for point, sign in crossings:
        winding = winding_2d(basis @ point, polygon)
        if winding is None:
            return None
        total += sign * winding
    return total


@dataclass(frozen=True)
class LinkingDetails:
    """The linking argument's numbers (None: not reached), and the hypothesis
    that failed (None when it holds)."""

    failure: str | None = None
    start_clearance: float | None = None
    linking_number: int | None = None
    tip_gap: float | None = None
    tip_gap_limit: float | None = None
    loop_distance: float | None = None

    def summary(self, proof: Proof) -> str:
        if self.failure is not None:
            return self.failure
        return (f"holds: linking number {self.linking_number}, tip gap {self.tip_gap:.6f} m "
                f"<= {self.tip_gap_limit:.6f} m, core {self.loop_distance:.6f} m from the "
                "hand loop")

    def to_json(self, proof: Proof) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name in ("start_clearance", "linking_number", "tip_gap", "tip_gap_limit",
                     "loop_distance"):
            if getattr(self, name) is not None:
                out[name] = getattr(self, name)
        if self.failure is not None:
            out["reason"] = self.failure
        return out


def hand_loop_segments(problem: Problem, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(K, 3) starts and ends [m] of the hand loop of a two-fingered hand: the
    links of both fingers, the virtual tip segment and the palm segment."""
    joints = problem.hand.joint_positions(theta)
    starts = [joints[0, :-1], joints[1, :-1], joints[0, -1:], joints[1, :1]]
    ends = [joints[0, 1:], joints[1, 1:], joints[1, -1:], joints[0, :1]]
    return np.concatenate(starts), np.concatenate(ends)


def loop_distance(problem: Problem, theta: FloatArray, ring: Torus, pose: Pose) -> float:
    """A lower bound [m] on the distance between the ring's core circle and the
    hand loop (:func:`hand_loop_segments`), within
    :data:`~cageopt.geometry.tolerances.CONTACT_ACCURACY`."""
    a, b = hand_loop_segments(problem, theta)
    centre = np.asarray(pose.position, dtype=float)[None]
    axis = pose.rotation[:, 2][None]
    lower, _ = segment_circle_bounds(a, b, centre, axis, ring.core_radius, CONTACT_ACCURACY)
    return float(lower.min())


def _palm_closes_the_loop(problem: Problem, theta: FloatArray) -> bool:
    """Whether the loop's closing edge is the palm body itself (a segment for N = 2)."""
    joints = problem.hand.joint_positions(theta)
    palm = np.asarray(problem.hand.palm_vertices, dtype=float)
    return len(palm) == 2 and (np.allclose(palm, joints[:, 0], rtol=0.0, atol=DEGENERATE)
                               or np.allclose(palm[::-1], joints[:, 0], rtol=0.0,
                                              atol=DEGENERATE))


def start_clearance(shape: HandShape, ring: Torus, pose: Pose) -> float:
    """A lower bound [m] on the ring's clearance at its start, positive whenever
    the start is clear by more than the finest accuracy."""
    # Coarse first: the bound only has to be positive. It is at most about
    # ``tolerance`` below the true clearance, so a bound below −2·tolerance is a
    # start in collision that no finer (and far costlier) bound can free.
    for tolerance in (PATH_ACCURACY, CONTACT_ACCURACY, FINEST):
        start = clearance_bound(shape, ring, pose, tolerance)
        if start > 0.0 or start < -2.0 * tolerance:
            break
    return start


def prove_linking(problem: Problem, theta: Any, pose: Pose) -> Proof:
    """The linking argument (module docstring) for a torus at θ̄ (L,) [rad] and
    ``pose``: caged, or unknown with the hypothesis that fails."""
    began = time.perf_counter()
    hand, ring = problem.paper_hand("the ring's linking argument"), problem.object
    if not isinstance(ring, Torus):
        raise TypeError(f"the linking argument is for tori, not {type(ring).__name__}")
    theta = hand.check_theta(theta)
    found: dict[str, Any] = {}

    def done(failure: str | None, capture: Capture | None = None) -> Proof:
        verdict = Verdict.CAGED if failure is None else Verdict.UNKNOWN
        return Proof(verdict, Method.LINKING, 0.0, LinkingDetails(failure, **found),
                     capture=capture, reason=None if failure is None else Reason.HYPOTHESIS,
                     time_s=time.perf_counter() - began)

    if hand.fingers != 2:
        return done("the hand loop is defined for two-fingered hands")
    if not _palm_closes_the_loop(problem, theta):
        return done("the palm is not the segment between the finger bases")
    shape = HandShape.of(hand, theta)
    found["start_clearance"] = start = start_clearance(shape, ring, pose)
    if not start > 0.0:
        return done("the start pose is not collision-free")
    found["linking_number"] = number = ring_linking_number(hand, theta, ring, pose)
    if not number:
        return done("the core is not linked with the hand loop")
    tube, finger = 0.5 * ring.tube_diameter, float(hand.finger_radius)
    joints = hand.joint_positions(theta)
    gap = float(np.linalg.norm(joints[0, -1] - joints[1, -1]))
    found.update(tip_gap=gap, tip_gap_limit=2.0 * (tube + finger) - 2.0 * SAFETY)
    if not gap <= found["tip_gap_limit"]:
        return done("the fingertip gap exceeds 2 (tube radius + finger radius)")
    found["loop_distance"] = distance = loop_distance(problem, theta, ring, pose) - SAFETY
    if not distance > 0.0:  # cannot happen for a collision-free start; kept as a guard
        return done("the core comes within the safety margin of the hand loop")
    ratio = min(distance / (2.0 * ring.core_radius), 1.0)
    rotation = min(2.0 * math.asin(ratio), 0.5 * math.pi)
    return done(None, Capture(distance, rotation, None, None))


__all__ = ["LinkingDetails", "hand_loop_2d", "hand_loop_segments",
           "loop_distance", "prove_linking", "ring_linking_number", "start_clearance",
           "winding_2d"]
