"""A mesh object as the cell engine sees it: SO(3) cells, sound bounds, and a
reference point inside the solid.

:func:`prover_mesh` moves a mesh object's frame so that its origin is the
centre of one of its inner balls (:mod:`cageopt.mesh.inner_spheres`; the
one whose farthest vertex is nearest, so that the reach ρ is small) and keeps
the balls with it: a :class:`CellMesh`. :class:`MeshBounds` implements the
engine's object bounds (:class:`cageopt.proofs.bounds.ObjectBounds`) for it
and is registered with :func:`cageopt.proofs.bounds.register`, so that the
engine (which imports neither fcl nor trimesh) bounds it.

**Blocked** (every pose of a cell collides): one of the inner balls meets a
hand body at every pose of the cell
(:func:`cageopt.geometry.sphere_set_bounds.spheres_blocked`). The engine's
Δ = t + ρ α (t half the cube's diagonal, α the orientation cell's radius)
bounds every point's motion; a ball centre at distance d ≤ ρ from the origin
moves by at most t + d α = Δ − (ρ − d) α (a turn by at most α moves it by
2 d sin(α/2) ≤ d α), which is what its test uses when the engine passes α.

**Lower clearance.** In the cells, a cheap bound: every solid point lies
within ρ of the origin and the point clearance g (distance to a body's core
less its thickness) is 1-Lipschitz, so the solid's clearance is at least
g(origin) − ρ − THIN (THIN: the palm body's thickness in
:class:`cageopt.collision.MeshClearance`). Far from the hand this makes a
cell free; elsewhere it stays mixed, which the flood treats like free, so the
bound costs no soundness. On paths (the straight slides, the screen, the
dense re-check) and at the start: :class:`cageopt.collision.MeshClearance`,
exact mesh–hand distances less 10⁻⁹ m.

**The palm wall.** The engine bars a cube face inside the palm polygon when
the object contains its centre. The origin here is an inner ball's centre,
proven inside the solid (its winding number is proven 1), and
:attr:`MeshBounds.contains_centre` re-checks that it lies inside one of the
balls; a rigid motion keeps it inside the moved solid, which cannot cross
the palm without meeting it.

**The exit region.** The solid lies in the convex hull of its vertices, so
its half extent along each axis at a rotation R is at most the largest
|(R v)_k| over the hull's vertices v: a sound outer bound.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import THIN, MeshClearance
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import OrientationCells
from cageopt.geometry.rotations import matrix_quaternions
from cageopt.geometry.so3_cells import orientations_for
from cageopt.geometry.sphere_set_bounds import spheres_blocked
from cageopt.mesh.inner_spheres import InnerSpheres, inner_spheres
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import CageObject, Pose
from cageopt.proofs import bounds as engine_bounds

#: Poses per call of the exact mesh clearance inside ``classify`` (memory).
_CHUNK = 4096


@dataclass(frozen=True, eq=False)
class CellMesh(MeshObject):
    """A mesh object whose origin is the centre of one of its inner balls.

    Attributes:
        spheres: the inner balls, in this frame (``reference`` at the origin).
        offset: (3,) where this frame's origin lies in the original mesh frame [m].
    """

    spheres: InnerSpheres | None = None
    offset: FloatArray = field(default_factory=lambda: np.zeros(3))

    def to_user(self, pose: Pose) -> Pose:
        """The original mesh frame's pose when this one is at ``pose``."""
        return Pose(np.asarray(pose.position) - pose.rotation @ self.offset, pose.quaternion)

    def from_user(self, pose: Pose) -> Pose:
        """This frame's pose when the original mesh frame is at ``pose``."""
        return Pose(pose.apply(np.asarray(self.offset)[None])[0], pose.quaternion)


def prover_mesh(obj: MeshObject, engaged: Callable[[FloatArray, FloatArray], FloatArray]
                | None = None) -> CellMesh:
    """``obj`` in a frame whose origin is an inner ball's centre (module docstring):
    the ball with the least ``engaged(centres (K, 3), radii (K,))`` score, e.g.
    its clearance to the hand at the start less its radius (the ball that holds
    the object: its centre's motion is then the cube's alone); without a score,
    the ball whose farthest vertex is nearest."""
    if isinstance(obj, CellMesh):
        return obj
    balls = inner_spheres(obj.mesh)
    vertices = np.asarray(obj.mesh.vertices)
    reaches = np.array([np.linalg.norm(vertices - c, axis=1).max() for c in balls.centres])
    best = int(np.argmin(reaches if engaged is None else engaged(balls.centres, balls.radii)))
    offset = np.array(balls.centres[best], dtype=float)
    moved = obj.mesh.copy()
    moved.apply_translation(-offset)
    spheres = InnerSpheres(balls.centres - offset, balls.radii, np.zeros(3),
                           float(reaches[best]), balls.spacing)
    return CellMesh(moved, obj.path, obj.primitive, spheres=spheres, offset=offset)


