"""Inner spheres of a mesh (cageopt.mesh.inner_spheres): every ball lies inside
the solid (analytic solids: a cube and an ellipsoid; trimesh's ray test for the
mug), the reach is the farthest vertex, and on a cube the balls cover the solid
as the cover rule promises."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from cageopt.errors import ProblemError
from cageopt.mesh.inner_spheres import InnerSpheres, inner_spheres, surface_distances
from cageopt.mesh_objects.load import ellipsoid, mug

HALF = 0.05  # the cube's half side [m]


def ball_samples(spheres: InnerSpheres, per_ball: int, seed: int) -> np.ndarray:
    """(K · per_ball, 3) points of every ball: uniform inside, and on its boundary."""
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(spheres.count, per_ball, 3))
    direction /= np.linalg.norm(direction, axis=2, keepdims=True)
    scale = rng.random((spheres.count, per_ball, 1)) ** (1.0 / 3.0)
    scale[:, : max(per_ball // 4, 1)] = 1.0  # a quarter (or all, when few) on the sphere
    if per_ball <= 12:
        scale[:] = 1.0
    return (spheres.centres[:, None] + spheres.radii[:, None, None] * scale * direction
            ).reshape(-1, 3)


def point_triangle_distances(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(P, T) exact distances [m] from points (P, 3) to filled triangles (T, 3, 3):
    the height above the plane when the foot is inside, else the nearest edge."""
    a, b, c = (triangles[:, k][None] for k in range(3))
    p = points[:, None, :]
    normal = np.cross(b - a, c - a)
    normal = normal / np.linalg.norm(normal, axis=2, keepdims=True)
    height = np.sum((p - a) * normal, axis=2)
    foot = p - height[..., None] * normal
    inside = np.ones(height.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.sum(np.cross(v - u, foot - u) * normal, axis=2) >= 0.0

    def edge(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        d = v - u
        t = np.clip(np.sum((p - u) * d, axis=2) / np.sum(d * d, axis=2), 0.0, 1.0)
        return np.linalg.norm(p - (u + t[..., None] * d), axis=2)

    edges = np.minimum(np.minimum(edge(a, b), edge(b, c)), edge(c, a))
    return np.where(inside, np.abs(height), edges)


@pytest.fixture(scope="module")
def cube_spheres() -> InnerSpheres:
    return inner_spheres(trimesh.creation.box(extents=[2 * HALF] * 3))


@pytest.fixture(scope="module")
def mug_and_spheres() -> tuple[trimesh.Trimesh, InnerSpheres]:
    mesh = mug()
    return mesh, inner_spheres(mesh, count=30)


def test_the_balls_of_a_cube_are_inside_it_with_their_exact_radii(
        cube_spheres: InnerSpheres) -> None:
    points = ball_samples(cube_spheres, 400, seed=1)
    assert np.all(np.abs(points) <= HALF)
    # The distance from an inside point to the cube's surface: its nearest face.
    exact = HALF - np.abs(cube_spheres.centres).max(axis=1)
    assert np.allclose(cube_spheres.radii, exact, rtol=0.0, atol=2e-9)
    assert np.all(cube_spheres.radii < exact)
    # Largest first: the grid point nearest the centre, half a step off it per axis.
    step = cube_spheres.spacing
    assert cube_spheres.radii[0] == pytest.approx(HALF - 0.5 * step, abs=1e-9)
    assert np.all(np.diff(cube_spheres.radii) <= 0.0)
    assert np.array_equal(cube_spheres.reference, cube_spheres.centres[0])
    assert cube_spheres.reach == pytest.approx(
        float(np.linalg.norm(HALF + np.abs(cube_spheres.reference))), rel=1e-12)


def test_the_balls_cover_the_cube(cube_spheres: InnerSpheres) -> None:
    # Every point of the cube is within √3/2 · step of a grid point, which lies
    # inside; every inside grid point is within one step of a ball.
    points = np.random.default_rng(2).uniform(-HALF, HALF, size=(20000, 3))
    gaps = (np.linalg.norm(points[:, None] - cube_spheres.centres[None], axis=2)
            - cube_spheres.radii[None]).min(axis=1)
    step = cube_spheres.spacing
    assert gaps.max() <= (1.0 + math.sqrt(3.0) / 2.0) * step
    # ...and the grid points themselves within one step.
    axis = np.arange(-HALF + 0.5 * step, HALF, step)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    grid_gaps = (np.linalg.norm(grid[:, None] - cube_spheres.centres[None], axis=2)
                 - cube_spheres.radii[None]).min(axis=1)
    assert grid_gaps.max() <= step + 1e-12


def test_the_balls_of_an_ellipsoid_mesh_are_inside_the_ellipsoid() -> None:
    axes = np.array([0.1, 0.06, 0.04])
    mesh = ellipsoid(axes, subdivisions=3)
    spheres = inner_spheres(mesh, count=20)
    assert spheres.count == 20
    points = ball_samples(spheres, 300, seed=3)
    # The mesh is inscribed in the ellipsoid, so its solid is inside the ellipsoid ...
    assert np.all(((points / axes) ** 2).sum(axis=1) <= 1.0)
    # ... and the balls are inside the mesh itself (trimesh's ray test, on the spheres).
    assert mesh.contains(ball_samples(spheres, 8, seed=6)).all()


def test_the_balls_of_the_mug_are_inside_it(
        mug_and_spheres: tuple[trimesh.Trimesh, InnerSpheres]) -> None:
    mesh, spheres = mug_and_spheres
    assert spheres.count == 30
    # Centres inside (trimesh's ray test), and no triangle nearer than the radius.
    assert mesh.contains(spheres.centres).all()
    nearest = point_triangle_distances(spheres.centres, np.asarray(mesh.triangles)).min(axis=1)
    assert np.all(spheres.radii < nearest)
    assert np.all(spheres.radii > nearest - 1e-8)
    points = ball_samples(spheres, 12, seed=4)  # on the spheres themselves
    assert mesh.contains(points).all()
    # Balls in the body and in the handle (the torus of MugShape: core radius 0.06
    # about (0.07, 0, 0) in the x–z plane; outside the body's radius 0.05).
    handle = np.hypot(np.linalg.norm(spheres.centres[:, [0, 2]] - [0.07, 0.0], axis=1) - 0.06,
                      spheres.centres[:, 1]) < 0.015
    assert np.any(handle & (np.linalg.norm(spheres.centres[:, :2], axis=1) > 0.05))
    assert spheres.reach == pytest.approx(
        float(np.linalg.norm(mesh.vertices - spheres.reference, axis=1).max()), rel=1e-12)


def test_a_mesh_that_is_not_watertight_is_refused_in_one_line() -> None:
    box = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-1], process=False)
    with pytest.raises(ProblemError) as error:
        inner_spheres(open_box)
    assert "watertight" in str(error.value) and "\n" not in str(error.value)
    with pytest.raises(ProblemError, match="spacing"):
        inner_spheres(box, spacing=-1.0)
    with pytest.raises(ProblemError, match="count"):
        inner_spheres(box, count=0)
    with pytest.raises(ProblemError, match="candidate centres"):
        inner_spheres(box, spacing=1e-4)


