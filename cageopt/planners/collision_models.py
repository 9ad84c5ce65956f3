"""The paper's collision geometry (Sec. VI): polyhedral objects for PQP.

* sphere — "a polyhedron with 64 surfaces": a UV sphere of 8 meridians × 8
  bands (triangle fans at the poles, quads between), one convex piece;
* disk — "a regular dodecagon": a 12-gon prism of negligible thickness, one
  convex piece;
* torus — "a polyhedron with 144 surfaces": 12 × 12 quads (12 stations along
  the core × 12 around the tube); as 12 convex pieces, each the hull of two
  neighbouring tube cross-sections, so that their union is the *solid*
  polyhedron (a BVH mesh is only a surface, blind to a finger inside the
  tube). Measured on this machine: one fcl query of a finger cylinder
  against one convex piece ≈ 2 µs against ≈ 7.6 µs for the 288-triangle BVH,
  and with the collider's bounding spheres ≈ 0.2 piece queries per
  configuration against ≈ 2.3 for the BVH — the convex pieces are the faster
  choice (as python-fcl's and trimesh's notes on ``Convex`` vs ``BVHModel``
  also suggest).

Vertices lie on the exact surface, as in a tessellated mesh: the polyhedra are
*inscribed*, so they are optimistic by at most their sagitta (sphere: its
faces come within 0.909 r of the centre; dodecagon 0.034 r; torus tube
0.034 r_tube plus the core's 0.034 R_core). Only the planning uses them; a
cage is always accepted by :func:`cageopt.certify` on the exact bodies, and
``PlanStats.path_certified`` says whether the path is free for them too.
Finger bodies in this model are cylinders (``link_shape="cylinder"``), radius
``finger_radius`` (0.01 m in the paper).
"""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial import ConvexHull

from cageopt._validate import FloatArray
from cageopt.collision import THIN, ObjectPiece, convex_piece
from cageopt.objects import CageObject, Disk, Pose, Sphere, Torus

#: Faces of the paper's polyhedra.
SPHERE_MERIDIANS, SPHERE_BANDS = 8, 8
DISK_SIDES = 12
TORUS_STATIONS, TORUS_SIDES = 12, 12


def sphere_polyhedron(radius: float) -> tuple[FloatArray, list[list[int]]]:
    """UV sphere with 8 × 8 = 64 faces: ((58, 3) vertices [m], faces)."""
    m, b = SPHERE_MERIDIANS, SPHERE_BANDS
    polar = np.pi * np.arange(1, b) / b
    azimuth = 2 * np.pi * np.arange(m) / m
    rings = np.stack([np.outer(np.sin(polar), np.cos(azimuth)),
                      np.outer(np.sin(polar), np.sin(azimuth)),
                      np.outer(np.cos(polar), np.ones(m))], axis=-1).reshape(-1, 3)
    vertices = radius * np.concatenate([[[0.0, 0.0, 1.0]], rings, [[0.0, 0.0, -1.0]]])
    top, bottom = 0, len(vertices) - 1

    def ring(k: int, i: int) -> int:
        return 1 + k * m + i % m

    faces = [[top, ring(0, i), ring(0, i + 1)] for i in range(m)]
    for k in range(b - 2):
        faces += [[ring(k, i), ring(k + 1, i), ring(k + 1, i + 1), ring(k, i + 1)]
                  for i in range(m)]
    faces += [[bottom, ring(b - 2, i + 1), ring(b - 2, i)] for i in range(m)]
    return vertices, faces


def disk_polyhedron(radius: float) -> tuple[FloatArray, list[list[int]]]:
    """Regular dodecagon prism of thickness THIN: ((24, 3) vertices [m], 14 faces)."""
    n = DISK_SIDES
    angles = 2 * np.pi * np.arange(n) / n
    rim = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(n)], axis=1)
    offset = np.array([0.0, 0.0, 0.5 * THIN])
    vertices = np.concatenate([rim + offset, rim - offset])
    faces = [list(range(n)), list(range(2 * n - 1, n - 1, -1))]
    faces += [[i, i + n, (i + 1) % n + n, (i + 1) % n] for i in range(n)]
    return vertices, faces


def torus_pieces(torus: Torus) -> list[FloatArray]:
    """The 144-face torus as 12 convex pieces: (24, 3) vertices each [m] (two
    tube cross-sections of 12 vertices, at neighbouring core stations)."""
    stations = 2 * np.pi * np.arange(TORUS_STATIONS + 1) / TORUS_STATIONS
    around = 2 * np.pi * np.arange(TORUS_SIDES) / TORUS_SIDES
    tube = 0.5 * torus.tube_diameter
    radial = torus.core_radius + tube * np.cos(around)
    height = tube * np.sin(around)

    def section(angle: float) -> FloatArray:
        return np.stack([radial * np.cos(angle), radial * np.sin(angle), height], axis=1)

    return [np.concatenate([section(a), section(b)])
            for a, b in itertools.pairwise(stations)]


def _hull_faces(vertices: FloatArray) -> list[list[int]]:
    """Outward-oriented triangles of the convex hull of (n, 3) vertices."""
    hull = ConvexHull(vertices)
    centre = vertices.mean(axis=0)
    faces = []
    for simplex in hull.simplices:
        a, b, c = vertices[simplex]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            simplex = simplex[::-1]
        faces.append([int(k) for k in simplex])
    return faces


def paper_object_pieces(obj: CageObject, pose: Pose) -> list[ObjectPiece]:
    """The paper's polyhedral model of ``obj`` at ``pose`` as convex fcl pieces."""
    if isinstance(obj, Sphere):
        vertices, faces = sphere_polyhedron(obj.radius)
        return [convex_piece(pose.apply(vertices), faces)]
    if isinstance(obj, Disk):
        vertices, faces = disk_polyhedron(obj.radius)
        return [convex_piece(pose.apply(vertices), faces)]
    if isinstance(obj, Torus):
        return [convex_piece(pose.apply(v), _hull_faces(v)) for v in torus_pieces(obj)]
    raise TypeError(f"the paper gives no polyhedral model for {type(obj).__name__}")
