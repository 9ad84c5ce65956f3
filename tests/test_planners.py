"""The planners: the paper's RRT baseline, approach paths, their collision checks.

Collision-freedom of returned paths is judged here without fcl: the finger
links are sampled densely and their distance to the exact object computed in
closed form (sphere: point–centre; disk: point–flat disk; torus: point–core
circle), with the sampling error subtracted.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt.certificate import certify
from cageopt.collision import HandObjectCollider, clearance, exact_object_pieces
from cageopt.objects import Disk, Pose, Sphere, Torus
from cageopt.planners import PlanStatus, RRTOptions, plan, rrt, rrt_connect
from cageopt.planners.collision_models import (
    disk_polyhedron,
    paper_object_pieces,
    sphere_polyhedron,
    torus_pieces,
)
from cageopt.planners.motion import (
    certified_segment,
    default_pose,
    joints_batch,
    motion_bound,
    motion_weights,
)
from cageopt.problem import Problem, load_problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
NAMES = ("sphere", "disk", "ring")
#: Joint-space spacing of the dense resampling of a path [rad].
SPACING = 0.01


def resample(path: np.ndarray, spacing: float) -> np.ndarray:
    """The (K, L) path with extra states so that no two consecutive ones are
    more than ``spacing`` [rad] apart (every original state kept)."""
    path = np.asarray(path, dtype=float)
    out = [path[0]]
    for a, b in itertools.pairwise(path):
        pieces = max(1, math.ceil(float(np.linalg.norm(b - a)) / spacing))
        out.extend(a + (k / pieces) * (b - a) for k in range(1, pieces + 1))
    return np.array(out)


def paper(name: str) -> Problem:
    return load_problem(PROBLEMS / f"paper_{name}.toml")


# ---------------------------------------------------------------- fcl-independent geometry


def object_distance(problem: Problem, pose: Pose, points: np.ndarray) -> np.ndarray:
    """Exact distance [m] from (n, 3) palm-frame points to the object's surface
    (negative inside a sphere or the torus tube), in closed form."""
    local = (points - pose.position) @ pose.rotation  # palm → object frame
    obj = problem.object
    if isinstance(obj, Sphere):
        return np.linalg.norm(local, axis=1) - obj.radius
    radial = np.hypot(local[:, 0], local[:, 1])
    if isinstance(obj, Disk):
        return np.hypot(np.maximum(radial - obj.radius, 0.0), local[:, 2])
    assert isinstance(obj, Torus)
    return np.hypot(radial - obj.core_radius, local[:, 2]) - 0.5 * obj.tube_diameter


def segment_clear(problem: Problem, pose: Pose, a: np.ndarray, b: np.ndarray,
                  radius: float) -> bool:
    """Whether every point of the segment a–b is farther than ``radius`` [m]
    from the object: Lipschitz branch and bound on the segment parameter (the
    distance changes at most |b − a| per unit of it), so the answer is exact
    up to intervals of 1e-12 m."""
    length = float(np.linalg.norm(b - a))
    edges = np.linspace(0.0, 1.0, 65)
    lo, hi = edges[:-1], edges[1:]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        gap = object_distance(problem, pose, a + mid[:, None] * (b - a)) - radius
        if np.any(gap <= 0.0):
            return False
        undecided = gap - 0.5 * length * (hi - lo) <= 0.0
        if not undecided.any():
            return True
        lo, hi, mid = lo[undecided], hi[undecided], mid[undecided]
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        if length * float((hi - lo).max()) < 1e-12:
            return False
    return False


def state_is_free(problem: Problem, pose: Pose, theta: np.ndarray) -> bool:
    """Whether the hand (capsule links of radius finger_radius, and the palm)
    keeps clear of the object at θ̄, decided without fcl."""
    hand = problem.hand
    joints = hand.joint_positions(theta)
    for finger in joints:
        for a, b in itertools.pairwise(finger):
            if not segment_clear(problem, pose, a, b, hand.finger_radius):
                return False
    if hand.fingers == 2:  # the palm segment
        return segment_clear(problem, pose, hand.palm_vertices[0], hand.palm_vertices[1], 0.0)
    # Sphere and disk centred on the palm axis above the palm polygon, the disk
    # parallel to it: the palm is nearest straight below, at the height h (− r).
    assert np.allclose(pose.position[:2], 0.0) and pose.position[2] > 0.0
    below = pose.position[2] - (problem.object.size if isinstance(problem.object, Sphere) else 0)
    return bool(below > 0.0)


def assert_path_free(problem: Problem, pose: Pose, path: np.ndarray) -> None:
    dense = resample(path, SPACING)
    for k, theta in enumerate(dense):
        assert state_is_free(problem, pose, theta), f"state {k} of {len(dense)} touches"


@pytest.mark.parametrize("name", NAMES)
def test_the_fcl_free_judge_agrees_with_fcl(name: str) -> None:
    # The judge above must be able to say "touches": on random configurations
    # it agrees with the certificate's fcl clearance wherever that is not ~0.
    problem = paper(name)
    pose = default_pose(problem)
    rng = np.random.default_rng(7)
    verdicts = []
    for theta in rng.uniform(0.0, 1.5708, size=(30, 3)):
        gap, _ = clearance(problem.hand, problem.hand.joint_positions(theta), problem.object, pose)
        if abs(gap) > 1e-3:  # the ring's fcl model is up to 2·deviation ≈ 1e-4 m conservative
            verdicts.append((state_is_free(problem, pose, theta), gap > 0))
    assert all(ours == theirs for ours, theirs in verdicts)
    assert {theirs for _, theirs in verdicts} == {True, False}


# --------------------------------------------------------------------------- kinematics, bound


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-1.6, 3.2), min_size=3, max_size=3))
def test_batched_joint_positions_match_the_hand(theta: list[float]) -> None:
    hand = paper("sphere").hand
    assert np.allclose(joints_batch(hand, np.array([theta]))[0], hand.joint_positions(theta))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.0, 1.5708), min_size=3, max_size=3),
       st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_motion_bound_covers_every_joint_displacement(start: list[float],
                                                      delta: list[float]) -> None:
    # Along the segment every joint (hence, by linearity within a link, every
    # axis point) stays within Σ_j (l_j + … + l_L)|Δθ_j| of where it started.
    hand = paper("sphere").hand
    a, d = np.array(start), np.array(delta)
    weights = np.array([0.3, 0.2, 0.1])  # l = 0.1 each: W_j = Σ_{k ≥ j} l_k
    assert np.allclose(motion_weights(hand), weights)
    origin = hand.joint_positions(a)
    moved = max(np.linalg.norm(hand.joint_positions(a + s * d) - origin, axis=-1).max()
                for s in np.linspace(0.0, 1.0, 41))
    assert moved <= float(np.abs(d) @ weights) + 1e-12
    assert motion_bound(motion_weights(hand), d) == pytest.approx(float(np.abs(d) @ weights))


# -------------------------------------------------------------------------- collision models


@pytest.mark.parametrize("name", NAMES)
def test_collider_agrees_with_the_certificate_clearance(name: str) -> None:
    problem = paper(name)
    pose = default_pose(problem)
    collider = HandObjectCollider(problem.hand, exact_object_pieces(problem.object, pose))
    rng = np.random.default_rng(3)
    for theta in rng.uniform(0.0, 1.5708, size=(40, 3)):
        joints = problem.hand.joint_positions(theta)
        reference, _ = clearance(problem.hand, joints, problem.object, pose)
        assert collider.clearance(joints) == pytest.approx(reference, abs=1e-6)
        assert collider.collides(joints) == (reference <= 0.0)


def test_paper_polyhedra_have_the_papers_face_counts() -> None:
    vertices, faces = sphere_polyhedron(0.1)
    assert len(faces) == 64
    assert np.allclose(np.linalg.norm(vertices, axis=1), 0.1)  # inscribed: vertices on it
    vertices, faces = disk_polyhedron(0.1)
    rim = vertices[:12]
    assert len(rim) == 12 and np.allclose(np.hypot(rim[:, 0], rim[:, 1]), 0.1)
    torus = Torus(0.3, 0.1)
    pieces = torus_pieces(torus)
    # 12 pieces along the core, each bounded by 12 side quads: 144 surface faces.
    assert len(pieces) == 12 and all(p.shape == (24, 3) for p in pieces)
    points = np.concatenate(pieces)
    tube = np.hypot(np.hypot(points[:, 0], points[:, 1]) - 0.1, points[:, 2])
    assert np.allclose(tube, 0.05)
    # The convex pieces stand for the solid: a finger inside the tube collides.
    problem = paper("ring")
    pose = Pose(np.zeros(3))
    collider = HandObjectCollider(problem.hand, paper_object_pieces(torus, pose), "cylinder")
    inside = np.zeros((2, 4, 3))
    inside[:, :, 0] = [[0.1, 0.1001, 0.1002, 0.1003], [-0.1, -0.1001, -0.1002, -0.1003]]
    assert collider.collides(inside)


# -------------------------------------------------------------------------------------- RRT


@pytest.mark.parametrize("name", NAMES)
def test_rrt_reaches_a_certified_cage_along_a_free_path(name: str) -> None:
    problem = paper(name)
    result = rrt(problem, seed=1, options=RRTOptions(max_iterations=2000, time_limit=60.0))
    assert result.status is PlanStatus.CAGED
    assert np.array_equal(result.path[0], problem.start_theta)
    pose = result.object_pose
    assert certify(problem, result.theta, pose).caged
    assert_path_free(problem, pose, result.path)
    steps = np.linalg.norm(np.diff(result.path, axis=0), axis=1)
    assert steps.max() <= 0.1 + 1e-12  # the bounded step of Sec. V, step 4
    stats = result.stats
    assert stats.nodes >= len(result.path) and stats.collision_checks > 0
    assert stats.path_certified is True and stats.certify_calls >= 1
    # Only a disk needs a proof; the goal test counts the ones it ran.
    assert (stats.proofs >= 1) == (name == "disk")
    assert stats.proofs + stats.proofs_skipped <= stats.certify_calls


@pytest.mark.parametrize("name", NAMES)
def test_rrt_with_the_papers_polyhedra_ends_in_a_certified_cage_along_a_free_path(
        name: str) -> None:
    # The polyhedra are inscribed (optimistic): the path must still be free for
    # the exact bodies, judged here without fcl.
    problem = paper(name)
    result = rrt(problem, seed=2, options=RRTOptions(max_iterations=2000, geometry="paper"))
    assert result.status is PlanStatus.CAGED and result.geometry == "paper"
    assert certify(problem, result.theta, result.object_pose).caged
    assert np.array_equal(result.path[0], problem.start_theta)
    assert result.stats.path_certified is True
    assert_path_free(problem, result.object_pose, result.path)


@pytest.mark.parametrize("seed", [1, 6])
def test_paper_polyhedra_ring_never_reports_caged_on_an_unproven_path(seed: int) -> None:
    # With seeds 1 and 6 the polyhedral ring's RRT path cuts through
    # the true torus (−6.6 mm, −7.0 mm). Without repair that must be
    # PATH_NOT_CERTIFIED (exit 1, caged false) with the goal still a cage;
    # with repair, CAGED only along a path free for the exact bodies.
    problem = paper("ring")
    options = RRTOptions(max_iterations=2000, geometry="paper", repair=False)
    raw = rrt(problem, seed=seed, options=options)
    dense = resample(raw.path, 0.002)
    assert not all(state_is_free(problem, raw.object_pose, theta) for theta in dense)
    assert raw.status is PlanStatus.PATH_NOT_CERTIFIED and raw.status.exit_code == 1
    assert not raw.caged and raw.goal_certified
    assert raw.stats.path_certified is False
    assert certify(problem, raw.theta, raw.object_pose).caged
    payload = raw.to_json()
    assert payload["caged"] is False and payload["goal_certified"] is True
    assert payload["status"] == "path_not_certified"

    fixed = rrt(problem, seed=seed, options=RRTOptions(max_iterations=2000, geometry="paper"))
    assert fixed.status in (PlanStatus.CAGED, PlanStatus.PATH_NOT_CERTIFIED)
    if fixed.caged:
        assert fixed.stats.path_certified is True and fixed.stats.extra["path_repaired"]
        assert np.array_equal(fixed.path[0], problem.start_theta)
        assert np.array_equal(fixed.theta, raw.theta)  # the same cage, a new way there
        assert_path_free(problem, fixed.object_pose, fixed.path)
    assert fixed.status is PlanStatus.CAGED  # the repair is cheap here; it must succeed


def test_rrt_is_reproducible() -> None:
    problem = paper("sphere")
    a = rrt(problem, seed=4, options=RRTOptions(max_iterations=500))
    b = rrt(problem, seed=4, options=RRTOptions(max_iterations=500))
    assert len(a.path) > 2 and np.array_equal(a.path, b.path)  # a real search (26 nodes)


def test_blocked_problem_ends_with_no_cage_within_budget() -> None:
    # A sphere of radius 0.01 m with the paper's hand: eq. (12) needs
    # r > s_1 d_1 / (2 + s_1 (d_1 − d_2)/l_1) with d_1 = palm side = 0.1412,
    # which is ≥ 0.707 · 0.1412 / 3.42 ≈ 0.029 m for any θ̄ — never below 0.01.
    data = paper("sphere").to_dict()
    data["object"]["radius"] = 0.01
    from cageopt.problem import problem_from_dict

    problem = problem_from_dict(data, "tiny_sphere")
    result = rrt(problem, seed=0, options=RRTOptions(max_iterations=300, time_limit=20.0))
    assert result.status is PlanStatus.NO_CAGE_WITHIN_BUDGET
    assert result.status.exit_code == 1
    assert result.certificate is None and not result.caged
    assert result.stats.iterations == 300 and result.stats.certify_calls == 0


def test_start_in_collision_is_reported() -> None:
    problem = paper("sphere")
    through_palm = Pose(np.array([0.0, 0.0, 0.05]))
    result = rrt(problem, object_pose=through_palm, options=RRTOptions(max_iterations=50))
    assert result.status is PlanStatus.START_IN_COLLISION and result.stats.iterations == 0


# ---------------------------------------------------------------- approach paths, RRT-Connect


def test_certified_segment_is_sound() -> None:
    problem = paper("sphere")
    pose = default_pose(problem)
    hand = problem.hand
    collider = HandObjectCollider(hand, exact_object_pieces(problem.object, pose))
    weights = motion_weights(hand)
    rng = np.random.default_rng(5)
    proven = 0
    for _ in range(25):
        a, b = rng.uniform(0.0, 1.5708, size=(2, 3))
        if certified_segment(collider, hand, weights, a, b).free:
            proven += 1
            assert_path_free(problem, pose, np.array([a, b]))
    assert proven > 0


def test_rrt_connect_goes_around_an_obstacle() -> None:
    # Joint space [0, 1]^3 with a slab 0.4 < x < 0.6 that leaves only the
    # window y > 0.8 open; edges are tested exactly (segment vs box).
    def blocked(p: np.ndarray) -> bool:
        return bool(0.4 < p[0] < 0.6 and p[1] <= 0.8)

    def edge_free(a: np.ndarray, b: np.ndarray) -> bool:
        return not any(blocked(a + s * (b - a)) for s in np.linspace(0.0, 1.0, 200))

    start, goal = np.array([0.1, 0.1, 0.5]), np.array([0.9, 0.1, 0.5])
    found = rrt_connect(start, goal, edge_free, np.zeros(3), np.ones(3),
                        rng=np.random.default_rng(0), step_size=0.1, max_iterations=5000)
    assert found.path is not None
    assert np.array_equal(found.path[0], start) and np.array_equal(found.path[-1], goal)
    assert all(edge_free(a, b) for a, b in itertools.pairwise(found.path))
    assert max(p[1] for p in found.path) > 0.8  # it went through the window


@pytest.mark.parametrize("name", NAMES)
def test_plan_optimise_ends_at_the_synthesised_optimum(name: str) -> None:
    from cageopt.synthesis import synthesize

    problem = paper(name)
    optimum = synthesize(problem, starts=8, seed=0)
    result = plan(problem, "optimise", seed=0)
    assert result.status is PlanStatus.CAGED and optimum.theta is not None
    assert np.allclose(result.theta, optimum.theta, atol=1e-9)
    assert np.array_equal(result.path[0], problem.start_theta)
    assert result.certificate is not None and result.certificate.caged
    assert certify(problem, result.theta, result.object_pose).caged
    assert result.stats.path_certified is True
    assert_path_free(problem, result.object_pose, result.path)


def _tiny_sphere() -> Problem:
    data = paper("sphere").to_dict()
    data["object"]["radius"] = 0.01  # blocked: the run would go on to its budget
    from cageopt.problem import problem_from_dict

    return problem_from_dict(data, "tiny_sphere")


def _fake_clock(monkeypatch: pytest.MonkeyPatch, step: float) -> None:
    """The RRT's clock advances ``step`` seconds at every reading."""
    import importlib

    rrt_module = importlib.import_module("cageopt.planners.rrt")  # (`rrt` is also the function)
    readings = iter(range(10**9))
    monkeypatch.setattr(rrt_module, "clock", lambda: step * next(readings))


