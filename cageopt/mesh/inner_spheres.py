"""Balls proven inside the solid of a watertight mesh, covering it.

What they are for: a mesh solid collides with the hand at every pose of a
configuration-space cell when one of its inner balls does
(:mod:`cageopt.geometry.sphere_set_bounds`), and balls are cheap to test.

**Why each ball is inside.** A candidate centre c is inside the solid when its
generalised winding number (the triangles' solid angles summed, over 4π) is 1:
the number is an integer away from the surface, and
:func:`cageopt.collision.solid_side` accepts c only where its rounding bound —
which grows as (R / d)³ for a point at distance d from the surface and R from
the farthest vertex — is below 1/4, so the computed number rounds to the true
one. Its radius is its exact distance to the surface (closest points on the
triangles: :func:`surface_distances`) less :data:`INNER_TOL`: an open ball about
an inside point that does not meet the surface lies inside (it is connected).

**Which balls.** Candidate centres are a grid of step ``spacing`` over the
bounding box. Largest first, the candidate farthest from the surface among
those not yet covered becomes a ball, and covers every candidate within
``spacing`` of it (|p − c| ≤ r + spacing); until every inside candidate is
covered, or ``count`` balls are chosen. So every inside grid point is within
``spacing`` of a ball, and every point of the solid that is within √3/2 ·
spacing of an inside grid point is within (1 + √3/2) · spacing of one.
Then each ball's centre is polished (a pattern search towards a larger
distance to the surface, :func:`_polished`, proven inside again): a grid
misses a solid's deepest points by up to √3/2 · spacing, and a ball's depth
is what blocks cells. The cover's claim is about the grid's balls; after the
polish it holds up to how far the centres moved (a heuristic: no proof
rests on the cover).

``reference`` is the centre of the largest ball (a point deep inside) and
``reach`` ρ the largest distance from it to a vertex: the solid lies in the
convex hull of its vertices, so within ρ of the reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from cageopt._validate import FloatArray, frozen_array
from cageopt.collision import solid_side
from cageopt.errors import ProblemError
from cageopt.mesh_objects.load import validate_mesh

#: Subtracted from every ball's exact distance to the surface [m] (rounding of
#: the closest-point computation, about 1e-16 m at these sizes).
INNER_TOL = 1e-9
#: Default grid step: the bounding box's largest extent over this (or a quarter
#: of its smallest extent, when that is less).
DEFAULT_DIVISIONS = 16
#: How many times the grid is halved when no grid point lands inside a thin mesh.
MAX_HALVINGS = 2
#: The most candidate centres (a finer grid is refused).
MAX_CANDIDATES = 1_000_000


@dataclass(frozen=True)
class InnerSpheres:
    """Balls inside a mesh solid, in the mesh frame.

    Attributes:
        centres: (K, 3) [m], largest ball first.
        radii: (K,) [m].
        reference: (3,) the centre of the largest ball [m].
        reach: ρ, the largest distance from ``reference`` to a mesh vertex [m].
        spacing: the candidate grid's step [m].
    """

    centres: FloatArray
    radii: FloatArray
    reference: FloatArray
    reach: float
    spacing: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centres", frozen_array("centres", self.centres, (None, 3)))
        object.__setattr__(self, "radii",
                           frozen_array("radii", self.radii, (len(self.centres),)))
        object.__setattr__(self, "reference", frozen_array("reference", self.reference, (3,)))

    @property
    def count(self) -> int:
        return len(self.radii)


def _grid(mesh: trimesh.Trimesh, spacing: float) -> FloatArray:
    """(P, 3) points at ``spacing`` [m] over the bounding box, half a step in."""
    low, high = np.asarray(mesh.bounds[0]), np.asarray(mesh.bounds[1])
    axes = [np.arange(lo + 0.5 * spacing, hi, spacing) for lo, hi in zip(low, high, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def surface_distances(mesh: trimesh.Trimesh, points: FloatArray) -> FloatArray:
    """(P,) exact distances [m] from (P, 3) points to the mesh's triangles.

    The smallest of the closest-point distances (Ericson's region test,
    ``trimesh.triangles.closest_point``) over the faces near each point
    (``trimesh.proximity.nearby_faces``: every face whose box meets the box
    reaching to the nearest vertex, which holds the nearest face).
    ``trimesh.proximity.closest_point`` is not used: between two candidates whose
    squared distances differ by less than ``trimesh.tol.merge`` (1e-8 m²) it
    keeps the one whose normal faces the point, which can be the farther one —
    by up to 1e-8 / (2 d) m at distance d (6e-7 m was seen on the mug)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    candidates = trimesh.proximity.nearby_faces(mesh, points)
    counts = np.array([len(c) for c in candidates])
    faces = np.concatenate(candidates).astype(np.int64)
    rows = np.repeat(np.arange(len(points)), counts)
    closest = trimesh.triangles.closest_point(np.asarray(mesh.triangles)[faces], points[rows])
    distance = np.linalg.norm(points[rows] - closest, axis=1)
    return np.minimum.reduceat(distance, np.concatenate([[0], np.cumsum(counts)[:-1]]))


