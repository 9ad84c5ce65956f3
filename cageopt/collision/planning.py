"""Many hand configurations against one fixed object (for the planners)."""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision.bodies import RING_SEGMENTS, THIN, distance, object_bodies, palm_body
from cageopt.hand import Hand
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing

# --- Planning: many hand configurations against one fixed object -----------------------------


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
        link_shape: ``"capsule"`` (docs/reference.md) or ``"cylinder"`` (paper, Sec. VI).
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
