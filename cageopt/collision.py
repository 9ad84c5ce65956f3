"""Distances between hand bodies and objects, with python-fcl (the only module
that imports fcl).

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


def segment_distance(p1: FloatArray, q1: FloatArray, p2: FloatArray, q2: FloatArray) -> float:
    """Exact distance [m] between the segments p1–q1 and p2–q2 ((3,) each)."""
    return float(segment_distances(*(np.asarray(v, float)[None] for v in (p1, q1, p2, q2)))[0])


@dataclass(frozen=True)
class SweptSphere:
    """A body that is a segment ``start``–``end`` (3,) [m] grown by ``radius``
    [m]: a capsule, or a sphere when the two ends coincide."""

    start: FloatArray
    end: FloatArray
    radius: float

    def distance_to(self, other: SweptSphere) -> float:
        """Exact signed distance [m] (negative: penetration depth along the segments)."""
        gap = segment_distance(self.start, self.end, other.start, other.end)
        return gap - self.radius - other.radius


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
    return [Body(-1, -1, palm_body(hand))] + [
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


def clearance(hand: Hand, joints: FloatArray, obj: CageObject, pose: Pose) -> tuple[float, str]:
    """Smallest signed distance between the object and any hand body [m], and
    the name of that body."""
    pieces = object_bodies(obj, pose)
    pairs = [(body, piece) for body in hand_bodies(hand, joints) for piece in pieces]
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
    pairs = list(_checked_pairs(hand, hand_bodies(hand, joints), tips_touch))
    if not pairs:
        return SelfClearance(float("inf"), ("", ""), bool(tips_touch))
    gaps = pair_distances(pairs)
    best = int(np.argmin(gaps))
    return SelfClearance(float(gaps[best]), (pairs[best][0].name, pairs[best][1].name),
                         bool(tips_touch))


# --- Planning: many hand configurations against one fixed object -----------------------------
# (appended for the planners, issue 4; everything above is unchanged)


@dataclass(frozen=True)
class ObjectPiece:
    """One convex piece of an object model for planning, with a bounding
    sphere (``centre`` (3,) [m], ``radius`` [m]) used to skip far pairs
    before asking fcl."""

    obj: fcl.CollisionObject
    centre: FloatArray
    radius: float


def exact_object_pieces(obj: CageObject, pose: Pose) -> list[ObjectPiece]:
    """:func:`object_bodies` (the certificate's model) with bounding spheres."""
    bodies = object_bodies(obj, pose)
    if isinstance(obj, Sphere | Disk):
        return [ObjectPiece(bodies[0].obj, np.array(pose.position, float), obj.radius + THIN)]
    if isinstance(obj, SweptCircleRing):
        core, deviation = obj.core_polyline(RING_SEGMENTS)
        core = pose.apply(core)
        ends = np.roll(core, -1, axis=0)
        tube = 0.5 * obj.tube_diameter + deviation
        half = 0.5 * np.linalg.norm(ends - core, axis=1)
        return [ObjectPiece(body.obj, 0.5 * (a + b), float(h + tube))
                for body, a, b, h in zip(bodies, core, ends, half, strict=True)]
    raise TypeError(f"no collision model for {type(obj).__name__}")


def convex_piece(vertices: FloatArray, faces: list[list[int]]) -> ObjectPiece:
    """A convex polyhedron (``vertices`` (n, 3) in the palm frame [m]; ``faces``
    vertex-index lists, outward counter-clockwise) as an fcl ``Convex``."""
    vertices = np.asarray(vertices, dtype=float)
    flat = [k for face in faces for k in (len(face), *face)]
    shape = fcl.Convex(vertices, len(faces), np.asarray(flat, dtype=np.int32))
    centre = vertices.mean(axis=0)
    return ObjectPiece(fcl.CollisionObject(shape), centre,
                       float(np.linalg.norm(vertices - centre, axis=1).max()))


def mesh_piece(vertices: FloatArray, triangles: FloatArray) -> ObjectPiece:
    """A triangle mesh (``vertices`` (n, 3) [m], ``triangles`` (t, 3) indices) as
    an fcl ``BVHModel`` (OBBRSS): a surface, not a solid."""
    vertices = np.asarray(vertices, dtype=float)
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(triangles))
    model.addSubModel(vertices, np.asarray(triangles, dtype=np.int32))
    model.endModel()
    centre = vertices.mean(axis=0)
    return ObjectPiece(fcl.CollisionObject(model), centre,
                       float(np.linalg.norm(vertices - centre, axis=1).max()))


