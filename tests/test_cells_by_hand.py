"""The cell prover's pieces on levels built by hand (``cageopt.proofs.cells``):
the capture region of an oriented object, the classes inherited from the
coarser level or asked of the bounds, the exit gap, the orientation steps, the
run's cell count, a chain escape of two cells, the order of a cell's steps,
and a mesh's escape through a chain of three cells turned about the vertical
(it leaves from the last cell, at that cell's rotation); each expected value
from the geometry of the octahedron's faces, the test's own bounds or its own
cells. A guard of ``proofs/cells.py`` in the mutation runs
(benchmarks/mutation.py).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from internals import bounds_of

from cageopt import Pose, load_problem
from cageopt.proofs.cells import levels

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def edge_sharing(vertices: np.ndarray, o: int) -> set[int]:
    """The triangles of (T, 3, 3) axis-line vertices that share two vertex lines
    with triangle ``o`` (each line's sign fixed by its first nonzero coordinate)."""
    lines = np.round(vertices, 12) + 0.0
    lead = np.take_along_axis(lines, np.argmax(np.abs(lines) > 1e-9, axis=2)[..., None], 2)
    lines = np.where(lead < 0.0, -lines, lines) + 0.0
    mine = {tuple(v) for v in lines[o]}
    return {k for k in range(len(lines)) if k != o
            and len(mine & {tuple(v) for v in lines[k]}) == 2}


def test_a_disk_cell_steps_to_its_faces_and_its_orientation_neighbours() -> None:
    """At face cells of level 1, cell (1, 1, 1, o) steps to its six face
    neighbours at o and, in its cube, to the face cells sharing an edge with o
    (the triangles with two vertex lines in common: ±v is one axis line, so the
    triangles on the equator meet those across it), as integer cells."""
    grid = face_grid(0.01, 3, level=1)
    for o in (0, 5, 15):
        targets, source = grid.steps(np.array([[1, 1, 1, o]]))
        assert targets.dtype == np.int64 and (source == 0).all()
        faces = {(1 + dx, 1 + dy, 1 + dz, o) for dx, dy, dz in
                 [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]}
        sharing = {(1, 1, 1, k) for k in edge_sharing(grid.axes.vertices, o)}
        assert {tuple(int(v) for v in t) for t in targets} == faces | sharing


def test_the_steps_come_cell_by_cell_faces_first_in_the_order_of_faces() -> None:
    """Cells (1, 1, 1, 5) and (2, 1, 1, 9) of a 3-cube grid: first the first
    cell's six face neighbours at +x, −x, +y, −y, +z, −z, then the second's
    five (its +x lies outside the grid), then each cell's orientation
    neighbours in its cube (their set: the faces sharing an edge with its own)."""
    grid = face_grid(0.01, 3, level=1)
    targets, source = grid.steps(np.array([[1, 1, 1, 5], [2, 1, 1, 9]]))
    faces = [(2, 1, 1, 5), (0, 1, 1, 5), (1, 2, 1, 5), (1, 0, 1, 5), (1, 1, 2, 5),
             (1, 1, 0, 5), (1, 1, 1, 9), (2, 2, 1, 9), (2, 0, 1, 9), (2, 1, 2, 9),
             (2, 1, 0, 9)]
    assert [tuple(int(v) for v in t) for t in targets[:11]] == faces
    assert source[:11].tolist() == [0] * 6 + [1] * 5
    turned = targets[11:]
    width = len(turned) // 2
    assert width >= 3 and source[11:].tolist() == [0] * width + [1] * width
    for k, (cube, o) in enumerate([((1, 1, 1), 5), ((2, 1, 1), 9)]):
        mine = turned[k * width:(k + 1) * width]
        assert (mine[:, :3] == cube).all() and o not in mine[:, 3]
        assert set(mine[:, 3].tolist()) == edge_sharing(grid.axes.vertices, o)


# --- the capture region and the classes on hand-built levels ---------------------------------
# Axis-line cells of level 0 are the four faces of the upper octahedron: each a
# quarter of the hemisphere (π/2 sr), a cap of radius arccos(1/√3) about its
# centre (the angle to a vertex), and every two of their centre lines arccos(1/3)
# apart (|(±1, ±1, 1)·(±1, ±1, 1)| / 3 = 1/3).
FACE_SOLID = 0.5 * math.pi
FACE_RADIUS = math.acos(1.0 / math.sqrt(3.0))
FACE_APART = math.acos(1.0 / 3.0)


class FakeBounds:
    """An oriented object of reach ``reach`` [m] whose bounds are set by the test:
    a cell at x index 0 (cube edge ``edge``) is blocked, at index 1 its lower
    bound is exactly Δ (mixed: not above Δ + SAFETY), else Δ + 1e-6 m (free).
    Records each cell it is asked about, with its turn [rad]."""

    oriented = True

    def __init__(self, reach: float, edge: float) -> None:
        self.reach, self.edge = reach, edge
        self.asked: list[tuple[tuple[float, ...], float]] = []

    def classify(self, positions, rotations, delta, turn):
        index = np.floor(positions[:, 0] / self.edge).astype(int)
        self.asked += [(tuple(p), float(t)) for p, t in zip(positions, turn, strict=True)]
        lower = np.where(index == 1, delta, delta + 1e-6)
        return lower, index == 0


def hand_region(grid, cells: list[tuple[int, int, int, int, int]], start: tuple) -> object:
    """A region of the given (ix, iy, iz, o, class) cells around ``start`` (its
    first cell), as a flood leaves it."""
    from cageopt.proofs.flood import SortedRegion

    start_key = grid.key(np.array([start]))
    region = SortedRegion(start_key)
    rest = np.array([c for c in cells if tuple(c[:4]) != tuple(start)])
    keys = grid.key(rest[:, :4])
    order = np.argsort(keys)
    region.add(keys[order], rest[order, 4].astype(np.int8), np.repeat(start_key, len(keys)))
    return region


def face_grid(edge: float, count: int, level: int = 0, bounds=None) -> object:
    from cageopt.geometry.orientations import axis_cells
    from cageopt.proofs.cells import Grid

    return Grid(np.zeros(3), edge, np.full(3, count), axis_cells(level),
                bounds if bounds is not None else FakeBounds(0.01, edge))


def test_the_capture_region_of_a_disk_by_hand() -> None:
    """Start at the centre of cube (2, 2, 2), axis at face 0's centre. The open
    cubes at face 0 are the 3 × 3 × 3 block around it (a blocked one beyond):
    1.5 edges to the nearest cube outside, 27 cubes. At the start cube face 1 is
    open, face 2 blocked, face 3 not visited: the nearest cell not in the
    component is arccos(1/3) away less its cap radius; faces 0 and 1 make π sr.
    Open faces 2 and 3 at cube (3, 3, 3) are not at the start's cube. With every
    face open at the start cube: π/2 and the whole hemisphere."""
    from cageopt.proofs.cells import capture_of
    from cageopt.proofs.flood import BLOCKED, FREE, MIXED

    edge = 0.01
    grid = face_grid(edge, 6)
    centres = grid.axes.centres
    between = np.abs(centres @ centres.T)[~np.eye(4, dtype=bool)]
    np.testing.assert_allclose(between, 1.0 / 3.0, rtol=1e-12)
    np.testing.assert_allclose(grid.axes.radius, FACE_RADIUS, rtol=1e-9)  # padded by rounding
    rotation = grid.axes.rotations[0]
    position = np.full(3, 2.5 * edge)
    start = (2, 2, 2, 0)
    block = [(2 + i, 2 + j, 2 + k, 0, FREE if (i + j + k) % 2 else MIXED)
             for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)]
    around = [(0, 2, 2, 0, BLOCKED), (3, 3, 3, 2, FREE), (3, 3, 3, 3, MIXED)]
    partial = hand_region(grid, [*block, *around, (2, 2, 2, 1, FREE), (2, 2, 2, 2, BLOCKED)],
                          start)
    capture = capture_of(grid, partial, position, rotation)
    assert capture.translation == pytest.approx(1.5 * edge, rel=1e-12)
    assert capture.position_volume == pytest.approx(27 * edge ** 3, rel=1e-12)
    assert capture.rotation == pytest.approx(FACE_APART - FACE_RADIUS, rel=1e-9)
    assert capture.orientation_solid_angle == pytest.approx(2 * FACE_SOLID, rel=1e-9)
    whole = hand_region(grid, [*block, *[(2, 2, 2, o, FREE) for o in (1, 2, 3)]], start)
    capture = capture_of(grid, whole, position, rotation)
    assert capture.rotation == 0.5 * math.pi
    assert capture.orientation_solid_angle == pytest.approx(4 * FACE_SOLID, rel=1e-9)


