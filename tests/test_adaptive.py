"""Leak-directed refinement (cageopt.proofs.adaptive): the adjacency across
levels over-approximates the true one, and the verdict does not depend on
the order in which leaking cells are refined.

The true adjacency is computed here from the cells' boxes (two closed boxes
that share a piece of a face of positive area), not from the tree.
"""

from __future__ import annotations

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from internals import bounds_of

from cageopt import certify, load_problem
from cageopt.proofs import Verdict
from cageopt.proofs.adaptive import Tree, level_of, prove_adaptive, reopen, untagged
from cageopt.proofs.cells import BATCH, default_resolution, levels, prove_cells
from cageopt.proofs.flood import End, SortedRegion, flood
from cageopt.proofs.height_tree import Complete, TreeCeiling, raised
from cageopt.proofs.paths import Exits

SPHERE_THETA = np.array([1.063, 0.994, 0.402])


def sphere_tree() -> Tree:
    problem = load_problem("problems/paper_sphere.toml")
    bounds = bounds_of(problem, SPHERE_THETA)
    grids = list(levels(bounds, default_resolution(problem)))[:3]
    return Tree(grids, Exits(bounds))


def boxes(tree: Tree, keys: np.ndarray) -> np.ndarray:
    """(M, 2, 3) lower and upper corners [m] of the leaves' cubes."""
    out = np.empty((len(keys), 2, 3))
    for k, key in enumerate(keys):
        grid = tree.grids[int(level_of(np.array([key]))[0])]
        low = grid.origin + grid.edge * grid.cells(untagged(np.array([key])))[0, :3]
        out[k] = low, low + grid.edge
    return out


def share_a_face(corners: np.ndarray, tol: float = 1e-12) -> np.ndarray:
    """(M, M) whether two closed boxes (M, 2, 3) touch across a face piece of
    positive area: they meet in one coordinate and overlap in the other two."""
    low, high = corners[:, None, 0], corners[:, None, 1]
    low2, high2 = corners[None, :, 0], corners[None, :, 1]
    touch = (np.abs(high - low2) < tol) | (np.abs(high2 - low) < tol)
    overlap = np.minimum(high, high2) - np.maximum(low, low2) > tol
    return (touch.sum(axis=2) == 1) & (overlap.sum(axis=2) == 2)


def three_levels(seed: int) -> tuple[Tree, np.ndarray]:
    """A tree and its leaves in a block of 4³ level-0 cells: a random half of
    them refined, then a random third of their children (three levels side by
    side)."""
    tree = sphere_tree()
    rng = np.random.default_rng(seed)
    grid0 = tree.grids[0]
    corner = grid0.counts // 2 - 2
    block = np.array([[*(corner + np.array([i, j, k])), 0] for i in range(4) for j in range(4)
                      for k in range(4)])
    chosen = block[rng.random(len(block)) < 0.5]
    tree.refine((np.int64(0) << 56) | grid0.key(chosen))
    kids, _ = tree.split(0, chosen)
    picked = kids[rng.random(len(kids)) < 0.33]
    tree.refine((np.int64(1) << 56) | tree.grids[1].key(picked))
    leaves = np.unique(tree.resolve(0, block)[0])
    assert len(np.unique(level_of(leaves))) == 3  # three levels of leaves
    return tree, leaves


def test_every_pair_of_leaves_that_share_a_face_is_adjacent() -> None:
    tree, leaves = three_levels(3)
    corners = boxes(tree, leaves)
    found, source = tree.neighbours(leaves)
    adjacent = {(int(leaves[s]), int(k)) for s, k in zip(source, found, strict=True)}
    faces = np.argwhere(share_a_face(corners))
    missing = [(i, j) for i, j in faces if (int(leaves[i]), int(leaves[j])) not in adjacent]
    assert missing == []
    across = level_of(leaves[faces[:, 0]]) != level_of(leaves[faces[:, 1]])
    assert across.sum() > 200  # many of the pairs checked are across levels