def _link_poses(joints: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Link segments of (M, N, L+1, 3) joint positions: starts and ends (M, N·L, 3),
    centres (M, N·L, 3) and quaternions [w, x, y, z] (M, N·L, 4) turning e_z onto
    each link (the axis of fcl's capsules and cylinders)."""
    m = joints.shape[0]
    starts = joints[:, :, :-1].reshape(m, -1, 3)
    ends = joints[:, :, 1:].reshape(m, -1, 3)
    axis = ends - starts
    axis = axis / np.linalg.norm(axis, axis=2, keepdims=True)
    # Half-way quaternion from e_z to the axis: (1 + z·a, e_z × a), normalised.
    quat = np.stack([1.0 + axis[..., 2], -axis[..., 1], axis[..., 0],
                     np.zeros_like(axis[..., 0])], axis=-1)
    flipped = quat[..., 0] < 1e-9  # axis = −e_z: a half turn about x
    quat[flipped] = (0.0, 1.0, 0.0, 0.0)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return starts, ends, 0.5 * (starts + ends), quat


def segment_point_distances(starts: FloatArray, ends: FloatArray, points: FloatArray
                             ) -> FloatArray:
    """(M, K, P) distances from P points (P, 3) to M×K segments (M, K, 3) [m]."""
    axis = ends - starts
    rel = points[None, None, :, :] - starts[:, :, None, :]
    length2 = np.einsum("mkd,mkd->mk", axis, axis)[..., None]
    t = np.clip(np.einsum("mkpd,mkd->mkp", rel, axis) / length2, 0.0, 1.0)
    return np.linalg.norm(rel - t[..., None] * axis[:, :, None, :], axis=3)


_COLLISION_REQUEST = fcl.CollisionRequest()


class HandObjectCollider:
    """Hand links against one fixed object, for many configurations (planning).

    The link bodies (capsules, or the paper's cylinders, of radius
    ``finger_radius + inflate``) are built once and only moved; a bounding-sphere
    test in numpy skips link–piece pairs that cannot touch, and fcl decides the
    rest. The palm does not move: its clearance to the object is computed once
    (:attr:`palm_clearance`). The counters ``states`` (configurations checked)
    and ``pair_queries`` (fcl calls) accumulate over the collider's life.

    Args:
        hand: the hand.
        pieces: the object model (:func:`exact_object_pieces`, or polyhedra).
        link_shape: ``"capsule"`` (conventions.md) or ``"cylinder"`` (paper, Sec. VI).
        inflate: added to the finger radius [m] (see the planners' edge checks).
    """

    def __init__(self, hand: Hand, pieces: list[ObjectPiece], link_shape: str = "capsule",
                 inflate: float = 0.0) -> None:
        if link_shape not in ("capsule", "cylinder"):
            raise ValueError(f"link_shape must be 'capsule' or 'cylinder', not {link_shape!r}")
        if not pieces:
            raise ValueError("the object model has no pieces")
        self.hand = hand
        self.link_radius = float(hand.finger_radius + inflate)
        make = fcl.Capsule if link_shape == "capsule" else fcl.Cylinder
        lengths = np.tile(hand.link_lengths, hand.fingers)  # finger-major, like _link_poses
        self._links = [fcl.CollisionObject(make(self.link_radius, float(length)))
                       for length in lengths]
        self._pieces = [piece.obj for piece in pieces]
        self._centres = np.array([piece.centre for piece in pieces], dtype=float)
        self._reach = np.array([piece.radius for piece in pieces]) + self.link_radius
        palm = palm_body(hand)
        self.palm_clearance = min(distance(palm, piece) for piece in self._pieces)
        self.states = 0
        self.pair_queries = 0

    def _prepare(self, joints: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        joints = np.asarray(joints, dtype=float)
        if joints.ndim == 3:
            joints = joints[None]
        starts, ends, centres, quats = _link_poses(joints)
        gaps = segment_point_distances(starts, ends, self._centres) - self._reach
        return gaps, centres, quats

    def _place(self, k: int, centre: FloatArray, quat: FloatArray) -> fcl.CollisionObject:
        link = self._links[k]
        link.setQuatRotation(quat)
        link.setTranslation(centre)
        return link

    def first_collision(self, joints: FloatArray) -> int:
        """Index of the first of (M, N, L+1, 3) configurations whose links touch
        the object (−1 when none does; 0 for every one when the palm does)."""
        gaps, centres, quats = self._prepare(joints)
        if self.palm_clearance <= 0.0:
            self.states += 1
            return 0
        for m in range(gaps.shape[0]):
            self.states += 1
            for k, p in zip(*np.nonzero(gaps[m] <= 0.0), strict=True):
                self.pair_queries += 1
                link = self._place(int(k), centres[m, k], quats[m, k])
                if fcl.collide(link, self._pieces[p], _COLLISION_REQUEST, fcl.CollisionResult()):
                    return m
        return -1

    def collides(self, joints: FloatArray) -> bool:
        """Whether the hand at (N, L+1, 3) joint positions touches the object."""
        return self.first_collision(joints) >= 0

    def clearance(self, joints: FloatArray) -> float:
        """Smallest signed distance [m] between the object and the hand (palm
        included) at (N, L+1, 3) joint positions; pairs whose bounding-sphere
        bound exceeds the best distance so far are skipped (exact minimum)."""
        gaps, centres, quats = self._prepare(joints)
        self.states += 1
        best = self.palm_clearance
        order = np.argsort(gaps[0], axis=None)
        pieces = len(self._pieces)
        for flat in order:
            k, p = divmod(int(flat), pieces)
            if gaps[0, k, p] >= best:
                break
            self.pair_queries += 1
            link = self._place(k, centres[0, k], quats[0, k])
            best = min(best, distance(link, self._pieces[p]))
        return float(best)


# --- For the escape planner of cageopt.verify (appended, issue 5) -------------------------


def _swept_circle_mesh(core: FloatArray, tube: float, sides: int) -> fcl.BVHModel:
    """A triangulated tube of ``sides``-gons around a closed core polyline (n, 3)."""
    tangent = np.roll(core, -1, axis=0) - np.roll(core, 1, axis=0)
    frames = _frames_along(tangent)
    v = 2.0 * np.pi * np.arange(sides) / sides
    offsets = (np.cos(v)[None, :, None] * frames[:, None, :, 0]
               + np.sin(v)[None, :, None] * frames[:, None, :, 1])
    vertices = (core[:, None, :] + tube * offsets).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(len(core)), np.arange(sides), indexing="ij")
    a, b = i * sides + j, ((i + 1) % len(core)) * sides + j
    c, d = ((i + 1) % len(core)) * sides + (j + 1) % sides, i * sides + (j + 1) % sides
    triangles = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                                np.stack([a, c, d], -1).reshape(-1, 3)])
    model = fcl.BVHModel()
    model.beginModel(len(vertices), len(triangles))
    model.addSubModel(vertices, triangles.astype(np.int32))
    model.endModel()
    return model


