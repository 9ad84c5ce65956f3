"""Hand and object bodies, and the exact distance between two of them.

Bodies (docs/reference.md): each link is a capsule of radius ``finger_radius``
around its segment; the palm is its polygon (N >= 3) or segment (N = 2), given
a negligible thickness below z = 0 so that distances from above are exact.
Distances between swept spheres (capsule–capsule, sphere–capsule: every
finger pair, the sphere, the ring's chain) are computed in closed form from
their segments (:func:`segment_distances`), not by fcl: fcl's GJK was seen to
report +1e-18 … +1e-9 for pairs that overlap by up to 2.4 mm when the contact
is at a capsule's end cap. For the pairs left to fcl (palm, disk, meshes) a
reported distance below :data:`CONTACT_TOL` counts as contact
(:func:`distance`). fcl objects are built on first use. The smallest of these
distances over a configuration's pairs, the clearances the certificate uses,
are :mod:`~cageopt.collision.clearances`'.

Objects: the sphere and the disk are exact primitives (the disk a cylinder of
negligible length); a swept-circle ring is a chain of capsules along chords of
its core whose radius is the tube radius plus the chords' largest deviation
from the core — a convex decomposition that *contains* the ring, so every
distance reported for a ring is a lower bound, at most ``2 · deviation`` below the
true one (the chords dip up to ``deviation`` inside the core, and the radius adds
as much again; never optimistic).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache, partial

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.hand import AnyHand
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing
from cageopt.serial_hand import SerialHand

#: Thickness given to the zero-thickness palm and disk [m].
THIN = 1e-7
#: Chords per ring core in the convex decomposition.
RING_SEGMENTS = 96

_REQUEST = fcl.DistanceRequest(enable_signed_distance=True)


def _frames_along(directions: FloatArray) -> FloatArray:
    """(n, 3, 3) rotations whose third columns are the (n, 3) ``directions``
    (normalised; a zero direction gets the identity)."""
    directions = np.atleast_2d(np.asarray(directions, dtype=float))
    norms = np.sqrt(np.einsum("ij,ij->i", directions, directions))[:, None]
    z = np.where(norms > 0, directions / np.where(norms > 0, norms, 1.0), [0.0, 0.0, 1.0])
    u, v = perpendicular_basis(z)
    return np.stack([-u, -v, z], axis=2)  # (−u, −v, z) is right-handed too


def capsules(starts: FloatArray, ends: FloatArray, radius: float | FloatArray
             ) -> list[fcl.CollisionObject]:
    """Capsules of ``radius`` [m] (one, or (n,) each) around the segments
    ``starts[k]``–``ends[k]`` ((n, 3) [m])."""
    starts, ends = np.atleast_2d(starts), np.atleast_2d(ends)
    axes = ends - starts
    lengths = np.linalg.norm(axes, axis=1)
    frames = _frames_along(axes)
    centres = 0.5 * (starts + ends)
    radii = np.broadcast_to(np.asarray(radius, dtype=float), lengths.shape)
    return [
        fcl.CollisionObject(fcl.Capsule(float(r), float(length)), fcl.Transform(frame, centre))
        for r, length, frame, centre in zip(radii, lengths, frames, centres, strict=True)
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
    if e_ok.any():
        denom = a * e - b * b
        s = np.where(denom > 0.0, np.clip((b * f - c * e) / np.where(denom > 0.0, denom, 1.0),
                                          0.0, 1.0), 0.0)
        t = (b * s + f) / safe_e
        below, above = t < 0.0, t > 1.0
        s = np.where(below, np.clip(-c / safe_a, 0.0, 1.0), s)
        s = np.where(above, np.clip((b - c) / safe_a, 0.0, 1.0), s)
        t = np.clip(t, 0.0, 1.0)
    else:  # every p2[k]–q2[k] a point (a sphere's centre): the masks below set s and t
        s, t = np.zeros(len(a)), np.zeros(len(a))
    if not (a_ok.all() and e_ok.all()):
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
    (0-based, or -1 for the palm), its fcl object (or a function that builds it:
    only pairs that are not two swept spheres need one, so it is built on first
    use), and its exact shape when it is a swept sphere."""

    finger: int
    link: int
    shape: fcl.CollisionObject | Callable[[], fcl.CollisionObject] | None
    swept: SweptSphere | None = None

    @cached_property
    def obj(self) -> fcl.CollisionObject:
        """The fcl object (built now if it was deferred)."""
        return self.shape() if callable(self.shape) else self.shape

    @property
    def name(self) -> str:
        return "palm" if self.finger < 0 else f"finger{self.finger + 1}_link{self.link + 1}"


