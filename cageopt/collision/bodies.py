"""Hand and object bodies, and the distances the certificate uses.

Bodies (conventions.md): each link is a capsule of radius ``finger_radius``
around its segment; the palm is its polygon (N >= 3) or segment (N = 2), given
a negligible thickness below z = 0 so that distances from above are exact.
Distances between swept spheres (capsule–capsule, sphere–capsule: every
finger pair, the sphere, the ring's chain) are computed in closed form from
their segments, not by fcl: fcl's GJK was seen to report +1e-18 … +1e-9 for
pairs that overlap by up to 2.4 mm when the contact is at a capsule's end cap.
For the pairs left to fcl (palm, disk, meshes) a reported distance below
:data:`CONTACT_TOL` counts as contact.

Objects: the sphere and the disk are exact primitives (the disk a cylinder of
negligible length); a swept-circle ring is a chain of capsules along chords of
its core whose radius is the tube radius plus the chords' largest deviation
from the core — a convex decomposition that *contains* the ring, so every
distance reported for a ring is a lower bound, at most ``2 · deviation`` below the
true one (the chords dip up to ``deviation`` inside the core, and the radius adds
as much again; never optimistic).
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


#: fcl distances below this are treated as contact [m] (see the module docstring).
CONTACT_TOL = 1e-6


def bvh_model(vertices: FloatArray, triangles: FloatArray) -> fcl.BVHModel:
    """A triangle surface (``vertices`` (n, 3) [m], ``triangles`` (t, 3)
    indices) as an fcl ``BVHModel`` (OBBRSS): a surface, not a solid."""
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(triangles))
    model.addSubModel(np.asarray(vertices, dtype=float), np.asarray(triangles, dtype=np.int32))
    model.endModel()
    return model


def distance(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float:
    """Signed distance by fcl [m]: > 0 apart, ≤ 0 touching or penetrating
    (anything below :data:`CONTACT_TOL` is reported as 0, contact)."""
    gap = float(fcl.distance(a, b, _REQUEST, fcl.DistanceResult()))
    return 0.0 if 0.0 < gap < CONTACT_TOL else gap


def segment_distances(p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray
                      ) -> FloatArray:
    """(n,) exact distances [m] between the segments p1[k]–q1[k] and p2[k]–q2[k]
    ((n, 3) each; a segment may be a point), from the closest-point parameters
    (Ericson, Real-Time Collision Detection, §5.1.9), vectorised."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, r)
    f = np.einsum("ij,ij->i", d2, r)
    tiny = 1e-300
    a_ok, e_ok = a > tiny, e > tiny
    safe_a, safe_e = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    s = np.where(denom > 0.0, np.clip((b * f - c * e) / np.where(denom > 0.0, denom, 1.0),
                                      0.0, 1.0), 0.0)
    t = (b * s + f) / safe_e
    below, above = t < 0.0, t > 1.0
    s = np.where(below, np.clip(-c / safe_a, 0.0, 1.0), s)
    s = np.where(above, np.clip((b - c) / safe_a, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    # Degenerate segments: a point against a segment, or two points.
    s = np.where(a_ok, np.where(e_ok, s, np.clip(-c / safe_a, 0.0, 1.0)), 0.0)
    t = np.where(e_ok, np.where(a_ok, t, np.clip(f / safe_e, 0.0, 1.0)), 0.0)
    gap = p1 + s[:, None] * d1 - (p2 + t[:, None] * d2)
    return np.linalg.norm(gap, axis=1)


@dataclass(frozen=True)
class SweptSphere:
    """A body that is a segment ``start``–``end`` (3,) [m] grown by ``radius``
    [m]: a capsule, or a sphere when the two ends coincide."""

    start: FloatArray
    end: FloatArray
    radius: float


@dataclass(frozen=True)
class Body:
    """One rigid body: ``finger`` (0-based, or -1 for the palm), ``link``
    (0-based, or -1 for the palm), its fcl object, and its exact shape when it
    is a swept sphere."""

    finger: int
    link: int
    obj: fcl.CollisionObject
    swept: SweptSphere | None = None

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
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    links = capsules(starts, ends, hand.finger_radius)
    # The two-fingered palm is a segment: a swept sphere (exact distances) too.
    vertices = hand.palm_vertices
    palm = SweptSphere(vertices[0], vertices[1], THIN) if hand.fingers == 2 else None
    return [Body(-1, -1, palm_body(hand), palm)] + [
        Body(k // hand.links, k % hand.links, link,
             SweptSphere(starts[k], ends[k], hand.finger_radius))
        for k, link in enumerate(links)
    ]


def object_bodies(obj: CageObject, pose: Pose) -> list[Body]:
    """The object at ``pose`` as bodies (exact, or a containing decomposition)."""
    transform = fcl.Transform(pose.rotation, pose.position)
    if isinstance(obj, Sphere):
        centre = np.asarray(pose.position, dtype=float)
        return [Body(-1, -1, fcl.CollisionObject(fcl.Sphere(obj.radius), transform),
                     SweptSphere(centre, centre, obj.radius))]
    if isinstance(obj, Disk):
        return [Body(-1, -1, fcl.CollisionObject(fcl.Cylinder(obj.radius, THIN), transform))]
    if isinstance(obj, SweptCircleRing):
        core, deviation = obj.core_polyline(RING_SEGMENTS)
        core = pose.apply(core)
        ends = np.roll(core, -1, axis=0)
        radius = 0.5 * obj.tube_diameter + deviation
        return [Body(-1, -1, piece, SweptSphere(a, b, radius))
                for piece, a, b in zip(capsules(core, ends, radius), core, ends, strict=True)]
    raise TypeError(f"no collision model for {type(obj).__name__}")


def pair_distances(pairs: list[tuple[Body, Body]]) -> FloatArray:
    """(n,) signed distances [m] of body pairs: exact (vectorised) for two swept
    spheres, fcl otherwise."""
    out = np.empty(len(pairs))
    swept = [k for k, (a, b) in enumerate(pairs) if a.swept is not None and b.swept is not None]
    if swept:
        ends = [(pairs[k][0].swept, pairs[k][1].swept) for k in swept]
        stack = [np.array([getattr(x, part) for x, _ in ends]) for part in ("start", "end")]
        other = [np.array([getattr(y, part) for _, y in ends]) for part in ("start", "end")]
        radii = np.array([x.radius + y.radius for x, y in ends])  # type: ignore[union-attr]
        out[swept] = segment_distances(stack[0], stack[1], other[0], other[1]) - radii
    for k, (a, b) in enumerate(pairs):
        if a.swept is None or b.swept is None:
            out[k] = distance(a.obj, b.obj)
    return out


def clearance(hand: Hand, joints: FloatArray, obj: CageObject, pose: Pose,
              bodies: list[Body] | None = None) -> tuple[float, str]:
    """Smallest signed distance between the object and any hand body [m], and
    the name of that body. ``bodies``: the hand's bodies at ``joints``, when the
    caller already has them (:func:`hand_bodies`)."""
    pieces = object_bodies(obj, pose)
    bodies = hand_bodies(hand, joints) if bodies is None else bodies
    pairs = [(body, piece) for body in bodies for piece in pieces]
    gaps = pair_distances(pairs)
    best = int(np.argmin(gaps))
    return float(gaps[best]), pairs[best][0].name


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


def self_clearance(hand: Hand, joints: FloatArray, bodies: list[Body] | None = None
                   ) -> SelfClearance:
    """Self-collision of the hand at (N, L+1, 3) joint positions [m]: fingers
    against fingers (non-adjacent links of one finger, any links of two
    fingers) and fingers against the palm. ``bodies`` as for :func:`clearance`."""
    tips = joints[:, -1]
    touching = 2.0 * hand.finger_radius + 1e-12
    tips_touch = {
        (a, b)
        for a in range(hand.fingers)
        for b in range(a + 1, hand.fingers)
        if np.linalg.norm(tips[a] - tips[b]) <= touching
    }
    bodies = hand_bodies(hand, joints) if bodies is None else bodies
    pairs = list(_checked_pairs(hand, bodies, tips_touch))
    if not pairs:
        return SelfClearance(float("inf"), ("", ""), bool(tips_touch))
    gaps = pair_distances(pairs)
    best = int(np.argmin(gaps))
    return SelfClearance(float(gaps[best]), (pairs[best][0].name, pairs[best][1].name),
                         bool(tips_touch))
