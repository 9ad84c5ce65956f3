"""The primitive a mesh is caged through, and the poses that relate the two.

A mesh object (:class:`cageopt.mesh_objects.load.MeshObject`) is caged through a
shape primitive it contains (paper, Sec. IV.E; :mod:`cageopt.mesh.composite`):
an inscribed sphere, a disk in its flat plane, or a torus in its handle
(:mod:`cageopt.mesh.primitives`). Here: which primitive, its fit, the
orientation that suits the optimiser, and the mesh's pose from the
primitive's (and back).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.mesh.primitives import (
    FittedPrimitive,
    handle_ring,
    inscribed_disk,
    inscribed_sphere,
)
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import Disk, Pose, Sphere, Torus
from cageopt.problem import Problem

#: An object is "flat" (auto primitive: disk) when its thinnest extent is below
#: this fraction of the middle one.
FLAT_RATIO = 0.4


def choose_primitive(obj: MeshObject, hand: Hand) -> str:
    """The primitive to cage ``obj`` through: its own choice, or for "auto"
    a ring with two fingers, a disk for a flat object, else a sphere."""
    if obj.primitive != "auto":
        kind = obj.primitive
        if kind == "ring" and hand.fingers != 2:
            raise ProblemError("object.primitive", "a ring primitive needs N = 2 fingers")
        if kind in ("sphere", "disk") and hand.fingers < 3:
            raise ProblemError("object.primitive", f"a {kind} primitive needs N >= 3 fingers")
        return kind
    if hand.fingers == 2:
        return "ring"
    extents = np.sort(obj.mesh.bounding_box_oriented.primitive.extents)
    return "disk" if extents[0] < FLAT_RATIO * extents[1] else "sphere"


def fit_primitive(problem: Problem) -> FittedPrimitive:
    """Fit the problem's primitive to its mesh (object frame). A disk is fitted
    parallel to the palm when the problem fixes the orientation, else in the
    object's flat plane (and the object is then turned to lie flat)."""
    obj = mesh_object_of(problem)
    kind = choose_primitive(obj, problem.paper_hand("caging a mesh"))
    if kind == "sphere":
        return inscribed_sphere(obj.mesh)
    if kind == "disk":
        normal = None
        if problem.quaternion is not None:
            normal = Pose(np.zeros(3), problem.quaternion).rotation.T @ np.array([0.0, 0.0, 1.0])
        return inscribed_disk(obj.mesh, normal)
    return handle_ring(obj.mesh)


def object_orientation(problem: Problem, fitted: FittedPrimitive) -> FloatArray:
    """(4,) the mesh's orientation [w, x, y, z] in the palm frame: the
    problem's, or when it gives none, one that suits the optimiser — a disk
    parallel to the palm; a ring with its axis along x and its handle side
    towards the palm (as the paper's Figs. 13–14); identity for a sphere."""
    if problem.quaternion is not None:
        return np.asarray(problem.quaternion)
    prim = fitted.pose.rotation  # object ← primitive
    if isinstance(fitted.primitive, Disk):
        matrix = prim.T
    elif isinstance(fitted.primitive, Torus):
        obj = mesh_object_of(problem)
        n = prim[:, 2]
        away = fitted.pose.position - np.asarray(obj.mesh.center_mass)
        away -= (away @ n) * n
        h = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-9 else prim[:, 0]
        target = np.stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]], axis=1)
        matrix = target @ np.stack([n, h, np.cross(n, h)], axis=1).T
    else:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.asarray(Rotation.from_matrix(matrix).as_quat(scalar_first=True))


def primitive_problem(problem: Problem, fitted: FittedPrimitive, orientation: FloatArray,
                      clearance_min: float | None = None) -> Problem:
    """The problem of caging the primitive alone, with its orientation (and,
    when the mesh's position is fixed, its position) in the palm frame."""
    rotation = Pose(np.zeros(3), orientation).rotation
    quaternion = Rotation.from_matrix(rotation @ fitted.pose.rotation).as_quat(scalar_first=True)
    position = None
    if problem.position is not None:
        position = rotation @ fitted.pose.position + problem.position
    return Problem(hand=problem.hand, object=fitted.primitive, start_theta=problem.start_theta,
                   position=position, quaternion=quaternion,
                   clearance_min=problem.clearance_min if clearance_min is None else clearance_min,
                   name=f"{problem.name}:{fitted.primitive.shape}")


def mesh_pose(primitive_pose: Pose, fitted: FittedPrimitive, orientation: FloatArray) -> Pose:
    """The mesh's pose in the palm frame that puts the primitive at ``primitive_pose``."""
    rotation = Pose(np.zeros(3), orientation).rotation
    return Pose(primitive_pose.position - rotation @ fitted.pose.position, orientation)


def primitive_pose_of(object_pose: Pose, fitted: FittedPrimitive) -> Pose:
    """The primitive's pose in the palm frame when the mesh is at ``object_pose``."""
    rotation = object_pose.rotation @ fitted.pose.rotation
    return Pose(object_pose.apply(fitted.pose.position[None])[0],
                Rotation.from_matrix(rotation).as_quat(scalar_first=True))


def primitive_json(fitted: FittedPrimitive, pose: Pose) -> dict[str, Any]:
    """``primitive`` of the JSON output: shape, sizes, pose in the palm frame."""
    obj = fitted.primitive
    sizes: dict[str, float] = {}
    if isinstance(obj, Sphere | Disk):
        sizes["radius"] = obj.radius
    elif isinstance(obj, Torus):
        sizes = {"outer_diameter": obj.outer_diameter, "inner_diameter": obj.inner_diameter,
                 "core_radius": obj.core_radius, "tube_diameter": obj.tube_diameter}
    return {"shape": obj.shape, **sizes, "pose": pose.to_json(), "method": fitted.method,
            "containment_slack": fitted.slack}


def mesh_object_of(problem: Problem) -> MeshObject:
    """The problem's mesh object (a ProblemError unless ``shape = "mesh"``)."""
    if not isinstance(problem.object, MeshObject):
        raise ProblemError("object.shape", "composite synthesis needs shape = \"mesh\"")
    return problem.object
