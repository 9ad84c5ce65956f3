"""Shape primitives contained in a mesh (paper, Sec. IV.E).

A complex object is caged by caging a primitive it *contains*: a sphere, a
disk or a ring (torus). Each fit returns a :class:`FittedPrimitive` whose
containment has been **verified** from the mesh by :func:`containment_slack`
(≥ 0 proves it); the fits themselves are optimisations that may fall short of
the largest primitive:

* sphere, convex mesh — the Chebyshev centre of the facets, an LP solved with
  cvxpy + Clarabel: max r s.t. n_f·c + r ≤ b_f for every facet plane. This *is*
  the largest inscribed sphere (exact up to solver tolerance; the radius
  reported is recomputed from the facets and shrunk by 1e-9 relative).
* sphere, non-convex mesh — candidate centres sampled inside (generalised
  winding number), the best refined by Nelder–Mead on the exact signed
  distance (trimesh closest point). The ball is proven inside; that it is the
  largest is approximate (a local optimum of a sampled search).
* disk, convex mesh — largest disk with a given normal n over *all* planes
  with that normal, an LP: max r s.t. a_f·c + r‖(I − n nᵀ) a_f‖ ≤ b_f (exact).
* disk, non-convex mesh — sampled centres in the plane section through the
  centroid, refined (offset included) on the exact distance to the section;
  proven inside, approximately largest.
* ring — for a mesh with a handle (genus ≥ 1): a plane section through the
  centre of mass normal to a principal axis that shows a hole; a core circle
  around the hole, its centre and radius maximising the smallest exact signed
  distance along it; the tube diameter is twice that distance (the handle's
  smallest thickness around the core) less the sampling bound. Proven inside;
  the circle (plane from principal axes, local optimum) is approximate.

Containment proofs use: a connected set that contains a point inside a closed
surface and does not meet the surface lies inside it. "Inside" is a
generalised winding number > 1/2 (exact for a closed mesh up to rounding;
:func:`cageopt.enclosure.winding_numbers`, NaN — so not inside — on the surface).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import trimesh
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from cageopt._validate import FloatArray
from cageopt.collision import MeshSurface
from cageopt.enclosure import winding_numbers
from cageopt.errors import ProblemError
from cageopt.geometry.distances import nearest_segment_distance
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.mesh.inner_spheres import surface_distances
from cageopt.objects import CageObject, Disk, Pose, Sphere, Torus

#: Relative shrink applied to every fitted size, so containment is strict.
SHRINK = 1e-9
#: Core samples along a ring's circle for the verification (Lipschitz bound).
RING_SAMPLES = 960


@dataclass(frozen=True)
class FittedPrimitive:
    """A primitive contained in a mesh.

    Attributes:
        primitive: the Sphere, Disk or Torus.
        pose: the primitive's frame in the *object* (mesh) frame.
        method: how it was fitted (see the module docstring).
        slack: verified lower bound on the distance between the primitive and
            the mesh surface [m]; ≥ 0 proves containment.
    """

    primitive: CageObject
    pose: Pose
    method: str
    slack: float

    def to_json(self) -> dict[str, Any]:
        return {**self.primitive.to_json(), "method": self.method, "slack": self.slack,
                "pose_in_object": self.pose.to_json()}


# --- Exact geometry on the mesh ---------------------------------------------------------------


def inside(mesh: trimesh.Trimesh, points: FloatArray) -> Any:
    """(P,) bool: whether (P, 3) points lie inside the closed mesh."""
    return winding_numbers(points, np.asarray(mesh.triangles)) > 0.5


def surface_distance(mesh: trimesh.Trimesh, points: FloatArray) -> FloatArray:
    """(P,) exact distances [m] from (P, 3) points to the mesh surface: the
    containment proofs below rest on them, so they come from
    :func:`cageopt.mesh.inner_spheres.surface_distances` (trimesh's
    ``closest_point`` may return a farther face on near-ties)."""
    return surface_distances(mesh, points)


def signed_distance(mesh: trimesh.Trimesh, points: FloatArray) -> FloatArray:
    """(P,) exact signed distances [m]: positive inside the solid."""
    distance = surface_distance(mesh, points)
    return np.where(inside(mesh, points), distance, -distance)


class _Field:
    """Fast distances for the *searches* (fcl BVH, accurate to about 1e-6 m);
    never used to prove containment (that is :func:`containment_slack`)."""

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.triangles = np.asarray(mesh.triangles)
        self.surface = MeshSurface(np.asarray(mesh.vertices), np.asarray(mesh.faces))

    def inside(self, points: FloatArray) -> Any:
        """(P,) bool."""
        return winding_numbers(points, self.triangles) > 0.5

    def signed(self, points: FloatArray) -> FloatArray:
        distance = self.surface.point_distances(points)
        return np.where(self.inside(points), distance, -distance)


def section_segments(mesh: trimesh.Trimesh, origin: FloatArray, normal: FloatArray
                     ) -> FloatArray:
    """(k, 2, 3) the mesh surface cut by the plane through ``origin`` normal to
    ``normal``: a segment per crossed triangle, and the edges of triangles lying
    in the plane (so nothing of the surface in the plane is missed)."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    tri = np.asarray(mesh.triangles)
    h = (tri - origin) @ normal  # (T, 3) heights of the vertices
    scale = max(float(np.abs(tri).max()), 1e-12)
    flat = np.all(np.abs(h) <= 1e-12 * scale, axis=1)
    crossing = (h.min(axis=1) <= 0.0) & (h.max(axis=1) >= 0.0) & ~flat
    segments = [np.stack([tri[flat][:, k], tri[flat][:, (k + 1) % 3]], axis=1) for k in range(3)]
    for t, hv in zip(tri[crossing], h[crossing], strict=True):
        points = [t[k] for k in range(3) if hv[k] == 0.0]
        for k in range(3):
            j = (k + 1) % 3
            if hv[k] * hv[j] < 0.0:
                s = hv[k] / (hv[k] - hv[j])
                points.append(t[k] + s * (t[j] - t[k]))
        if len(points) >= 2:
            segments.append(np.array([points[0], points[-1]])[None])
    return np.concatenate(segments, axis=0) if segments else np.zeros((0, 2, 3))


