"""Sphere: the sound voxel test proves the paper's cage, proves the
escapes of the open hand and of the enclosure counterexample (whose paper
conditions hold), and brackets the escape radius.

Every check here uses this file's own geometry: the hand from the paper's
kinematics (docs/reference.md) and plain point–segment and point–square
distances written out below — no fcl, no cageopt.geometry.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from own_geometry import Body, paper_sphere_hand, random_walks

from cageopt import Pose, Problem, Sphere, certify, load_problem
from cageopt.problem import problem_from_dict
from cageopt.verify import Method, Verdict, verify

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE_THETA = [1.063, 0.994, 0.402]
COUNTEREXAMPLE_THETA = [2.928, 0.361, 2.29]
FINGERS, LINK, SIDE, FINGER_RADIUS, RADIUS = 4, 0.1, 0.1412, 0.01, 0.1


def paper_sphere() -> Problem:
    return load_problem(PROBLEMS / "paper_sphere.toml")


def counterexample_problem() -> Problem:
    data = paper_sphere().to_dict()
    data["hand"]["joint_limits"] = [[0.0, math.pi]] * 3
    data["object"]["position"] = [0.0, 0.0, 0.15]
    return problem_from_dict(data, name="counterexample")


class Bodies:
    """The hand at θ̄, rebuilt from docs/reference.md, with plain distances."""

    def __init__(self, theta: list[float]) -> None:
        palm_radius = SIDE / (2.0 * math.sin(math.pi / FINGERS))
        phi = 2.0 * math.pi * np.arange(FINGERS) / FINGERS
        u = np.stack([np.cos(phi), np.sin(phi), np.zeros(FINGERS)], axis=1)
        psi = np.cumsum(theta)
        rho = palm_radius + np.concatenate([[0.0], np.cumsum(LINK * np.cos(psi))])
        z = np.concatenate([[0.0], np.cumsum(LINK * np.sin(psi))])
        self.joints = rho[None, :, None] * u[:, None, :] + z[None, :, None] * np.array([0, 0, 1.])
        self.segments = [(a, b) for f in self.joints for a, b in itertools.pairwise(f)]
        self.corners = palm_radius * u  # counter-clockwise seen from +z
        self.reach = float(np.linalg.norm(self.joints, axis=2).max()) + FINGER_RADIUS

    @staticmethod
    def _segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)

    def _palm(self, points: np.ndarray) -> np.ndarray:
        """Distance to the filled square palm in z = 0."""
        inside = np.ones(len(points), dtype=bool)
        edges = []
        for i in range(FINGERS):
            a, b = self.corners[i], self.corners[(i + 1) % FINGERS]
            inside &= ((b[0] - a[0]) * (points[:, 1] - a[1])
                       - (b[1] - a[1]) * (points[:, 0] - a[0])) >= 0.0
            edges.append(self._segment(points, a, b))
        return np.where(inside, np.abs(points[:, 2]), np.min(edges, axis=0))

    def clearance(self, centres: np.ndarray, radius: float) -> np.ndarray:
        """Clearance of spheres at (M, 3) centres [m] (> 0 free)."""
        link = np.min([self._segment(centres, a, b) for a, b in self.segments], axis=0)
        return np.minimum(link - radius - FINGER_RADIUS, self._palm(centres) - radius)


def assert_escape_path_free(bodies: Bodies, path: list[Pose], start: np.ndarray,
                            radius: float) -> None:
    """The path starts at the start, ends where the sphere cannot touch the hand,
    and is collision-free: along each straight piece, samples at spacing δ
    with lower bounds c_i, c_{i+1} and c_i + c_{i+1} > δ prove it (1-Lipschitz)."""
    centres = np.array([p.position for p in path])
    np.testing.assert_allclose(centres[0], start, atol=1e-12)
    assert np.linalg.norm(centres[-1]) > bodies.reach + radius
    for a, b in itertools.pairwise(centres):
        count = max(1, math.ceil(np.linalg.norm(b - a) / 2e-4))
        points = a + np.linspace(0.0, 1.0, count + 1)[:, None] * (b - a)
        lower = bodies.clearance(points, radius)
        for k in range(count):
            # Where the samples are too close to the hand for their spacing,
            # bisect that sub-piece (the path may pass the hand by less than 2e-4).
            assert proven_free(bodies, radius, points[k], points[k + 1], lower[k],
                               lower[k + 1]), "a piece of the path is not proven free"


def proven_free(bodies: Bodies, radius: float, a: np.ndarray, b: np.ndarray, clear_a: float,
                clear_b: float, depth: int = 0) -> bool:
    """Whether the straight piece a–b is collision-free: clearances c_a + c_b > |b − a|
    prove it (1-Lipschitz); otherwise halve it, down to 2⁻³⁰ of its length."""
    if clear_a <= 0.0 or clear_b <= 0.0:
        return False
    if clear_a + clear_b > np.linalg.norm(b - a):
        return True
    if depth >= 30:
        return False
    middle = 0.5 * (a + b)
    clear_m = float(bodies.clearance(middle[None], radius)[0])
    return (proven_free(bodies, radius, a, middle, clear_a, clear_m, depth + 1)
            and proven_free(bodies, radius, middle, b, clear_m, clear_b, depth + 1))


def assert_rays_blocked(bodies: Bodies, start: np.ndarray, radius: float,
                        directions: np.ndarray) -> None:
    """No straight line from the start leaves: each ray meets a point whose
    clearance upper bound is ≤ 0 (a collision for sure)."""
    length = bodies.reach + radius + 0.05
    s = np.arange(0.0, length, 2e-4)
    for d in directions:
        assert np.any(bodies.clearance(start + s[:, None] * d, radius) <= 0.0), (
            f"free straight escape along {d}")


def test_open_hand_escape_is_proven_with_a_free_path() -> None:
    problem = paper_sphere()
    start = np.array([0.0, 0.0, 0.15])
    report = verify(problem, [0.0, 0.0, 0.0], Pose(start))
    assert report.verdict is Verdict.ESCAPES
    assert report.method is Method.CSPACE_CELLS
    assert_escape_path_free(Bodies([0.0, 0.0, 0.0]), list(report.escape_path), start, RADIUS)


def test_open_hand_escape_from_contact() -> None:
    """A sphere resting on the palm (clearance 1 µm) still gets out."""
    start = np.array([0.0, 0.0, RADIUS + 1e-6])
    report = verify(paper_sphere(), [0.3, 0.3, 0.3], Pose(start))
    assert report.verdict is Verdict.ESCAPES
    assert_escape_path_free(Bodies([0.3, 0.3, 0.3]), list(report.escape_path), start, RADIUS)


def test_nearly_open_hand_escape_is_proven_where_the_leak_is_refined() -> None:
    """The paper's sphere hand opened to 0.85 θ̄: the uniform levels leak down
    to their finest cells without a way out; refined only where the component
    leaks, the cells prove the escape. The path is free by this file's geometry."""
    theta = [0.85 * t for t in SPHERE_THETA]
    start = np.array([0.0, 0.0, 0.10731446710696461])
    report = verify(paper_sphere(), theta, Pose(start))
    assert report.verdict is Verdict.ESCAPES
    assert report.method is Method.CSPACE_CELLS
    uniform, refined = report.outcome.attempts[:2]
    assert uniform.verdict is Verdict.UNKNOWN and refined.verdict is Verdict.ESCAPES
    assert_escape_path_free(Bodies(theta), list(report.escape_path), start, RADIUS)