def test_refined_leaves_leave_no_gap_and_no_overlap() -> None:
    tree = sphere_tree()
    grid0 = tree.grids[0]
    cell = np.array([[*(grid0.counts // 2), 0]])
    tree.refine((np.int64(0) << 56) | grid0.key(cell))
    leaves, _ = tree.resolve(0, cell)
    volume = sum(np.prod(b[1] - b[0]) for b in boxes(tree, leaves))
    assert len(leaves) == 8 and volume == pytest.approx(grid0.edge ** 3)


@pytest.mark.parametrize("scale", [1.0, 0.9, 0.8])
def test_the_verdict_does_not_depend_on_the_refinement_order(scale: float) -> None:
    problem = load_problem("problems/paper_sphere.toml")
    theta = SPHERE_THETA * scale
    pose = certify(problem, theta, prove=False).object_pose
    resolution = default_resolution(problem)
    coarse = prove_adaptive(problem, theta, pose, budget=100_000, resolution=resolution)
    fine = prove_adaptive(problem, theta, pose, budget=100_000, resolution=resolution,
                          order="fine")
    uniform = prove_cells(problem, theta, pose, budget=100_000, resolution=resolution)
    assert coarse.verdict is fine.verdict is uniform.verdict
    assert coarse.verdict in (Verdict.CAGED, Verdict.ESCAPES)
    if scale == 0.9:  # this one leaks at the first level: refinement decided it
        assert len(coarse.details.levels) > 1 and len(fine.details.levels) > 1


def resume_after(tree: Tree, region: SortedRegion, picks: np.ndarray, pending: np.ndarray,
                 pose_at: tuple[np.ndarray, np.ndarray]) -> tuple[SortedRegion, np.ndarray,
                                                                    np.ndarray]:
    """Refine ``picks`` and reopen the region as the proof does: the region, the
    frontier, and the start's leaf now."""
    assert tree.refine(picks) > 0
    start = tree.leaf_at(*pose_at)
    region, frontier = reopen(tree, region, picks, pending, start)
    return region, frontier, start


def assert_same_flood(tree: Tree, region: SortedRegion, frontier: np.ndarray,
                      start: np.ndarray) -> None:
    """The resumed flood, expanding every open cell but the exit cells, visits
    exactly the cells, with the same classes, as a flood from the start alone
    over the same leaves."""
    everything = 10 ** 9  # exit cells to find: the whole component is flooded
    resumed = flood(tree, start, exit_gap=tree.exit_gap, batch=BATCH, region=region,
                    frontier=frontier, leaks=everything)
    fresh = flood(tree, start, exit_gap=tree.exit_gap, batch=BATCH,
                  region=tree.region_of(start), leaks=everything)
    assert resumed.end is fresh.end
    np.testing.assert_array_equal(resumed.region.keys, fresh.region.keys)
    np.testing.assert_array_equal(resumed.region.classes, fresh.region.classes)
    np.testing.assert_array_equal(np.sort(resumed.exits), np.sort(fresh.exits))


def test_a_resumed_flood_after_leaks_visits_what_a_fresh_flood_visits() -> None:
    """Leaks of the paper's sphere hand opened to 0.85, refined round after round
    (coarse first, 4 leaks a round), the flood resumed each time."""
    problem = load_problem("problems/paper_sphere.toml")
    theta = SPHERE_THETA * 0.85
    pose = certify(problem, theta, prove=False).object_pose
    bounds = bounds_of(problem, theta)
    tree = Tree(list(levels(bounds, default_resolution(problem))), Exits(bounds))
    at = (np.asarray(pose.position, dtype=float), pose.rotation)
    start = tree.start_leaf(*at)
    region, frontier = tree.region_of(start), start
    cut = 0
    for _ in range(10):
        done = flood(tree, start, exit_gap=tree.exit_gap, batch=BATCH, region=region,
                     frontier=frontier, leaks=4)
        assert done.end is End.EXIT
        chains = np.unique(np.concatenate([region.chain(int(k)) for k in done.exits]))
        picks = tree.leaking(region, chains, "coarse")
        cut += len(region.reached_through(picks)) - len(picks)
        region, frontier, start = resume_after(tree, region, picks, done.pending, at)
    assert cut > 100  # cells reached through refined ones left the region and came back
    assert len(np.unique(level_of(region.keys))) >= 2
    assert_same_flood(tree, region, frontier, start)


def test_a_resumed_flood_after_any_refinement_visits_what_a_fresh_flood_visits() -> None:
    """Orientation cells too: the optimiser's disk cage, random mixed leaves of
    its component refined in three rounds (the start's leaf among them once)."""
    problem = load_problem("problems/paper_disk.toml")
    theta = np.array([1.1472309979764184, 1.2507664012671083, 1.3893644513988623])
    pose = certify(problem, theta, prove=False).object_pose
    bounds = bounds_of(problem, theta)
    tree = Tree(list(levels(bounds, default_resolution(problem)))[:3], Exits(bounds))
    at = (np.asarray(pose.position, dtype=float), pose.rotation)
    start = tree.leaf_at(*at)
    region, frontier = tree.region_of(start), start
    rng = np.random.default_rng(5)
    for round_ in range(3):
        done = flood(tree, start, exit_gap=tree.exit_gap, batch=BATCH, region=region,
                     frontier=frontier)
        assert done.complete
        mixed = region.keys[(region.classes == 1) & (level_of(region.keys) < 2)]
        picks = np.unique(rng.choice(mixed, size=min(25, len(mixed)), replace=False))
        if round_ == 1:
            picks = np.union1d(picks, start)
        region, frontier, start = resume_after(tree, region, picks, np.zeros(0, np.int64), at)
    assert_same_flood(tree, region, frontier, start)


def test_the_verdict_does_not_depend_on_which_leaking_leaves_are_refined() -> None:
    """Any non-empty part of the candidates refined per leak (drawn at random)
    gives the verdict of the uniform levels: the paper's sphere hand opened to
    0.9 is caged, and its first level leaks."""
    problem = load_problem("problems/paper_sphere.toml")
    theta = SPHERE_THETA * 0.9
    pose = certify(problem, theta, prove=False).object_pose
    resolution = default_resolution(problem)
    reference = prove_cells(problem, theta, pose, budget=100_000, resolution=resolution)
    assert reference.verdict is Verdict.CAGED
    reached = reach.counter("test_adaptive: refined in another order")

    @settings(max_examples=4, deadline=None)
    @given(st.integers(0, 2 ** 32 - 1), st.sampled_from([1, 4, 32]))
    def check(seed: int, leaks: int) -> None:
        rng = np.random.default_rng(seed)
        chosen = [0]

        def some(candidates: np.ndarray) -> np.ndarray:
            part = candidates[rng.random(len(candidates)) < 0.75]
            chosen[0] += 1
            return part if part.size else candidates[:1]

        proof = prove_adaptive(problem, theta, pose, budget=100_000, resolution=resolution,
                               order=some, leaks=leaks)
        reached["cases"] += 1
        reached["refined"] += chosen[0] > 1
        assert proof.verdict is reference.verdict

    check()
    reach.require(reached, "refined", share=0.9)


def test_adjacent_holds_every_leaf_that_has_a_leaf_among_its_neighbours() -> None:
    """``adjacent`` (what a resumed flood expands again) is the reverse of
    ``neighbours`` too: for leaves of three levels side by side, every leaf A
    with B among its neighbours is among B's adjacent leaves."""
    tree, leaves = three_levels(8)
    rng = np.random.default_rng(8)
    found, source = tree.neighbours(leaves)
    coarser = level_of(leaves[source]) < level_of(found)
    assert coarser.sum() > 100  # pairs whose first leaf is the coarser
    pairs = np.concatenate([rng.choice(np.flatnonzero(coarser), 150, replace=False),
                            rng.choice(np.flatnonzero(~coarser), 50, replace=False)])
    for a, b in zip(leaves[source[pairs]], found[pairs], strict=True):
        assert a in tree.adjacent(np.array([b]))


def test_a_flood_raised_to_a_higher_ceiling_visits_what_a_fresh_flood_visits() -> None:
    """The escape height's floods (cageopt.proofs.height_tree): the complete
    component of the paper's sphere hand opened to 0.85 under a low ceiling,
    random mixed leaves of it refined, then raised to a higher ceiling. Leaves
    the low ceiling walled off come back (counted), as do leaves reached
    through refined ones."""
    problem = load_problem("problems/paper_sphere.toml")
    theta = SPHERE_THETA * 0.85
    pose = certify(problem, theta, prove=False).object_pose
    bounds = bounds_of(problem, theta)
    tree = Tree(list(levels(bounds, default_resolution(problem)))[:4], Exits(bounds))
    at = (np.asarray(pose.position, dtype=float), pose.rotation)
    start = tree.start_leaf(*at)
    z0 = float(at[0][2])
    low = TreeCeiling(tree, np.array([0.0, 0.0, 1.0]), z0 + 0.02)
    done = flood(low, start, batch=BATCH, region=tree.region_of(start))  # no exit test
    assert done.complete
    below = Complete(done.region, low.ceiling, tree.mark)
    walled = done.region.keys[(done.region.classes == 0)
                              & (tree.classify(done.region.keys) != 0)]
    rng = np.random.default_rng(3)
    region = done.region
    mixed = region.keys[(region.classes == 1) & (level_of(region.keys) < 3)]
    picks = np.unique(rng.choice(mixed, size=min(40, len(mixed)), replace=False))
    assert tree.refine(picks) > 0
    assert len(region.reached_through(picks)) > len(picks)  # some leaves were reached through them
    high = low.under(z0 + 0.05)
    assert (high.classify(walled) != 0).sum() > 0  # the low ceiling walled these off alone
    start = tree.leaf_at(*at)
    region, frontier = raised(high, below, start)
    resumed = flood(high, start, batch=BATCH, region=region, frontier=frontier)
    fresh = flood(high, start, batch=BATCH, region=tree.region_of(start))
    assert resumed.complete and fresh.complete
    assert fresh.region.size > below.region.size
    np.testing.assert_array_equal(resumed.region.keys, fresh.region.keys)
    np.testing.assert_array_equal(resumed.region.classes, fresh.region.classes)
