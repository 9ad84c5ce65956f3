"""Object bounds: what the cell engine knows of the object against the hand,
vectorised over many object poses at once.

:class:`ObjectBounds` is a protocol; sphere, disk and torus implement it
(:func:`bounds_for`). A pose is a position (M, 3) [m] and a rotation
(M, 3, 3) (a disk's or a torus' axis n is its third column; ignored for the
sphere). For each pose, ``classify`` returns

* ``lower`` (M,) — a *lower* bound on the clearance [m] (smallest distance
  between the object and any hand body; capsules count their radius);
* ``blocked`` (M,) — True only when the object intersects a hand body at
  *every* pose whose points are within ``delta`` [m] of the centre pose's.

Both are proven, never estimated; each comparison carries
:data:`~cageopt.geometry.tolerances.SAFETY` = 1e-9 m. The arguments:

* **Sphere** — exact clearance
  (:meth:`~cageopt.geometry.hand_shape.HandShape.sphere_clearance`); blocked when
  ``clearance < −delta``: the centre is that deep inside a grown body.
* **Disk vs segment** — ``g(t) = dist(a + t (b − a), disk)`` is convex and
  |b − a|-Lipschitz; golden-section search brackets its minimiser to width w
  and ``g(t_mid) − |b − a| w`` is a lower bound; the smallest value evaluated
  is an upper bound (it is a distance actually attained).
* **Disk vs palm polygon** — the closest pair has a palm-edge point (edges are
  segments) or a rim point over the polygon's interior, whose distance is at
  least the disk's distance to the palm plane; a separating direction (the
  horizontal one from the polygon towards the disk's centre, support function
  ``max_disk u·x = u·c + r |u − (u·n) n|``) gives a second lower bound.
* **Torus** (core circle of radius R, tube t) — ``dist(y(τ), circle)`` along a
  segment is |b − a|-Lipschitz in τ and ``dist(circle(φ), palm)`` is
  R-Lipschitz in φ: K samples bound the minimum from below by the smallest
  sample minus Lipschitz constant × half the spacing, and from above by the
  smallest sample.
* **Zero thickness (crossing).** A distance ≥ 0 can never block a flat disk
  against a flat palm, nor a disk against a finger thinner than ``delta``. A
  degree argument does: let a segment S (a finger core, the palm segment, or
  the disk's steepest diameter) cross a planar convex region Q (the disk, or
  the palm polygon) transversally at q. The map ``Φ(s, y) = x(s) − y`` on
  S × Q is affine with a single regular zero, so its degree is ±1. Moving the
  object by at most δ changes Φ by at most δ; if |Φ| > δ on the boundary of
  S × Q, the moved map still has a zero (homotopy invariance): they still
  intersect. On the boundary: an endpoint of S is at least its height |h|
  above Q's plane; a point of S at parameter τ from q has height |τ| sin β
  and in-plane distance ≥ m − |τ| cos β to ∂Q, m the in-plane distance from q
  to ∂Q, so its distance to ∂Q is ≥ √((τ sin β)² + (m − τ cos β)²) ≥ m sin β.
  Hence: ``min(|h_a|, |h_b|, m sin β) > delta`` ⇒ blocked.
* **Depth (disk, thick fingers and the palm).** The crossing test above
  ignores the finger's radius, and a distance test cannot see a disk that is
  pierced. For the pose at a cell's centre, :mod:`.disk_depth` bounds
  the penetration depth ``min_u (h_disk(u) + h_body(−u))`` (h a support
  function) from below: ``r_f + min(ρ_D, ρ_s) |ŝ · n|`` for a link segment
  piercing the disk, ``min(ρ_D, ρ_P) |n × e_z|`` at a chord point where the
  disk cuts the palm polygon (the arguments are in :mod:`.centre_flood`).
  Moving every object point by at most δ changes a support function by at
  most δ, so a depth above δ leaves every pose of the cell with positive
  depth: blocked. The palm is passed as the polygon {x : u_i · x ≤ a} with
  a the *smallest* edge offset, a sub-polygon of the palm (its in-palm
  radii are no larger, so the bound stays a lower bound). Measured on the
  paper's disk θ̄: at 5.8 mm × 2.5° cells this blocks 27 % of the cells the
  tests above leave mixed, and the 2.9 mm level's component closes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cached_property
from typing import Protocol

import numpy as np

from cageopt import kernels
from cageopt._validate import FloatArray
from cageopt.errors import UnsupportedProblemError
from cageopt.geometry.distances import (
    circle_polygon_bounds,
    golden_steps,
    rows,
    segment_circle_bounds,
    segment_disk_bounds,
)
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import (
    OrientationCells,
    axis_cells,
    level_for,
    single_orientation,
)
from cageopt.geometry.tolerances import DEGENERATE, FINEST, PARALLEL, SAFETY
from cageopt.objects import CageObject, Disk, Pose, Sphere, Torus
from cageopt.proofs.disk_depth import DiskBodies, disk_depth


class ObjectBounds(Protocol):
    """What the cell engine needs of an object against one hand configuration."""

    #: The hand.
    shape: HandShape
    #: ``"sphere"``, ``"disk"``, ``"torus"``, … (names the object in reports).
    kind: str
    #: ρ [m]: the largest distance of an object point from its centre.
    reach: float
    #: False when the object has no orientation (a sphere: one orientation cell).
    oriented: bool
    #: Whether the object contains its centre (then the palm wall holds).
    contains_centre: bool
    #: The thinnest wall the object meets [m] (the first level's Δ).
    wall: float
    #: (3,) corners of a box containing every hand body [m].
    box_lo: FloatArray
    box_hi: FloatArray
    #: Whether an orientation is a whole rotation (cells of SO(3): escape paths
    #: turn, and measure, whole rotations), not an axis line.
    full_rotation: bool

    @property
    def path_clearance(self) -> Callable[[Pose, float], float] | None:
        """The dense re-check's clearance bound (pose, tolerance [m]) → [m] for an
        object :func:`.paths.clearance_bound` does not know; None: that one."""

    def classify(self, positions: FloatArray, rotations: FloatArray, delta: FloatArray,
                 tolerance: float | None = None, turn: FloatArray | None = None
                 ) -> tuple[FloatArray, np.ndarray]:
        """(lower (M,) [m], blocked (M,) bool) for poses (M, 3) and (M, 3, 3) whose
        points all move by at most ``delta`` (M,) [m] within their cells; ``lower``
        within ``tolerance`` [m] (default Δ / 10) of the truth where below Δ.
        ``turn`` (M,) [rad]: the cells' orientation radii, when known (then a
        point at distance d from the centre moves by at most
        ``delta − (ρ − d) · turn``; bounds may ignore it)."""

    def lower(self, positions: FloatArray, rotations: FloatArray,
              tolerance: float) -> FloatArray:
        """(M,) clearance lower bounds [m], at most about ``tolerance`` below the truth."""

    def half_extent(self, rotations: FloatArray) -> FloatArray:
        """(M, 3) the object's half extent along x, y, z [m] at (M, 3, 3) rotations."""

    def orientations(self, angle: float) -> OrientationCells:
        """The coarsest orientation cells whose angular radii are all at most
        ``angle`` [rad]."""