def test_paper_sphere_cage_is_proven() -> None:
    problem = paper_sphere()
    report = verify(problem, SPHERE_THETA)  # placed like certify places it
    assert report.verdict is Verdict.CAGED
    assert report.caged and report.escape_path == ()
    start = report.object_pose.position
    assert Bodies(SPHERE_THETA).clearance(start[None], RADIUS)[0] > 0.0  # a free start
    # r* beside it: the paper's (11) for j = 2 binds; computed here from the joints.
    d = [2.0 * abs(r) * math.sin(math.pi / 4) for r in
         np.linalg.norm(Bodies(SPHERE_THETA).joints[0, :, :2], axis=1)]
    s2 = math.sqrt(1.0 - ((d[1] - d[2]) / (2 * LINK)) ** 2)
    assert report.certified_radius is not None
    assert report.certified_radius >= 0.5 * s2 * max(d[1], d[2]) - 1e-9
    assert report.certified_radius < RADIUS


def test_enclosure_counterexample_escapes_although_the_conditions_hold() -> None:
    problem = counterexample_problem()
    certificate = certify(problem, COUNTEREXAMPLE_THETA)
    for name in ("eq12", "eq11_j2", "eq11_j3", "eq14"):  # (11)–(14) all hold
        assert certificate.conditions[name] > 0.0
    assert certificate.clearance > 0.0  # and the sphere is collision-free there
    report = verify(problem, COUNTEREXAMPLE_THETA)
    assert report.verdict is Verdict.ESCAPES
    assert_escape_path_free(Bodies(COUNTEREXAMPLE_THETA), list(report.escape_path),
                            np.array([0.0, 0.0, 0.15]), RADIUS)


