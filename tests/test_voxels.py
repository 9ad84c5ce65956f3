"""The sphere's voxel proof (``cageopt.proofs.voxels``) piece by piece, against
this file's own expectations: the grids' arithmetic by hand, the clearances
and the segments' freedom by the tests' own geometry (tests/own_geometry.py:
the paper's kinematics and plain distances), and the verdicts at the edges
of the resolution and of the budget. The guard of ``proofs/voxels.py`` in the
mutation runs (benchmarks/mutation.py), with tests/test_verify_sphere.py.

The hand: the paper's four-fingered sphere hand (problems/paper_sphere.toml),
open (θ̄ = 0: the fingers lie flat and straight, finger 0 along +x in z = 0),
slightly closed (θ̄ = 0.3 each), and at the paper's cage.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from internals import (
    HandShape,
    VoxelGrid,
    clearances,
    interrupt,
    prove_voxels,
    voxel_seeds,
    voxel_segment,
    voxel_shortcut,
    voxels_reach_boundary,
)
from own_geometry import paper_sphere_hand, sphere_moves_free

from cageopt import Pose, Problem, Sphere, load_problem
from cageopt.proofs import Method, Proof, Reason, Verdict
from cageopt.proofs import voxels as voxels_module
from cageopt.proofs.flood import BLOCKED, FREE, MIXED
from cageopt.proofs.voxels import VoxelDetails, VoxelLevel

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
FINGER_RADIUS = 0.01
CAGE_THETA = [1.063, 0.994, 0.402]
CAGE_START = np.array([0.0, 0.0, 0.10731447])
UP = np.array([0.0, 0.0, 1.0])


def sphere_problem(radius: float = 0.1) -> Problem:
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    return dataclasses.replace(problem, object=Sphere(radius))


def shape_at(theta: list[float]) -> HandShape:
    problem = sphere_problem()
    return HandShape.of(problem.hand, np.asarray(theta, dtype=float))


def free_by_own_geometry(theta: list[float], radius: float, a: np.ndarray, b: np.ndarray
                         ) -> bool:
    return sphere_moves_free(paper_sphere_hand(theta), radius, a, b)


# --- the clearances and the segments -------------------------------------------------------

def test_the_clearances_are_the_exact_ones_chunk_by_chunk(monkeypatch) -> None:
    """Chunks of 7 centres give the clearances of our own distances."""
    theta = [0.3, 0.3, 0.3]
    centres = np.random.default_rng(5).uniform(-0.3, 0.3, size=(23, 3))
    monkeypatch.setattr(voxels_module, "_CHUNK", 7)
    np.testing.assert_allclose(clearances(shape_at(theta), 0.05, centres),
                               paper_sphere_hand(theta).sphere_clearance(centres, 0.05), atol=1e-12)


#: Beside the open hand's finger 0 (the capsule about x ∈ [0.0998, 0.3998], y = z = 0,
#: radius 1 cm), a sphere of 2 cm: across the finger, over it, and far from it.
ACROSS = (np.array([0.2, -0.1, 0.0]), np.array([0.2, 0.1, 0.0]))
OVER = (np.array([0.2, -0.1, 0.05]), np.array([0.2, 0.1, 0.05]))


def test_a_segment_through_a_finger_is_refused_though_its_ends_are_free() -> None:
    shape, sphere = shape_at([0.0] * 3), Sphere(0.02)
    assert (paper_sphere_hand([0.0] * 3).sphere_clearance(np.array(ACROSS), 0.02) > 0.05).all()
    assert not free_by_own_geometry([0.0] * 3, 0.02, *ACROSS)
    assert voxel_segment(shape, sphere, *ACROSS) == -math.inf


def test_a_free_segment_gets_a_bound_below_its_clearance() -> None:
    """Over the finger: 5 cm above its axis, the clearance dips to 5 − 1 − 2 = 2 cm
    in the middle; the bound is positive and at most that."""
    shape, sphere = shape_at([0.0] * 3), Sphere(0.02)
    assert free_by_own_geometry([0.0] * 3, 0.02, *OVER)
    value = voxel_segment(shape, sphere, *OVER)
    assert 0.0 < value <= 0.02 + 1e-12


def greedy(theta: list[float], radius: float, path: np.ndarray, lookahead: int) -> list[int]:
    """The greedy shortcut with our own check: from each kept point the farthest
    of the next ``lookahead`` points joined by a free segment (the next one else)."""
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        kept.append(next(j for j in range(min(len(path) - 1, i + lookahead), i, -1)
                         if j == i + 1 or free_by_own_geometry(theta, radius, path[i], path[j])))
    return kept


def test_the_shortcut_jumps_to_the_farthest_point_in_sight() -> None:
    """Around finger 0 and back: the jump from the first point to the last would
    cross the finger; the kept points are those of our own greedy search."""
    theta, sphere = [0.0] * 3, Sphere(0.02)
    path = np.array([ACROSS[0], ACROSS[0] + [0.0, 0.0, 0.1], ACROSS[1] + [0.0, 0.0, 0.1],
                     ACROSS[1]])
    kept = greedy(theta, 0.02, path, 48)
    assert kept[0] == 0 and kept[-1] == 3 and len(kept) < 4
    np.testing.assert_array_equal(voxel_shortcut(shape_at(theta), sphere, path), path[kept])


@pytest.mark.parametrize(("points", "lookahead", "kept"), [
    (60, None, [0, 48, 59]),  # the default looks 48 points ahead
    (10, 3, [0, 3, 6, 9]),
    (2, 3, [0, 1]),
])
def test_the_shortcut_of_a_free_line_looks_lookahead_points_ahead(
        points: int, lookahead: int | None, kept: list[int]) -> None:
    """Evenly spaced points up the open hand's axis, far from every body."""
    path = np.array([0.0, 0.0, 0.2]) + np.linspace(0.0, 0.2, points)[:, None] * UP
    extra = {} if lookahead is None else {"lookahead": lookahead}
    short = voxel_shortcut(shape_at([0.0] * 3), Sphere(0.02), path, **extra)
    np.testing.assert_array_equal(short, path[kept])