class _HandBodies:
    """The hand's bodies as the bounds use them: link segments with their
    radius, the palm segment of a two-fingered hand (radius 0), or the palm
    polygon with its half-planes; and the box around them."""

    kind = ""
    reach = 0.0
    full_rotation = False
    path_clearance: Callable[[Pose, float], float] | None = None

    def __init__(self, shape: HandShape) -> None:
        self.shape = shape
        palm = np.asarray(shape.palm, dtype=float)
        starts, ends = [shape.starts], [shape.ends]
        radii = [shape.link_radii]
        self.links = len(shape.starts)
        self.polygon: FloatArray | None = None
        if len(palm) == 2:  # the palm is a segment: a body of thickness 0
            starts.append(palm[:1])
            ends.append(palm[1:])
            radii.append(np.zeros(1))
        else:
            self.polygon = palm
            assert shape.polygon is not None
            self.palm = shape.polygon
        self.a, self.b = np.concatenate(starts), np.concatenate(ends)
        self.radii: np.ndarray = np.concatenate(radii)
        self.box_lo, self.box_hi = shape.box()

    def classify(self, positions: FloatArray, rotations: FloatArray, delta: FloatArray,
                 tolerance: float | None = None, turn: FloatArray | None = None
                 ) -> tuple[FloatArray, np.ndarray]:
        if tolerance is None:
            tolerance = max(0.1 * float(np.min(delta)), FINEST)
        axes = np.ascontiguousarray(rotations[:, :, 2])
        return self._classify(positions, axes, delta, tolerance)

    def _classify(self, c: FloatArray, n: FloatArray, delta: FloatArray, tolerance: float
                  ) -> tuple[FloatArray, np.ndarray]:
        raise NotImplementedError

    def lower(self, positions: FloatArray, rotations: FloatArray,
              tolerance: float) -> FloatArray:
        # A Δ of 1 m makes every pair relevant: the bound is tight everywhere.
        lower, _ = self.classify(positions, rotations, np.ones(len(positions)), tolerance)
        return lower


