"""Disk and ring: the SE(3) escape planner finds the escapes there
are (re-checked here), never calls the absence of one a cage, and the ring's
linking number agrees with a Gauss integral computed in this file.

The geometry is this file's own: the hand from the paper's kinematics, point
samples of the ring's core and the disk with their covering radii, and
scipy's Slerp for the motion between poses — no fcl, no cageopt.geometry.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from own_geometry import gauss_linking
from scipy.spatial.transform import Rotation, Slerp

from cageopt import Pose, Problem, load_problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.placement import place_object
from cageopt.proofs import Budget, clearance_bound
from cageopt.proofs import budget as budgets
from cageopt.verify import Method, Verdict, verify

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
RING_THETA = [0.914, 1.069, 0.669]
DISK_THETA = [0.991, 1.240, 1.276]
UPRIGHT = [0.7071068, 0.0, 0.7071068, 0.0]
FINGER_RADIUS = 0.01
CORE_RADIUS, TUBE_RADIUS, DISK_RADIUS = 0.1, 0.05, 0.1


def problem(name: str) -> Problem:
    return load_problem(PROBLEMS / f"paper_{name}.toml")


def hand_joints(fingers: int, palm_radius: float, link: float, theta: list[float]) -> np.ndarray:
    """(N, L+1, 3) joints (docs/reference.md, eqs. 9–10)."""
    phi = 2.0 * math.pi * np.arange(fingers) / fingers
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(fingers)], axis=1)
    psi = np.cumsum(theta)
    rho = palm_radius + np.concatenate([[0.0], np.cumsum(link * np.cos(psi))])
    z = np.concatenate([[0.0], np.cumsum(link * np.sin(psi))])
    return rho[None, :, None] * u[:, None, :] + z[None, :, None] * np.array([0.0, 0.0, 1.0])


def ring_joints(theta: list[float]) -> np.ndarray:
    return hand_joints(2, 0.1, 0.1, theta)


def disk_joints(theta: list[float]) -> np.ndarray:
    return hand_joints(4, 0.113 / (2.0 * math.sin(math.pi / 4)), 0.08, theta)


def point_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)


def links(joints: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(f[j], f[j + 1]) for f in joints for j in range(len(f) - 1)]


def ring_core(pose: Pose, count: int = 2000) -> tuple[np.ndarray, float]:
    """Samples of the core circle (local x–y plane) and their covering radius."""
    a = 2.0 * math.pi * np.arange(count) / count
    local = CORE_RADIUS * np.stack([np.cos(a), np.sin(a), np.zeros(count)], axis=1)
    return pose.apply(local), 2.0 * CORE_RADIUS * math.sin(math.pi / (2 * count))


def ring_bounds(joints: np.ndarray, pose: Pose) -> tuple[float, float]:
    """(lower, upper) bounds on the ring's clearance: tube around the core,
    capsule links and the palm segment between the finger bases."""
    core, cover = ring_core(pose)
    near = min(float(point_segment(core, a, b).min()) - FINGER_RADIUS
               for a, b in links(joints))
    near = min(near, float(point_segment(core, joints[0, 0], joints[1, 0]).min()))
    return near - cover - TUBE_RADIUS, near - TUBE_RADIUS


def disk_samples(pose: Pose, spacing: float) -> tuple[np.ndarray, float]:
    """Points of the disk on rings spaced ``spacing``; every disk point is within
    ``spacing`` of one (radially within spacing/2, along the ring within spacing/2)."""
    points = [np.zeros((1, 3))]
    for radius in np.arange(spacing, DISK_RADIUS + 0.5 * spacing, spacing):
        radius = min(radius, DISK_RADIUS)
        count = max(8, math.ceil(2.0 * math.pi * radius / spacing))
        a = 2.0 * math.pi * np.arange(count) / count
        points.append(radius * np.stack([np.cos(a), np.sin(a), np.zeros(count)], axis=1))
    return pose.apply(np.concatenate(points)), spacing


def disk_lower_bound(joints: np.ndarray, pose: Pose) -> float:
    """Lower bound on the disk's clearance: disk samples against the capsule links
    and the square palm (each exact from a sample), less the samples' cover."""
    spacing = 0.002
    points, cover = disk_samples(pose, spacing)
    near = min(float(point_segment(points, a, b).min()) - FINGER_RADIUS
               for a, b in links(joints))
    palm = joints[:, 0]
    inside = np.ones(len(points), dtype=bool)
    edges = []
    for i in range(len(palm)):
        a, b = palm[i], palm[(i + 1) % len(palm)]
        inside &= ((b[0] - a[0]) * (points[:, 1] - a[1])
                   - (b[1] - a[1]) * (points[:, 0] - a[0])) >= 0.0
        edges.append(point_segment(points, a, b))
    to_palm = np.where(inside, np.abs(points[:, 2]), np.min(edges, axis=0))
    return min(near, float(to_palm.min())) - cover


