"""Collision geometry with python-fcl: the only package that imports fcl.

* :mod:`~cageopt.collision.bodies` — hand and object bodies and the distance
  between two of them (exact for swept spheres, fcl otherwise);
* :mod:`~cageopt.collision.clearances` — the smallest of those distances the
  certificate uses: the hand against the object and against itself;
* :mod:`~cageopt.collision.planning` — many hand configurations against one
  fixed object (the planners);
* :mod:`~cageopt.collision.escape` — boolean checks for the SE(3) escape planner
  (its collision test, :func:`fcl_collision`);
* :mod:`~cageopt.collision.mesh` — triangle meshes (complex objects);
* :mod:`~cageopt.collision.mesh_bounds` — sound lower bounds on the distance
  between a mesh solid and the hand, for many poses at once.
"""

from cageopt.collision.bodies import (
    CONTACT_TOL,
    RING_SEGMENTS,
    THIN,
    Bodies,
    Body,
    SweptSphere,
    bodies_at,
    capsule,
    capsules,
    distance,
    hand_bodies,
    object_bodies,
    palm_body,
    real_growth,
    segment_distances,
)
from cageopt.collision.clearances import (
    SelfClearance,
    clearance,
    pair_distances,
    self_clearance,
)
from cageopt.collision.escape import collides, fcl_collision, grown_object_body
from cageopt.collision.mesh import MeshHandCollider, MeshSurface
from cageopt.collision.mesh_bounds import MESH_DISTANCE_TOL, MeshClearance, SolidSide, solid_side
from cageopt.collision.planning import (
    HandObjectCollider,
    ObjectPiece,
    convex_piece,
    exact_object_pieces,
    segment_point_distances,
)

__all__ = [
    "CONTACT_TOL",
    "MESH_DISTANCE_TOL",
    "RING_SEGMENTS",
    "THIN",
    "Bodies",
    "Body",
    "HandObjectCollider",
    "MeshClearance",
    "MeshHandCollider",
    "MeshSurface",
    "ObjectPiece",
    "SelfClearance",
    "SolidSide",
    "SweptSphere",
    "bodies_at",
    "capsule",
    "capsules",
    "clearance",
    "collides",
    "convex_piece",
    "distance",
    "exact_object_pieces",
    "fcl_collision",
    "grown_object_body",
    "hand_bodies",
    "object_bodies",
    "pair_distances",
    "palm_body",
    "real_growth",
    "segment_distances",
    "segment_point_distances",
    "self_clearance",
    "solid_side",
]