def _inside_candidates(mesh: trimesh.Trimesh, spacing: float) -> tuple[FloatArray, FloatArray]:
    """Grid points proven inside and their radii [m] (exact distance less INNER_TOL)."""
    points = _grid(mesh, spacing)
    if not len(points):
        return np.zeros((0, 3)), np.zeros(0)
    distance = surface_distances(mesh, points)
    radius = distance - INNER_TOL
    side = solid_side(points, np.asarray(mesh.triangles), radius)
    keep = side.inside & (radius > 0.0)
    return points[keep], radius[keep]


def _greedy_cover(points: FloatArray, radii: FloatArray, spacing: float,
                  count: int | None) -> FloatArray:
    """Indices of the balls chosen largest first until every point is within
    ``spacing`` of one (or ``count`` are chosen)."""
    order = np.argsort(-radii, kind="stable")
    covered = np.zeros(len(points), dtype=bool)
    chosen = []
    for k in order:
        if covered[k]:
            continue
        chosen.append(k)
        reach = np.linalg.norm(points - points[k], axis=1)
        covered |= reach <= radii[k] + spacing
        if covered.all() or (count is not None and len(chosen) >= count):
            break
    return np.array(chosen, dtype=int)


def _polished(mesh: trimesh.Trimesh, centres: FloatArray, radii: FloatArray, spacing: float
              ) -> tuple[FloatArray, FloatArray]:
    """The balls moved, by a pattern search of steps from ``spacing`` / 2 down to
    ``spacing`` / 32 along ±x, ±y, ±z (three rounds per step), to where their
    distance to the surface is larger (a grid misses a solid's deepest points by
    up to √3/2 · spacing).
    Each moved centre is proven inside again; a ball whose new centre is not
    keeps its old one."""
    best, depth = centres.copy(), radii + INNER_TOL
    moves = np.concatenate([np.eye(3), -np.eye(3)])
    step = 0.5 * spacing
    while step > spacing / 32.0:
        # Every ball tries all six moves at once; each takes its best (a few rounds).
        for _ in range(3):
            trials = (best[:, None, :] + step * moves[None]).reshape(-1, 3)
            far = surface_distances(mesh, trials).reshape(len(best), 6)
            pick = np.argmax(far, axis=1)
            gain = far[np.arange(len(best)), pick]
            better = gain > depth
            if not better.any():
                break
            best[better] = trials.reshape(len(best), 6, 3)[better, pick[better]]
            depth[better] = gain[better]
        step *= 0.5
    radius = depth - INNER_TOL
    inside = solid_side(best, np.asarray(mesh.triangles), radius).inside & (radius > 0.0)
    return np.where(inside[:, None], best, centres), np.where(inside, radius, radii)


def inner_spheres(mesh: trimesh.Trimesh, *, spacing: float | None = None,
                  count: int | None = None) -> InnerSpheres:
    """Balls proven inside the solid of the watertight ``mesh`` (module docstring):
    candidate centres ``spacing`` [m] apart (default: the largest extent / 16, or a
    quarter of the smallest when less), at most ``count`` balls (default: as many
    as the cover needs)."""
    validate_mesh(mesh, "<mesh>")
    if spacing is None:
        spacing = min(float(np.max(mesh.extents)) / DEFAULT_DIVISIONS,
                      0.25 * float(np.min(mesh.extents)))
    if not (isinstance(spacing, int | float) and np.isfinite(spacing) and spacing > 0.0):
        raise ProblemError("spacing", f"must be a positive length in metres, got {spacing!r}")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int)
                              or count < 1):
        raise ProblemError("count", f"must be a positive integer, got {count!r}")
    step = float(spacing)
    if np.prod(np.ceil(np.asarray(mesh.extents) / step)) > MAX_CANDIDATES:
        raise ProblemError("spacing", f"{step:g} m makes more than {MAX_CANDIDATES:,} "
                           "candidate centres; choose a larger spacing")
    for _ in range(MAX_HALVINGS + 1):
        points, radii = _inside_candidates(mesh, step)
        if len(points):
            break
        step *= 0.5  # a solid thinner than the grid: finer candidates
    else:
        raise ProblemError("spacing", f"no grid point {step:g} m apart is provably inside "
                           "the mesh (too thin for inner spheres)")
    chosen = _greedy_cover(points, radii, step, count)
    centres, radii = _polished(mesh, points[chosen], radii[chosen], step)
    order = np.argsort(-radii, kind="stable")
    centres, radii = centres[order], radii[order]
    reference = centres[0]
    reach = float(np.linalg.norm(np.asarray(mesh.vertices) - reference, axis=1).max())
    return InnerSpheres(centres, radii, reference, reach, step)


__all__ = ["INNER_TOL", "InnerSpheres", "inner_spheres", "surface_distances"]