class Bodies(list[Body]):
    """A list of bodies that also keeps its swept spheres as arrays (built on
    first use): ``starts``, ``ends`` (n, 3) [m], ``radii`` (n,) [m] and ``index``
    (n,), the positions in the list of the bodies that are swept spheres."""

    @cached_property
    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        index = np.array([k for k, b in enumerate(self) if b.swept is not None], dtype=int)
        swept = [self[k].swept for k in index]
        if not swept:
            empty = np.zeros((0, 3))
            return empty, empty, np.zeros(0), index
        return (np.array([w.start for w in swept]), np.array([w.end for w in swept]),
                np.array([w.radius for w in swept]), index)


def palm_body(hand: AnyHand) -> fcl.CollisionObject:
    """The palm polygon (segment for N = 2) as an fcl object (one per palm
    shape, shared: nothing moves or changes it)."""
    return _palm_body(tuple(np.asarray(hand.palm_vertices, dtype=float).ravel()))


@lru_cache(maxsize=64)
def _palm_body(flat: tuple[float, ...]) -> fcl.CollisionObject:
    vertices = np.array(flat).reshape(-1, 3)
    if len(vertices) == 2:
        return capsule(vertices[0], vertices[1], THIN)
    n = len(vertices)
    prism = np.concatenate([vertices, vertices - np.array([0.0, 0.0, THIN])])
    faces = [n, *range(n), n, *range(2 * n - 1, n - 1, -1)]
    for i in range(n):
        k = (i + 1) % n
        faces += [4, i, i + n, k + n, k]
    return fcl.CollisionObject(fcl.Convex(prism, n + 2, np.asarray(faces, dtype=np.int32)))