def point_segment_distance(points: FloatArray, segments: FloatArray) -> FloatArray:
    """(P,) smallest distance [m] from each of (P, 3) points to (k, 2, 3) segments
    (a segment of length 0, a section through a vertex, is its point)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    if len(segments) == 0:
        return np.full(len(points), np.inf)
    return nearest_segment_distance(points, segments[:, 0], segments[:, 1])


def _frame(normal: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Orthonormal (u, v, n) with n the unit ``normal``."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    u, v = perpendicular_basis(n)
    return -u, -v, n  # (−u, −v, n) is right-handed too


def _pose(centre: FloatArray, u: FloatArray, v: FloatArray, n: FloatArray) -> Pose:
    matrix = np.stack([u, v, n], axis=1)
    return Pose(np.asarray(centre, float),
                Rotation.from_matrix(matrix).as_quat(scalar_first=True))


# --- Verification -----------------------------------------------------------------------------


def containment_slack(mesh: trimesh.Trimesh, fitted: FittedPrimitive) -> float:
    """A lower bound [m] on the distance between the primitive and the mesh
    surface, recomputed from scratch; ≥ 0 proves the mesh contains it
    (−inf when the primitive's centre or core is not inside)."""
    obj, pose = fitted.primitive, fitted.pose
    centre = np.asarray(pose.position)
    if isinstance(obj, Sphere):
        if not inside(mesh, centre[None])[0]:
            return -np.inf
        return float(surface_distance(mesh, centre[None])[0] - obj.radius)
    if isinstance(obj, Disk):
        # The disk meets the surface only where the surface meets its plane.
        if not inside(mesh, centre[None])[0]:
            return -np.inf
        segments = section_segments(mesh, centre, pose.rotation[:, 2])
        return float(point_segment_distance(centre[None], segments)[0] - obj.radius)
    if isinstance(obj, Torus):
        core, _ = obj.core_polyline(RING_SAMPLES)
        core = pose.apply(core)
        # Distance is 1-Lipschitz and every core point is within half an arc
        # step of a sample: if all samples are farther than that from the
        # surface, the core circle never meets it, and one sample inside puts
        # the whole (connected) circle inside.
        half_step = np.pi * obj.core_radius / RING_SAMPLES
        distance = surface_distance(mesh, core)
        if not (distance.min() > half_step and inside(mesh, core[:1])[0]):
            return -np.inf
        return float(distance.min() - half_step - 0.5 * obj.tube_diameter)
    raise TypeError(f"no containment check for {type(obj).__name__}")


def _verified(mesh: trimesh.Trimesh, obj: CageObject, pose: Pose, method: str
              ) -> FittedPrimitive:
    fitted = FittedPrimitive(obj, pose, method, 0.0)
    slack = containment_slack(mesh, fitted)
    if not slack >= 0.0:
        raise ProblemError("object.primitive",
                           f"the fitted {obj.shape} is not inside the mesh ({method})")
    return FittedPrimitive(obj, pose, method, slack)


def _facet_planes(mesh: trimesh.Trimesh) -> tuple[FloatArray, FloatArray]:
    """Unique outward facet planes (unit normals (F, 3), offsets (F,)) of a convex mesh."""
    normals = np.asarray(mesh.face_normals, float)
    offsets = np.einsum("fk,fk->f", normals, np.asarray(mesh.triangles)[:, 0])
    planes = np.unique(np.round(np.column_stack([normals, offsets]), 12), axis=0)
    return planes[:, :3], planes[:, 3]


# --- Spheres ----------------------------------------------------------------------------------


def inscribed_sphere(mesh: trimesh.Trimesh, *, samples: int = 1000, seed: int = 0
                     ) -> FittedPrimitive:
    """The largest sphere inside the mesh (exact for a convex mesh, a verified
    local optimum otherwise; see the module docstring)."""
    if mesh.is_convex:
        try:
            return chebyshev_sphere(mesh)
        except ProblemError:
            pass  # not convex after all: the sampled method below is sound anyway
    return sampled_sphere(mesh, samples=samples, seed=seed)


def chebyshev_sphere(mesh: trimesh.Trimesh) -> FittedPrimitive:
    """Chebyshev centre of a convex mesh's facets (LP, cvxpy + Clarabel)."""
    import cvxpy as cp  # lazy: a slow import, needed only here and in _lp_disk

    normals, offsets = _facet_planes(mesh)
    centre, radius = cp.Variable(3), cp.Variable()
    program = cp.Problem(cp.Maximize(radius), [normals @ centre + radius <= offsets, radius >= 0])
    program.solve(solver=cp.CLARABEL)
    if program.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or centre.value is None:
        raise ProblemError("object.primitive", f"Chebyshev LP failed ({program.status})")
    c = np.asarray(centre.value, float)
    # The radius of c itself, from the facets: exact for a convex polytope.
    r = float((offsets - normals @ c).min())
    return _verified(mesh, Sphere(r * (1.0 - SHRINK)), Pose(c), "chebyshev-lp")


def sampled_sphere(mesh: trimesh.Trimesh, *, samples: int = 1000, seed: int = 0,
                   refine: int = 4) -> FittedPrimitive:
    """Best ball at sampled interior centres, refined by Nelder–Mead on the
    signed distance (non-convex meshes); verified exactly at the end."""
    field = _Field(mesh)
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    points = rng.uniform(lo, hi, size=(samples, 3))
    points = points[field.inside(points)]
    if len(points) == 0:
        raise ProblemError("object.primitive", "no sample fell inside the mesh")
    distance = field.surface.point_distances(points)
    best_c, best_r = points[0], -np.inf
    for k in np.argsort(-distance)[:refine]:
        step = 0.2 * distance[k]
        simplex = points[k] + np.vstack([np.zeros(3), step * np.eye(3)])
        result = minimize(lambda x: -float(field.signed(x[None])[0]), points[k],
                          method="Nelder-Mead",
                          options={"initial_simplex": simplex, "xatol": 1e-7, "fatol": 1e-9,
                                   "maxiter": 300})
        c = result.x if -result.fun >= distance[k] else points[k]
        r = float(signed_distance(mesh, c[None])[0])  # exact
        if r > best_r:
            best_c, best_r = c, r
    return _verified(mesh, Sphere(best_r * (1.0 - SHRINK)), Pose(best_c), "sampled+nelder-mead")


# --- Disks ------------------------------------------------------------------------------------


def flat_normal(mesh: trimesh.Trimesh) -> FloatArray:
    """(3,) the direction in which the mesh is thinnest: the principal axis of
    largest moment of inertia (the normal of a flat object)."""
    components = np.asarray(mesh.principal_inertia_components)
    return np.asarray(mesh.principal_inertia_vectors)[int(np.argmax(components))]


def inscribed_disk(mesh: trimesh.Trimesh, normal: FloatArray | None = None, *,
                   samples: int = 800, seed: int = 0) -> FittedPrimitive:
    """The largest disk with unit ``normal`` (default :func:`flat_normal`)
    inside the mesh (exact LP for a convex mesh, a verified local optimum otherwise)."""
    n = flat_normal(mesh) if normal is None else np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    if mesh.is_convex:
        try:
            return _lp_disk(mesh, n)
        except ProblemError:
            pass
    return _sampled_disk(mesh, n, samples=samples, seed=seed)


def _lp_disk(mesh: trimesh.Trimesh, n: FloatArray) -> FittedPrimitive:
    import cvxpy as cp

    normals, offsets = _facet_planes(mesh)
    in_plane = np.linalg.norm(normals - np.outer(normals @ n, n), axis=1)  # ‖(I − n nᵀ) a_f‖
    centre, radius = cp.Variable(3), cp.Variable()
    program = cp.Problem(cp.Maximize(radius),
                         [normals @ centre + cp.multiply(in_plane, radius) <= offsets,
                          radius >= 0])
    program.solve(solver=cp.CLARABEL)
    if program.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or centre.value is None:
        raise ProblemError("object.primitive", f"inscribed-disk LP failed ({program.status})")
    c = np.asarray(centre.value, float)
    gaps = offsets - normals @ c
    tilted = in_plane > 1e-12
    r = float((gaps[tilted] / in_plane[tilted]).min())
    u, v, _ = _frame(n)
    return _verified(mesh, Disk(r * (1.0 - SHRINK)), _pose(c, u, v, n), "section-lp")


def _sampled_disk(mesh: trimesh.Trimesh, n: FloatArray, *, samples: int, seed: int
                  ) -> FittedPrimitive:
    u, v, _ = _frame(n)
    origin = np.asarray(mesh.center_mass, float)
    extent = float(np.linalg.norm(mesh.extents))

    def radius_at(x: FloatArray) -> float:  # x = (a, b, offset)
        c = origin + x[0] * u + x[1] * v + x[2] * n
        if not inside(mesh, c[None])[0]:
            return -np.inf
        return float(point_segment_distance(c[None], section_segments(mesh, c, n))[0])

    rng = np.random.default_rng(seed)
    grid = rng.uniform(-0.5 * extent, 0.5 * extent, size=(samples, 2))
    centres = origin + grid[:, :1] * u + grid[:, 1:] * v
    ok = inside(mesh, centres)
    segments = section_segments(mesh, origin, n)
    distance = np.where(ok, point_segment_distance(centres, segments), -np.inf)
    if not np.isfinite(distance.max()):
        raise ProblemError("object.primitive", "no section sample fell inside the mesh")
    start = np.array([*grid[int(np.argmax(distance))], 0.0])
    result = minimize(lambda x: -radius_at(x), start, method="Nelder-Mead",
                      options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 400})
    x = result.x if -result.fun > distance.max() else start
    c = origin + x[0] * u + x[1] * v + x[2] * n
    return _verified(mesh, Disk(radius_at(x) * (1.0 - SHRINK)), _pose(c, u, v, n),
                     "sampled-section+nelder-mead")


