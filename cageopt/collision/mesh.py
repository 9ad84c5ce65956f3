"""Meshes: a triangle surface against points and the hand (:mod:`cageopt.mesh.composite`)."""

from __future__ import annotations

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision.bodies import THIN, bvh_model, hand_bodies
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
