"""Distances between hand bodies and objects, with python-fcl (the only module
that imports fcl).

Bodies (conventions.md): each link is a capsule of radius ``finger_radius``
around its segment; the palm is its polygon (N >= 3) or segment (N = 2), given
a negligible thickness below z = 0 so that distances from above are exact.
Objects: the sphere and the disk are exact primitives (the disk a cylinder of
negligible length); a swept-circle ring is a chain of capsules along chords of
its core whose radius is the tube radius plus the chords' largest deviation
from the core — a convex decomposition that *contains* the ring, so every
distance reported for a ring is a lower bound, at most ``deviation`` below the
true one (never optimistic).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.hand import Hand
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing

#: Thickness given to the zero-thickness palm and disk [m].
THIN = 1e-7
#: Chords per ring core in the convex decomposition.
RING_SEGMENTS = 96

_REQUEST = fcl.DistanceRequest(enable_signed_distance=True)


def _frames_along(directions: FloatArray) -> FloatArray:
    """(n, 3, 3) rotations whose third columns are the (n, 3) ``directions``
    (normalised; a zero direction gets the identity)."""
    directions = np.atleast_2d(np.asarray(directions, dtype=float))
    norms = np.linalg.norm(directions, axis=1, keepdims=True)
    z = np.where(norms > 0, directions / np.where(norms > 0, norms, 1.0), [0.0, 0.0, 1.0])
    helper = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=2)


def capsules(starts: FloatArray, ends: FloatArray, radius: float) -> list[fcl.CollisionObject]:
    """Capsules of ``radius`` [m] around the segments ``starts[k]``–``ends[k]`` ((n, 3) [m])."""
    starts, ends = np.atleast_2d(starts), np.atleast_2d(ends)
    axes = ends - starts
    lengths = np.linalg.norm(axes, axis=1)
    frames = _frames_along(axes)
    centres = 0.5 * (starts + ends)
    return [
        fcl.CollisionObject(fcl.Capsule(radius, float(length)), fcl.Transform(frame, centre))
        for length, frame, centre in zip(lengths, frames, centres, strict=True)
    ]


def capsule(start: FloatArray, end: FloatArray, radius: float) -> fcl.CollisionObject:
    """A capsule of ``radius`` [m] around the segment ``start``–``end`` (3,) [m]."""
    return capsules(np.asarray(start, float), np.asarray(end, float), radius)[0]


def distance(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float:
    """Signed distance [m]: > 0 apart, ≤ 0 touching or penetrating."""
    return float(fcl.distance(a, b, _REQUEST, fcl.DistanceResult()))


@dataclass(frozen=True)
class Body:
    """One rigid body of the hand: ``finger`` (0-based, or -1 for the palm),
    ``link`` (0-based, or -1 for the palm) and its fcl object."""

    finger: int
    link: int
    obj: fcl.CollisionObject

    @property
    def name(self) -> str:
        return "palm" if self.finger < 0 else f"finger{self.finger + 1}_link{self.link + 1}"


def palm_body(hand: Hand) -> fcl.CollisionObject:
    """The palm polygon (segment for N = 2) as an fcl object."""
    vertices = hand.palm_vertices
    if hand.fingers == 2:
        return capsule(vertices[0], vertices[1], THIN)
    n = hand.fingers
    prism = np.concatenate([vertices, vertices - np.array([0.0, 0.0, THIN])])
    faces = [n, *range(n), n, *range(2 * n - 1, n - 1, -1)]
    for i in range(n):
        k = (i + 1) % n
        faces += [4, i, i + n, k + n, k]
    return fcl.CollisionObject(fcl.Convex(prism, n + 2, np.asarray(faces, dtype=np.int32)))


def hand_bodies(hand: Hand, joints: FloatArray) -> list[Body]:
    """Every hand body at the given (N, L+1, 3) joint positions [m]."""
    links = capsules(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                     hand.finger_radius)
    return [Body(-1, -1, palm_body(hand))] + [
        Body(k // hand.links, k % hand.links, link) for k, link in enumerate(links)
    ]


def object_bodies(obj: CageObject, pose: Pose) -> list[fcl.CollisionObject]:
    """The object at ``pose`` as fcl objects (exact, or a containing decomposition)."""
    transform = fcl.Transform(pose.rotation, pose.position)
    if isinstance(obj, Sphere):
        return [fcl.CollisionObject(fcl.Sphere(obj.radius), transform)]
    if isinstance(obj, Disk):
        return [fcl.CollisionObject(fcl.Cylinder(obj.radius, THIN), transform)]
    if isinstance(obj, SweptCircleRing):
        core, deviation = obj.core_polyline(RING_SEGMENTS)
        core = pose.apply(core)
        radius = 0.5 * obj.tube_diameter + deviation
        return capsules(core, np.roll(core, -1, axis=0), radius)
    raise TypeError(f"no collision model for {type(obj).__name__}")


def clearance(hand: Hand, joints: FloatArray, obj: CageObject, pose: Pose) -> tuple[float, str]:
    """Smallest signed distance between the object and any hand body [m], and
    the name of that body."""
    pieces = object_bodies(obj, pose)
    best, name = np.inf, ""
    for body in hand_bodies(hand, joints):
        for piece in pieces:
            gap = distance(body.obj, piece)
            if gap < best:
                best, name = gap, body.name
    return float(best), name


@dataclass(frozen=True)
class SelfClearance:
    """Hand self-collision at one configuration.

    Attributes:
        distance: smallest signed distance over the body pairs that must not
            touch [m] (+inf when there are none).
        pair: names of the two bodies at that distance.
        tip_contact: whether fingertip bodies of different fingers touch; their
            last links may then overlap (conventions.md, item 3) and are not
            counted in ``distance``.
    """

    distance: float
    pair: tuple[str, str]
    tip_contact: bool


def _checked_pairs(hand: Hand, bodies: list[Body], tips_touch: set[tuple[int, int]]) -> Iterator[
    tuple[Body, Body]
]:
    last = hand.links - 1
    for a_index, a in enumerate(bodies):
        for b in bodies[a_index + 1:]:
            if a.finger < 0:  # palm against links beyond the first (link 1 is mounted on it)
                if b.link >= 1:
                    yield a, b
            elif a.finger == b.finger:
                if abs(a.link - b.link) >= 2:
                    yield a, b
            elif not (a.link == b.link == last and (a.finger, b.finger) in tips_touch):
                yield a, b


def self_clearance(hand: Hand, joints: FloatArray) -> SelfClearance:
    """Self-collision of the hand at (N, L+1, 3) joint positions [m]: fingers
    against fingers (non-adjacent links of one finger, any links of two
    fingers) and fingers against the palm."""
    tips = joints[:, -1]
    touching = 2.0 * hand.finger_radius + 1e-12
    tips_touch = {
        (a, b)
        for a in range(hand.fingers)
        for b in range(a + 1, hand.fingers)
        if np.linalg.norm(tips[a] - tips[b]) <= touching
    }
    bodies = hand_bodies(hand, joints)
    best, pair = np.inf, ("", "")
    for a, b in _checked_pairs(hand, bodies, tips_touch):
        gap = distance(a.obj, b.obj)
        if gap < best:
            best, pair = gap, (a.name, b.name)
    return SelfClearance(float(best), pair, bool(tips_touch))
