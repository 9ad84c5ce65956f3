"""Pictures of a cage: the hand, the object (or mesh and its primitive) and,
optionally, the C-obstacles and the cage surface (matplotlib 3-D, GLB, GIF).

Views follow the paper's Figs. 11–14: a perspective view, the *front* view
(looking along +y at the hand's x–z plane, where finger 1 and, for N = 2,
finger 2 move) and the *side* view (looking along −x at the y–z plane); front
and side are orthographic, with a scale bar. Everything is a triangle mesh in
the palm frame [m], built with trimesh, so the same scene exports to GLB.

The C-obstacles drawn are the links inflated by the object's defining size
(the sphere's radius, the ring's tube radius, the disk's radius): for a
sphere that is exactly the C-obstacle of its centre; for the others it is a
picture of the paper's construction (Sec. IV.B–D), not an exact C-space.

matplotlib is imported inside the functions only (``cageopt.viz`` rule).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from cageopt._validate import FloatArray, frozen_array
from cageopt.enclosure import cage_surface, hand_loop
from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.meshes import MeshObject
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus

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

    hand: Hand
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


def _palm_prism(hand: Hand) -> trimesh.Trimesh:
    """The N-gon palm as a prism of :data:`SHOWN_THICKNESS` below z = 0."""
    n = hand.fingers
    top = hand.palm_vertices
    bottom = top - np.array([0.0, 0.0, SHOWN_THICKNESS])
    vertices = np.vstack([top, bottom, [[0.0, 0.0, 0.0]],
                          [[0.0, 0.0, -SHOWN_THICKNESS]]])
    faces = []
    for i in range(n):
        k = (i + 1) % n
        faces += [[2 * n, i, k], [2 * n + 1, n + k, n + i], [i, n + i, n + k], [i, n + k, k]]
    mesh = trimesh.Trimesh(vertices, np.asarray(faces))
    mesh.fix_normals()
    return mesh


def hand_parts(hand: Hand, theta: FloatArray) -> list[Part]:
    """The palm and every link capsule at θ̄."""
    joints = hand.joint_positions(theta)
    if hand.fingers == 2:
        palm = capsule_mesh(hand.palm_vertices[0], hand.palm_vertices[1],
                            0.6 * hand.finger_radius)
    else:
        palm = _palm_prism(hand)
    parts = [Part("palm", palm, COLOURS["palm"])]
    for i in range(hand.fingers):
        for j in range(hand.links):
            parts.append(Part(f"finger{i + 1}_link{j + 1}",
                              capsule_mesh(joints[i, j], joints[i, j + 1], hand.finger_radius),
                              COLOURS["finger"]))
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


# --- matplotlib -------------------------------------------------------------------------------

#: (title, elevation, azimuth, orthographic) of the three panels [deg].
VIEWS = (("3-D", 22.0, -58.0, False), ("front (x–z)", 0.0, -90.0, True),
         ("side (y–z)", 0.0, 0.0, True))


def _view_direction(elev: float, azim: float) -> FloatArray:
    """Unit vector from the scene towards the camera (matplotlib's convention)."""
    e, a = np.radians(elev), np.radians(azim)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _shaded(parts: Sequence[Part], light: FloatArray) -> tuple[FloatArray, FloatArray]:
    """All triangles (T, 3, 3) and their shaded RGBA colours (T, 4)."""
    triangles, colours = [], []
    for part in parts:
        tri = np.asarray(part.mesh.triangles)
        normals = np.asarray(part.mesh.face_normals)
        lit = 0.45 + 0.55 * np.abs(normals @ light)
        rgba = np.tile(np.asarray(part.colour, float), (len(tri), 1))
        rgba[:, :3] *= lit[:, None]
        triangles.append(tri)
        colours.append(rgba)
    return np.concatenate(triangles), np.concatenate(colours)


def _bounds(parts: Sequence[Part]) -> tuple[FloatArray, float]:
    """Centre (3,) and half-size [m] of a cube around the opaque parts."""
    points = np.concatenate([p.mesh.vertices for p in parts if p.name != "cobstacle"])
    lo, hi = points.min(axis=0), points.max(axis=0)
    return 0.5 * (lo + hi), 0.55 * float((hi - lo).max())


def _scale_length(half: float) -> float:
    """A round scale-bar length [m] about a fifth of the view."""
    target = 0.4 * half
    for length in (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0):
        if length >= target:
            return length
    return 1.0


def draw(ax: Any, parts: Sequence[Part], view: tuple[str, float, float, bool],
         centre: FloatArray, half: float) -> None:
    """Draw the parts on a 3-D axes from one of :data:`VIEWS`."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    name, elev, azim, ortho = view
    triangles, colours = _shaded(parts, _view_direction(elev, azim + 25.0 if ortho else azim))
    # One collection: matplotlib depth-sorts the polygons within it.
    ax.add_collection3d(Poly3DCollection(triangles, facecolors=colours, edgecolors="none",
                                         linewidths=0.0))
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.view_init(elev=elev, azim=azim)
    if ortho:
        ax.set_proj_type("ortho")
    ax.set_title(name, fontsize=10)
    labels = {"x": "x [m]", "y": "y [m]", "z": "z [m]"}
    ax.set_xlabel(labels["x"], fontsize=8)
    ax.set_ylabel(labels["y"], fontsize=8)
    ax.set_zlabel(labels["z"], fontsize=8)
    ax.tick_params(labelsize=6)
    length = _scale_length(half)
    base = centre - 0.9 * half
    direction = {-90.0: np.array([1.0, 0.0, 0.0]), 0.0: np.array([0.0, 1.0, 0.0])}.get(
        azim, np.array([1.0, 0.0, 0.0]))
    end = base + length * direction
    ax.plot(*np.stack([base, end]).T, color="black", linewidth=2.5)
    ax.text(*(0.5 * (base + end) + np.array([0.0, 0.0, 0.06 * half])),
            f"{length * 100:g} cm", fontsize=7, ha="center")
    if ortho:  # a flat view: the axis across the line of sight carries no information
        if azim == -90.0:
            ax.set_yticks([])
            ax.set_ylabel("")
        else:
            ax.set_xticks([])
            ax.set_xlabel("")


def render_png(scene: Scene, out: str | Path, *, cobstacles: bool = False,
               surface: bool = False, dpi: int = 110) -> Path:
    """Write the three views of ``scene`` to a PNG file; returns its path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    parts = scene_parts(scene, cobstacles=cobstacles, surface=surface)
    centre, half = _bounds(parts)
    fig = plt.figure(figsize=(13.5, 5.0))
    for k, view in enumerate(VIEWS):
        ax = fig.add_subplot(1, 3, k + 1, projection="3d")
        draw(ax, parts, view, centre, half)
    heading = scene.title + ("\n" + "   ".join(scene.notes) if scene.notes else "")
    fig.suptitle(heading, fontsize=10)
    legend = [("hand", COLOURS["finger"]), ("object", COLOURS["object"])]
    if scene.primitive is not None:
        legend.append(("primitive", COLOURS["primitive"]))
    if cobstacles:
        legend.append(("C-obstacles", (*COLOURS["cobstacle"][:3], 0.5)))
    if surface:
        legend.append(("cage surface" if scene.hand.fingers >= 3 else "hand loop",
                       (*COLOURS["surface"][:3], 0.6)))
    handles = [plt.Rectangle((0, 0), 1, 1, color=colour) for _, colour in legend]
    fig.legend(handles, [label for label, _ in legend], loc="lower center",
               ncol=len(legend), fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.08, top=0.86, wspace=0.02)
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def render_gif(scene: Scene, out: str | Path, *, frames: int = 30, fps: int = 10,
               dpi: int = 70) -> Path:
    """An animation (GIF, pillow) of the hand along ``scene.path`` (or, without
    one, the straight joint-space line from the open hand to ``scene.theta``),
    front and 3-D views, the object fixed at its pose."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = scene.path
    if path is None or len(path) < 2:
        start = scene.extra.get("start_theta", np.zeros_like(scene.theta))
        path = np.linspace(np.asarray(start, float), scene.theta, frames)
    path = np.asarray(path, float)
    # Resample by arc length so that the motion has an even pace.
    steps = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))]
    at = np.linspace(0.0, steps[-1], frames) if steps[-1] > 0 else np.zeros(frames)
    states = np.stack([np.interp(at, steps, path[:, j]) for j in range(path.shape[1])], axis=1)
    everything = [*scene_parts(scene, states[0]), *scene_parts(scene, states[-1])]
    centre, half = _bounds(everything)
    fig = plt.figure(figsize=(8.0, 4.2))
    axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]

    def frame(k: int) -> list[Any]:
        parts = scene_parts(scene, states[k])
        for ax, view in zip(axes, VIEWS[:2], strict=True):
            ax.clear()
            draw(ax, parts, view, centre, half)
        fig.suptitle(f"{scene.title}\nθ = [{', '.join(f'{v:.3f}' for v in states[k])}] rad"
                     f"   ({k + 1}/{frames})", fontsize=9)
        return []

    animation = FuncAnimation(fig, frame, frames=frames, blit=False)
    out = Path(out)
    animation.save(str(out), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return out


def export_glb(scene: Scene, out: str | Path, *, cobstacles: bool = False,
               surface: bool = False) -> Path:
    """Export the scene (coloured meshes, palm frame [m]) as binary glTF."""
    glb = trimesh.Scene()
    for k, part in enumerate(scene_parts(scene, cobstacles=cobstacles, surface=surface)):
        mesh = part.mesh.copy()
        mesh.visual = trimesh.visual.ColorVisuals(
            mesh, face_colors=np.tile(np.round(np.asarray(part.colour) * 255), (len(mesh.faces),
                                                                                  1)))
        glb.add_geometry(mesh, node_name=f"{part.name}_{k}", geom_name=f"{part.name}_{k}")
    out = Path(out)
    out.write_bytes(glb.export(file_type="glb"))
    return out


# --- Scenes from problems and results ---------------------------------------------------------


def scene_from_problem(problem: Any, theta: FloatArray | None = None,
                       object_pose: Pose | None = None) -> Scene:
    """A scene of ``problem`` at θ̄ (default the start), certified on the way:
    the object is placed as ``certify`` (or, for a mesh, the composite
    certificate) places it, and the verdict goes into the notes."""
    theta = problem.start_theta if theta is None else problem.hand.check_theta(theta, "--theta")
    if problem.object.shape == "mesh":
        from cageopt.composite import certify_composite

        cert = certify_composite(problem, theta, object_pose)
        return _scene(problem, theta, cert.object_pose,
                      (cert.fitted.primitive, cert.primitive_pose), cert.caged, cert.margin,
                      cert.mesh_clearance)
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
        scene = Scene(**{**scene.__dict__, "path": path})
    return scene


def payload_configuration(payload: dict[str, Any], problem: Any
                          ) -> tuple[FloatArray | None, Pose | None, FloatArray | None]:
    """θ̄ (L,) [rad], the object's pose and the joint-space path (K, L) [rad]
    of a result JSON, each None when absent, validated against ``problem``.

    A result with ``theta`` must give ``object_pose`` (``position`` (3,) [m],
    ``quaternion`` (4,) [w, x, y, z]); ProblemError names the offending field.
    """
    hand = problem.hand
    theta = payload.get("theta")
    if theta is None:
        result_theta, pose = None, None
    else:
        result_theta = hand.check_theta(theta, "theta")
        pose = _payload_pose(payload.get("object_pose"), "object_pose")
    path = payload.get("path")
    if path is None or (isinstance(path, list) and not path):
        return result_theta, pose, None
    return result_theta, pose, frozen_array("path", path, (None, hand.links))


def _payload_pose(table: Any, name: str) -> Pose:
    if not isinstance(table, dict):
        missing = "missing" if table is None else f"expected a table, got {type(table).__name__}"
        raise ProblemError(name, f"{missing} (position and quaternion of the object)")
    for key in ("position", "quaternion"):
        if key not in table:
            raise ProblemError(f"{name}.{key}", "missing")
    try:
        return Pose(frozen_array(f"{name}.position", table["position"], (3,)),
                    frozen_array(f"{name}.quaternion", table["quaternion"], (4,)))
    except ProblemError as error:
        if error.field.startswith(name):
            raise
        raise ProblemError(f"{name}.{error.field.rsplit('.', 1)[-1]}", error.reason) from None


def image_formats() -> tuple[str, ...]:
    """File suffixes (without the dot) that :func:`render_png` can write: the
    formats of matplotlib's own backends, less pgf (which needs LaTeX)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return tuple(sorted(set(FigureCanvasBase.get_supported_filetypes()) - {"pgf"}))


def check_output(flag: str, name: str, formats: Sequence[str]) -> Path:
    """``name`` as a path whose suffix is one of ``formats`` and whose folder
    exists; ProblemError naming ``flag`` otherwise (before any work is done)."""
    path = Path(name)
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        got = f"{path.suffix!r}" if path.suffix else "no suffix"
        raise ProblemError(flag, f"{name!r}: expected a file ending in "
                           f"{', '.join('.' + f for f in formats)} (got {got})")
    if path.is_dir():
        raise ProblemError(flag, f"{name!r} is a folder")
    if not path.parent.resolve().is_dir():
        raise ProblemError(flag, f"folder of {name!r} does not exist")
    return path


def _scene(problem: Any, theta: FloatArray, pose: Pose,
           primitive: tuple[CageObject, Pose] | None, caged: bool, margin: Any,
           clearance: Any) -> Scene:
    shape = problem.object.shape
    if primitive is not None:
        shape = f"mesh through its {primitive[0].shape}"

    def number(value: Any) -> str:
        if value is None or not np.isfinite(value):
            return "—"
        return f"{value:.2e} m" if abs(value) < 1e-3 else f"{value:.4f} m"

    notes = (f"θ = [{', '.join(f'{v:.3f}' for v in theta)}] rad",
             f"margin {number(margin)}", f"clearance {number(clearance)}",
             "CAGED (certified)" if caged else "not caged")
    return Scene(problem.hand, np.asarray(theta, float), problem.object, pose, primitive,
                 title=f"{problem.name}: {shape}, N = {problem.hand.fingers}", notes=notes,
                 extra={"start_theta": np.asarray(problem.start_theta, float)},
                 caged=bool(caged))

