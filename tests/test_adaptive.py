"""Leak-directed refinement (cageopt.proofs.adaptive): the adjacency across
levels over-approximates the true one, and the verdict does not depend on
the order in which leaking cells are refined.

The true adjacency is computed here from the cells' boxes (two closed boxes
that share a piece of a face of positive area), not from the tree.
"""

from __future__ import annotations

import numpy as np
import pytest

from cageopt import certify, load_problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.proofs import Verdict
from cageopt.proofs.adaptive import Tree, level_of, prove_adaptive, untagged
from cageopt.proofs.bounds import bounds_for
from cageopt.proofs.cells import default_resolution, levels, prove_cells
from cageopt.proofs.paths import Exits

SPHERE_THETA = np.array([1.063, 0.994, 0.402])


def sphere_tree() -> Tree:
    problem = load_problem("problems/paper_sphere.toml")
    bounds = bounds_for(HandShape.of(problem.hand, SPHERE_THETA), problem.object)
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


def test_every_pair_of_leaves_that_share_a_face_is_adjacent() -> None:
    tree = sphere_tree()
    rng = np.random.default_rng(3)
    # Refine a random half of a block of level-0 cells, then a random third of
    # the children of those: leaves of three levels side by side.
    grid0 = tree.grids[0]
    corner = grid0.counts // 2 - 2
    block = np.array([[*(corner + np.array([i, j, k])), 0] for i in range(4) for j in range(4)
                      for k in range(4)])
    chosen = block[rng.random(len(block)) < 0.5]
    tree.refine((np.int64(0) << 56) | grid0.key(chosen))
    kids, _ = tree.split(0, chosen)
    picked = kids[rng.random(len(kids)) < 0.33]
    tree.refine((np.int64(1) << 56) | tree.grids[1].key(picked))
    leaves, _ = tree.resolve(0, block)
    leaves = np.unique(leaves)
    assert len(np.unique(level_of(leaves))) == 3  # three levels of leaves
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