# --- the grid --------------------------------------------------------------------------

def test_a_voxel_is_classified_by_its_clearance_against_its_half_diagonal() -> None:
    grid = VoxelGrid(np.zeros(3), 0.02, np.zeros((1, 1, 1), dtype=np.int8))
    h = grid.half_diagonal
    assert h == pytest.approx(0.01 * math.sqrt(3.0), rel=1e-15)
    f = np.array([-1.0, -h, np.nextafter(-h, 0.0), 0.0, h, np.nextafter(h, 1.0), 1.0])
    np.testing.assert_array_equal(grid.classify_clearances(f),
                                  [BLOCKED, BLOCKED, MIXED, MIXED, MIXED, FREE, FREE])
    assert grid.classify_clearances(f).dtype == np.int8


def test_the_grid_indices_centres_and_keys_by_hand() -> None:
    """Voxels of 0.5 m from (1, 2, 3) m, a 3 × 4 × 5 grid."""
    grid = VoxelGrid(np.array([1.0, 2.0, 3.0]), 0.5, np.full((3, 4, 5), FREE, dtype=np.int8))
    np.testing.assert_allclose(grid.centres(np.array([[0, 0, 0], [2, 3, 4]])),
                               [[1.25, 2.25, 3.25], [2.25, 3.75, 5.25]])
    assert grid.index_of(np.array([1.7, 2.0, 4.99])) == (1, 0, 3)
    assert grid.index_of(np.array([-5.0, 9.0, 3.2])) == (0, 3, 0)  # clipped into the grid
    grid.classes[1, 2, 3] = BLOCKED
    grid.pad()
    padded = grid.padded.reshape(5, 6, 7)
    assert (padded[0] == BLOCKED).all() and (padded[:, :, -1] == BLOCKED).all()
    np.testing.assert_array_equal(padded[1:-1, 1:-1, 1:-1], grid.classes)
    index = np.array(list(itertools.product(range(3), range(4), range(5))))
    keys = grid.key(index)
    np.testing.assert_array_equal(keys, [((i + 1) * 6 + j + 1) * 7 + k + 1 for i, j, k in index])
    np.testing.assert_array_equal(grid.index(keys), index)
    np.testing.assert_array_equal(grid.to_boundary(keys),
                                  [min(i, 2 - i, j, 3 - j, k, 4 - k) for i, j, k in index])
    around, source = grid.neighbours(grid.key(np.array([[1, 1, 1], [1, 2, 3]])))
    for row, middle in enumerate([(1, 1, 1), (1, 2, 3)]):
        steps = {tuple(v) for v in grid.index(around[source == row]) - middle}
        assert steps == set(itertools.product((-1, 0, 1), repeat=3)) - {(0, 0, 0)}