def test_escape_radius_bracket() -> None:
    """lo escapes (its path re-checked here), hi is caged (rays blocked), and
    the bracket lies below the paper's radius."""
    problem = paper_sphere()
    report = verify(problem, SPHERE_THETA, threshold=True, resolution=0.005)
    assert report.escape_radius is not None
    lo, hi = report.escape_radius
    assert lo is not None and hi is not None
    assert 0.0 < lo < hi <= RADIUS
    start = report.object_pose.position
    bodies = Bodies(SPHERE_THETA)
    smaller = dataclasses.replace(problem, object=Sphere(lo))
    escape = verify(smaller, SPHERE_THETA, report.object_pose, resolution=0.005)
    assert escape.verdict is Verdict.ESCAPES
    assert_escape_path_free(bodies, list(escape.escape_path), start, lo)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(40, 3))
    assert_rays_blocked(bodies, start, hi, directions / np.linalg.norm(directions, axis=1,
                                                                        keepdims=True))


def test_proven_cages_have_no_escape_of_ours() -> None:
    """Voxel and cell soundness: starts drawn about the paper's cage; wherever
    verify proves a cage, neither a random ray nor the random walks of
    tests/own_geometry.py get out; wherever it proves an escape, its path is
    free by this file's geometry. A quarter of the starts at least are caged."""
    reached = reach.counter("test_verify_sphere: proven cages against our searches")
    own = paper_sphere_hand(SPHERE_THETA)

    @settings(max_examples=12, deadline=None, derandomize=True)
    @given(st.lists(st.floats(-0.01, 0.01), min_size=3, max_size=3),
           st.floats(-1.0, 1.0), st.floats(0.0, 2.0 * math.pi))
    def check(offset: list[float], cos_polar: float, azimuth: float) -> None:
        start = _CAGE_START + np.array(offset)
        if _CAGE_BODIES.clearance(start[None], RADIUS)[0] <= 0.0:
            return
        reached["cases"] += 1
        report = verify(paper_sphere(), SPHERE_THETA, Pose(start))
        if report.verdict is Verdict.ESCAPES:
            reached["escapes"] += 1
            assert_escape_path_free(_CAGE_BODIES, list(report.escape_path), start, RADIUS)
        elif report.verdict is Verdict.CAGED:
            reached["caged"] += 1
            sin_polar = math.sqrt(1.0 - cos_polar ** 2)
            direction = np.array([sin_polar * math.cos(azimuth),
                                  sin_polar * math.sin(azimuth), cos_polar])
            assert_rays_blocked(_CAGE_BODIES, start, RADIUS, direction[None])
            walks = random_walks(own, Body("sphere", RADIUS), start, np.array([0.0, 0.0, 1.0]),
                                 walkers=16, steps=80)
            assert not walks.escaped

    check()
    reach.require(reached, "caged")


_CAGE_BODIES = Bodies(SPHERE_THETA)
_CAGE_START = np.array([0.0, 0.0, 0.10731447])  # where certify places the paper sphere


@pytest.fixture(scope="module", autouse=True)
def _cage_start_is_proven() -> None:
    """The property test above is about a proven cage: make sure this one is."""
    report = verify(paper_sphere(), SPHERE_THETA, Pose(_CAGE_START))
    assert report.verdict is Verdict.CAGED


def test_verdicts_agree_with_brute_force() -> None:
    """Hands around the paper's cage and free starts on the axis (drawn among the
    heights where this file's geometry finds the sphere free): a proven escape
    has a free path, a proven cage blocked rays (checked with this file's
    geometry). A quarter of the hands at least get a proof."""
    reached = reach.counter("test_verify_sphere: verdicts against brute force")

    @settings(max_examples=10, deadline=None)
    @given(st.lists(st.floats(-0.3, 0.3), min_size=3, max_size=3), st.floats(0.0, 1.0))
    def check(offset: list[float], where: float) -> None:
        theta = [max(0.0, t + o) for t, o in zip(SPHERE_THETA, offset, strict=True)]
        bodies = Bodies(theta)
        heights = np.linspace(0.09, 0.25, 321)
        axis = np.stack([np.zeros_like(heights), np.zeros_like(heights), heights], axis=1)
        free = heights[bodies.clearance(axis, RADIUS) > 1e-4]
        assume(len(free) > 0)
        start = np.array([0.0, 0.0, float(free[min(int(where * len(free)), len(free) - 1)])])
        reached["cases"] += 1
        report = verify(paper_sphere(), theta, Pose(start), resolution=0.005)
        if report.verdict is Verdict.ESCAPES:
            reached["escapes"] += 1
            assert_escape_path_free(bodies, list(report.escape_path), start, RADIUS)
        elif report.verdict is Verdict.CAGED:
            reached["caged"] += 1
            directions = np.random.default_rng(1).normal(size=(20, 3))
            assert_rays_blocked(bodies, start, RADIUS,
                                directions / np.linalg.norm(directions, axis=1, keepdims=True))
        reached["proven"] = reached["escapes"] + reached["caged"]

    check()
    reach.require(reached, "proven")