def test_a_thin_plate_gets_a_finer_grid() -> None:
    plate = trimesh.creation.box(extents=[0.06, 0.06, 0.004])
    spheres = inner_spheres(plate, count=5)
    assert spheres.spacing == pytest.approx(0.001)  # a quarter of the thickness
    assert np.all(spheres.radii <= 0.002)
    points = ball_samples(spheres, 200, seed=5)
    assert np.all(np.abs(points[:, 2]) <= 0.002) and np.all(np.abs(points[:, :2]) <= 0.03)
    # Asked for a grid whose points all lie on the faces (z = ±0.002): halved once.
    assert inner_spheres(plate, spacing=0.008, count=5).spacing == pytest.approx(0.004)


@pytest.mark.parametrize("distances", ["inner_spheres", "composite"])
def test_surface_distances_are_exact_near_the_mug(
        mug_and_spheres: tuple[trimesh.Trimesh, InnerSpheres], distances: str) -> None:
    """Both the inner balls' distances and the composite containment's are the
    exact distances to the nearest triangle, near the surface too, where
    candidate faces are close in distance."""
    from cageopt.mesh.primitives import surface_distance

    measure = surface_distances if distances == "inner_spheres" else surface_distance
    mesh, _ = mug_and_spheres
    rng = np.random.default_rng(7)
    surface, _ = trimesh.sample.sample_surface(mesh, 400, seed=7)
    points = surface[:150] + rng.normal(scale=0.004, size=(150, 3))
    exact = point_triangle_distances(points, np.asarray(mesh.triangles)).min(axis=1)
    assert np.allclose(measure(mesh, points), exact, rtol=0.0, atol=1e-15)


def test_a_centre_not_proven_inside_is_never_used(monkeypatch: pytest.MonkeyPatch) -> None:
    # Were the winding number undecided everywhere (every point too near the
    # surface for its rounding bound), there would be no ball at all.
    from cageopt.collision import SolidSide
    from cageopt.mesh import inner_spheres as module

    def undecided(points: np.ndarray, triangles: np.ndarray,
                  clearance: np.ndarray) -> SolidSide:
        none = np.zeros(len(points), dtype=bool)
        return SolidSide(inside=none, outside=none)

    monkeypatch.setattr(module, "solid_side", undecided)
    with pytest.raises(ProblemError, match="provably inside"):
        inner_spheres(trimesh.creation.box(extents=[0.1, 0.1, 0.1]), spacing=0.025)