def assert_path_free(path: list[Pose], bound, rho: float, joints: np.ndarray) -> None:
    """Each segment (linear position, slerp) cut into pieces of motion δ ≤ 1 mm:
    lower bounds c_i + c_{i+1} > δ prove every piece free (every object point
    moves at most |Δp| + ρ φ along it). The path ends outside the hand's ball."""
    for a, b in itertools.pairwise(path):
        rotations = Rotation.from_quat(np.array([a.quaternion, b.quaternion]),
                                       scalar_first=True)
        angle = float((rotations[0].inv() * rotations[1]).magnitude())
        motion = float(np.linalg.norm(b.position - a.position)) + rho * angle
        count = max(1, math.ceil(motion / 1e-3))
        s = np.linspace(0.0, 1.0, count + 1)
        turn = Slerp([0.0, 1.0], rotations)(s).as_quat(scalar_first=True)
        poses = [Pose(a.position + si * (b.position - a.position), q)
                 for si, q in zip(s, turn, strict=True)]
        lower = np.array([bound(joints, p) for p in poses])
        assert np.all(lower[:-1] + lower[1:] > motion / count), "path piece not proven free"
    reach = float(np.linalg.norm(joints, axis=2).max()) + FINGER_RADIUS
    assert np.linalg.norm(path[-1].position) > reach + rho


def test_ring_cage_is_linked_and_proven_by_linking() -> None:
    pose = Pose(np.array([0.0, 0.0, 0.2]), np.array(UPRIGHT))
    report = verify(problem("ring"), RING_THETA, pose, budget=300, seed=0)
    joints = ring_joints(RING_THETA)
    loop = np.concatenate([joints[0], joints[1][::-1]])
    core, _ = ring_core(pose, 512)
    expected = round(gauss_linking(loop, core))
    assert abs(expected) == 1
    assert report.linking_number == expected
    # 300 cells are far too few for the cells, but the linking argument needs none
    # (linked, tip gap below 2 (tube + finger radius)): a proven cage.
    assert report.method is Method.LINKING
    assert report.verdict is Verdict.CAGED
    assert report.escape_path == ()
    assert report.cells is None
    assert report.to_json()["stats"]["linking"]["linking_number"] == expected


def test_optimiser_ring_cage_is_linked_and_proven_by_linking() -> None:
    synthesis = pytest.importorskip("cageopt.synthesis")
    ring = problem("ring")
    result = synthesis.synthesize(ring, starts=2, seed=0)
    assert result.status is synthesis.Status.CAGED
    report = verify(ring, result.theta, result.object_pose, budget=300, seed=0)
    assert report.linking_number in (1, -1)
    assert report.verdict is Verdict.CAGED and report.method is Method.LINKING


def cage_placement(paper: Problem) -> Pose:
    """Where ``verify`` puts the disk for the paper's θ̄: the pose of largest
    clearance on the palm axis."""
    return place_object(paper, paper.hand.joint_positions(DISK_THETA))


def test_disk_far_from_the_hand_escapes() -> None:
    pose = Pose(np.array([0.0, 0.0, 0.5]))
    report = verify(problem("disk"), DISK_THETA, pose, budget=100)
    assert report.verdict is Verdict.ESCAPES
    assert report.linking_number is None
    np.testing.assert_allclose(report.escape_path[0].position, pose.position)
    assert_path_free(list(report.escape_path), disk_lower_bound, DISK_RADIUS,
                     disk_joints(DISK_THETA))


