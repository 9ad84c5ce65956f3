"""Objects given as triangle meshes: loading, validation, generated shapes.

A :class:`MeshObject` is a closed, consistently oriented triangle mesh in its
own object frame [m] (``[object] shape = "mesh"`` in a problem file). The
paper's conditions do not apply to it directly; it is caged through a shape
primitive it contains (paper, Sec. IV.E; :mod:`cageopt.mesh.primitives`,
:mod:`cageopt.mesh.composite`).

Every mesh is checked on loading: readable, non-empty, watertight, with a
consistent winding and a positive volume. Otherwise a :class:`ProblemError`
names the field ``object.path`` and the file.

Generators (all watertight, outward normals, object frame at the centre unless
said otherwise): :func:`cuboid`, :func:`ellipsoid`, :func:`cylinder` and
:func:`mug` (a solid body with a torus-shaped handle, united with manifold3d).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import trimesh

from cageopt._validate import FloatArray
from cageopt.errors import MissingFileError, ProblemError
from cageopt.objects import CageObject

#: The primitives a mesh can be caged through ("auto": chosen from the hand and the mesh).
PRIMITIVES = ("sphere", "disk", "ring", "auto")
#: Mesh file types read by :func:`load_mesh`.
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb")


@dataclass(frozen=True, eq=False)
class MeshObject(CageObject):
    """A closed triangle mesh to cage through a primitive.

    Attributes:
        mesh: the validated mesh (vertices in the object frame [m]); treat as read-only.
        path: where it was read from ("" for a generated mesh).
        primitive: "sphere" | "disk" | "ring" | "auto".
        scale: the factor the file's vertices were scaled by about its origin
            (``mesh`` is the scaled mesh).
    """

    mesh: trimesh.Trimesh
    path: str = ""
    primitive: str = "auto"
    scale: float = 1.0
    shape: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        if self.primitive not in PRIMITIVES:
            raise ProblemError("object.primitive",
                               f"expected one of {', '.join(PRIMITIVES)}; got {self.primitive!r}")
        validate_mesh(self.mesh, self.path or "<generated mesh>")
        self.mesh.vertices.flags.writeable = False
        self.mesh.faces.flags.writeable = False

    @property
    def size(self) -> float:
        """Half the smallest bounding-box extent [m] (a scale only: margins of a
        mesh problem are measured on its primitive)."""
        return float(0.5 * self.mesh.extents.min())

    @property
    def reach(self) -> float:
        """ρ [m]: the farthest vertex from the object's origin."""
        return float(np.linalg.norm(np.asarray(self.mesh.vertices), axis=1).max())

    def to_json(self) -> dict[str, object]:
        table: dict[str, object] = {"shape": self.shape, "path": self.path,
                                    "primitive": self.primitive}
        if self.scale != 1.0:
            table["scale"] = self.scale
        return table