# --- Rings ------------------------------------------------------------------------------------


def genus(mesh: trimesh.Trimesh) -> int:
    """Number of handles (holes through the solid) of a closed connected mesh:
    Euler characteristic χ = 2 − 2g."""
    return (2 - int(mesh.euler_number)) // 2


def _section_loops(mesh: trimesh.Trimesh, origin: FloatArray, normal: FloatArray
                   ) -> list[FloatArray]:
    """Closed loops (each (k, 3)) of the plane section, chained through the
    mesh edges they cross (the plane is nudged off any vertex)."""
    tri_idx = np.asarray(mesh.faces)
    vertices = np.asarray(mesh.vertices)
    h = (vertices - origin) @ normal
    if np.any(np.abs(h) < 1e-12):
        h = h + 1e-9 * float(np.abs(vertices).max())
    point_of: dict[tuple[int, int], FloatArray] = {}
    links: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for face in tri_idx:
        crossed = []
        for k in range(3):
            a, b = int(face[k]), int(face[(k + 1) % 3])
            if h[a] * h[b] < 0.0:
                key = (min(a, b), max(a, b))
                if key not in point_of:
                    s = h[key[0]] / (h[key[0]] - h[key[1]])
                    point_of[key] = vertices[key[0]] + s * (vertices[key[1]] - vertices[key[0]])
                crossed.append(key)
        if len(crossed) == 2:
            links.setdefault(crossed[0], []).append(crossed[1])
            links.setdefault(crossed[1], []).append(crossed[0])
    loops, seen = [], set()
    for start in links:
        if start in seen:
            continue
        loop, previous, current = [start], None, start
        seen.add(start)
        while True:
            following = [k for k in links[current] if k != previous]
            if not following or following[0] == start:
                break
            previous, current = current, following[0]
            if current in seen:
                break
            seen.add(current)
            loop.append(current)
        loops.append(np.array([point_of[k] for k in loop]))
    return loops