def grown_object_body(obj: CageObject, grow: float) -> fcl.CollisionObject:
    """One fcl object, at the identity (object frame), containing the object
    grown by ``grow`` [m], so that "no collision" means a clearance above
    ``grow``. The ring is a mesh whose tube radius makes up for the chords'
    sagittas (core and tube polygons: an approximation of containment that the
    verifier's own re-check does not rely on)."""
    if isinstance(obj, Sphere):
        return fcl.CollisionObject(fcl.Sphere(obj.radius + grow))
    if isinstance(obj, Disk):
        return fcl.CollisionObject(fcl.Cylinder(obj.radius + grow, 2.0 * grow + THIN))
    if isinstance(obj, SweptCircleRing):
        sides = 16
        core, deviation = obj.core_polyline(RING_SEGMENTS)
        tube = (0.5 * obj.tube_diameter + grow + 2.0 * deviation) / np.cos(np.pi / sides)
        return fcl.CollisionObject(_swept_circle_mesh(core, tube, sides))
    raise TypeError(f"no collision model for {type(obj).__name__}")


def collides(bodies: list[Body], body: fcl.CollisionObject, pose: Pose) -> bool:
    """Whether ``body`` (from :func:`grown_object_body`) placed at ``pose`` touches
    any of the hand ``bodies``."""
    body.setTransform(fcl.Transform(pose.rotation, pose.position))
    return any(fcl.collide(hand.obj, body, _VERIFY_REQUEST, fcl.CollisionResult())
               for hand in bodies)


