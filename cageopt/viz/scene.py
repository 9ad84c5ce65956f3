"""The scene of a cage as coloured triangle meshes in the palm frame [m].

A :class:`Scene` is what to draw (hand, object, its primitive, a path); it is
built from a problem or a result file, certified on the way, and turned into
:class:`Part` meshes (trimesh) that :mod:`.render` draws with matplotlib or
exports to GLB.

The C-obstacles drawn are the links inflated by the object's defining size
(the sphere's radius, the ring's tube radius, the disk's radius): for a
sphere that is exactly the C-obstacle of its centre; for the others it is a
picture of the paper's construction (Sec. IV.B–D), not an exact C-space.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import trimesh

from cageopt._validate import FloatArray
from cageopt.enclosure import cage_surface, hand_loop
from cageopt.errors import ProblemError
from cageopt.hand import AnyHand
from cageopt.hand_model import HandModel
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.results import payload_configuration
from cageopt.serial_hand import SerialHand

#: RGBA colours of the scene's parts.
COLOURS = {
    "palm": (0.33, 0.36, 0.42, 1.0),
    "finger": (0.55, 0.62, 0.72, 1.0),
    "object": (0.93, 0.58, 0.20, 1.0),
    "mesh": (0.93, 0.58, 0.20, 0.45),
    "primitive": (0.80, 0.15, 0.15, 1.0),
    "cobstacle": (0.35, 0.55, 0.95, 0.07),
    "surface": (0.20, 0.70, 0.45, 0.22),
}
#: Thickness given to the zero-thickness disk and palm in pictures [m].
SHOWN_THICKNESS = 0.002


@dataclass(frozen=True)
class Part:
    """One coloured triangle mesh of the scene (palm frame [m])."""

    name: str
    mesh: trimesh.Trimesh
    colour: tuple[float, float, float, float]


@dataclass(frozen=True)
class Scene:
    """What to draw.

    Attributes:
        hand, theta: the hand and its configuration (L,) [rad].
        obj, object_pose: the object (a primitive or a mesh object) and its pose.
        primitive: for a mesh object, its primitive and the primitive's pose
            in the palm frame (or None).
        title: the heading; notes: lines under it (margin, clearance, verdict).
        path: (K, L) joint-space path for animations (or None).
        caged: the verdict of the certificate computed for this scene (None
            when none was).
    """

    hand: AnyHand
    theta: FloatArray
    obj: CageObject
    object_pose: Pose
    primitive: tuple[CageObject, Pose] | None = None
    title: str = ""
    notes: tuple[str, ...] = ()
    path: FloatArray | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    caged: bool | None = None


# --- Geometry ---------------------------------------------------------------------------------


def _align_z(direction: FloatArray) -> FloatArray:
    """(4, 4) rotation taking e_z to the unit ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    if np.allclose(d, z):
        return np.eye(4)
    if np.allclose(d, -z):
        return trimesh.transformations.rotation_matrix(np.pi, [1.0, 0.0, 0.0])
    axis = np.cross(z, d)
    angle = np.arccos(np.clip(d @ z, -1.0, 1.0))
    return trimesh.transformations.rotation_matrix(angle, axis)