def shell(hole: tuple[int, int, int] | None, inside: np.int8 = FREE) -> VoxelGrid:
    """A 7³ grid, free but for a blocked shell around its middle 3³ (its
    inside ``inside``), with one voxel of the shell opened when ``hole``."""
    classes = np.full((7, 7, 7), FREE, dtype=np.int8)
    classes[1:6, 1:6, 1:6] = BLOCKED
    classes[2:5, 2:5, 2:5] = inside
    if hole is not None:
        classes[hole] = MIXED
    grid = VoxelGrid(np.zeros(3), 1.0, classes)
    grid.pad()
    return grid


@pytest.mark.parametrize(("hole", "inside", "reaches"), [
    (None, FREE, False), (None, MIXED, False),
    ((1, 3, 3), FREE, True),  # a face of the shell
    ((1, 1, 1), MIXED, True),  # its corner: 26-connected to the inside's corner
])
def test_the_component_reaches_the_boundary_only_through_the_shell(
        hole: tuple[int, int, int] | None, inside: np.int8, reaches: bool) -> None:
    grid = shell(hole, inside)
    try:
        answer = voxels_reach_boundary(grid, np.array([3.5, 3.5, 3.5]))
    except KeyboardInterrupt:  # only Ctrl-C in the flood may raise it
        pytest.fail("a flood that was not interrupted raised KeyboardInterrupt")
    assert answer is reaches


@pytest.mark.parametrize(("where", "start_f", "reach"), [
    ((4, 4, 4), 0.4, 1), ((4, 4, 4), 1.0, 1), ((4, 4, 4), 1.2, 2), ((4, 4, 4), 2.9, 3),
    ((4, 4, 4), 5.0, 3), ((0, 4, 8), 2.5, 3), ((8, 0, 1), 1.7, 2),
])
def test_the_seeds_are_the_free_voxels_the_start_sees(where: tuple[int, int, int],
                                                       start_f: float, reach: int) -> None:
    """Voxels of 0.5 m in a 9³ grid, the start at voxel ``where``'s centre, one
    voxel beside (4, 4, 4) blocked. The seeds: free voxels of the grid within
    ``reach`` voxels (the clearance in voxels, at least 1, at most 3) whose
    centres are nearer than the clearance (``start_f`` in voxels; a centre at
    exactly the clearance is not: the sphere would touch there)."""
    classes = np.full((9, 9, 9), FREE, dtype=np.int8)
    classes[5, 4, 4] = BLOCKED
    grid = VoxelGrid(np.zeros(3), 0.5, classes)
    start = 0.5 * (np.array(where) + 0.5)
    expected = {(i, j, k) for i, j, k in itertools.product(range(9), repeat=3)
                if max(abs(i - where[0]), abs(j - where[1]), abs(k - where[2])) <= reach
                and classes[i, j, k] == FREE
                and math.dist((i, j, k), where) < start_f}
    seeds = voxel_seeds(grid, start, 0.5 * start_f)
    assert {tuple(int(v) for v in s) for s in seeds} == expected and len(seeds) == len(expected)


# --- the proof ---------------------------------------------------------------------------