class SphereBounds(_HandBodies):
    """A sphere of ``radius`` [m]: exact clearances."""

    kind = "sphere"
    oriented = False
    contains_centre = True

    def __init__(self, shape: HandShape, radius: float) -> None:
        super().__init__(shape)
        self.radius = self.reach = float(radius)
        self.wall = self.radius + shape.finger_radius

    def _classify(self, c: FloatArray, n: FloatArray, delta: FloatArray, tolerance: float
                  ) -> tuple[FloatArray, np.ndarray]:
        f = self.shape.sphere_clearance(c, self.radius)
        return f, f < -delta - SAFETY

    def half_extent(self, rotations: FloatArray) -> FloatArray:
        return np.full((len(rotations), 3), self.radius)

    def orientations(self, angle: float) -> OrientationCells:
        return single_orientation()


class _CircleBounds(_HandBodies):
    """A disk or a torus: a circle of radius ``radius`` [m] about the axis, and a
    tube of radius ``tube`` [m] around it (0 for the disk)."""

    oriented = True

    def __init__(self, shape: HandShape, radius: float, tube: float) -> None:
        super().__init__(shape)
        self.radius, self.tube = float(radius), float(tube)
        self.reach = self.radius + self.tube

    def half_extent(self, rotations: FloatArray) -> FloatArray:
        # A circle of radius R with normal n spans R |e_k − n_k n| = R √(1 − n_k²) along e_k.
        axes = rotations[:, :, 2]
        return self.radius * np.sqrt(np.clip(1.0 - axes * axes, 0.0, 1.0)) + self.tube

    def orientations(self, angle: float) -> OrientationCells:
        return axis_cells(level_for(angle))


