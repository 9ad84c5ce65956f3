"""Sound lower bounds on the distance between a mesh solid and the hand, for many poses.

A mesh object is a closed triangle surface ∂S bounding a solid S (mesh frame
[m]); a pose puts its ``reference`` point at a position and turns it by a
quaternion: ``x ↦ position + R (x − reference)``.

**What fcl computes.** The mesh and the hand are both fcl BVH models (OBBRSS)
of triangles: the hand's link cores as degenerate triangles (a, b, b) — their
segments — and its palm polygon as a fan of triangles (N = 2: its segment).
Between two BVH models fcl's distance is the smallest closed-form
triangle–triangle distance (PQP's TriDist: edge–edge segment distances and
vertex–face projections; a degenerate triangle only loses its own face test,
which a segment does not need), the tree pruning only nodes whose RSS distance
is at least the best found so far: python-fcl passes its solver type where fcl
takes ``rel_err``, so ``rel_err = abs_err = 0`` with the default solver
(GST_LIBCCD = 0). No iterative GJK is involved (GJK is what reports
+1e-18 … +1e-9 m for overlapping capsules, :mod:`.bodies`): the distance is
exact up to rounding (measured: never above a brute-force distance by more
than 3e-17 m); on contact fcl returns 0 or, for intersecting triangles, an
implementation-defined negative value (mostly −1), read here as 0.
:data:`MESH_DISTANCE_TOL` (1e-9 m) is subtracted from every distance.

**From the surface to the solid.** The hand's skeleton H (palm polygon and link
segments) is connected: every finger starts at a palm vertex. When H is at a
distance g > 0 from ∂S, it lies wholly inside or wholly outside S, and one point
of H decides which: the vertex of H that lies farthest outside the mesh's
bounding box (in the mesh frame) is outside S when it is outside the box (S lies
in the convex hull of its vertices, hence in the box), else its winding number
decides (:func:`solid_side`, which knows when rounding could flip it). Outside, the
distance from S to a capsule of radius r is the distance from ∂S to its core
less r, and to the palm body (the polygon thickened by
:data:`~cageopt.collision.bodies.THIN` below it) at least the polygon's less
THIN. Inside or undecided, the bound is −r_f (contact).

**Palm shortcut.** The palm body lies in z ≤ 0, so a solid whose lowest vertex
is at z_min > 0 is at least z_min from it; fcl is asked about the palm only
when that is below the links' bound.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import cast

import fcl
import numpy as np
import numpy.typing as npt

from cageopt._validate import FloatArray
from cageopt.collision.bodies import THIN, bvh_model
from cageopt.enclosure import winding_numbers
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.so3_cells import quaternion_matrices
from cageopt.hand import Hand

BoolArray = npt.NDArray[np.bool_]

#: Subtracted from every distance fcl reports between two triangle models [m]
#: (rounding; measured errors are below 3e-17 m).
MESH_DISTANCE_TOL = 1e-9
#: The unit roundoff of float64.
_U = 2.0 ** -53
#: Bound on the rounding of one triangle's Van Oosterom–Strackee numerator and
#: denominator, in units of u · |a||b||c| (see :func:`winding_rounding`).
_TRIANGLE_ROUNDING = 80.0
_REQUEST = fcl.DistanceRequest()


@dataclass(frozen=True)
class SolidSide:
    """Which side of a closed surface points are on, where rounding cannot flip it.

    Attributes:
        inside: (P,) proven inside the solid (winding number ≥ 1).
        outside: (P,) proven outside (winding number 0); both False: undecided.
    """

    inside: BoolArray
    outside: BoolArray


def winding_rounding(triangles: int, clearance: FloatArray, far: FloatArray) -> FloatArray:
    """(P,) a bound on the rounding error of the computed winding number of points
    at least ``clearance`` [m] from a closed surface of ``triangles`` triangles
    whose vertices are all within ``far`` [m] of the point.

    The winding number is Σ θ_t / 2π with θ_t = atan2(num, den), num = a·(b × c),
    den = |a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b| (Van Oosterom & Strackee;
    a, b, c the corners less the point). Computing a, b, c, the norms and the
    sums of products errs by at most 80 u |a||b||c| in (num, den) together (u =
    2⁻⁵³; a generous count of the operations). The identity num² + den² =
    2 (|a||b||c|)² (1 + cos ab)(1 + cos bc)(1 + cos ca) and, for an edge at
    distance ≥ d from the point, 1 + cos ≥ (d / R)² (an obtuse angle at the point
    has its foot on the edge, and sin of it ≥ √2 d / R) give
    |(num, den)| ≥ √2 |a||b||c| (d / R)³, so θ_t errs by at most
    √2 · 80 u (R/d)³ + 2u. The sum of T terms of size ≤ π adds T² u π at most.
    Below 1/2 the computed number rounds to the true integer.
    """
    ratio = np.minimum(np.asarray(far, dtype=float)
                       / np.maximum(np.asarray(clearance, dtype=float), 1e-300), 1e100)
    per_triangle = math.sqrt(2.0) * _TRIANGLE_ROUNDING * _U * ratio ** 3 + 2.0 * _U
    return (triangles * per_triangle + triangles ** 2 * _U * math.pi) / (2.0 * math.pi) + _U


def solid_side(points: FloatArray, triangles: FloatArray, clearance: FloatArray,
               far: FloatArray | None = None) -> SolidSide:
    """Inside or outside the solid of the closed (T, 3, 3) ``triangles`` [m], for
    (P, 3) ``points`` [m] at least ``clearance`` (P,) [m] from the surface: decided
    by the winding number where :func:`winding_rounding` is below 1/4 (and the
    surface distance is positive), else left undecided. ``far`` (P,) [m]: bounds
    on the distance from each point to every vertex (default: through the
    vertices' box centre c, |p − c| + max |v − c|)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    if far is None:
        corners = np.asarray(triangles, dtype=float).reshape(-1, 3)
        centre = 0.5 * (corners.min(axis=0) + corners.max(axis=0))
        far = (np.linalg.norm(points - centre, axis=1)
               + float(np.linalg.norm(corners - centre, axis=1).max()))
    clearance = np.asarray(clearance, dtype=float)
    sure = (clearance > 0.0) & (winding_rounding(len(triangles), clearance, far) < 0.25)
    number = np.full(len(points), np.nan)
    if sure.any():
        number[sure] = winding_numbers(points[sure], triangles)
    return SolidSide(inside=sure & (number > 0.5), outside=sure & (number < 0.5))


@dataclass(frozen=True)
class _Layer:
    """Hand bodies of one thickness as one fcl model: ``thickness`` [m] is added
    around the triangles (a capsule's radius; the palm's THIN)."""

    model: fcl.CollisionObject
    thickness: float
    palm: bool


def _triangles_object(vertices: FloatArray, faces: npt.ArrayLike) -> fcl.CollisionObject:
    """An fcl object of the triangles ``faces`` (t, 3) (indices into ``vertices``)."""
    # bvh_model's second argument is annotated as floats; it takes any integer array.
    return fcl.CollisionObject(bvh_model(vertices, cast(FloatArray, np.asarray(faces))))


def _segments_model(starts: FloatArray, ends: FloatArray) -> fcl.CollisionObject:
    """Segments (K, 3) → (K, 3) [m] as a BVH of degenerate triangles (a, b, b)."""
    count = len(starts)
    vertices = np.concatenate([starts, ends])
    faces = np.stack([np.arange(count), np.arange(count) + count, np.arange(count) + count], 1)
    return _triangles_object(vertices, faces)


def _polygon_model(vertices: FloatArray) -> fcl.CollisionObject:
    """A convex polygon (n ≥ 3, (n, 3) [m] in order) as a BVH fan of triangles."""
    n = len(vertices)
    faces = np.stack([np.zeros(n - 2, dtype=int), np.arange(1, n - 1), np.arange(2, n)], 1)
    return _triangles_object(vertices, faces)


class MeshClearance:
    """Lower bounds on the distance between a mesh solid and the hand at θ̄.

    Args:
        hand: the hand (its bodies: :func:`cageopt.collision.hand_bodies`).
        theta: (L,) joint angles [rad].
        vertices: (V, 3) mesh vertices in the mesh frame [m]; ``faces`` (T, 3)
            indices of a closed, consistently wound surface.
        reference: (3,) the mesh point that a pose's position places [m].

    Attributes:
        reach: ρ, the largest distance from ``reference`` to a vertex [m].
    """

    def __init__(self, hand: Hand, theta: FloatArray, vertices: FloatArray,
                 faces: npt.ArrayLike, reference: FloatArray) -> None:
        theta = hand.check_theta(theta)
        self._setup(HandShape.of(hand, theta), vertices, faces, reference)

    @classmethod
    def of_shape(cls, shape: HandShape, vertices: FloatArray, faces: npt.ArrayLike,
                 reference: FloatArray) -> MeshClearance:
        """The same bounds for the hand given as plain geometry (the prover's
        :class:`~cageopt.geometry.hand_shape.HandShape`: the same link segments,
        finger radius and palm as :func:`cageopt.collision.hand_bodies`)."""
        out = cls.__new__(cls)
        out._setup(shape, vertices, faces, reference)
        return out

    def for_hand(self, shape: HandShape) -> MeshClearance:
        """The same mesh (its BVH built once) against the hand at another
        configuration: the planners move the hand around a fixed mesh."""
        out = copy.copy(self)
        out._set_hand(shape)
        return out

    def _setup(self, shape: HandShape, vertices: FloatArray, faces: npt.ArrayLike,
               reference: FloatArray) -> None:
        self._vertices = np.asarray(vertices, dtype=float)
        self._faces = np.asarray(faces, dtype=np.int32)
        self._triangles = self._vertices[self._faces]
        self.reference = np.array(reference, dtype=float)
        self.reference.setflags(write=False)
        self.reach = float(np.linalg.norm(self._vertices - self.reference, axis=1).max())
        self._low, self._high = self._vertices.min(axis=0), self._vertices.max(axis=0)
        self._box_centre = 0.5 * (self._low + self._high)
        self._box_radius = float(np.linalg.norm(self._vertices - self._box_centre, axis=1).max())
        self._mesh = _triangles_object(self._vertices, self._faces)
        self._set_hand(shape)

    def _set_hand(self, shape: HandShape) -> None:
        self.finger_radius = float(shape.finger_radius)
        palm_vertices = np.asarray(shape.palm, dtype=float)
        # Links first: the palm's shortcut compares with their bound. The palm is a
        # segment of radius THIN for N = 2, else the polygon (thickened by THIN).
        self._layers = (
            _Layer(_segments_model(np.asarray(shape.starts), np.asarray(shape.ends)),
                   self.finger_radius, palm=False),
            _Layer(_polygon_model(palm_vertices), THIN, palm=True) if len(palm_vertices) > 2
            else _Layer(_segments_model(palm_vertices[:1], palm_vertices[1:]), THIN, palm=True))
        # Every vertex of the skeleton, for the inside/outside decision.
        self._skeleton = shape.vertices

    def lower(self, positions: FloatArray, quaternions: FloatArray) -> FloatArray:
        """(M,) lower bounds [m] on the distance between the hand's bodies and the
        solid placed with ``reference`` at each of (M, 3) ``positions`` [m], turned
        by (M, 4) ``quaternions`` [w, x, y, z]; ≤ 0: they may touch."""
        return self.lower_at(positions, quaternion_matrices(quaternions))

    def lower_at(self, positions: FloatArray, rotations: FloatArray) -> FloatArray:
        """:meth:`lower` for (M, 3, 3) rotation matrices in place of quaternions."""
        positions = np.atleast_2d(np.asarray(positions, dtype=float))
        rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
        shifts = positions - np.einsum("mij,j->mi", rotations, self.reference)
        # Lowest point of the solid per pose (its vertices' lowest z).
        lowest = (np.einsum("mj,vj->mv", rotations[:, 2, :], self._vertices).min(axis=1)
                  + shifts[:, 2])
        out = np.empty(len(positions))
        gaps = np.empty(len(positions))
        for m in range(len(positions)):
            self._mesh.setTransform(fcl.Transform(rotations[m], shifts[m]))
            best, gap = np.inf, np.inf
            for layer in self._layers:
                floor = lowest[m] - MESH_DISTANCE_TOL
                if layer.palm and floor >= best:
                    # The palm is no nearer than the links (a floor ≤ 0 is still a
                    # lower bound on its gap, and then the links already touch).
                    gap = min(gap, floor)
                    continue
                distance = max(float(fcl.distance(self._mesh, layer.model, _REQUEST,
                                                  fcl.DistanceResult())), 0.0)
                distance -= MESH_DISTANCE_TOL
                gap = min(gap, distance)
                best = min(best, distance - layer.thickness)
            out[m], gaps[m] = best, gap
        # A skeleton that meets the surface already has out ≤ −thickness; one that
        # misses it may still be inside the solid.
        inside = (gaps > 0.0) & ~self._skeleton_outside(positions, rotations, gaps)
        out[inside] = -self.finger_radius
        return out

    def _skeleton_outside(self, positions: FloatArray, rotations: FloatArray,
                          gaps: FloatArray) -> BoolArray:
        """(M,) whether the skeleton, at ``gaps`` (M,) [m] from the surface, is
        proven outside the solid (module docstring)."""
        # The skeleton's vertices in the mesh frame: Rᵀ (x − p) + reference.
        local = (np.einsum("mji,mhj->mhi", rotations,
                           self._skeleton[None, :, :] - positions[:, None, :]) + self.reference)
        excess = np.maximum(self._low - local, local - self._high).max(axis=2)  # (M, H)
        probe = np.argmax(excess, axis=1)
        rows = np.arange(len(positions))
        outside = excess[rows, probe] > MESH_DISTANCE_TOL
        unsure = np.flatnonzero(~outside & (gaps > 0.0))
        if len(unsure):
            points = local[unsure, probe[unsure]]
            far = np.linalg.norm(points - self._box_centre, axis=1) + self._box_radius
            outside[unsure] = solid_side(points, self._triangles, gaps[unsure], far).outside
        return outside


__all__ = ["MESH_DISTANCE_TOL", "MeshClearance", "SolidSide", "solid_side", "winding_rounding"]