@pytest.mark.parametrize("height", [0.05, 0.1])
def test_a_colliding_start_is_not_judged(height: float) -> None:
    """Half the sphere under the palm, or resting on it (clearance 0: contact)."""
    start = np.array([0.0, 0.0, height])
    proof = prove_voxels(sphere_problem(), CAGE_THETA, Pose(start), resolution=0.01,
                         budget=10 ** 6)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.START_COLLIDES
    assert proof.method is Method.SPHERE_VOXELS and proof.resolution == 0.01
    details = proof.details
    assert details.levels == ()
    assert details.start_clearance == pytest.approx(height - 0.1, abs=1e-12)
    assert details.summary(proof) == "no voxels (the start collides)"


@pytest.fixture(scope="module")
def cage() -> object:
    lines: list[str] = []
    began = time.perf_counter()
    proof = prove_voxels(sphere_problem(), CAGE_THETA, Pose(CAGE_START), resolution=0.005,
                         budget=10 ** 6, progress=lines.append)
    return proof, lines, time.perf_counter() - began


def first_grid(theta: list[float], start: np.ndarray, radius: float = 0.1
               ) -> tuple[np.ndarray, float, np.ndarray]:
    """The first grid's lower corner (3,) [m], voxel [m] and counts (3,): the box
    of the hand's joints and the start grown by r + r_f and two voxels, voxels of
    1/24 of its longest side before the two voxels."""
    points = np.concatenate([paper_sphere_hand(theta).joints.reshape(-1, 3), start[None]])
    grow = radius + FINGER_RADIUS
    voxel = (float((points.max(axis=0) - points.min(axis=0)).max()) + 2.0 * grow) / 24.0
    low = points.min(axis=0) - grow - 2.0 * voxel
    counts = np.ceil((points.max(axis=0) + grow + 2.0 * voxel - low) / voxel).astype(int)
    return low, voxel, counts


def test_the_paper_cage_levels_by_hand(cage) -> None:
    """The first grid (:func:`first_grid`), each voxel classified by our own
    clearance at its centre; the next grid halves the voxels and evaluates the
    ambiguous ones' children."""
    proof, lines, elapsed = cage
    assert proof.verdict is Verdict.CAGED and proof.path == () and proof.capture is None
    hand = paper_sphere_hand(CAGE_THETA)
    low, voxel, counts = first_grid(CAGE_THETA, CAGE_START)
    first, second = proof.details.levels
    assert first.voxel == pytest.approx(voxel, rel=1e-12)
    assert first.shape == tuple(int(c) for c in counts) and first.evaluated == counts.prod()
    index = np.indices(counts).reshape(3, -1).T
    f = hand.sphere_clearance(low + voxel * (index + 0.5), 0.1)
    h = 0.5 * math.sqrt(3.0) * voxel
    assert (first.blocked, first.free, first.ambiguous) == (
        int(np.sum(f <= -h)), int(np.sum(f > h)), int(np.sum((f > -h) & (f <= h))))
    assert second.voxel == pytest.approx(0.5 * voxel, rel=1e-12)
    assert second.shape == tuple(2 * int(c) for c in counts)
    assert second.evaluated == 8 * first.ambiguous
    assert second.blocked + second.free + second.ambiguous == 8 * counts.prod()
    assert second.blocked >= 8 * first.blocked and second.free >= 8 * first.free
    assert proof.resolution == second.voxel
    assert lines == [f"voxel {lv.voxel:.5f} m: {lv.blocked} blocked, {lv.free} free, "
                     f"{lv.ambiguous} ambiguous" for lv in (first, second)]
    # The times measured: the proof's within the call's, each grid's within the proof's.
    assert 0.0 < proof.time_s <= elapsed
    assert all(0.0 <= lv.time_s <= proof.time_s for lv in (first, second))


def test_the_numbers_as_json(cage) -> None:
    proof, _, _ = cage
    first, second = proof.details.levels
    assert proof.details_json() == {
        "start_clearance": proof.details.start_clearance, "path_clearance": None,
        "levels": [{"voxel": lv.voxel, "shape": list(lv.shape), "blocked": lv.blocked,
                    "free": lv.free, "ambiguous": lv.ambiguous, "evaluated": lv.evaluated,
                    "time_s": lv.time_s} for lv in (first, second)]}
    assert proof.details.start_clearance == pytest.approx(
        float(paper_sphere_hand(CAGE_THETA).sphere_clearance(CAGE_START[None], 0.1)[0]), abs=1e-12)
    assert proof.details.summary(proof) == f"2 grids, the last of {second.voxel:.5f} m voxels"