def _concatenate(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    merged = trimesh.util.concatenate(meshes)
    assert isinstance(merged, trimesh.Trimesh)
    return merged


def capsule_mesh(start: FloatArray, end: FloatArray, radius: float, sections: int = 14
                 ) -> trimesh.Trimesh:
    """A capsule of ``radius`` [m] around the segment start–end (3,) [m]."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(end - start))
    mesh = trimesh.creation.capsule(height=max(length, 1e-9), radius=radius,
                                    count=[sections, sections])
    transform = _align_z(end - start if length > 0 else np.array([0.0, 0.0, 1.0]))
    transform[:3, 3] = 0.5 * (start + end)
    mesh.apply_transform(transform)
    return mesh


def _palm_prism(hand: AnyHand) -> trimesh.Trimesh:
    """The palm polygon as a prism of :data:`SHOWN_THICKNESS` below z = 0."""
    top = np.asarray(hand.palm_vertices, dtype=float)
    n = len(top)
    bottom = top - np.array([0.0, 0.0, SHOWN_THICKNESS])
    centre = top.mean(axis=0)
    vertices = np.vstack([top, bottom, [centre], [centre - [0.0, 0.0, SHOWN_THICKNESS]]])
    faces = []
    for i in range(n):
        k = (i + 1) % n
        faces += [[2 * n, i, k], [2 * n + 1, n + k, n + i], [i, n + i, n + k], [i, n + k, k]]
    mesh = trimesh.Trimesh(vertices, np.asarray(faces))
    mesh.fix_normals()
    return mesh


def hand_parts(hand: AnyHand, theta: FloatArray) -> list[Part]:
    """The palm and every link capsule (each with its own radius) at θ̄."""
    starts, ends, radii = hand.segments(theta)
    if len(hand.palm_vertices) == 2:
        palm = capsule_mesh(hand.palm_vertices[0], hand.palm_vertices[1],
                            0.6 * hand.finger_radius)
    else:
        palm = _palm_prism(hand)
    parts = [Part("palm", palm, COLOURS["palm"])]
    if isinstance(hand, SerialHand):  # every capsule of every body, the palm's too
        labels = [("palm" if finger < 0 else f"finger{finger + 1}_link{link + 1}")
                  for finger, link in hand.layout]
    else:
        labels = [f"finger{k // hand.links + 1}_link{k % hand.links + 1}"
                  for k in range(len(radii))]
    for label, a, b, radius in zip(labels, starts, ends, radii, strict=True):
        parts.append(Part(label, capsule_mesh(a, b, float(radius)),
                          COLOURS["palm" if label == "palm" else "finger"]))
    return parts


def object_mesh(obj: CageObject, pose: Pose) -> trimesh.Trimesh:
    """The object as a triangle mesh in the palm frame (a disk gets
    :data:`SHOWN_THICKNESS`; a general swept ring a chain of capsules)."""
    if isinstance(obj, Sphere):
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=obj.radius)
    elif isinstance(obj, Disk):
        mesh = trimesh.creation.cylinder(radius=obj.radius, height=SHOWN_THICKNESS, sections=64)
    elif isinstance(obj, Torus):
        mesh = trimesh.creation.torus(major_radius=obj.core_radius,
                                      minor_radius=0.5 * obj.tube_diameter,
                                      major_sections=64, minor_sections=24)
    elif isinstance(obj, SweptCircleRing):
        core, _ = obj.core_polyline(64)
        mesh = _concatenate([capsule_mesh(a, b, 0.5 * obj.tube_diameter, 10)
                                         for a, b in zip(core, np.roll(core, -1, 0),
                                                         strict=True)])
    elif isinstance(obj, MeshObject):
        mesh = obj.mesh.copy()
    else:
        raise TypeError(f"cannot draw {type(obj).__name__}")
    transform = np.eye(4)
    transform[:3, :3] = pose.rotation
    transform[:3, 3] = pose.position
    mesh.apply_transform(transform)
    return mesh


def scene_parts(scene: Scene, theta: FloatArray | None = None, cobstacles: bool = False,
                surface: bool = False) -> list[Part]:
    """Every part of the scene, hand at ``theta`` (default the scene's)."""
    theta = scene.theta if theta is None else theta
    parts = hand_parts(scene.hand, theta)
    is_mesh = scene.obj.shape == "mesh"
    parts.append(Part("object", object_mesh(scene.obj, scene.object_pose),
                      COLOURS["mesh" if is_mesh and scene.primitive else "object"]))
    if scene.primitive is not None:
        prim, prim_pose = scene.primitive
        parts.append(Part("primitive", object_mesh(prim, prim_pose), COLOURS["primitive"]))
    if (cobstacles or surface) and isinstance(scene.hand, SerialHand):
        raise ProblemError("--cobstacles" if cobstacles else "--surface",
                           "draws a hand of joint-to-joint chains, not one read as chains "
                           "of bodies")
    if not (cobstacles or surface):
        return parts
    joints = scene.hand.joint_positions(theta)
    if cobstacles:
        caged = scene.primitive[0] if scene.primitive is not None else scene.obj
        inflate = scene.hand.finger_radius + caged.size
        for i in range(scene.hand.fingers):
            for j in range(scene.hand.links):
                parts.append(Part("cobstacle", capsule_mesh(joints[i, j], joints[i, j + 1],
                                                            inflate, 16), COLOURS["cobstacle"]))
    if surface:
        if scene.hand.fingers >= 3:
            triangles = cage_surface(joints)
            mesh = trimesh.Trimesh(triangles.reshape(-1, 3),
                                   np.arange(len(triangles) * 3).reshape(-1, 3), process=False)
        else:  # N = 2: the closed hand loop as a thin tube (the paper's "Hopf link")
            loop = hand_loop(joints)
            mesh = _concatenate([
                capsule_mesh(a, b, 0.3 * scene.hand.finger_radius, 8)
                for a, b in zip(loop, np.roll(loop, -1, 0), strict=True)])
        parts.append(Part("surface", mesh, COLOURS["surface"]))
    return parts


# --- Scenes from problems and results ---------------------------------------------------------


def scene_from_problem(problem: Any, theta: FloatArray | None = None,
                       object_pose: Pose | None = None) -> Scene:
    """A scene of ``problem`` at θ̄ (default the start), certified on the way:
    the object is placed as ``certify`` (or, for a mesh, the composite
    certificate) places it, and the verdict goes into the notes."""
    theta = problem.start_theta if theta is None else problem.hand.check_theta(theta, "--theta")
    if problem.object.shape == "mesh":
        from cageopt.mesh.composite import certify_composite

        cert = certify_composite(problem, theta, object_pose)
        return _scene(problem, theta, cert.object_pose,
                      (cert.fitted.primitive, cert.primitive_pose), cert.caged, cert.margin,
                      cert.mesh_clearance)
    if isinstance(problem.hand, HandModel | SerialHand):  # no paper's conditions: the prover's
        from cageopt.posture_search.check import check_hand

        checked = check_hand(problem, theta, object_pose)
        return _scene(problem, theta, checked.object_pose, None, checked.caged, None,
                      checked.clearance, "proven")
    from cageopt.certificate import certify

    plain = certify(problem, theta, object_pose)
    return _scene(problem, theta, plain.object_pose, None, plain.caged, plain.margin,
                  plain.clearance)


def scene_from_payload(payload: dict[str, Any], problem: Any,
                       theta: FloatArray | None = None) -> Scene:
    """A scene of a result JSON (``solve --out``, ``plan --json``…) for
    ``problem``; with ``theta`` given, that configuration is drawn instead.

    The result's own verdict (``caged``, ``margin``…) is not trusted: the
    configuration is certified again (:func:`scene_from_problem`) and the
    scene shows that verdict. Bad payloads raise ProblemError naming the field.
    """
    result_theta, pose, path = payload_configuration(payload, problem)
    if theta is not None:
        scene = scene_from_problem(problem, theta)
    else:
        scene = scene_from_problem(problem, result_theta, pose)
    if path is not None:
        scene = replace(scene, path=path)
    return scene


def _scene(problem: Any, theta: FloatArray, pose: Pose,
           primitive: tuple[CageObject, Pose] | None, caged: bool, margin: Any,
           clearance: Any, how: str = "certified") -> Scene:
    shape = problem.object.shape
    if primitive is not None:
        shape = f"mesh through its {primitive[0].shape}"

    def number(value: Any) -> str:
        if value is None or not np.isfinite(value):
            return "—"
        return f"{value:.2e} m" if abs(value) < 1e-3 else f"{value:.4f} m"

    notes = (f"θ = [{', '.join(f'{v:.3f}' for v in theta)}] rad",
             f"margin {number(margin)}", f"clearance {number(clearance)}",
             f"CAGED ({how})" if caged else "not caged")
    return Scene(problem.hand, np.asarray(theta, float), problem.object, pose, primitive,
                 title=f"{problem.name}: {shape}, N = {problem.hand.fingers}", notes=notes,
                 extra={"start_theta": np.asarray(problem.start_theta, float)},
                 caged=bool(caged))