def coarse_face(axis: np.ndarray, vertices: np.ndarray) -> int:
    """The level-0 face whose geodesic triangle holds ``axis`` (3,): the one with
    ``axis`` on the inner side of all three edges' great circles."""
    sides = np.stack([np.cross(vertices[:, i], vertices[:, (i + 1) % 3]) @ axis
                      for i in range(3)], axis=1)
    return int(np.argmax(sides.min(axis=1)))


def test_the_classes_are_inherited_from_the_coarser_level_else_bounded() -> None:
    """A level of cubes 0.01 m and face cells of level 1 under one of 0.02 m and
    level 0. The coarse cube (0, 0, 0) at face 1 is blocked, (1, 0, 0) at face 2
    free, (0, 1, 0) at face 0 mixed: their parts (cube index // 2, the face whose
    triangle holds the fine cell's centre line) take the blocked and free classes
    unasked; every other cell is asked of the bounds, with its cap radius as the
    turn, and is blocked, mixed (bound exactly Δ) or free by its x index."""
    from cageopt.proofs.cells import LevelSpace
    from cageopt.proofs.flood import BLOCKED, FREE, MIXED

    edge, reach = 0.01, 0.03
    fine_bounds = FakeBounds(reach, edge)
    coarse, fine = face_grid(2 * edge, 2), face_grid(edge, 4, level=1, bounds=fine_bounds)
    decided = {(0, 0, 0, 1): BLOCKED, (1, 0, 0, 2): FREE, (0, 1, 0, 0): MIXED}
    parent = hand_region(coarse, [(*c, k) for c, k in decided.items()], (0, 1, 0, 0))
    space = LevelSpace(fine, exits=None, parent=(coarse, parent))
    cells = np.array([(x, y, z, o) for x in range(4) for y in range(4) for z in range(4)
                      for o in range(fine.axes.count)])
    faces = [coarse_face(c, coarse.axes.vertices) for c in fine.axes.centres]
    assert sorted(faces) == sorted(list(range(4)) * 4)
    got = space.classify(fine.key(cells))
    by_bound = {0: BLOCKED, 1: MIXED}
    asked = set()
    for cell, klass in zip(cells, got, strict=True):
        inherited = decided.get((*(int(v) // 2 for v in cell[:3]), faces[cell[3]]), MIXED)
        if inherited != MIXED:
            assert klass == inherited, cell
        else:
            assert klass == by_bound.get(int(cell[0]), FREE), cell
            centre = tuple(edge * (cell[:3] + 0.5))
            asked.add((centre, int(cell[3])))
    expected = {(c, float(fine.axes.radius[o])) for c, o in asked}
    got_asked = {(tuple(round(v, 12) for v in p), t) for p, t in fine_bounds.asked}
    assert len(fine_bounds.asked) == len(asked)
    assert got_asked == {(tuple(round(v, 12) for v in c), t) for c, t in expected}
    assert (got == BLOCKED).sum() > 0 and (got == FREE).sum() > 0 and (got == MIXED).sum() > 0


def test_how_near_the_exit_a_cell_is_less_its_delta() -> None:
    """The exit gap of a cell is the gap of its centre pose less Δ = (√3/2) h + ρ α."""
    from cageopt.proofs.cells import LevelSpace

    class Gaps:
        def gap(self, positions, rotations):
            return positions[:, 0] * 10.0

    edge, reach = 0.01, 0.03
    grid = face_grid(edge, 4, level=1, bounds=FakeBounds(reach, edge))
    cells = np.array([(x, 1, 2, o) for x in range(4) for o in (0, 5, 15)])
    gaps = LevelSpace(grid, Gaps(), None).exit_gap(grid.key(cells))
    delta = 0.5 * math.sqrt(3.0) * edge + reach * grid.axes.radius[cells[:, 3]]
    np.testing.assert_allclose(gaps, 10.0 * edge * (cells[:, 0] + 0.5) - delta, rtol=1e-12)


def test_a_run_counts_the_cells_a_flood_added() -> None:
    """A resumed flood's region holds the cells counted before: the run adds the
    ones it is told were added, else the whole region."""
    from cageopt.proofs.cells import _Run
    from cageopt.proofs.flood import End, Flood, SortedRegion

    grid = face_grid(0.01, 3)
    region = SortedRegion(grid.key(np.array([[0, 0, 0, 0], [1, 0, 0, 0], [2, 0, 0, 0]])))
    run = _Run(0.0, grid.bounds, 0.01, 0.1)
    run.record(grid, Flood(region, End.COMPLETE), None, added=2)
    assert run.visited == 2
    run.record(grid, Flood(region, End.COMPLETE), None)
    assert run.visited == 5


def test_a_chain_of_two_cells_escapes_through_the_second() -> None:
    """A flood whose exit cell neighbours the start (the cube above it, at the
    half-open hand of θ = 0.5 rad): the escape runs from the start pose through
    that cell's centre and on out of the box, proven."""
    from cageopt.proofs.cells import chain_escape
    from cageopt.proofs.flood import End, Flood, SortedRegion
    from cageopt.proofs.paths import Exits

    problem, theta = load_problem(PROBLEMS / "paper_sphere.toml"), [0.5] * 3
    bounds = bounds_of(problem, theta)
    grid = next(levels(bounds, 0.0025))
    start = Pose(np.array([0.0, 0.0, 0.12]))
    cell = grid.locate(start.position, start.rotation)
    above = cell + np.array([0, 0, 1, 0])
    region = SortedRegion(grid.key(cell[None]))
    region.add(grid.key(above[None]), np.array([1], dtype=np.int8), grid.key(cell[None]))
    visited = Flood(region, End.EXIT, exit_key=int(grid.key(above[None])[0]))
    clearance = float(bounds.lower(start.position[None], start.rotation[None], 1e-6)[0])
    escape = chain_escape(problem, bounds, Exits(bounds), grid.key_centres, visited, start,
                          clearance)
    assert escape is not None
    path, path_clearance = escape
    np.testing.assert_array_equal(path[0].position, start.position)
    assert path_clearance > 0.0 and len(path) >= 2
    # Out of the box straight up from the exit cell's centre.
    np.testing.assert_allclose(path[-1].position[:2],
                               grid.key_centres(grid.key(above[None]))[0][0, :2], atol=1e-12)


def rotation_z(angle: float) -> np.ndarray:
    """The rotation by ``angle`` [rad] about z."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_a_mesh_leaves_a_chain_of_three_cells_from_the_last_at_its_rotation(
        tmp_path: Path) -> None:
    """The L-shaped mesh above the box hand of its case (posts 0.16 m, finger
    radius 0.01 m: the hand ends at z = 0.17 m; the L reaches less than 0.08 m
    from its origin), its start at z = 0.30 m and a chain of three cells: up
    0.02 m turned by 40° about z, up again turned by 80°, then 0.02 m along x
    turned by 120°, all clear of the hand. The escape's last pose (shortcut keeps
    it) goes straight up from the last cell's centre (same x and y, beyond the
    hand's top) at the last cell's rotation: a mesh has no axis of symmetry, so
    its cells' rotations are whole, not only their third columns."""
    import dataclasses

    from mesh_cases import l_block_that_must_turn

    from cageopt.geometry.hand_shape import HandShape
    from cageopt.mesh.cell_bounds import MeshBounds, prover_mesh
    from cageopt.proofs.cells import chain_escape
    from cageopt.proofs.flood import End, Flood, SortedRegion
    from cageopt.proofs.paths import Exits

    case = l_block_that_must_turn(tmp_path)
    obj = prover_mesh(case.problem.object)
    problem = dataclasses.replace(case.problem, object=obj)
    bounds = MeshBounds(HandShape.of(problem.hand, case.theta), obj)
    assert bounds.reach < 0.08
    start = Pose(np.array([0.0, 0.0, 0.30]))
    positions = np.array([[0.0, 0.0, 0.32], [0.0, 0.0, 0.34], [0.02, 0.0, 0.34]])
    rotations = np.array([rotation_z(math.radians(a)) for a in (40.0, 80.0, 120.0)])
    region = SortedRegion(np.array([0]))
    for key in (1, 2, 3):  # the chain 0 → 1 → 2 → 3, as a flood's parents
        region.add(np.array([key]), np.array([1], dtype=np.int8), np.array([key - 1]))
    visited = Flood(region, End.EXIT, exit_key=3)

    def centres(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return positions[keys - 1], rotations[keys - 1]

    escape = chain_escape(problem, bounds, Exits(bounds), centres, visited, start,
                          bounds.path_clearance(start, 0.0))
    assert escape is not None
    path, clearance = escape
    assert clearance > 0.0 and len(path) >= 2
    np.testing.assert_array_equal(path[0].position, start.position)
    tail = path[-1]
    np.testing.assert_allclose(tail.position[:2], positions[-1, :2], atol=1e-12)
    assert tail.position[2] - 0.08 > 0.17
    np.testing.assert_allclose(tail.rotation, rotations[-1], atol=1e-9)