def test_an_opened_disk_hand_escape_the_cells_miss_is_found_by_the_planner() -> None:
    """The paper's disk hand opened to 0.7 θ̄, the disk where the cage placed it:
    MuJoCo's shake lets it out (benchmarks/shake_table.py), and the prover's
    first cells and the centre flood prove nothing within their budgets. The
    SE(3) planner, tried after the first cells, finds the way out, and this
    file's own geometry proves the path free."""
    paper = problem("disk")
    theta = [0.7 * t for t in DISK_THETA]
    start = cage_placement(paper)
    report = verify(paper, theta, start, seed=0)
    assert report.verdict is Verdict.ESCAPES
    assert report.method is Method.SE3_RRT_CONNECT
    np.testing.assert_allclose(report.escape_path[0].position, start.position)
    assert_path_free(list(report.escape_path), disk_lower_bound, DISK_RADIUS,
                     disk_joints(theta))


def _longer_search_seed(paper: Problem, theta: list[float], start: Pose) -> int:
    """A seed whose first run of the escape search finds a way out only after more
    iterations than the planner's try: which seeds do is a property of the floating point of the
    machine (RRT-Connect amplifies the last bit of a collision test), so the test
    looks among a few, each costing about a second."""
    from cageopt.collision import fcl_collision
    from cageopt.proofs import cascade
    from cageopt.proofs.se3_escape import PlannerDetails, plan_escape

    for seed in range(4):
        found = plan_escape(paper.hand, np.asarray(theta), paper.object, start,
                            resolution=cascade.planner_resolution(paper),
                            budget=cascade.DISK_PLANNER // cascade.DISK_RESTARTS,
                            collision=fcl_collision, seed=seed)
        assert isinstance(found.details, PlannerDetails)
        if found.verdict is Verdict.ESCAPES and found.details.iterations > budgets.PLANNER:
            return seed
    pytest.fail("no seed of four lets the longer search alone find the escape")


def test_an_opened_disk_hand_escape_the_first_try_misses_is_found_by_the_longer_search(
        ) -> None:
    """The paper's disk hand opened to 0.75 θ̄, the disk where the cage placed it:
    MuJoCo's shake lets it out (benchmarks/shake_table.py); the planner's first
    try (2,000 iterations) finds no way out, nor do the cells and the centre
    flood within their budgets. The disk's longer escape search after the
    centre flood finds one, and this file's own geometry proves the path free."""
    paper = problem("disk")
    theta = [0.75 * t for t in DISK_THETA]
    start = cage_placement(paper)
    report = verify(paper, theta, start, seed=_longer_search_seed(paper, theta, start))
    assert report.verdict is Verdict.ESCAPES
    methods = [p.method for p in report.outcome.attempts]
    assert methods == [Method.CSPACE_CELLS, Method.SE3_RRT_CONNECT, Method.CENTRE_FLOOD,
                       Method.SE3_RRT_CONNECT]
    assert report.outcome.attempts[1].verdict is Verdict.UNKNOWN  # the first try missed it
    np.testing.assert_allclose(report.escape_path[0].position, start.position)
    assert_path_free(list(report.escape_path), disk_lower_bound, DISK_RADIUS,
                     disk_joints(theta))


