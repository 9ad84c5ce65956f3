"""Meshes: a triangle surface against points and the hand (:mod:`cageopt.mesh.composite`),
and a mesh solid against the moving hand (the planners)."""

from __future__ import annotations

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision.bodies import THIN, bvh_model, hand_bodies
from cageopt.collision.mesh_bounds import MeshClearance
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import Hand
from cageopt.objects import Pose

# --- Meshes: a triangle surface against points and the hand ----------------------------------
# (composite objects: a mesh caged through a primitive it contains)


class MeshSurface:
    """A closed triangle surface (``vertices`` (n, 3) [m] in its own frame,
    ``faces`` (t, 3) indices) as an fcl BVH (OBBRSS).

    A *surface*, not a solid: a body entirely inside it is at a positive
    distance; callers decide inside-ness separately (winding numbers). fcl's
    GJK works to about 1e-6 m, so distances here are that accurate.
    """

    def __init__(self, vertices: FloatArray, faces: FloatArray) -> None:
        self._model = bvh_model(vertices, faces)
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


class MeshHandCollider:
    """The planners' state-validity test for a mesh object at a fixed pose: the hand
    at many configurations against one mesh solid (its BVH built once).

    ``clearance`` is :class:`~cageopt.collision.mesh_bounds.MeshClearance`'s sound
    lower bound on the distance between the solid and every hand body (capsules
    and palm), exact up to :data:`~cageopt.collision.mesh_bounds.MESH_DISTANCE_TOL`;
    ≤ 0 when they may touch. ``inflate`` [m] thickens every finger for the RRT's
    edge checks (:mod:`cageopt.planners.motion`). The counters are the planners'
    (``states`` configurations checked, ``pair_queries`` mesh–hand distance queries).

    Args:
        hand: the paper's hand (its palm and finger radius).
        vertices: (V, 3) the mesh's vertices in its own frame [m]; ``faces`` (T, 3).
        pose: the mesh's pose in the palm frame.
        inflate: added to the finger radius in :meth:`collides` [m].
    """

    def __init__(self, hand: Hand, vertices: FloatArray, faces: FloatArray, pose: Pose,
                 inflate: float = 0.0) -> None:
        self._hand = hand
        self._bounds = MeshClearance(hand, np.zeros(hand.coordinates), vertices, faces,
                                     np.zeros(3))
        self._position = np.asarray(pose.position, dtype=float)[None]
        self._rotation = np.asarray(pose.rotation, dtype=float)[None]
        self.inflate = float(inflate)
        self.states = 0
        self.pair_queries = 0

    def clearance(self, joints: FloatArray) -> float:
        """Lower bound [m] on the distance between the solid and the hand at
        (N, L+1, 3) joint positions (every finger's links and the palm)."""
        joints = np.asarray(joints, dtype=float)
        shape = HandShape(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                          float(self._hand.finger_radius),
                          np.asarray(self._hand.palm_vertices, dtype=float))
        self.states += 1
        self.pair_queries += 1
        return float(self._bounds.for_hand(shape).lower_at(self._position, self._rotation)[0])

    def collides(self, joints: FloatArray) -> bool:
        """Whether the hand at (N, L+1, 3) joints, fingers inflated, may touch the solid."""
        return self.clearance(joints) <= self.inflate

    def first_collision(self, joints: FloatArray) -> int:
        """Index of the first of (M, N, L+1, 3) configurations that may collide, or −1."""
        for k, state in enumerate(np.asarray(joints, dtype=float)):
            if self.collides(state):
                return k
        return -1
