"""The cell prover's outcomes and numbers (``cageopt.proofs.cells``) on the
paper's sphere hand: a cage on the first level, a hand opened to 0.85 θ̄ that
leaks down to the resolution, a slide, a colliding start, the budget, the
deadline and Ctrl-C; each pinned to what the levels' arithmetic or the
geometry gives here. The guard of ``proofs/cells.py`` in the mutation runs
(benchmarks/mutation.py), with the capture and box tests.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from internals import bounds_of, interrupt

from cageopt import Pose, load_problem
from cageopt.geometry.tolerances import RELATIVE
from cageopt.proofs import Method, Reason, Verdict
from cageopt.proofs import cells as cells_module
from cageopt.proofs.cells import (
    CellLevel,
    cube_gap,
    default_resolution,
    levels,
    missing_cubes,
    prove_cells,
)

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
CAGE_THETA = [1.063, 0.994, 0.402]
CAGE_START = np.array([0.0, 0.0, 0.10731447])
OPENED = [0.85 * t for t in CAGE_THETA]


def sphere() -> object:
    return load_problem(PROBLEMS / "paper_sphere.toml")


def test_the_paper_cage_on_one_level() -> None:
    lines: list[str] = []
    began = time.perf_counter()
    proof = prove_cells(sphere(), CAGE_THETA, Pose(CAGE_START), budget=10 ** 6,
                        resolution=0.0025, progress=lines.append)
    elapsed = time.perf_counter() - began
    assert proof.verdict is Verdict.CAGED and proof.capture is not None
    assert proof.method is Method.CSPACE_CELLS and 0.0 < proof.time_s <= elapsed
    details = proof.details
    (level,) = details.levels
    assert not level.leaks and level.cell_angle == 0.0 and 0.0 <= level.time_s <= elapsed
    assert level.cells == details.visited == level.blocked + level.mixed + level.free
    assert (details.blocked, details.mixed, details.free) == (level.blocked, level.mixed,
                                                               level.free)
    assert proof.resolution == details.cell_size == level.cell_size and details.cell_angle == 0.0
    assert lines == [f"cells {level.cell_size * 1e3:.2f} mm x 0.00 deg: {level.cells} visited "
                     f"({level.blocked} blocked, {level.mixed} mixed, {level.free} free)"]
    assert proof.summary == (f"{level.cells} cells visited ({level.blocked} blocked, "
                             f"{level.mixed} mixed, {level.free} free)")
    payload = proof.details_json()
    assert payload == {
        "cells_visited": details.visited, "cells_blocked": details.blocked,
        "cells_free": details.free, "cells_mixed": details.mixed,
        "cell_size": details.cell_size, "cell_angle": 0.0,
        "memory_bytes": details.memory_bytes, "start_clearance": details.start_clearance,
        "levels": [level.to_json()]}
    assert details.memory_bytes >= level.cells


def test_a_level_as_json() -> None:
    level = CellLevel(0.5, 0.25, 10, 8, 4, 3, 3, True, 1.5)
    assert level.to_json() == {"cell_size": 0.5, "cell_angle": 0.25, "cells": 10,
                               "evaluated": 8, "blocked": 4, "mixed": 3, "free": 3,
                               "leaks": True, "time_s": 1.5}


def recording_flood(calls: list[dict]):
    """The flood, noting the batch, the budget and the coarser level it was given."""
    real = cells_module.flood

    def flood(space, *args, **kwargs):
        calls.append({"batch": kwargs["batch"], "budget": kwargs["budget"],
                      "parent": space.parent})
        return real(space, *args, **kwargs)
    return flood


@pytest.fixture(scope="module")
def opened() -> tuple:
    lines: list[str] = []
    calls: list[dict] = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(cells_module, "flood", recording_flood(calls))
        proof = prove_cells(sphere(), OPENED, Pose(CAGE_START), budget=10 ** 6,
                            resolution=0.0025, progress=lines.append)
    return proof, lines, calls


def test_the_opened_hand_leaks_down_to_the_resolution(opened) -> None:
    """Each level halves the cubes, the last one is the first whose half would be
    finer than the resolution; every level leaks; the counts add up. The budget
    counts the cells of every level: each level's flood may visit what the
    levels before it left. A sphere's flood expands 2,048 cells at a time; each
    level after the first takes the classes of the one before it. (Checked here,
    in the test that first asks for the fixture, so a mutation run that picks the
    tests calling the prover runs these checks.)"""
    proof, lines, calls = opened
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.RESOLUTION
    levels = proof.details.levels
    edges = [level.cell_size for level in levels]
    np.testing.assert_allclose(edges, edges[0] / 2.0 ** np.arange(len(levels)), rtol=1e-12)
    assert edges[-1] >= 0.0025 * (1.0 - RELATIVE) > edges[-1] / 2.0
    assert all(level.leaks for level in levels) and len(lines) == len(levels)
    assert all(line.endswith(", leaks") for line in lines)
    assert proof.details.visited == sum(level.cells for level in levels)
    assert proof.resolution == edges[-1] == proof.details.cell_size
    assert proof.summary.endswith(", stopped by the resolution")
    assert len(calls) == len(levels)
    before = np.concatenate([[0], np.cumsum([level.cells for level in levels])[:-1]])
    assert [call["budget"] for call in calls] == [10 ** 6 - int(b) for b in before]
    assert all(call["batch"] == 2048 for call in calls)
    parents = [call["parent"] for call in calls]
    assert parents[0] is None and all(p is not None for p in parents[1:])
    coarser = [2.0 * level.cell_size for level in levels[1:]]
    assert [p[0].edge for p in parents[1:]] == pytest.approx(coarser, rel=1e-12)
    assert [p[1].size for p in parents[1:]] == [level.cells for level in levels[:-1]]
    assert proof.details.memory_bytes == 2 * 64 * max(level.cells for level in levels)
    assert all(level.evaluated == level.cells - 1 for level in levels)  # all but the start


@pytest.mark.parametrize(("budget", "deadline", "reason"), [
    (1000, None, Reason.BUDGET), (10 ** 6, -math.inf, Reason.TIME)])
def test_the_budget_and_the_deadline_stop_it(budget: int, deadline: float | None,
                                             reason: Reason) -> None:
    proof = prove_cells(sphere(), OPENED, Pose(CAGE_START), budget=budget, resolution=0.0025,
                        deadline=deadline)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is reason
    assert proof.summary.endswith(f", stopped by the {reason.value}")
    if reason is Reason.BUDGET:
        assert proof.details.visited > 0 and proof.details.levels


def test_the_open_hand_slides_out_before_any_level() -> None:
    proof = prove_cells(sphere(), [0.0] * 3, Pose(np.array([0.0, 0.0, 0.15])), budget=10 ** 6,
                        resolution=0.0025)
    assert proof.verdict is Verdict.ESCAPES and proof.path and proof.path_clearance > 0.0
    assert proof.resolution == 0.0025 and proof.details.levels == ()
    assert proof.details.cell_size == 0.0 and proof.details.memory_bytes == 0
    assert proof.summary == "0 cells visited (0 blocked, 0 mixed, 0 free)"


def test_a_colliding_start_is_not_judged() -> None:
    proof = prove_cells(sphere(), CAGE_THETA, Pose(np.array([0.0, 0.0, 0.05])), budget=10 ** 6,
                        resolution=0.0025)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.START_COLLIDES
    assert proof.resolution == 0.0025 and proof.details.start_clearance <= 0.0


def test_ctrl_c_in_the_slides_is_interrupted(monkeypatch) -> None:
    monkeypatch.setattr(cells_module, "straight_slide", interrupt)
    proof = prove_cells(sphere(), CAGE_THETA, Pose(CAGE_START), budget=10 ** 6,
                        resolution=0.0025)
    assert proof.verdict is Verdict.INTERRUPTED and proof.details.levels == ()


def test_ctrl_c_between_levels_keeps_them(monkeypatch) -> None:
    monkeypatch.setattr(cells_module, "chain_escape", interrupt)
    proof = prove_cells(sphere(), OPENED, Pose(CAGE_START), budget=10 ** 6, resolution=0.0025)
    assert proof.verdict is Verdict.INTERRUPTED and len(proof.details.levels) == 1
    assert proof.details.visited == proof.details.levels[0].cells > 0


def test_ctrl_c_in_a_flood_is_interrupted(monkeypatch) -> None:
    monkeypatch.setattr(cells_module.LevelSpace, "classify", interrupt)
    proof = prove_cells(sphere(), CAGE_THETA, Pose(CAGE_START), budget=10 ** 6,
                        resolution=0.0025)
    assert proof.verdict is Verdict.INTERRUPTED and len(proof.details.levels) == 1


def test_the_default_resolutions() -> None:
    assert default_resolution(sphere()) == pytest.approx(0.1 / 40.0)
    disk = load_problem(PROBLEMS / "paper_disk.toml")
    assert default_resolution(disk) == pytest.approx(0.125 * float(disk.hand.finger_radius))


def test_the_gap_to_the_nearest_cube_by_hand() -> None:
    """Cubes of 1 m with lower corners (2, 0, 0) and (0, 3, 0): from (0.5, 0.5, 0.5)
    1.5 m to the first's face x = 2; from (−1, 3.5, 2) √2 m to the second's edge
    x = 0, z = 1; inside one: 0."""
    corners = np.array([[2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    assert cube_gap(np.array([0.5, 0.5, 0.5]), corners, 1.0) == pytest.approx(1.5)
    assert cube_gap(np.array([-1.0, 3.5, 2.0]), corners, 1.0) == pytest.approx(math.sqrt(2.0))
    assert cube_gap(np.array([2.5, 0.5, 0.5]), corners, 1.0) == 0.0


def test_the_missing_cubes_by_hand() -> None:
    """Two cubes side by side: their box grown by one layer is 4 × 3 × 3 cubes,
    all missing but the two."""
    cubes = np.array([[0, 0, 0], [1, 0, 0]])
    missing = {tuple(int(v) for v in row) for row in missing_cubes(cubes)}
    box = {(i, j, k) for i in range(-1, 3) for j in range(-1, 2) for k in range(-1, 2)}
    assert missing == box - {(0, 0, 0), (1, 0, 0)} and len(missing_cubes(cubes)) == 34


def expected_first_grid(bounds) -> tuple[np.ndarray, float, np.ndarray, int]:
    """The first level by the module docstring's rules: Δ the thinnest wall the
    object meets or 1/16 of the box grown by ρ; a cube edge of 2Δ/√3 (a sphere)
    or Δ/√3 (half of Δ from the cube, half from the orientation cell); the box
    padded by one edge, its lower z snapped to a multiple of the edge below the
    palm's plane z = 0. Returns the origin (3,), the edge, the counts (3,) and
    the layers below z = 0."""
    lo, hi = bounds.box_lo - bounds.reach, bounds.box_hi + bounds.reach
    delta = min(bounds.wall, float((hi - lo).max()) / 16.0)
    edge = delta / math.sqrt(3.0) * (1.0 if bounds.oriented else 2.0)
    origin = lo - edge
    below = math.ceil(-origin[2] / edge)
    origin[2] = -below * edge
    return origin, edge, np.ceil((hi + edge - origin) / edge).astype(int), below


def strictly_inside(polygon: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """(len(xs), len(ys)) whether each grid corner (x, y) lies strictly inside the
    convex (V, 2) polygon: strictly on the same side of every edge."""
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    sides = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        sides.append((b[0] - a[0]) * (gy - a[1]) - (b[1] - a[1]) * (gx - a[0]))
    stack = np.stack(sides)
    return (stack > 1e-12).all(axis=0) | (stack < -1e-12).all(axis=0)


@pytest.mark.parametrize(("name", "theta"), [("paper_sphere", CAGE_THETA),
                                             ("paper_disk", [0.991, 1.240, 1.276]),
                                             ("thumb_sphere", None)])
def test_the_levels_by_hand(name: str, theta: list[float] | None) -> None:
    """Each level halves the edge and doubles the counts from the same origin,
    down to the first edge whose half is finer than the resolution; the palm's
    plane is a plane of cube faces, with the palm wall at every level; a disk's
    orientation cells are finer at each level. The thumb hand's box is longer
    along y than along x."""
    problem = load_problem(PROBLEMS / f"{name}.toml")
    bounds = bounds_of(problem, problem.start_theta if theta is None else theta)
    origin, edge, counts, below = expected_first_grid(bounds)
    assert below > 0
    grids = list(levels(bounds, 0.004))
    assert grids[-1].edge >= 0.004 * (1.0 - RELATIVE) > 0.5 * grids[-1].edge
    assert len(grids) == 1 + math.floor(math.log2(edge / 0.004))
    for k, grid in enumerate(grids):
        np.testing.assert_allclose(grid.origin, origin, atol=1e-15)
        assert grid.edge == pytest.approx(edge / 2 ** k, rel=1e-12)
        np.testing.assert_array_equal(grid.counts, counts * 2 ** k)
        assert grid.wall is not None and grid.wall.plane == below * 2 ** k
        corners = [origin[a] + grid.edge * np.arange(counts[a] * 2 ** k + 1) for a in (0, 1)]
        np.testing.assert_array_equal(grid.wall.inside, strictly_inside(
            bounds.shape.polygon.vertices[:, :2], *corners))
        assert not (grid.origin.flags.writeable or grid.counts.flags.writeable
                    or grid.delta.flags.writeable)
        if bounds.oriented:
            assert grid.axes.level == grids[0].axes.level + k
            assert grid.delta.max() <= grids[0].delta.max() / 2 ** k * (1.0 + 1e-12)


def test_a_cell_is_located_in_the_grid_or_at_its_nearest_border() -> None:
    grid = next(levels(bounds_of(sphere(), CAGE_THETA), 0.004))
    inside = grid.origin + grid.edge * np.array([2.5, 3.5, 4.5])
    np.testing.assert_array_equal(grid.locate(inside, np.eye(3)), [2, 3, 4, 0])
    far = grid.origin + grid.edge * (grid.counts + 5.0)
    np.testing.assert_array_equal(grid.locate(far, np.eye(3))[:3], grid.counts - 1)
    np.testing.assert_array_equal(grid.locate(grid.origin - 1.0, np.eye(3))[:3], [0, 0, 0])
    assert grid.locate(far, np.eye(3)).dtype == np.int64


def test_the_steps_stay_in_the_grid_and_off_the_palm() -> None:
    """The face neighbours of a corner cell that lie in the grid; the cell just
    above the palm's centre may not step down through it, the one beside the
    palm may."""
    grid = next(levels(bounds_of(sphere(), CAGE_THETA), 0.004))
    below = round(-grid.origin[2] / grid.edge)
    for corner in ([0, 0, 0, 0], [*(grid.counts - 1), 0]):
        targets, source = grid.steps(np.array([corner]))
        expected = {tuple(np.add(corner, step)) for step in
                    [(1, 0, 0, 0), (-1, 0, 0, 0), (0, 1, 0, 0), (0, -1, 0, 0), (0, 0, 1, 0),
                     (0, 0, -1, 0)]}
        expected = {t for t in expected if all(0 <= t[i] < grid.counts[i] for i in range(3))}
        assert {tuple(int(v) for v in t) for t in targets} == expected and (source == 0).all()
    middle = np.floor(-grid.origin[:2] / grid.edge).astype(int)  # the cell over (0, 0)
    over_palm = np.array([[*middle, below, 0]])
    targets, _ = grid.steps(over_palm)
    assert [*middle, below - 1, 0] not in targets.tolist() and len(targets) == 5
    beside = np.array([[1, 1, below, 0]])
    expected = {(1 + dx, 1 + dy, below + dz, 0) for dx, dy, dz in
                [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]}
    assert {tuple(int(v) for v in t) for t in grid.steps(beside)[0]} == expected


def test_a_disk_floods_in_batches_of_8192_with_its_cells_angle(monkeypatch) -> None:
    """The disk of the optimiser's cage, stopped by its deadline in the first
    level: that level's flood ran 8,192 cells at a time, and the details give
    its largest orientation cell radius [rad]."""
    calls: list[dict] = []
    monkeypatch.setattr(cells_module, "flood", recording_flood(calls))
    disk = load_problem(PROBLEMS / "paper_disk.toml")
    theta = [1.1472309979767017, 1.2507664012672766, 1.389364451399348]
    proof = prove_cells(disk, theta, Pose(np.array([0.0, 0.0, 0.06893014319738175])),
                        budget=10 ** 6, resolution=0.004, deadline=-math.inf)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.TIME
    assert calls == [{"batch": 8192, "budget": 10 ** 6, "parent": None}]
    first = next(levels(bounds_of(disk, theta), 0.004))
    assert proof.details.cell_angle == float(first.axes.radius.max()) > 0.0


def test_an_escape_through_the_flood_s_chain_of_cells(monkeypatch) -> None:
    """With the straight slides taken away, the sphere of a hand half open
    (θ = 0.5 rad each) leaves through the first level's chain of cells: a path
    from the start pose that ends beyond the hand's box (the object wholly past
    one side of it), each segment re-checked here with the independent re-check."""
    from internals import recheck_poses

    monkeypatch.setattr(cells_module, "straight_slide", lambda *_, **__: None)
    problem = sphere()
    start = Pose(np.array([0.0, 0.0, 0.12]))
    proof = prove_cells(problem, [0.5] * 3, start, budget=10 ** 6, resolution=0.0025)
    assert proof.verdict is Verdict.ESCAPES and len(proof.details.levels) == 1
    path = proof.path
    np.testing.assert_array_equal(path[0].position, start.position)
    bounds = bounds_of(problem, [0.5] * 3)
    end = np.asarray(path[-1].position)
    radius = problem.object.reach
    assert ((end - radius > bounds.box_hi) | (end + radius < bounds.box_lo)).any()
    clearance, _ = recheck_poses(bounds.shape, problem.object,
                                 np.array([p.position for p in path]),
                                 np.array([p.quaternion for p in path]), 1e-4)
    assert clearance > 0.0 and proof.path_clearance > 0.0


def test_a_torus_has_no_palm_wall() -> None:
    """A ring does not contain its centre (a free path may take its centre
    through the palm while the ring hangs around it): the Shadow hand's palm
    lies in z = 0, yet no level of its ring has a wall."""
    ring = load_problem(PROBLEMS / "shadow_ring.toml")
    bounds = bounds_of(ring, ring.start_theta)
    polygon = bounds.shape.polygon
    assert polygon is not None and np.abs(polygon.vertices[:, 2]).max() < 1e-12
    assert not bounds.contains_centre
    assert all(grid.wall is None for grid in levels(bounds, 0.02))


def test_a_resolution_of_exactly_a_level_s_edge_is_reached() -> None:
    """Refined to a resolution of a quarter of the first edge, the levels are
    that edge, its half and its quarter: the quarter is not finer than the
    resolution (within RELATIVE), the next one is."""
    bounds = bounds_of(sphere(), CAGE_THETA)
    first = next(levels(bounds, 1.0)).edge
    edges = [grid.edge for grid in levels(bounds, first / 4.0)]
    assert edges == pytest.approx([first, first / 2.0, first / 4.0], rel=1e-12)