@pytest.mark.parametrize(("given", "last"), [(None, 14_300_000), (Budget(cells=60_000), 60_000)])
def test_the_disks_last_cells_have_the_millions_an_opened_hand_needs(
        monkeypatch: pytest.MonkeyPatch, given: Budget | None, last: int) -> None:
    """The paper's disk hand opened to 0.95 θ̄ and to 0.85 θ̄ is caged (MuJoCo's
    shake keeps the disk), and the cells prove it at their second level after
    2.6 M and 14.3 M cells (benchmarks/shake_table.py; 0.85: ten minutes on a
    loaded machine): the disk's last cells get at least that many
    when the caller gives no budget, and the caller's cells when it does (and
    the escape search after the centre flood no more iterations than the
    planner's first try). The cells are recorded here and cut short, and so
    is the escape planner (the proof itself takes a minute), and the centre
    flood before them (with its own 12 M cells it proves the cage at 0.95 θ̄)."""
    import cageopt.proofs.cascade as cascade

    asked: list[int] = []
    real = cascade.prove_cells
    flood = cascade.prove_disk_cage

    def short_flood(*args: object, budget: Budget, **kwargs: object) -> object:
        return flood(*args, budget=Budget(cells=1000, deadline=budget.deadline), **kwargs)

    monkeypatch.setattr(cascade, "prove_disk_cage", short_flood)

    def recorded(*args: object, budget: int, **kwargs: object) -> object:
        asked.append(budget)
        return real(*args, budget=min(budget, 20_000), **kwargs)  # type: ignore[arg-type]

    plan = cascade.plan_escape
    iterations: list[int] = []

    seeds: list[int] = []

    def short(*args: object, budget: int, seed: int, **kwargs: object) -> object:
        iterations.append(budget)
        seeds.append(seed)
        return plan(*args, budget=10, seed=seed, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(cascade, "prove_cells", recorded)
    monkeypatch.setattr(cascade, "plan_escape", short)
    paper = problem("disk")
    report = verify(paper, [0.95 * t for t in DISK_THETA], cage_placement(paper), budget=given)
    assert report.verdict is Verdict.UNKNOWN
    assert asked[0] <= 20_000 and asked[-1] >= last
    assert given is None or asked[-1] == last
    # The planner's try, then its search after the centre flood: longer, in three
    # runs of the next seeds, unless the caller bounds the cells (a small budget
    # ends soon: one run of the try's iterations).
    if given is None:
        assert seeds == [0, 0, 1, 2] and len(set(iterations[1:])) == 1
        assert sum(iterations[1:]) > 10 * iterations[0]
    else:
        assert seeds == [0, 0] and iterations[1] == iterations[0]


def test_the_centre_flood_proves_the_paper_disk_hand_opened_to_095() -> None:
    """The paper's disk hand opened to 0.95 θ̄ (MuJoCo's shake keeps the disk):
    the centre flood's second rung proves it caged (docs/disk-certificate.md,
    "Rungs"), where a flood of one rung of 2,000 cells a cube reaches the
    outside (after 11 M cells)."""
    from cageopt.proofs import Method

    paper = problem("disk")
    report = verify(paper, [0.95 * t for t in DISK_THETA], cage_placement(paper))
    proof = report.outcome.proof
    assert report.verdict is Verdict.CAGED and proof is not None
    assert proof.method is Method.CENTRE_FLOOD and proof.details.per_cube > 2000


def test_ctrl_c_in_the_planners_try_is_interrupted_and_skips_the_bracket(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C anywhere in the planner (also outside its own guard) ends the
    disk's verification as interrupted, in the planner, with nothing more
    tried: no flood, no second round of cells, no threshold bracket."""
    import cageopt.proofs.cascade as cascade

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cascade, "plan_escape", interrupted)
    paper = problem("disk")
    start = cage_placement(paper)
    report = verify(paper, [0.7 * t for t in DISK_THETA], start, threshold=True)
    assert report.verdict is Verdict.INTERRUPTED and report.interrupted_in == "planner"
    stats = report.to_json()["stats"]
    assert "centre_flood" not in stats
    assert [p.method for p in report.outcome.attempts] == [Method.CSPACE_CELLS]
    assert stats["interrupted"] is True and report.escape_radius is None


def test_paper_disk_without_escape_is_unknown_not_caged() -> None:
    report = verify(problem("disk"), DISK_THETA, budget=150)
    assert report.verdict is Verdict.UNKNOWN
    assert not report.caged


def test_ring_slips_through_open_fingertips_although_linked() -> None:
    """Linking alone is no cage: with the fingertips 0.107 m apart (> d_ring = 0.1
    plus two finger radii) eq. (18) fails and the planner finds the way out."""
    theta = [0.914, 1.069, 0.2]
    joints = ring_joints(theta)
    gap = float(np.linalg.norm(joints[0, -1] - joints[1, -1])) - 2.0 * FINGER_RADIUS
    assert gap > 2.0 * TUBE_RADIUS
    pose = Pose(np.array([0.0, 0.0, 0.18]), np.array(UPRIGHT))
    report = verify(problem("ring"), theta, pose, budget=1500, seed=0)
    assert report.linking_number in (1, -1)
    assert report.verdict is Verdict.ESCAPES
    np.testing.assert_allclose(report.escape_path[0].position, pose.position)
    assert_path_free(list(report.escape_path), ring_bounds_lower,
                     CORE_RADIUS + TUBE_RADIUS, joints)


def ring_bounds_lower(joints: np.ndarray, pose: Pose) -> float:
    return ring_bounds(joints, pose)[0]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.15, 0.15), min_size=3, max_size=3),
       st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
           lambda q: np.linalg.norm(q) > 0.1))
def test_ring_clearance_bound_is_a_lower_bound(offset: list[float], q: list[float]) -> None:
    """The re-check's ring bound never exceeds the clearance (its upper bound here),
    nor falls more than about its tolerance below it (our own lower bound)."""
    ring = problem("ring")
    pose = Pose(np.array([0.0, 0.0, 0.15]) + np.array(offset), np.array(q) / np.linalg.norm(q))
    shape = HandShape.of(ring.hand, np.array(RING_THETA))
    lower = clearance_bound(shape, ring.object, pose, 1e-4)
    own_lower, upper = ring_bounds(ring_joints(RING_THETA), pose)
    assert lower <= upper + 1e-12
    # And a tight one: within about its tolerance of the truth, above our own lower bound.
    assert lower >= own_lower - 2e-4


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(-0.15, 0.15), min_size=3, max_size=3),
       st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
           lambda q: np.linalg.norm(q) > 0.1))
def test_disk_clearance_bound_is_a_lower_bound(offset: list[float], q: list[float]) -> None:
    """The re-check's disk bound never exceeds the clearance of the disk's samples,
    nor falls more than about its tolerance below our own lower bound."""
    disk = problem("disk")
    pose = Pose(np.array([0.0, 0.0, 0.1]) + np.array(offset), np.array(q) / np.linalg.norm(q))
    shape = HandShape.of(disk.hand, np.array(DISK_THETA))
    lower = clearance_bound(shape, disk.object, pose, 1e-4)
    own_lower = disk_lower_bound(disk_joints(DISK_THETA), pose)
    upper = own_lower + 0.002  # samples, no cover
    assert lower <= upper + 1e-12
    # And a tight one: within about its tolerance of the truth, above our own lower bound.
    assert lower >= own_lower - 2e-4


def test_linking_number_matches_gauss_integral() -> None:
    """Crossing count (cageopt.proofs.linking) = Gauss's integral (this file),
    for ring poses around the hand loop not too close to it; at least a quarter
    of the poses are compared, and a quarter of those are linked."""
    from internals import ring_linking_number

    reached = reach.counter("test_verify_se3: linking number against Gauss")
    ring = problem("ring")
    joints = ring_joints(RING_THETA)
    loop = np.concatenate([joints[0], joints[1][::-1]])

    @settings(max_examples=30, deadline=None)
    @given(st.lists(st.floats(-0.15, 0.15), min_size=3, max_size=3),
           st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
               lambda q: np.linalg.norm(q) > 0.1), st.booleans())
    def check(offset: list[float], q: list[float], near: bool) -> None:
        # Half the rings centred near a point of finger 1's middle link: one crossing of
        # the loop's plane inside the loop, one outside, so most of them are linked.
        centre = (0.5 * (joints[0, 1] + joints[0, 2]) + 0.2 * np.array(offset) if near
                  else np.array([0.0, 0.0, 0.12]) + np.array(offset))
        pose = Pose(centre, np.array(q) / np.linalg.norm(q))
        core, _ = ring_core(pose, 256)
        closest = min(float(point_segment(core, a, b).min())
                      for a, b in zip(loop, np.roll(loop, -1, axis=0), strict=True))
        reached["cases"] += 1
        if closest < 0.01:
            return  # too close for the quadrature (and near the undefined case)
        reached["compared"] += 1
        expected = round(gauss_linking(loop, core, 60, 2))
        reached["linked"] += expected != 0
        assert ring_linking_number(ring.hand, np.array(RING_THETA), ring.object, pose) == expected

    check()
    reach.require(reached, "compared")
    reach.require(reached, "linked", of="compared")


# --- the hand's shape as the re-check sees it ---------------------------------------------

def test_the_hand_box_and_ball_bound_every_body_and_the_palm_edges_go_round() -> None:
    """Four fingers of three 0.1 m links on a palm of circumradius 0.1 m, r_f = 1 cm.
    Flat, the joints reach 0.4 m along ±x and ±y in z = 0: the box is ±0.41 m by
    ±0.01 m and the ball is centred at the palm's centre with radius 0.41 m.
    Bent, the box's corners are the joints' extremes (the joints of this file's
    kinematics) less and plus r_f, and the ball is centred at the box's middle,
    reaching the farthest joint plus r_f. The palm's edges run round the square
    of the finger bases in order; a two-fingered palm is its one segment."""
    from cageopt.hand import Hand

    hand = Hand(4, np.array([0.1] * 3), 0.1, FINGER_RADIUS, np.array([[0.0, math.pi]] * 3))
    flat = HandShape.of(hand, np.zeros(3))
    lo, hi = flat.box()
    np.testing.assert_allclose(lo, [-0.41, -0.41, -0.01], atol=1e-12)
    np.testing.assert_allclose(hi, [0.41, 0.41, 0.01], atol=1e-12)
    centre, radius = flat.bounding_sphere()
    np.testing.assert_allclose(centre, 0.0, atol=1e-12)
    assert radius == pytest.approx(0.41, abs=1e-12)
    bent = [0.4, 0.3, 0.2]
    joints = hand_joints(4, 0.1, 0.1, bent).reshape(-1, 3)
    lo, hi = HandShape.of(hand, np.array(bent)).box()
    np.testing.assert_allclose(lo, joints.min(axis=0) - FINGER_RADIUS, atol=1e-12)
    np.testing.assert_allclose(hi, joints.max(axis=0) + FINGER_RADIUS, atol=1e-12)
    middle = 0.5 * (joints.min(axis=0) + joints.max(axis=0))
    assert middle[2] > 0.05  # the fingers rise: the middle is off the palm
    centre, radius = HandShape.of(hand, np.array(bent)).bounding_sphere()
    np.testing.assert_allclose(centre, middle, atol=1e-12)
    assert radius == pytest.approx(np.linalg.norm(joints - middle, axis=1).max()
                                   + FINGER_RADIUS, abs=1e-12)
    bases = [(0.1, 0.0, 0.0), (0.0, 0.1, 0.0), (-0.1, 0.0, 0.0), (0.0, -0.1, 0.0)]
    edges = flat.palm_edges()
    assert len(edges) == 4
    for (a, b), k in zip(edges, range(4), strict=True):
        np.testing.assert_allclose([a, b], [bases[k], bases[(k + 1) % 4]], atol=1e-12)
    two = Hand(2, np.array([0.1] * 3), 0.1, FINGER_RADIUS, np.array([[0.0, math.pi]] * 3))
    (a, b), = HandShape.of(two, np.zeros(3)).palm_edges()
    np.testing.assert_allclose([a, b], [(0.1, 0.0, 0.0), (-0.1, 0.0, 0.0)], atol=1e-12)


def test_a_disk_bound_sees_the_palm_beneath_its_rim() -> None:
    """Three fingers standing up from a triangular palm (circumradius 0.15 m, so
    its edges are 0.075 m from its centre); a disk of radius 0.05 m centred
    0.026 m above the palm's centre, tilted by 30°: its lowest rim point, at
    0.05 cos 30° = 0.043 m from the axis and 0.026 − 0.05 sin 30° = 0.001 m above
    the palm, lies over the palm's inside (0.075 − 0.043 cos 60° > 0.05 m from the
    edges). So the clearance is 0.001 m (the fingers are 0.09 m away at least):
    the bound is at most that, and within its tolerance of it."""
    from cageopt.hand import Hand

    hand = Hand(3, np.array([0.1] * 3), 0.15, FINGER_RADIUS, np.array([[0.0, math.pi]] * 3))
    shape = HandShape.of(hand, np.array([0.5 * math.pi, 0.0, 0.0]))
    tilt = math.radians(30.0)
    normal = np.array([0.0, math.sin(tilt), math.cos(tilt)])
    centre = np.array([0.0, 0.0, 0.026])
    for tolerance in (1e-2, 1e-5):
        bound = shape.disk_clearance(centre, normal, 0.05, tolerance)
        assert 0.001 - 2.0 * tolerance <= bound <= 0.001 + 1e-12, tolerance