def test_a_level_as_json() -> None:
    level = VoxelLevel(0.5, (2, 3, 4), 1, 2, 3, 24, 0.25)
    assert level.to_json() == {"voxel": 0.5, "shape": [2, 3, 4], "blocked": 1, "free": 2,
                               "ambiguous": 3, "evaluated": 24, "time_s": 0.25}
    assert VoxelDetails(0.1, (level,)).to_json(dataclasses.replace(
        _unknown(), path_clearance=0.75))["path_clearance"] == 0.75


def _unknown() -> Proof:
    return Proof(Verdict.UNKNOWN, Method.SPHERE_VOXELS, 0.1, VoxelDetails(0.1),
                 reason=Reason.BUDGET)


def escape_checks(theta: list[float], start: np.ndarray, proof, radius: float = 0.1) -> None:
    """The path starts at the start, ends beyond the hand's reach grown by the
    radius, and every piece is free by our own geometry."""
    hand = paper_sphere_hand(theta)
    centres = np.array([p.position for p in proof.path])
    np.testing.assert_allclose(centres[0], start, atol=1e-12)
    assert np.linalg.norm(centres[-1]) > hand.reach + radius
    for a, b in itertools.pairwise(centres):
        assert free_by_own_geometry(theta, radius, a, b)


@pytest.mark.parametrize("want_path", [True, False])
def test_the_open_hand_escape(want_path: bool) -> None:
    """Re-checked: a shortcut path, its clearance bound positive; as the voxels
    give it: a chain of 26-adjacent wholly free voxel centres (own clearance
    above the half-diagonal), then straight away from the hand."""
    start, turned = np.array([0.0, 0.0, 0.15]), np.array([0.5, 0.5, 0.5, 0.5])
    proof = prove_voxels(sphere_problem(), [0.0] * 3, Pose(start, turned), resolution=0.005,
                         budget=10 ** 6, want_path=want_path)
    assert proof.verdict is Verdict.ESCAPES and proof.method is Method.SPHERE_VOXELS
    assert len(proof.details.levels) == 1
    assert proof.summary == f"1 grids, the last of {proof.resolution:.5f} m voxels"
    escape_checks([0.0] * 3, start, proof)
    assert all(np.allclose(p.quaternion, turned) for p in proof.path)  # the start's
    if want_path:
        assert proof.path_clearance is not None and 0.0 < proof.path_clearance <= 0.05 + 1e-12
        assert proof.details_json()["path_clearance"] == proof.path_clearance
        return
    assert proof.path_clearance is None
    assert_chain_ends_at_the_first_voxel_out_of_reach([0.0] * 3, start, proof, 0)
    voxel = proof.details.levels[-1].voxel
    chain = np.array([p.position for p in proof.path])[1:-1]
    steps = np.diff(chain, axis=0) / voxel
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.abs(np.round(steps)).max() == 1 and (np.abs(steps).sum(axis=1) > 0.5).all()
    free = paper_sphere_hand([0.0] * 3).sphere_clearance(chain, 0.1)
    assert (free > 0.5 * math.sqrt(3.0) * voxel).all()


#: 1 µm above the palm of the slightly closed hand: (centre [m], θ̄ [rad]); its
#: grids are of 0.0375, 0.01875 and 0.009375 m voxels (the first 29 × 29 × 15),
#: escaping on the third.
CONTACT = (np.array([0.0, 0.0, 0.1 + 1e-6]), [0.3] * 3)


@pytest.fixture(scope="module")
def contact_escape() -> Any:
    """The voxel proof's escape from :data:`CONTACT`."""
    start, theta = CONTACT
    return prove_voxels(sphere_problem(), theta, Pose(start), resolution=0.005, budget=10 ** 6)