def hand_bodies(hand: AnyHand, joints: FloatArray) -> Bodies:
    """Every hand body at the given (N, L+1, 3) joint positions [m]: the palm,
    then finger 1's links base to tip, finger 2's, …"""
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    links = joints.shape[1] - 1
    layout = [(k // links, k % links) for k in range(len(starts))]
    return _bodies(hand, starts, ends, hand.link_radii, layout)


def bodies_at(hand: AnyHand, theta: FloatArray, grow: FloatArray | float = 0.0) -> Bodies:
    """Every hand body at coordinates θ̄ [rad]: the palm, then each finger's
    capsules, as the hand gives them (:func:`hand_bodies` of its joints for a
    hand of joint-to-joint chains; every capsule of every link with its own
    end points, and the palm face's polygon, for a chain-of-bodies hand);
    a chain-of-bodies hand's capsules grown by ``grow`` [m] (a number, or one
    per capsule: :attr:`SerialHand.excess` makes each contain its file's geom)."""
    if isinstance(hand, SerialHand):
        starts, ends, radii = hand.segments(theta)
        return _bodies(hand, starts, ends, radii + grow, list(hand.layout))
    if np.any(np.asarray(grow) != 0.0):
        raise ValueError("only a chain-of-bodies hand's capsules stand for larger bodies")
    return hand_bodies(hand, hand.joint_positions(theta))


def real_growth(hand: AnyHand) -> FloatArray | float:
    """What :func:`bodies_at`'s ``grow`` must be for the hand's moving capsules
    to contain the bodies they stand for [m]: a chain-of-bodies hand's
    :attr:`~cageopt.serial_hand.SerialHand.excess` on its fingers' capsules (the
    palm's are left as they are: they do not move relative to the object);
    0 for a hand whose capsules are its bodies."""
    if not isinstance(hand, SerialHand):
        return 0.0
    moving = np.array([finger >= 0 for finger, _ in hand.layout])
    return np.where(moving, hand.excess, 0.0)


def _bodies(hand: AnyHand, starts: FloatArray, ends: FloatArray, radii: FloatArray,
            layout: list[tuple[int, int]]) -> Bodies:
    """The palm (its polygon, or segment), then a capsule around each segment
    ``starts[k]``–``ends[k]`` [m] of radius ``radii[k]`` [m], labelled
    ``layout[k]`` (finger, link)."""
    # The two-fingered palm is a segment: a swept sphere (exact distances) too.
    vertices = hand.palm_vertices
    palm = SweptSphere(vertices[0], vertices[1], THIN) if len(vertices) == 2 else None
    links = _Deferred(lambda: capsules(starts, ends, radii))  # all at once, on first use
    bodies = Bodies([Body(-1, -1, lambda: palm_body(hand), palm)])
    for k, (finger, link) in enumerate(layout):
        bodies.append(Body(finger, link, partial(links.item, k),
                           SweptSphere(starts[k], ends[k], float(radii[k]))))
    return bodies


class _Deferred:
    """A list of fcl objects built by ``build`` when one is first asked for."""

    def __init__(self, build: Callable[[], list[fcl.CollisionObject]]) -> None:
        self._build = build
        self._items: list[fcl.CollisionObject] | None = None

    def item(self, k: int) -> fcl.CollisionObject:
        if self._items is None:
            self._items = self._build()
        return self._items[k]


def _ring_segments(obj: SweptCircleRing, pose: Pose) -> tuple[FloatArray, FloatArray, float]:
    """The chords of the ring's decomposition at ``pose``: starts, ends (K, 3) [m]
    and the capsules' radius [m] (see the module docstring)."""
    core, deviation = obj.core_polyline(RING_SEGMENTS)
    core = pose.apply(core)
    return core, np.roll(core, -1, axis=0), 0.5 * obj.tube_diameter + deviation


def object_bodies(obj: CageObject, pose: Pose) -> Bodies:
    """The object at ``pose`` as bodies (exact, or a containing decomposition);
    fcl objects built on first use (a sphere's pairs are mostly exact)."""
    def placed(shape: fcl.CollisionGeometry) -> fcl.CollisionObject:
        return fcl.CollisionObject(shape, fcl.Transform(pose.rotation, pose.position))

    if isinstance(obj, Sphere):
        centre = np.asarray(pose.position, dtype=float)
        return Bodies([Body(-1, -1, lambda: placed(fcl.Sphere(obj.radius)),
                            SweptSphere(centre, centre, obj.radius))])
    if isinstance(obj, Disk):
        return Bodies([Body(-1, -1, lambda: placed(fcl.Cylinder(obj.radius, THIN)))])
    if isinstance(obj, SweptCircleRing):
        core, ends, radius = _ring_segments(obj, pose)
        pieces = _Deferred(lambda: capsules(core, ends, radius))
        return Bodies(Body(-1, -1, partial(pieces.item, k), SweptSphere(a, b, radius))
                      for k, (a, b) in enumerate(zip(core, ends, strict=True)))
    raise TypeError(f"no collision model for {type(obj).__name__}")


def object_segments(obj: CageObject, pose: Pose
                    ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """The object as swept spheres, when it is made of them: starts, ends (K, 3)
    [m] and radii (K,) [m] in the order of :func:`object_bodies`; None otherwise."""
    if isinstance(obj, Sphere):
        centre = np.asarray(pose.position, dtype=float)[None]
        return centre, centre, np.array([obj.radius])
    if isinstance(obj, SweptCircleRing):
        core, ends, radius = _ring_segments(obj, pose)
        return core, ends, np.full(len(core), radius)
    return None