def _contains_2d(polygon: FloatArray, point: FloatArray) -> bool:
    """Even–odd point-in-polygon test in the plane ((k, 2) polygon, (2,) point)."""
    x, y = polygon[:, 0], polygon[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    crosses = (y > point[1]) != (yn > point[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        at = x + (point[1] - y) * (xn - x) / (yn - y)
    return bool(np.count_nonzero(crosses & (point[0] < at)) % 2)


#: Nelder–Mead restarts of the ring search at most (:func:`_climb`).
CLIMB_RESTARTS = 8


def _climb(score: Callable[[FloatArray], float], x0: FloatArray) -> tuple[FloatArray, float]:
    """The point Nelder–Mead reaches from ``x0`` maximising ``score``, restarted
    from its own result until a restart gains less than 1e-9 m, and its score.

    The score (a smallest distance along a circle) is a max–min, not smooth,
    and a single Nelder–Mead run can collapse its simplex on a ridge short of
    the optimum: on the mug of :func:`cageopt.mesh_objects.load.mug` (48 sections),
    united with manifold3d 4.0.0 (882 vertices) it stopped 1.96 mm off the
    handle's plane of symmetry at a tube radius of 12.85 mm, against 14.79 mm
    reached with manifold3d 3.5.5 (908 vertices, the same volume to 1e-13 m³).
    One restart, from a fresh simplex, reaches 14.79 mm from both.
    """
    x, best = np.asarray(x0, float), score(np.asarray(x0, float))
    for _ in range(CLIMB_RESTARTS):
        result = minimize(lambda y: -score(y), x, method="Nelder-Mead",
                          options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 300})
        if not -result.fun > best + 1e-9:
            break
        x, best = np.asarray(result.x, float), float(-result.fun)
    return x, best


def handle_ring(mesh: trimesh.Trimesh, *, samples: int = 96) -> FittedPrimitive:
    """A torus inside the mesh's handle (see the module docstring); the search
    uses ``samples`` points along the core circle."""
    if genus(mesh) < 1:
        raise ProblemError("object.primitive",
                           "a ring primitive needs a handle (a hole through the mesh); "
                           "this mesh has none (genus 0)")
    field = _Field(mesh)
    origin = np.asarray(mesh.center_mass, float)
    angles = 2.0 * np.pi * np.arange(samples) / samples
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def smallest(x: FloatArray, u: FloatArray, v: FloatArray) -> float:
        """Smallest distance along the circle x = (centre a, b; radius) [m]; below −1 outside."""
        if x[2] <= 0.0:
            return -1.0
        planar = x[:2] + x[2] * ring
        points = origin + planar[:, :1] * u + planar[:, 1:] * v
        distance = field.surface.point_distances(points)
        # As in containment_slack: all samples clear of the surface by more than
        # half a chord and one inside means the whole circle is inside.
        if distance.min() > np.pi * x[2] / samples and field.inside(points[:1])[0]:
            return float(distance.min())
        signed = np.where(field.inside(points), distance, -distance)
        return float(signed.min()) - 1.0  # not inside: climb towards the inside

    best: tuple[float, FloatArray, FloatArray, FloatArray, FloatArray] | None = None
    for normal in np.asarray(mesh.principal_inertia_vectors):
        u, v, n = _frame(normal)
        loops = [np.column_stack([(p - origin) @ u, (p - origin) @ v])
                 for p in _section_loops(mesh, origin, n)]
        for i, loop in enumerate(loops):
            depth = sum(_contains_2d(other, loop[0]) for j, other in enumerate(loops) if j != i)
            if depth % 2 == 0 or len(loop) < 3:
                continue  # an outer boundary, not a hole
            centre0 = loop.mean(axis=0)
            spread = float(np.linalg.norm(loop - centre0, axis=1).mean())
            scan = [(smallest(np.array([*centre0, k * spread]), u, v), k)
                    for k in np.linspace(1.0, 3.0, 9)]
            _, k0 = max(scan)
            x, score = _climb(partial(smallest, u=u, v=v), np.array([*centre0, k0 * spread]))
            if best is None or score > best[0]:
                best = (score, x, u, v, n)
    if best is None or best[0] <= 0.0:
        raise ProblemError("object.primitive",
                           "found no circle inside the handle (no plane section with a hole)")
    _, x, u, v, n = best
    core = float(x[2])
    pose = _pose(origin + x[0] * u + x[1] * v, u, v, n)
    # The tube radius the dense samples allow (see containment_slack).
    circle = core * np.stack([np.cos(2.0 * np.pi * np.arange(RING_SAMPLES) / RING_SAMPLES),
                              np.sin(2.0 * np.pi * np.arange(RING_SAMPLES) / RING_SAMPLES),
                              np.zeros(RING_SAMPLES)], axis=1)
    # fcl's distances are good to ~1e-6 m: 1e-5 m less, then the exact check decides.
    distance = field.surface.point_distances(pose.apply(circle))
    tube = float(distance.min()) - np.pi * core / RING_SAMPLES - 1e-5
    if tube <= 0.0 or tube >= core:
        raise ProblemError("object.primitive", "the handle is too thin for a ring primitive")
    torus = Torus(2.0 * (core + tube), 2.0 * (core - tube))
    return _verified(mesh, torus, pose, "handle-section+nelder-mead")