def test_the_escape_from_contact_backs_off_first(contact_escape: Any) -> None:
    """1 µm above the palm of the slightly closed hand: the path starts with
    moves away from the palm, and every piece is free by our own geometry."""
    start = CONTACT[0]
    proof = contact_escape
    assert proof.verdict is Verdict.ESCAPES
    assert proof.summary == f"3 grids, the last of {proof.details.levels[2].voxel:.5f} m voxels"
    escape_checks([0.3] * 3, start, proof)
    # The back-off: straight up, until the clearance is twice the resolution.
    backed = proof.path[1].position
    np.testing.assert_allclose(backed, start + np.array([0.0, 0.0, 0.01]), atol=1e-9)
    start_f = float(paper_sphere_hand([0.3] * 3).sphere_clearance(start[None], 0.1)[0])
    assert proof.path_clearance is not None and 0.0 < proof.path_clearance <= start_f + 1e-15


@pytest.mark.parametrize(("refine", "grids", "reason"), [
    (True, 3, None),  # a budget of 8 times the second grid: it may halve again
    (False, 2, Reason.BUDGET),  # one voxel less
])
def test_the_budget_bounds_the_next_grid(refine: bool, grids: int, reason: Reason | None
                                         ) -> None:
    start, theta = CONTACT
    problem = sphere_problem()
    second = 2 * first_grid(theta, start)[2]  # the second grid's counts: voxels halved
    budget = 8 * int(np.prod(second)) - (0 if refine else 1)
    proof = prove_voxels(problem, theta, Pose(start), resolution=0.005, budget=budget)
    assert len(proof.details.levels) == grids and proof.reason is reason
    assert proof.verdict is (Verdict.ESCAPES if refine else Verdict.UNKNOWN)


@pytest.mark.parametrize(("coarser", "verdict"), [
    (1.0, Verdict.CAGED),  # the resolution is the second grid's voxel: it is reached
    (1.0 + 1e-6, Verdict.UNKNOWN),  # a hair coarser: the first grid is the last
])
def test_the_resolution_bounds_the_finest_grid(coarser: float, verdict: Verdict) -> None:
    """The paper's cage is proven on its second grid, not on its first."""
    resolution = first_grid(CAGE_THETA, CAGE_START)[1] / 2.0 * coarser
    proof = prove_voxels(sphere_problem(), CAGE_THETA, Pose(CAGE_START), resolution=resolution,
                         budget=10 ** 6)
    assert proof.verdict is verdict
    assert len(proof.details.levels) == (2 if verdict is Verdict.CAGED else 1)
    assert proof.reason is (None if verdict is Verdict.CAGED else Reason.RESOLUTION)
    assert proof.resolution == proof.details.levels[-1].voxel


@pytest.mark.parametrize("passable", [(MIXED, FREE), (FREE,)])
def test_ctrl_c_in_either_flood_is_interrupted(monkeypatch, passable: tuple) -> None:
    """Ctrl-C in the flood of the cage proof or in the one of the escape."""
    original = voxels_module._Voxels.classify

    def classify(self, keys: np.ndarray) -> np.ndarray:
        if self.passable == passable:
            raise KeyboardInterrupt
        return original(self, keys)

    monkeypatch.setattr(voxels_module._Voxels, "classify", classify)
    proof = prove_voxels(sphere_problem(), [0.0] * 3, Pose(np.array([0.0, 0.0, 0.15])),
                         resolution=0.005, budget=10 ** 6)
    assert proof.verdict is Verdict.INTERRUPTED and len(proof.details.levels) == 1


