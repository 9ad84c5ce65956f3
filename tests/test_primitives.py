"""Primitives contained in meshes, and composite cages through them.

Expected values come from the shapes' own geometry (half the smallest box
extent, a polygon's apothem, the torus the mug was built from); containment is
re-checked with methods other than the code's: a brute-force point–triangle
distance written here and trimesh's ray-parity ``contains``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt import enclosure
from cageopt.errors import ProblemError
from cageopt.mesh import primitives
from cageopt.mesh.composite import REFINE_TOL, certify_composite, synthesize_composite
from cageopt.mesh_objects import load as meshes
from cageopt.objects import Disk, Sphere, Torus
from cageopt.problem import load_problem
from cageopt.synthesis import Status

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def brute_distance(point: np.ndarray, mesh: trimesh.Trimesh) -> float:
    """Exact distance from a point to a triangle mesh, by brute force: the
    plane distance where the projection falls inside a triangle, else the
    nearest edge point."""
    tri = np.asarray(mesh.triangles)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    height = np.einsum("ij,ij->i", point - a, n)
    foot = point - height[:, None] * n
    # Barycentric sign test of the foot against each edge.
    inside = np.ones(len(tri), dtype=bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(q - p, foot - p), n) >= 0.0
    best = np.where(inside, np.abs(height), np.inf)
    for p, q in ((a, b), (b, c), (c, a)):
        t = np.clip(np.einsum("ij,ij->i", point - p, q - p)
                    / np.einsum("ij,ij->i", q - p, q - p), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(point - (p + t[:, None] * (q - p)), axis=1))
    return float(best.min())


def test_cuboid_inscribed_sphere_has_radius_of_half_the_smallest_side() -> None:
    extents = np.array([0.2, 0.3, 0.4])
    fitted = primitives.inscribed_sphere(meshes.cuboid(extents))
    assert isinstance(fitted.primitive, Sphere)
    assert fitted.method == "chebyshev-lp"
    assert fitted.primitive.radius == pytest.approx(0.1, abs=1e-7)
    # The centre is inside, and the sphere too: every face at least r away.
    centre = fitted.pose.position
    assert np.all(np.abs(centre) <= extents / 2 - fitted.primitive.radius + 1e-7)
    assert abs(centre[0]) < 1e-6  # the 0.2 side pins x
    assert meshes.cuboid(extents).contains(centre[None])[0]


@settings(max_examples=12, deadline=None)
@given(st.lists(st.floats(0.02, 0.5), min_size=3, max_size=3))
def test_box_chebyshev_radius_is_half_its_smallest_extent(extents: list[float]) -> None:
    fitted = primitives.inscribed_sphere(meshes.cuboid(extents))
    assert fitted.primitive.size == pytest.approx(min(extents) / 2, rel=1e-6)
    assert fitted.slack >= 0.0


def test_nonconvex_mesh_contains_its_fitted_sphere_by_exact_distance() -> None:
    mug = meshes.mug(sections=48)
    fitted = primitives.inscribed_sphere(mug)
    assert fitted.method == "sampled+nelder-mead"  # the mug is not convex
    centre, radius = fitted.pose.position, fitted.primitive.size
    assert mug.contains(centre[None])[0]
    assert brute_distance(centre, mug) >= radius
    # The largest ball is the body's: a 48-gon prism of circumradius 0.05 has apothem
    # 0.05 cos(π/48), and is 0.16 tall, so the body limits the radius.
    assert radius == pytest.approx(0.05 * math.cos(math.pi / 48), abs=2e-4)


def test_flat_ellipsoid_contains_its_disk() -> None:
    body = meshes.ellipsoid([0.11, 0.11, 0.03], subdivisions=3)
    fitted = primitives.inscribed_disk(body)
    assert isinstance(fitted.primitive, Disk)
    normal = fitted.pose.rotation[:, 2]
    assert abs(abs(normal[2]) - 1.0) < 1e-9  # the thin axis
    radius = fitted.primitive.radius
    # The equator of the polyhedron is a polygon inscribed in the 0.11 circle.
    assert 0.11 * 0.97 < radius <= 0.11
    angles = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    rim = fitted.pose.apply(0.999 * radius * np.stack(
        [np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1))
    assert body.contains(rim).all()


def test_mug_handle_gives_the_torus_it_was_built_from() -> None:
    shape = meshes.MugShape()
    mug = meshes.mug(shape, sections=48)
    fitted = primitives.handle_ring(mug)
    torus = fitted.primitive
    assert isinstance(torus, Torus)
    assert torus.core_radius == pytest.approx(shape.handle_radius, rel=0.02)
    # The handle is trimesh's torus of 48 major and 24 minor sections, its
    # vertices on the true surface (core a = 0.06 m, tube r = 0.015 m). Its
    # faces cut into the true tube by at most r(1 − cos(π/24)) across the tube
    # and a(1 − cos(π/48)) along the core; the fit gives up π·a/RING_SAMPLES
    # (its Lipschitz bound) and 1e-5 m more. Above: a section through a ring of
    # vertices is a 24-gon of inradius r·cos(π/24), which no circle through it
    # can exceed. (manifold3d 4.0.0 once left the search at 25.3 mm, 1.96 mm
    # off the handle's plane of symmetry.)
    a, r = shape.handle_radius, shape.handle_tube
    lower = r * math.cos(math.pi / 24) - a * (1 - math.cos(math.pi / 48)) \
        - math.pi * a / primitives.RING_SAMPLES - 1e-5
    assert 2 * lower <= torus.tube_diameter <= 2 * r * math.cos(math.pi / 24)
    assert fitted.pose.position == pytest.approx([shape.handle_offset, 0.0, 0.0], abs=1e-4)
    # Points of the torus surface itself lie inside the mug.
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 48, endpoint=False),
                       np.linspace(0, 2 * np.pi, 12, endpoint=False))
    r, a = 0.999 * torus.tube_diameter / 2, torus.core_radius
    local = np.stack([(a + r * np.cos(v)) * np.cos(u), (a + r * np.cos(v)) * np.sin(u),
                      r * np.sin(v)], axis=-1).reshape(-1, 3)
    assert mug.contains(fitted.pose.apply(local)).all()


def test_ring_needs_a_handle() -> None:
    assert primitives.genus(meshes.cuboid([0.1, 0.1, 0.1])) == 0
    with pytest.raises(ProblemError, match="handle"):
        primitives.handle_ring(meshes.cuboid([0.1, 0.1, 0.1]))


def test_containment_slack_refuses_a_sphere_too_big() -> None:
    box = meshes.cuboid([0.2, 0.2, 0.2])
    fitted = primitives.inscribed_sphere(box)
    bigger = primitives.FittedPrimitive(Sphere(0.11), fitted.pose, "test", 0.0)
    assert primitives.containment_slack(box, bigger) == pytest.approx(-0.01, abs=1e-9)


def test_mug_example_is_a_certified_composite_cage() -> None:
    problem = load_problem(PROBLEMS / "mug.toml")
    result = synthesize_composite(problem, starts=4)
    assert result.status is Status.CAGED
    cert = result.certificate
    assert cert is not None and cert.caged
    assert cert.primitive_certificate.caged  # step 1
    assert abs(cert.primitive_certificate.enclosure) == 1  # linked with the hand loop
    assert cert.containment >= 0.0  # step 2
    assert cert.mesh_clearance > 0.0 and cert.hand_outside  # step 3
    assert len(cert.argument) == 3
    # Step 3 again, independently: every link axis point is outside the mug and
    # farther than the finger radius from its surface (trimesh, brute force).
    pose = cert.object_pose
    joints = problem.hand.joint_positions(cert.theta)
    t = np.linspace(0.0, 1.0, 9)[:, None]
    points = np.concatenate([a + t * (b - a) for a, b in
                             zip(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                                 strict=True)])
    local = (points - pose.position) @ pose.rotation
    mug = problem.object.mesh
    assert not mug.contains(local).any()
    nearest = min(brute_distance(p, mug) for p in local)
    assert nearest > problem.hand.finger_radius


def test_composite_search_keeps_the_mesh_free_cage_of_most_margin() -> None:
    """The ellipsoid touches the hand at the primitive's own optimum; the search
    must end with a mesh-free cage whose clearance is within the refinement
    tolerance of one that touched, and report the best margin it certified."""
    problem = load_problem(PROBLEMS / "ellipsoid.toml")
    result = synthesize_composite(problem)
    assert result.status is Status.CAGED
    free = [a for a in result.attempts if a.caged]
    touched = [a for a in result.attempts if a.primitive_status is Status.CAGED and not a.caged]
    assert all(a.status is Status.NOT_CERTIFIED for a in touched)
    assert free and touched and not result.attempts[0].caged
    assert result.margin == max(a.margin for a in free)
    tightest = min(a.clearance_min for a in free)
    below = max(a.clearance_min for a in touched if a.clearance_min < tightest)
    assert tightest - below <= REFINE_TOL + 1e-12
    # The answer, re-checked from scratch: the composite certificate holds.
    again = certify_composite(problem, result.theta, result.object_pose, result.fitted)
    assert again.caged and again.margin == pytest.approx(result.margin, abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3))
def test_winding_numbers_of_a_box_match_its_inequalities(point: list[float]) -> None:
    # Inside the 0.2 x 0.3 x 0.4 box exactly when |x_k| < extents_k / 2.
    extents = np.array([0.2, 0.3, 0.4])
    p = np.array(point)
    margin = float(np.min(extents / 2 - np.abs(p)))
    if abs(margin) < 1e-6:
        return  # on the surface: tested below
    triangles = np.asarray(meshes.cuboid(extents).triangles)
    expected = 1.0 if margin > 0 else 0.0
    assert enclosure.winding_numbers(p[None], triangles)[0] == pytest.approx(expected, abs=1e-9)
    assert enclosure.winding_number(p, triangles) == pytest.approx(expected, abs=1e-9)


def test_winding_numbers_are_nan_on_the_surface_so_neither_inside_nor_outside() -> None:
    box = meshes.cuboid([0.2, 0.2, 0.2])
    points = np.array([[0.1, 0.02, -0.03], [0.0, 0.0, 0.0], [0.5, 0.0, 0.0]])  # face, in, out
    numbers = enclosure.winding_numbers(points, np.asarray(box.triangles), chunk=2)
    assert np.isnan(numbers[0])
    assert numbers[1:] == pytest.approx([1.0, 0.0], abs=1e-9)
    assert primitives.inside(box, points).tolist() == [False, True, False]


def test_point_segment_distance_by_hand() -> None:
    # Segment from (0,0,0) to (1,0,0), and a zero-length one at (0,50,0).
    segments = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]],
                         [[0.0, 50.0, 0.0], [0.0, 50.0, 0.0]]])
    points = np.array([[0.5, 3.0, 4.0],    # above the middle: sqrt(3² + 4²)
                       [-3.0, 0.0, 4.0],   # beyond the start: to (0,0,0)
                       [0.0, 50.5, 0.0]])  # next to the degenerate piece
    expected = [5.0, 5.0, 0.5]
    assert primitives.point_segment_distance(points, segments) == pytest.approx(expected)
    assert primitives.point_segment_distance(points, np.zeros((0, 2, 3))).tolist() == [np.inf] * 3