def test_ctrl_c_returns_the_tree_so_far(monkeypatch: pytest.MonkeyPatch) -> None:
    _fake_clock(monkeypatch, 0.05)
    seen: list[int] = []

    def interrupt(iterations: int, nodes: int, elapsed: float) -> None:
        seen.append(iterations)
        raise KeyboardInterrupt

    problem = _tiny_sphere()
    result = rrt(problem, options=RRTOptions(max_iterations=5000), progress=interrupt)
    assert result.status is PlanStatus.INTERRUPTED
    assert result.stats.iterations == seen[0] > 0 and result.stats.nodes > 1
    assert np.array_equal(result.path[0], problem.start_theta) and len(result.path) > 1


@pytest.mark.parametrize("step", [0.01, 0.3, 1.1])
def test_rrt_progress_comes_by_time_not_by_iterations(monkeypatch: pytest.MonkeyPatch,
                                                      step: float) -> None:
    """Whatever an iteration costs (here ``step`` s of a fake clock, read once
    per iteration), the callback comes every PROGRESS_INTERVAL seconds."""
    from cageopt.planners.rrt import PROGRESS_INTERVAL

    _fake_clock(monkeypatch, step)
    calls: list[tuple[int, float]] = []
    rrt(_tiny_sphere(), options=RRTOptions(max_iterations=600, time_limit=1e6),
        progress=lambda iterations, nodes, elapsed: calls.append((iterations, elapsed)))
    times = [0.0] + [elapsed for _, elapsed in calls]
    assert len(calls) >= 1
    gaps = np.diff(times)
    assert np.all(gaps >= PROGRESS_INTERVAL - 1e-9)
    assert np.all(gaps < PROGRESS_INTERVAL + 2 * step + 1e-9)  # none is skipped
    # The iterations between two calls follow the cost of one: about the interval over it.
    counts = np.diff([0] + [iterations for iterations, _ in calls])
    assert abs(counts[0] - PROGRESS_INTERVAL / step) <= 2