class DiskBounds(_CircleBounds):
    """A zero-thickness disk of ``radius`` [m] (module docstring)."""

    kind = "disk"
    contains_centre = True

    def __init__(self, shape: HandShape, radius: float) -> None:
        super().__init__(shape, radius, 0.0)
        self.wall = shape.finger_radius

    def _classify(self, c: FloatArray, n: FloatArray, delta: FloatArray, tolerance: float
                  ) -> tuple[FloatArray, np.ndarray]:
        if not kernels.compiled(0):
            return self._bounds(c, n, delta, tolerance)
        # The depth test first, compiled: a cell it blocks needs no distance search.
        # It is the last test of :meth:`_bounds`, which applies it where the
        # clearance bound is at most Δ; a cell deeper than Δ has every pose
        # colliding, so no sound clearance bound of it exceeds Δ: the classes
        # are those of :meth:`_bounds` alone.
        blocked = self._disk_depth(c, n) > delta + SAFETY
        lower = np.full(len(c), -np.inf)  # a cell that collides everywhere: no clearance
        rest = np.flatnonzero(~blocked)
        if rest.size:
            lower[rest], blocked[rest] = self._compiled_bounds(c[rest], n[rest], delta[rest],
                                                               tolerance)
        return lower, blocked

    @cached_property
    def _kernel_palm(self) -> tuple[tuple[FloatArray, ...], FloatArray, float, float]:
        """The palm as :func:`cageopt.kernels.disk_cells.cell_bounds` takes it
        (vertices, edge starts, edge ends, inward normals, offsets; none without
        a polygon), its plane (unit normal, offset [m]), its longest edge [m]."""
        if self.polygon is None:
            empty = np.zeros((0, 3))
            return (empty, empty, empty, empty, np.zeros(0)), np.zeros(3), 0.0, 0.0
        p = self.palm
        return ((p.vertices, p.starts, p.ends, p.inward, p.offsets), p.normal, p.offset,
                float(np.linalg.norm(p.ends - p.starts, axis=1).max()))

    @cached_property
    def _longest_body(self) -> float:
        """The longest body segment [m] (the golden-section steps' length)."""
        return float(np.linalg.norm(self.b - self.a, axis=1).max())

    def _compiled_bounds(self, c: FloatArray, n: FloatArray, delta: FloatArray,
                         tolerance: float) -> tuple[FloatArray, np.ndarray]:
        """:meth:`_bounds` without its depth test, compiled (:mod:`cageopt.kernels.disk_cells`)."""
        palm, normal, offset, longest_edge = self._kernel_palm
        bounds = kernels.kernel("disk_cells", "cell_bounds")
        return bounds(self.a, self.b, self.radii, palm, normal, offset, c, n, self.radius, delta,
                      golden_steps(self._longest_body, tolerance),
                      golden_steps(longest_edge, tolerance), SAFETY)

    def _bounds(self, c: FloatArray, n: FloatArray, delta: FloatArray, tolerance: float
                ) -> tuple[FloatArray, np.ndarray]:
        """The clearance lower bounds (M,) [m] and the blocked cells (M,) of the
        disks (c, n) (M, 3) with motions Δ (M,) [m] (the numpy path)."""
        r = self.radius
        # Pairs farther than Δ + the body's radius decide nothing: a cheap bound suffices.
        relevant = delta[:, None] + self.radii[None] + SAFETY
        lower_d, upper_d = segment_disk_bounds(self.a, self.b, c, n, r, tolerance, relevant,
                                               self.radii[None] - delta[:, None] - SAFETY)
        lower = (lower_d - self.radii).min(axis=1)
        blocked = ((upper_d - self.radii[None, :]) < -delta[:, None] - SAFETY).any(axis=1)
        blocked |= self._segments_cross_disk(c, n, delta)
        if self.polygon is not None:
            lower = np.minimum(lower, self._disk_palm_lower(c, n, tolerance,
                                                            delta[:, None] + SAFETY))
            blocked |= self._disk_crosses_palm(c, n, delta)
        todo = np.flatnonzero(~blocked & (lower <= delta + SAFETY))
        if todo.size:
            blocked[todo] = self._disk_depth(c[todo], n[todo]) > delta[todo] + SAFETY
        return lower, blocked

    @cached_property
    def _depth_bodies(self) -> tuple[DiskBodies, DiskBodies | None]:
        """The link capsules, and the palm (None unless it lies in z = 0), as
        :class:`.disk_depth.DiskBodies` for :meth:`_disk_depth`."""
        links = slice(0, self.links)
        empty = np.zeros((0, 3))
        # The thinnest link's radius for all: each capsule then lies inside the
        # real one, so a depth into it is a depth into the hand.
        bodies = DiskBodies(self.a[links], self.b[links], float(self.radii[links].min()),
                            empty, 0.0, empty, empty)
        if self.polygon is None or not np.all(self.polygon[:, 2] == 0.0):
            return bodies, None
        # {x : u_i · x ≤ a}, a the smallest offset: a sub-polygon of the palm.
        palm = self.palm
        return bodies, DiskBodies(bodies.starts, bodies.ends, bodies.finger_radius,
                                  -palm.inward, palm.apothem, palm.starts, palm.ends)

    def _disk_depth(self, c: FloatArray, n: FloatArray) -> FloatArray:
        """(M,) lower bound [m] on the penetration depth of the disks (c, n) (M, 3)
        into a link capsule or the palm polygon (module docstring, "Depth")."""
        bodies, palm = self._depth_bodies
        return disk_depth(bodies, palm, c, n, self.radius)

    def _segments_cross_disk(self, c: FloatArray, n: FloatArray, delta: FloatArray) -> np.ndarray:
        """The crossing test (module docstring) of every segment through every disk."""
        r = self.radius
        ha = rows(self.a[None] - c[:, None], n[:, None])  # (M, K) heights over the disk plane
        hb = rows(self.b[None] - c[:, None], n[:, None])
        opposite = ha * hb < 0.0
        s = np.where(opposite, ha / np.where(opposite, ha - hb, 1.0), 0.0)
        q = self.a[None] + s[..., None] * (self.b - self.a)[None]
        m = r - np.linalg.norm(q - c[:, None], axis=2)
        sin_beta = np.abs(ha - hb) / np.linalg.norm(self.b - self.a, axis=1)[None]
        need = delta[:, None] + SAFETY
        ok = (opposite & (np.abs(ha) > need) & (np.abs(hb) > need) & (m > 0.0)
              & (m * sin_beta > need))
        return ok.any(axis=1)

    def _disk_palm_lower(self, c: FloatArray, n: FloatArray, tolerance: float,
                         relevant: FloatArray) -> FloatArray:
        """Lower bound on the disk–palm distance: the largest of (the smaller of the
        edges' bound and the distance to the palm plane) and two separating
        directions' bounds (module docstring)."""
        assert self.polygon is not None
        r = self.radius
        palm = self.palm
        where: list[FloatArray] = []
        lower_e, _ = segment_disk_bounds(palm.starts, palm.ends, c, n, r, tolerance, relevant,
                                         where=where)
        nu = palm.normal
        height = c @ nu - palm.offset
        sideways = np.linalg.norm(np.cross(n, nu), axis=1)  # |ν − (ν·n) n|, computed directly
        plane = np.maximum(np.abs(height) - r * sideways, 0.0)
        bound = np.minimum(lower_e.min(axis=1), plane)
        # u1: horizontal, from the polygon towards the centre; u2: from the nearest
        # edge point found to its nearest disk point.
        u1 = palm.nearest_offset(c - height[:, None] * nu)
        best = np.argmin(lower_e, axis=1)
        t = where[0][np.arange(len(c)), best]
        y = palm.starts[best] + t[:, None] * (palm.ends - palm.starts)[best]
        rel = y - c
        flat = rel - rows(rel, n)[:, None] * n
        size = np.linalg.norm(flat, axis=1)
        x = c + flat * (np.minimum(size, r) / np.where(size > 0.0, size, 1.0))[:, None]
        for u in (u1, x - y):
            norm = np.linalg.norm(u, axis=1)
            ok = norm > DEGENERATE
            u = u / np.where(ok, norm, 1.0)[:, None]
            # min over the disk of u·x − max over the palm of u·y.
            disk_min = rows(u, c) - r * np.linalg.norm(u - rows(u, n)[:, None] * n, axis=1)
            sep = np.where(ok, disk_min - (u @ self.polygon.T).max(axis=1), -np.inf)
            bound = np.maximum(bound, sep)
        return bound

    def _disk_crosses_palm(self, c: FloatArray, n: FloatArray, delta: FloatArray) -> np.ndarray:
        """The crossing test with S the disk's steepest diameter and Q the palm."""
        r = self.radius
        palm = self.palm
        nu = palm.normal
        w = nu[None] - (n @ nu)[:, None] * n  # ν's part in the disk plane, |w| = sin β
        sin_beta = np.linalg.norm(w, axis=1)
        ok = sin_beta > PARALLEL
        w = w / np.where(ok, sin_beta, 1.0)[:, None]
        height = c @ nu - palm.offset
        h_plus, h_minus = height + r * sin_beta, height - r * sin_beta
        tau = -height / np.where(ok, sin_beta, 1.0)
        q = c + tau[:, None] * w
        inside = palm.depth(q)
        need = delta + SAFETY
        return (ok & (h_plus > need) & (h_minus < -need) & (inside > 0.0)
                & (inside * sin_beta > need))