class MeshBounds:
    """The engine's object bounds of a :class:`CellMesh` against a hand (module
    docstring)."""

    kind = "mesh"
    oriented = True
    full_rotation = True

    def __init__(self, shape: HandShape, obj: CellMesh) -> None:
        assert obj.spheres is not None
        self.shape, self.spheres = shape, obj.spheres
        mesh = obj.mesh
        vertices = np.asarray(mesh.vertices, dtype=float)
        self.reach = float(np.linalg.norm(vertices, axis=1).max())
        self.clearance = MeshClearance.of_shape(shape, vertices, np.asarray(mesh.faces),
                                                np.zeros(3))
        self.hull = np.asarray(mesh.convex_hull.vertices, dtype=float)
        # The origin lies in an inner ball, hence in the solid.
        self.contains_centre = bool(np.any(np.linalg.norm(self.spheres.centres, axis=1)
                                           < self.spheres.radii))
        self.ball_distance = np.linalg.norm(self.spheres.centres, axis=1)
        # The first level's Δ: a finger's radius (as a disk's).
        self.wall = float(shape.finger_radius)
        self.box_lo, self.box_hi = shape.box()

    def point_clearance(self, points: FloatArray) -> FloatArray:
        """(P,) the signed clearance [m] of points to the hand (exact distances)."""
        return self.shape.sphere_clearance(points, 0.0)

    def classify(self, positions: FloatArray, rotations: FloatArray, delta: FloatArray,
                 tolerance: float | None = None, turn: FloatArray | None = None
                 ) -> tuple[FloatArray, np.ndarray]:
        delta = np.asarray(delta, dtype=float)
        lower = self.point_clearance(positions) - self.reach - THIN
        near = np.flatnonzero(lower <= delta)
        blocked = np.zeros(len(positions), dtype=bool)
        s = self.spheres
        # Each ball centre's own motion: the translation part of Δ, plus its own
        # distance from the origin times the turn (module docstring).
        motion = np.broadcast_to(delta[:, None], (len(delta), s.count))
        if turn is not None:
            motion = delta[:, None] - np.outer(turn, self.reach - self.ball_distance)
        # A ball of radius s blocks only when g < s − motion somewhere, and g ≥ −r_f.
        useful = s.radii > motion.min(axis=0) - float(self.shape.finger_radius)
        if near.size and useful.any():
            blocked[near] = spheres_blocked(self.point_clearance, positions[near],
                                            matrix_quaternions(rotations[near]),
                                            motion[np.ix_(near, np.flatnonzero(useful))],
                                            s.centres[useful], s.radii[useful], s.reference)
        return lower, blocked

    def lower(self, positions: FloatArray, rotations: FloatArray,
              tolerance: float) -> FloatArray:
        out = np.empty(len(positions))
        for begin in range(0, len(positions), _CHUNK):
            part = slice(begin, begin + _CHUNK)
            out[part] = self.clearance.lower_at(positions[part], rotations[part])
        return out

    def path_clearance(self, pose: Pose, tolerance: float) -> float:
        """The exact mesh clearance bound [m] at ``pose`` (the re-check's)."""
        return float(self.clearance.lower_at(np.asarray(pose.position)[None],
                                             pose.rotation[None])[0])

    def half_extent(self, rotations: FloatArray) -> FloatArray:
        turned = np.einsum("mij,vj->mvi", np.asarray(rotations, dtype=float), self.hull)
        return np.abs(turned).max(axis=1)

    def orientations(self, angle: float) -> OrientationCells:
        return orientations_for(angle)


def _bounds(shape: HandShape, obj: CageObject) -> engine_bounds.ObjectBounds:
    assert isinstance(obj, CellMesh)
    return MeshBounds(shape, obj)


engine_bounds.register(CellMesh, _bounds)


__all__ = ["CellMesh", "MeshBounds", "prover_mesh"]