def test_the_goal_proves_only_margin_records_and_retries_the_skipped(monkeypatch) -> None:
    # The paper's own disk θ̄ needs about 0.2 M cells: with 1,000 its proof fails.
    from cageopt.planners import goal as goals

    problem = paper("disk")
    theta = np.array([0.991, 1.240, 1.276])
    pose = certify(problem, theta).object_pose
    margin = certify(problem, theta, pose, prove=False).margin
    monkeypatch.setattr(goals, "GOAL_PROOF_CELLS", 1000)
    counters = goals.GoalCounters()
    test = goals.caging_goal(problem, pose, counters)
    # The first candidate is not proven: its margin is the first record.
    assert test(theta) is None
    assert counters.candidates == 1 and counters.proofs == 0 and counters.skipped == 1
    assert counters.failed_margin == pytest.approx(margin)
    # The same candidate again: its margin is no record, so no proof runs ...
    for _ in range(goals.RETRY_EVERY - 2):
        assert test(theta) is None
    assert counters.proofs == 0 and counters.skipped == goals.RETRY_EVERY - 1
    # ... but every RETRY_EVERY-th skipped one is proven anyway (and fails here).
    assert test(theta) is None
    assert counters.proofs == 1 and counters.skipped == goals.RETRY_EVERY
    # With cells enough: the hand opened to 0.95 θ̄ first (a smaller margin, not
    # proven), then θ̄ (a record), proven caged at once.
    monkeypatch.setattr(goals, "GOAL_PROOF_CELLS", 600_000)
    fresh = goals.GoalCounters()
    found = goals.caging_goal(problem, pose, fresh)
    opened = certify(problem, 0.95 * theta, pose, prove=False)
    assert 0.0 < opened.margin < margin
    assert found(0.95 * theta) is None and fresh.proofs == 0
    cage = found(theta)
    assert cage is not None and cage.caged and fresh.proofs == 1 and fresh.skipped == 1
    # With a margin floor the first candidate is proven: such candidates are rare.
    floored = goals.GoalCounters()
    cage = goals.caging_goal(problem, pose, floored, min_margin=0.5 * margin)(theta)
    assert cage is not None and cage.caged and floored.proofs == 1 and floored.skipped == 0