def assert_chain_ends_at_the_first_voxel_out_of_reach(theta: list[float], start: np.ndarray,
                                                        proof: Proof, halvings: int) -> np.ndarray:
    """The chain of free voxels (the escape as the voxels prove it) ends at the
    first voxel it meets whose centre lies outside the ball B of the hand's
    reach grown by r, or on the grid's boundary (B: the box of the joints, its
    centre, the farthest joint plus r_f; the grid: :func:`first_grid` halved
    ``halvings`` times); then one straight step away from B's centre, as long as
    the reach plus 2 r. Returns the indices of the chain in the path."""
    joints = paper_sphere_hand(theta).joints.reshape(-1, 3)
    hub = 0.5 * (joints.min(axis=0) + joints.max(axis=0))
    reach = float(np.linalg.norm(joints - hub, axis=1).max()) + FINGER_RADIUS
    low, voxel, counts = first_grid(theta, start)
    last = proof.details.levels[-1]
    assert last.voxel == pytest.approx(voxel / 2 ** halvings, rel=1e-12)
    assert last.shape == tuple(2 ** halvings * int(c) for c in counts)
    centres = np.array([p.position for p in proof.path])
    index = np.floor((centres - low) / last.voxel).astype(int)
    on_grid = np.all(np.abs(low + last.voxel * (index + 0.5) - centres) < 1e-9, axis=1)
    chain = np.flatnonzero(on_grid)
    assert chain.size > 1 and np.all(np.diff(chain) == 1) and chain[-1] == len(centres) - 2
    boundary = np.minimum(index, np.array(last.shape) - 1 - index).min(axis=1) == 0
    target = (np.linalg.norm(centres - hub, axis=1) > reach + 0.1) | boundary
    assert target[chain[-1]] and not target[chain[:-1]].any()
    away = (centres[-2] - hub) / np.linalg.norm(centres[-2] - hub)
    np.testing.assert_allclose(centres[-1], centres[-2] + away * (reach + 0.2), atol=1e-12)
    return chain


def test_the_voxel_chain_from_contact(contact_escape: Any) -> None:
    start, theta = CONTACT
    proof = prove_voxels(sphere_problem(), theta, Pose(start), resolution=0.005,
                         budget=10 ** 6, want_path=False)
    assert proof.verdict is Verdict.ESCAPES and proof.path_clearance is None
    chain = assert_chain_ends_at_the_first_voxel_out_of_reach(theta, start, proof, 2)
    centres = np.array([p.position for p in proof.path])
    # Before the chain: the moves away from contact, the same as the shortcut path's.
    moves = np.array([p.position for p in contact_escape.path])[:chain[0]]
    assert chain[0] > 1
    np.testing.assert_array_equal(centres[:chain[0]], moves)
    away = np.diff(paper_sphere_hand(theta).sphere_clearance(moves, 0.1))
    assert np.all(away > 0.0)  # away from contact


def test_the_shortcut_keeps_the_next_point_even_when_unproven() -> None:
    """A path whose first step crosses finger 0 (the voxels vouch for their own
    steps): kept as it is, never a jump across the finger in its place."""
    theta, sphere = [0.0] * 3, Sphere(0.02)
    path = np.array([ACROSS[0], ACROSS[1], ACROSS[1] + [0.0, 0.1, 0.0]])
    assert not free_by_own_geometry(theta, 0.02, path[0], path[2])
    assert free_by_own_geometry(theta, 0.02, path[1], path[2])
    assert greedy(theta, 0.02, path, 48) == [0, 1, 2]
    np.testing.assert_array_equal(voxel_shortcut(shape_at(theta), sphere, path), path)


def test_an_off_axis_start_widens_the_first_grid() -> None:
    """Beyond the open hand's fingertips along +x: the box holds the start."""
    start = np.array([0.45, 0.0, 0.15])
    proof = prove_voxels(sphere_problem(), [0.0] * 3, Pose(start), resolution=0.005,
                         budget=10 ** 6)
    assert proof.verdict is Verdict.ESCAPES
    _, _, counts = first_grid([0.0] * 3, start)
    assert proof.details.levels[0].shape == tuple(int(c) for c in counts)
    assert counts[0] > counts[1]


def test_ctrl_c_while_backing_off_is_interrupted(monkeypatch) -> None:
    monkeypatch.setattr(voxels_module, "retreat", interrupt)
    proof = prove_voxels(sphere_problem(), [0.0] * 3, Pose(np.array([0.0, 0.0, 0.15])),
                         resolution=0.005, budget=10 ** 6)
    assert proof.verdict is Verdict.INTERRUPTED and proof.resolution == 0.005
    assert proof.details.levels == ()