def mesh_object(path: str | Path, primitive: str = "auto", base: str | Path | None = None,
                scale: Any = 1.0) -> MeshObject:
    """Load the mesh file ``path`` (relative to ``base`` when given and the
    path is relative) as a :class:`MeshObject`, its vertices scaled by ``scale``
    (a positive factor, about the file's origin)."""
    if not isinstance(path, str | Path) or not str(path):
        raise ProblemError("object.path", "expected a file name")
    if not isinstance(primitive, str):
        raise ProblemError("object.primitive", f"expected a string, got {primitive!r}")
    if isinstance(scale, bool) or not isinstance(scale, int | float) \
            or not (math.isfinite(scale) and scale > 0.0):
        raise ProblemError("object.scale", f"must be a positive number, got {scale!r}")
    full = Path(path)
    if base is not None and not full.is_absolute():
        full = Path(base) / full
    full = full.resolve()
    mesh = load_mesh(full)
    if scale != 1.0:
        mesh.apply_scale(float(scale))
    return MeshObject(mesh, str(full), primitive, float(scale))


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Read and validate a mesh file (STL, OBJ, PLY, OFF, GLB)."""
    path = Path(path)
    if path.is_dir():
        raise ProblemError("object.path", f"{path}: is a folder, not a mesh file")
    if not path.is_file():
        raise MissingFileError("object.path", f"{path}: mesh file not found")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ProblemError("object.path", f"{path}: unknown mesh type {path.suffix!r} "
                           f"(expected one of {', '.join(MESH_SUFFIXES)})")
    try:
        loaded: Any = trimesh.load(str(path), force="mesh", process=True)
    except Exception as error:  # trimesh raises many types on a malformed file
        raise ProblemError("object.path", f"{path}: {_unreadable(path, error)}") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise ProblemError("object.path", f"{path}: cannot read a triangle mesh")
    validate_mesh(loaded, str(path))
    return loaded


def _unreadable(path: Path, error: Exception) -> str:
    """Why trimesh could not read ``path``, for the user."""
    kind = path.suffix.lstrip(".").upper()
    # A damaged binary STL makes trimesh retry it as ASCII STL, which needs an
    # optional text-encoding detector: its ImportError says nothing about the file.
    if isinstance(error, ImportError):
        return f"not a readable {kind} mesh (truncated or damaged; it cannot be parsed)"
    return f"not a readable {kind} mesh (truncated or damaged: {type(error).__name__}: {error})"


def validate_mesh(mesh: trimesh.Trimesh, source: str) -> None:
    """Refuse a mesh that cannot bound a solid: empty, non-finite, not
    watertight, inconsistently wound, or of non-positive volume."""
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise ProblemError("object.path", f"{source}: mesh is empty (no triangles)")
    if not np.all(np.isfinite(mesh.vertices)):
        raise ProblemError("object.path", f"{source}: mesh has non-finite vertices")
    if not mesh.is_watertight:
        raise ProblemError("object.path", f"{source}: mesh is not watertight (it has open "
                           "edges), so it does not bound a solid")
    if not mesh.is_winding_consistent:
        raise ProblemError("object.path", f"{source}: mesh winding is inconsistent")
    if not mesh.volume > 0.0:
        raise ProblemError("object.path", f"{source}: mesh volume is {mesh.volume:g} "
                           "(normals point inwards, or it is flat)")


# --- Generated shapes ------------------------------------------------------------------------


def cuboid(extents: FloatArray) -> trimesh.Trimesh:
    """An axis-aligned box with side lengths ``extents`` (3,) [m], centred."""
    return trimesh.creation.box(extents=np.asarray(extents, dtype=float))


def ellipsoid(semi_axes: FloatArray, subdivisions: int = 4) -> trimesh.Trimesh:
    """A polyhedron inscribed in the ellipsoid with ``semi_axes`` (3,) [m]
    (a scaled icosphere: its vertices lie on the ellipsoid), centred."""
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    return trimesh.Trimesh(sphere.vertices * np.asarray(semi_axes, dtype=float), sphere.faces)


def cylinder(radius: float, height: float, sections: int = 64) -> trimesh.Trimesh:
    """A cylinder of ``radius`` and ``height`` [m] along local z, centred."""
    return trimesh.creation.cylinder(radius=radius, height=height, sections=sections)


@dataclass(frozen=True)
class MugShape:
    """Dimensions of :func:`mug` [m]: a solid cylindrical body of
    ``body_radius`` and ``body_height`` (axis local z, centred), and a handle:
    a torus of core radius ``handle_radius`` and tube radius ``handle_tube``
    whose axis is local y and whose core centre is at x = ``handle_offset``,
    z = 0, so that the handle sticks out on the +x side and its inner half
    runs inside the body."""

    body_radius: float = 0.05
    body_height: float = 0.16
    handle_radius: float = 0.06
    handle_tube: float = 0.015
    handle_offset: float = 0.07

    def __post_init__(self) -> None:
        inner = self.handle_offset - self.handle_radius - self.handle_tube
        if inner <= -self.body_radius:
            raise ProblemError("mug.handle_offset", "the handle pokes out through the body")
        if self.handle_offset + self.handle_radius - self.handle_tube <= self.body_radius:
            raise ProblemError("mug.handle_offset", "the handle has no hole outside the body")
        if self.handle_radius + self.handle_tube >= 0.5 * self.body_height:
            raise ProblemError("mug.handle_radius", "the handle is taller than the body")


def mug(shape: MugShape | None = None, sections: int = 64) -> trimesh.Trimesh:
    """A mug-like solid: :class:`MugShape`'s body united with its handle
    (manifold3d boolean), watertight with one hole through it (genus 1)."""
    shape = shape or MugShape()
    body = trimesh.creation.cylinder(radius=shape.body_radius, height=shape.body_height,
                                     sections=sections)
    handle = trimesh.creation.torus(major_radius=shape.handle_radius,
                                    minor_radius=shape.handle_tube,
                                    major_sections=sections, minor_sections=max(sections // 2, 8))
    # trimesh's torus has axis z; turn it to axis y, then move it to the side.
    turn = trimesh.transformations.rotation_matrix(np.pi / 2.0, [1.0, 0.0, 0.0])
    handle.apply_transform(turn)
    handle.apply_translation([shape.handle_offset, 0.0, 0.0])
    united = trimesh.boolean.union([body, handle], engine="manifold")
    if not isinstance(united, trimesh.Trimesh):  # pragma: no cover - manifold returns one mesh
        raise RuntimeError("mesh union failed")
    return united
