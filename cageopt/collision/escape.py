"""Boolean collision checks for the SE(3) escape planner (:mod:`cageopt.proofs.se3_escape`),
which ``verify``'s cascade and ``certify``'s disk proof run."""

from __future__ import annotations

from collections.abc import Callable

import fcl
import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision.bodies import RING_SEGMENTS, THIN, Body, _frames_along, bodies_at, bvh_model
from cageopt.hand import AnyHand
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing

# --- For the escape planner of cageopt.verify -------------------------------------------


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
    return bvh_model(vertices, triangles)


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


def fcl_collision(hand: AnyHand, theta: FloatArray, obj: CageObject,
                  grow: float) -> Callable[[Pose], bool]:
    """The escape planner's collision test (:data:`cageopt.proofs.se3_escape.CollisionTest`):
    ``obj`` grown by ``grow`` [m] against the hand's bodies at θ̄ (L,) [rad]."""
    bodies = bodies_at(hand, theta)
    model = grown_object_body(obj, grow)
    return lambda pose: collides(bodies, model, pose)


_VERIFY_REQUEST = fcl.CollisionRequest()
