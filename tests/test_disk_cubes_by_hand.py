"""The blocked cubes' search (cageopt/proofs/disk_cubes.py) on cubes whose
cells are counted by hand, on both the numpy path and the compiled one.

The hand: three fingers of one 0.2 m link standing straight up on the
palm's corners at 0.1 m (vertical capsules). A cube's search spends
9 × 13 = 117 probe disks (the cube's centre and its 8 octant centres, 13
axes each), then 4 root cells (the octahedron's 4 upper faces), then 8
children of a cell whose half diagonal ρ is at least its axis turn, else 4.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from internals import CellBudget, DiskBodies, palm_wall, search_cubes
from test_blocked_cubes import posts as upright_posts

from cageopt.hand import Hand
from cageopt.proofs import disk_cubes
from cageopt.proofs.flood import OutOfCells, OutOfTime

UP = np.array([0.0, 0.0, 1.0])
PROBE_DISKS = 9 * 13
ROOT_CELLS = 4


def posts(finger_radius: float) -> DiskBodies:
    """The three upright fingers of radius ``finger_radius`` [m], as the proof sees them."""
    return upright_posts(finger_radius)[0]


def both_searches(bodies: DiskBodies, centres: np.ndarray, side: float, radius: float,
                  finest: float, per_cube: int = disk_cubes.PER_CUBE
                  ) -> list[tuple[list[bool], list[int]]]:
    """The numpy search and the compiled one, each as (blocked, cells) lists,
    with ``per_cube`` cells a cube."""
    out = []
    for search in (disk_cubes.cube_search, disk_cubes._compiled):
        found, spent, _ = search(bodies, centres, side, radius, UP, finest, per_cube)
        out.append((found.tolist(), spent.tolist()))
    return out


def test_a_cube_whose_centre_disk_alone_is_free_is_decided_by_its_probes() -> None:
    """Fingers of 8 cm radius around the palm's centre, at 10 cm: a horizontal
    disk of radius 1.8 cm centred 10 cm above the palm's centre clears every
    finger by 10 − 8 − 1.8 = 0.2 cm, so the 8 cm cube there is passable by
    its centre probe, for the 117 probe disks and no cell. Each octant centre
    lies 2.8 cm off the axis towards a finger (within 45° of it), where the
    probe disks reach into the finger: only the centre probe decides."""
    bodies = posts(0.08)
    centre = np.array([[0.0, 0.0, 0.1]])
    assert both_searches(bodies, centre, 0.08, 0.018, 1e-3) == [([False], [PROBE_DISKS])] * 2


def test_a_cube_inside_a_finger_is_blocked_by_its_root_cells_within_the_cell_limit() -> None:
    """A 1 cm cube on the axis of a 5 cm finger, disk radius 2 cm: every root
    cell's disk has its centre more than 5 − 0.87 (the half diagonal) cm deep
    in the finger, past its Δ = 0.87 + 2 · 2 sin(27.4°) cm, so the 4 root
    cells show the cube blocked. A limit of 4 cells allows them (the limit is
    passed only above it); a limit of 3 does not: passable by the limit."""
    bodies = posts(0.05)
    centre = np.array([[0.1, 0.0, 0.1]])
    assert both_searches(bodies, centre, 0.01, 0.02, 1e-3, 4) == [
        ([True], [PROBE_DISKS + ROOT_CELLS])] * 2
    assert both_searches(bodies, centre, 0.01, 0.02, 1e-3, 3) == [([False], [PROBE_DISKS])] * 2


def test_a_cell_open_at_exactly_the_finest_delta_decides_its_cube() -> None:
    """A 6 cm cube around a 1 cm finger, disk radius 5 cm: every probe
    collides and the root cells are open. A root cell's Δ is its half
    diagonal 3√3 cm plus the turn 2 r sin(α/2) = r √(2 − 2/√3) of an axis
    within α = arccos(1/√3) of the face's centre axis. At ``finest`` equal to
    that Δ the first root cell decides (one cell); just below it the 4 roots
    are classified and their children searched."""
    bodies = posts(0.01)
    centre = np.array([[0.1, 0.0, 0.1]])
    side, radius = 0.06, 0.05
    root_delta = 0.5 * side * math.sqrt(3.0) + radius * math.sqrt(2.0 - 2.0 / math.sqrt(3.0))
    assert both_searches(bodies, centre, side, radius, root_delta) == [
        ([False], [PROBE_DISKS + 1])] * 2
    for found, spent in both_searches(bodies, centre, side, radius,
                                      float(np.nextafter(root_delta, 0.0))):
        assert found == [False] and spent[0] > PROBE_DISKS + ROOT_CELLS


def root_cell(rho: float) -> tuple[np.ndarray, ...]:
    """One cell of cube 0 centred at the origin, half diagonal ``rho`` [m],
    on the axis triangle x, y, z."""
    return (np.array([0]), np.zeros((1, 3)), np.array([rho]), np.eye(3)[None])


def test_a_cell_whose_half_diagonal_is_one_and_a_half_turns_splits_its_cube() -> None:
    """Splitting the cube into 8 halves ρ (ρ/2 off Δ for 3 doublings of the
    cells), the axis triangle into 4 about halves the turn (turn/2 for 2): the
    cube goes first once ρ/6 ≥ turn/4, ρ ≥ 1.5 turns. Half diagonal ρ = √3 (a
    cube of side 2) and a turn of ρ/1.5: the cube splits into its 8 octant
    cubes of side 1, centred ±0.5 on each axis, x slowest and −0.5 first (the
    order the compiled kernel takes them, so both spend the same cells), each
    of half diagonal √3/2 on the same axes. A turn of ρ/1.4 splits the axis
    triangle into 4 and keeps the cube."""
    rho = math.sqrt(3.0)
    ids, where, half, axes = disk_cubes._children(root_cell(rho), np.array([rho / 1.5]),
                                                  np.array([0]))
    signs = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    assert ids.tolist() == [0] * 8
    np.testing.assert_allclose(where, 0.5 * np.array(signs, dtype=float), atol=1e-15)
    np.testing.assert_allclose(half, [0.5 * rho] * 8)
    assert np.array_equal(axes, np.repeat(np.eye(3)[None], 8, axis=0))
    ids, where, half, axes = disk_cubes._children(root_cell(rho), np.array([rho / 1.4]),
                                                  np.array([0]))
    assert ids.tolist() == [0] * 4 and np.array_equal(where, np.zeros((4, 3)))
    assert half.tolist() == [rho] * 4 and axes.shape == (4, 3, 3)


def test_a_cell_budget_allows_exactly_its_cells_and_its_deadline() -> None:
    """A budget of 5 cells takes 5 and refuses the sixth; a deadline already
    past refuses the next cells however many are left."""
    budget = CellBudget(5)
    budget.spend(5)
    assert budget.spent == 5
    with pytest.raises(OutOfCells):
        budget.spend(1)
    with pytest.raises(OutOfTime):
        CellBudget(100, deadline=-1.0).spend(1)
    CellBudget(100, deadline=math.inf).spend(1)


def test_a_palm_segment_allows_every_step() -> None:
    """Two fingers have a palm segment with no inside: every one of the 26
    steps from every cube is allowed, as a boolean mask the flood indexes with."""
    hand = Hand(2, np.array([0.1]), 0.1, 0.01, np.array([[0.0, math.pi]]))
    steps = palm_wall(hand, np.zeros(3), 0.01, 5)(np.array([[5, 5, 5], [0, 0, 0]]))
    assert steps.dtype == np.bool_ and steps.shape == (2, 26) and steps.all()


def test_a_process_without_numba_searches_its_first_cubes_in_numpy(fresh_kernels) -> None:
    """Before numba is loaded and before the warm-up cells are spent, the
    blocked cubes are searched in numpy (the probe-decided cube of the first
    test: 117 probe disks), and numba stays unloaded."""
    budget = CellBudget(10 ** 6)
    found = search_cubes(posts(0.08), np.array([[0.0, 0.0, 0.1]]), 0.08, 0.018, UP, 1e-3,
                         budget)
    assert found.blocked.tolist() == [False] and found.capped.tolist() == [False]
    assert found.blocked.dtype == found.capped.dtype == bool and budget.spent == PROBE_DISKS
    assert "numba" not in sys.modules
