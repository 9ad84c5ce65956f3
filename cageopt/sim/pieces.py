"""Convex pieces of a mesh object, for a physics engine (MuJoCo collides convex bodies).

A convex mesh (a cuboid, an ellipsoid) is one piece: its convex hull. Any
other mesh is decomposed by CoACD (Wei et al., "Approximate Convex
Decomposition for 3D Meshes with Collision-Aware Concavity and Tree Search",
SIGGRAPH 2022; the ``coacd`` package) with :data:`COACD_SETTINGS`, and each
piece is replaced by its convex hull, so every piece is convex whatever the
decomposition returns.

The pieces cover the mesh (CoACD cuts the solid, then takes hulls of the
parts, so the union contains it) and stick out of it a little where a hull
bridges a concave part: on the mug of ``problems/mug.toml`` about 4 mm (its
handle's tube is 15 mm thick), measured by sampling the pieces' surfaces. So
the simulated object is slightly *larger* than ours; an escape of it is
re-checked against the exact mesh (:mod:`cageopt.sim.shake`).

Decomposing the mug costs seconds (:data:`COACD_SETTINGS`: 6.3–6.6 s on a
shared 2-core machine at a load of 5–7, against 8–15 s at CoACD's defaults), so the pieces of a
mesh are kept in the user's cache folder (:func:`cageopt.nlp.cache.cache_dir`,
same variables), named by the SHA-256 of the mesh's vertices and faces, the
settings and the CoACD version.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib import metadata
from typing import Any

import numpy as np
import trimesh

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import CageoptError, install_hint

#: CoACD's settings: its default concavity threshold (0.05), a shallower and
#: shorter tree search (the default: 20 nodes, 150 iterations, depth 3) and a
#: coarser preprocessing voxel grid (default 50). On the mug: 8 pieces that stick
#: out of it by at most 4.3 mm, in 6.3–6.6 s (defaults: 10 pieces, 4.7 mm, 8–15 s).
COACD_SETTINGS: dict[str, Any] = {"threshold": 0.05, "preprocess_resolution": 30,
                                  "mcts_iterations": 60, "mcts_max_depth": 2, "seed": 0}
#: Bumped when what a cached record holds changes.
FORMAT = 1


@dataclass(frozen=True)
class ConvexPiece:
    """One convex piece in the mesh's object frame.

    Attributes:
        vertices: (n, 3) [m]; faces: (t, 3) vertex indices, outward winding.
    """

    vertices: FloatArray
    faces: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", frozen_array("vertices", self.vertices, (None, 3)))
        faces = np.array(self.faces, dtype=np.int64)
        if faces.ndim != 2 or faces.shape[1] != 3 or faces.size == 0 or (
                faces.min() < 0 or faces.max() >= len(self.vertices)):
            raise CageoptError("a convex piece needs (t, 3) faces indexing its vertices")
        faces.setflags(write=False)
        object.__setattr__(self, "faces", faces)


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """SHA-256 of a mesh's vertices (float64) and faces (int64)."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()


def _hull(vertices: Any, faces: Any) -> ConvexPiece:
    hull = trimesh.Trimesh(np.asarray(vertices, dtype=float), np.asarray(faces)).convex_hull
    return ConvexPiece(np.asarray(hull.vertices), np.asarray(hull.faces))


def _decompose(mesh: trimesh.Trimesh) -> list[ConvexPiece]:
    try:
        import coacd
    except ImportError:
        raise CageoptError("simulating a non-convex mesh needs coacd: "
                           f"{install_hint('sim')}") from None
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, dtype=float),
                                       np.asarray(mesh.faces, dtype=np.int32)),
                            **COACD_SETTINGS)
    return [_hull(v, f) for v, f in parts]


def convex_pieces(mesh: trimesh.Trimesh, cache: bool = True) -> tuple[ConvexPiece, ...]:
    """The convex pieces of a closed mesh (object frame) for the engine.

    A convex mesh is its own hull (no decomposition); otherwise CoACD's pieces,
    read from the cache folder when an earlier run stored them (``cache=False``
    neither reads nor writes it).
    """
    if mesh.is_convex:
        return (_hull(mesh.vertices, mesh.faces),)
    from cageopt.nlp.cache import cache_dir, read_record, write_record

    folder = cache_dir() if cache else None
    try:
        version = metadata.version("coacd")
    except metadata.PackageNotFoundError:
        version = ""  # _decompose says how to install it
    digest = mesh_digest(mesh)
    key = {"format": FORMAT, "kind": "convex-pieces", "mesh": digest,
           "coacd": version, "settings": COACD_SETTINGS}
    if folder is not None:
        path = folder / f"pieces-{digest[:20]}.json"
        record = read_record(path, key)
        if record is not None:
            try:
                return tuple(ConvexPiece(np.asarray(p["vertices"], dtype=float),
                                         np.asarray(p["faces"], dtype=np.int64))
                             for p in record["pieces"])
            except (KeyError, TypeError, ValueError, CageoptError):
                pass  # a damaged record: decompose again and overwrite it
    pieces = _decompose(mesh)
    if folder is not None:
        write_record(path, key, {"pieces": [{"vertices": p.vertices.tolist(),
                                             "faces": p.faces.tolist()} for p in pieces]})
    return tuple(pieces)
