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
from internals import bounds_of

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


def interrupt(*_: object, **__: object) -> None:
    """Ctrl-C, where the proof calls this."""
    raise KeyboardInterrupt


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


@pytest.fixture(scope="module")
def opened() -> tuple:
    lines: list[str] = []
    proof = prove_cells(sphere(), OPENED, Pose(CAGE_START), budget=10 ** 6, resolution=0.0025,
                        progress=lines.append)
    return proof, lines


def test_the_opened_hand_leaks_down_to_the_resolution(opened) -> None:
    """Each level halves the cubes, the last one is the first whose half would be
    finer than the resolution; every level leaks; the counts add up."""
    proof, lines = opened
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


@pytest.mark.parametrize(("name", "theta"), [("paper_sphere", CAGE_THETA),
                                             ("paper_disk", [0.991, 1.240, 1.276])])
def test_the_levels_by_hand(name: str, theta: list[float]) -> None:
    """Each level halves the edge and doubles the counts from the same origin,
    down to the first edge whose half is finer than the resolution; the palm's
    plane is a plane of cube faces, with the palm wall at every level; a disk's
    orientation cells are finer at each level."""
    problem = load_problem(PROBLEMS / f"{name}.toml")
    bounds = bounds_of(problem, theta)
    origin, edge, counts, below = expected_first_grid(bounds)
    assert below > 0
    grids = list(levels(bounds, 0.004))
    assert grids[-1].edge >= 0.004 * (1.0 - RELATIVE) > 0.5 * grids[-1].edge
    assert len(grids) == 1 + math.floor(math.log2(edge / 0.004))
    for k, grid in enumerate(grids):
        np.testing.assert_allclose(grid.origin, origin, atol=1e-15)
        assert grid.edge == pytest.approx(edge / 2 ** k, rel=1e-12)
        np.testing.assert_array_equal(grid.counts, counts * 2 ** k)
        assert grid.wall is not None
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
    assert [1, 1, below - 1, 0] in grid.steps(beside)[0].tolist()
