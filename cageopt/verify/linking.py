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
"""

from __future__ import annotations

import math

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.tolerances import SAFETY
from cageopt.hand import Hand
from cageopt.objects import Pose, SweptCircleRing, Torus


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
                                                             1e-300), 0.0, 1.0)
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