class TorusBounds(_CircleBounds):
    """A torus: core circle of radius ``core`` [m], tube radius ``tube`` [m]."""

    kind = "torus"
    contains_centre = False

    def __init__(self, shape: HandShape, core: float, tube: float) -> None:
        super().__init__(shape, core, tube)
        self.wall = self.tube + shape.finger_radius

    def _classify(self, c: FloatArray, n: FloatArray, delta: FloatArray, tolerance: float
                  ) -> tuple[FloatArray, np.ndarray]:
        big, tube = self.radius, self.tube
        relevant = delta[:, None] + self.radii[None] + tube + SAFETY
        lo, up = segment_circle_bounds(self.a, self.b, c, n, big, tolerance, relevant,
                                       tube + self.radii[None] - delta[:, None] - SAFETY)
        lower = (lo - self.radii[None]).min(axis=1) - tube
        blocked = ((up - self.radii[None]) < tube - delta[:, None] - SAFETY).any(axis=1)
        if self.polygon is not None:
            plo, pup = circle_polygon_bounds(self.polygon, c, n, big, 16)
            fine = np.nonzero(~blocked & (plo - tube <= delta + SAFETY))[0]
            if fine.size:
                arc = max(16, math.ceil(math.pi * big / tolerance))
                plo[fine], pup[fine] = circle_polygon_bounds(self.polygon, c[fine], n[fine],
                                                             big, arc)
            lower = np.minimum(lower, plo - tube)
            blocked |= pup < tube - delta - SAFETY
        return lower, blocked