_VERIFY_REQUEST = fcl.CollisionRequest()


# --- Meshes: a triangle surface against points and the hand ----------------------------------
# (appended for composite objects, issue 7; everything above is unchanged)


class MeshSurface:
    """A closed triangle surface (``vertices`` (n, 3) [m] in its own frame,
    ``faces`` (t, 3) indices) as an fcl BVH (OBBRSS).

    A *surface*, not a solid: a body entirely inside it is at a positive
    distance; callers decide inside-ness separately (winding numbers). fcl's
    GJK works to about 1e-6 m, so distances here are that accurate.
    """

    def __init__(self, vertices: FloatArray, faces: FloatArray) -> None:
        model = fcl.BVHModel()
        vertices = np.asarray(vertices, dtype=float)
        model.beginModel(len(vertices), len(faces))
        model.addSubModel(vertices, np.asarray(faces, dtype=np.int32))
        model.endModel()
        self._model = model
        self._point = fcl.CollisionObject(fcl.Sphere(THIN))

    def point_distances(self, points: FloatArray) -> FloatArray:
        """(P,) unsigned distances [m] from (P, 3) points (mesh frame) to the surface."""
        surface = fcl.CollisionObject(self._model)
        out = np.empty(len(points))
        for k, point in enumerate(np.atleast_2d(np.asarray(points, dtype=float))):
            self._point.setTranslation(point)
            gap = fcl.distance(self._point, surface, fcl.DistanceRequest(), fcl.DistanceResult())
            out[k] = max(float(gap), 0.0) + THIN
        return out

    def hand_clearance(self, hand: Hand, joints: FloatArray, pose: Pose) -> tuple[float, str]:
        """Smallest distance [m] between the surface placed at ``pose`` and any
        hand body at (N, L+1, 3) joints, and that body's name; 0.0 when a body
        touches or crosses the surface (fcl reports no depth for meshes)."""
        surface = fcl.CollisionObject(self._model, fcl.Transform(pose.rotation, pose.position))
        best, name = np.inf, ""
        for body in hand_bodies(hand, joints):
            if fcl.collide(body.obj, surface, fcl.CollisionRequest(), fcl.CollisionResult()):
                gap = 0.0
            else:
                gap = float(fcl.distance(body.obj, surface, fcl.DistanceRequest(),
                                         fcl.DistanceResult()))
            if gap < best:
                best, name = gap, body.name
        return float(best), name
