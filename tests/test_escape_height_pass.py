"""The escape height's lower bound against a pass known from hand geometry,
at any cell size (cageopt.proofs.height_tree, cageopt.proofs.escape_height).

The cup of straight-ish fingers (tests/test_escape_height.py) lets the sphere
out over the pass between two adjacent fingertips, at the height
``z_pass = z_tip + √((r + r_f)² − (d/2)²)`` of its centre. A path of the
centre straight up the axis to ``z_pass + δ/2``, then level out over the
middle of the two tips, is proven collision-free here by the tests' own
distances (tests/own_geometry.py). So under any ceiling at or above
``z_pass + δ/2`` the start's component of not-blocked leaves holds an exit
leaf: a flood under it that ends *complete* is unsound, however coarse the
leaves. The ceiling ``z_pass + δ`` sits a fraction of a millimetre above the
pass, so a lowest height, a ceiling comparison or a resumed flood off by a
part of a cell shows here, where the bracket of the whole bisection (a cell
wide) hides it.

And the bisection's own bookkeeping: the lower bound it reports is a ceiling
one of its floods proved complete, above the start's own height.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cageopt.proofs import escape_height as escape_module
from cageopt.proofs.adaptive import Tree
from cageopt.proofs.cells import levels
from cageopt.proofs.flood import End, SortedRegion
from cageopt.proofs.height_result import gravity_vector
from cageopt.proofs.height_tree import Complete, Leak, TreeCeiling, refine_until_settled
from cageopt.proofs.paths import Exits
from tests.internals import bounds_of
from tests.own_geometry import paper_sphere_hand, sphere_moves_free
from tests.test_escape_height import (
    CUP_THETA,
    RADIUS,
    START,
    paper_sphere,
    tip_pass_rise,
)

#: How far above the pass [m] the tight ceiling sits (the own path crosses at half).
DELTA = 2e-4
#: Cells each flood may classify (the cup needs a few thousand at most).
CELLS = 20_000


def pass_height() -> float:
    """The centre's height [m] at the pass between fingertips 0 and 1."""
    return float(START.position[2]) + tip_pass_rise(CUP_THETA, float(START.position[2]))


def own_path_over_the_pass(height: float) -> list[np.ndarray]:
    """Centre positions (3,) [m]: up the axis to ``height``, then level out
    over the middle of fingertips 0 and 1 until clear of the hand."""
    hand = paper_sphere_hand(CUP_THETA)
    tips = hand.joints[:, -1, :]
    middle = 0.5 * (tips[0] + tips[1])
    outward = np.array([middle[0], middle[1], 0.0]) / np.linalg.norm(middle[:2])
    start = np.asarray(START.position, dtype=float)
    over = np.array([start[0], start[1], height])
    far = over + (hand.reach + 2.0 * RADIUS) * outward
    return [start, over, far]


def test_the_tests_own_path_crosses_the_pass_free() -> None:
    """The witness every test below leans on: free by the tests' own distances,
    within δ/2 of the pass (the same path a little lower collides, so the pass
    height is the true one, not a loose one)."""
    hand = paper_sphere_hand(CUP_THETA)
    path = own_path_over_the_pass(pass_height() + 0.5 * DELTA)
    assert all(sphere_moves_free(hand, RADIUS, a, b) for a, b in itertools.pairwise(path))
    assert hand.sphere_clearance(path[-1][None], RADIUS)[0] > 0.05
    lower = own_path_over_the_pass(pass_height() - 0.5 * DELTA)
    assert not sphere_moves_free(hand, RADIUS, lower[1], lower[2])


def cup_tree(resolution: float) -> tuple[TreeCeiling, tuple[np.ndarray, np.ndarray]]:
    """The escape height's tree of leaves for the cup palm up, its start leaf decided."""
    problem = paper_sphere()
    bounds = bounds_of(problem, CUP_THETA)
    tree = Tree(list(levels(bounds, resolution)), Exits(bounds))
    start_pose = (np.asarray(START.position, dtype=float), START.rotation)
    tree.start_leaf(*start_pose)
    return TreeCeiling(tree, -gravity_vector("palm-up") / 9.80665), start_pose


def flood_under(space: TreeCeiling, start_pose: tuple[np.ndarray, np.ndarray], ceiling: float,
                budget: int, below: Complete | None = None) -> Leak:
    return refine_until_settled(space.under(ceiling), start_pose,
                                budget=space.tree.evaluated + budget, below=below)


@pytest.mark.parametrize("resolution", [0.018, 0.009])
def test_no_flood_under_a_ceiling_over_the_pass_is_complete(resolution: float) -> None:
    """Fresh and resumed floods (the bisection's two kinds) under ceilings
    above the pass: each leaks; the one under half the pass is complete (the
    resumed floods rise from it, through leaves refined since)."""
    space, start_pose = cup_tree(resolution)
    z_pass = pass_height()
    half = 0.5 * (float(START.position[2]) + z_pass)
    low = flood_under(space, start_pose, half, CELLS)
    assert low.end is End.COMPLETE, "half the pass is below it: the cup holds there"
    assert isinstance(low.region, SortedRegion)
    below = Complete(low.region, half, space.tree.mark)
    # Resumed with no leaf refined since: it grows through the walls lifted only.
    assert flood_under(space, start_pose, z_pass + DELTA, CELLS, below).end is End.EXIT
    assert flood_under(space, start_pose, z_pass + 10.0 * DELTA, CELLS).end is End.EXIT
    assert space.tree.refined_since(below.mark).size > 0  # the next resumed flood meets them
    assert flood_under(space, start_pose, z_pass + 0.5 * DELTA, CELLS, below).end is End.EXIT
    assert flood_under(space, start_pose, z_pass + DELTA, CELLS).end is End.EXIT


def test_a_flood_out_of_cells_under_a_ceiling_over_the_pass_is_not_complete() -> None:
    space, start_pose = cup_tree(0.0045)
    ended = flood_under(space, start_pose, pass_height() + DELTA, 300)
    assert ended.end is End.BUDGET


def test_the_lower_bound_is_a_ceiling_proven_complete(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every flood of the bisection recorded: the lower bound plus the start's
    height [m] is the ceiling of one that ended complete, below the pass; with
    floods cut short by few cells (those leak, they prove nothing)."""
    ended: list[tuple[float, End]] = []

    def recorded(space: TreeCeiling, *args: object, **options: object) -> Leak:
        leak = refine_until_settled(space, *args, **options)  # type: ignore[arg-type]
        ended.append((space.ceiling, leak.end))
        return leak

    monkeypatch.setattr(escape_module, "refine_until_settled", recorded)
    z0, z_pass = float(START.position[2]), pass_height()
    for cells in (escape_module.BISECT_CELLS, 150):
        monkeypatch.setattr(escape_module, "BISECT_CELLS", cells)
        ended.clear()
        found = escape_module.escape_height(paper_sphere(), CUP_THETA, START,
                                            gravity_vector("palm-up"), resolution=0.009,
                                            budget=5 * CELLS)
        complete = [c for c, end in ended if end is End.COMPLETE and c < math.inf]
        assert complete and 0.0 < found.lower <= z_pass - z0
        assert any(z0 + found.lower == pytest.approx(c, abs=1e-12) for c in complete), (
            found.lower, complete)
    assert any(end is End.BUDGET for _, end in ended)  # the short floods were cut