#: The objects the cell engine bounds, by type.
_BOUNDS: dict[type, Callable[[HandShape, CageObject], ObjectBounds]] = {
    Sphere: lambda shape, obj: SphereBounds(shape, obj.radius),  # type: ignore[attr-defined]
    Disk: lambda shape, obj: DiskBounds(shape, obj.radius),  # type: ignore[attr-defined]
    Torus: lambda shape, obj: TorusBounds(shape, obj.core_radius,  # type: ignore[attr-defined]
                                          0.5 * obj.tube_diameter),  # type: ignore[attr-defined]
}


def register(kind: type, make: Callable[[HandShape, CageObject], ObjectBounds]) -> None:
    """Bound the objects of type ``kind`` with ``make(shape, obj)`` (an object kind
    whose bounds need more than numpy is registered by the package that owns them)."""
    _BOUNDS[kind] = make


def bounded(obj: CageObject) -> bool:
    """Whether :func:`bounds_for` knows the object's kind."""
    return type(obj) in _BOUNDS


def bounds_for(shape: HandShape, obj: CageObject) -> ObjectBounds:
    """The bounds of ``obj`` against the hand ``shape``."""
    make = _BOUNDS.get(type(obj))
    if make is None:
        raise UnsupportedProblemError(
            f"the cell engine bounds spheres, disks, tori and meshes, not {obj.shape!r}")
    return make(shape, obj)


__all__ = ["DiskBounds", "ObjectBounds", "SphereBounds", "TorusBounds", "bounded",
           "bounds_for", "register"]
