"""The compiled kernels (cageopt.kernels) against the numpy bounds they replace.

The numpy bounds of cageopt.proofs.disk_depth are tested for soundness
elsewhere (tests/test_disk_proof.py, tests/test_flood_fast.py, against the
tests' own geometry); here the kernels must give the same classes on many
random cells of several hands (same or tighter would be sound; the kernels are
built to be the same), the same depths to rounding, and the centre flood the
same cells and verdict on either path.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest
from internals import CellBudget, DiskBodies, blocked_cubes, disk_flood
from own_geometry import CEX_POSITION, CEX_QUATERNION, CEX_THETA

from cageopt import kernels
from cageopt.geometry import tolerances
from cageopt.hand import Hand
from cageopt.proofs import Verdict, disk_depth
from cageopt.proofs.flood import BLOCKED, FREE, MIXED

pytest.importorskip("numba")


def both(call):  # type: ignore[no-untyped-def]
    """``call()`` on the numpy path and on the compiled path."""
    try:
        kernels.use_compiled(False)
        reference = call()
        kernels.use_compiled(True)
        return reference, call()
    finally:
        kernels.use_compiled(None)


def random_cells(seed: int, fingers: int, count: int = 4000):
    """A hand, its bodies and ``count`` random cells: centres around the hand,
    unit axes on the upper hemisphere, Δ from 0 to 2 cm and its part from
    the axis turning (0 to Δ), a third of the centres near the palm's plane."""
    rng = np.random.default_rng(seed)
    hand = Hand(fingers, np.array([0.06, 0.05, 0.04][: 2 + seed % 2]), 0.06, 0.004 + 0.003 * seed,
                np.array([[-0.3, 1.8]] * (2 + seed % 2)))
    theta = rng.uniform(0.4, 1.5, 2 + seed % 2)
    bodies = DiskBodies.of(hand, hand.joint_positions(theta))
    centres = rng.uniform(-0.1, 0.1, (count, 3))
    centres[:, 2] = np.where(rng.random(count) < 0.33, rng.uniform(-0.01, 0.01, count),
                             rng.uniform(-0.05, 0.15, count))
    normals = rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[normals[:, 2] < 0.0] *= -1.0
    delta = rng.uniform(0.0, 0.02, count)
    radius = float(rng.uniform(0.02, 0.09))
    # A quarter graze the palm's plane: the rim's lowest point 0.1–30 µm above it,
    # where only the palm edges' bounds can tell a free disk.
    graze = rng.random(count) < 0.25
    tilt = np.linalg.norm(normals[:, :2], axis=1)
    centres[graze, 2] = radius * tilt[graze] + rng.uniform(1e-7, 3e-5, int(graze.sum()))
    turn = delta * rng.uniform(0.0, 1.0, count)
    return bodies, centres, normals, radius, delta, turn


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4), (2, 5), (3, 6)])
def test_the_kernel_classes_equal_the_numpy_classes(seed: int, fingers: int) -> None:
    bodies, centres, normals, radius, delta, turn = random_cells(seed, fingers)
    numpy_classes, kernel_classes = both(
        lambda: disk_depth.classify_cells(bodies, centres, normals, radius, delta, turn))
    # The numpy classes from the depth and gap directly (the kernel's reference).
    depth, gap = disk_depth.penetration(bodies, centres, normals, radius, turn)
    free = disk_depth.provably_free(centres, normals, radius, gap)
    expected = np.where(free, FREE, np.where(depth > delta + tolerances.SAFETY, BLOCKED, MIXED))
    assert np.array_equal(numpy_classes, expected)
    assert np.array_equal(kernel_classes, expected)
    # Every class is reached, so a kernel that errs on one cannot pass by absence;
    # and cells whose class the turn decides (blocked only with it).
    assert min(np.bincount(expected, minlength=3)) > 50
    still, _ = disk_depth.penetration(bodies, centres, normals, radius)
    assert np.sum((depth > delta + tolerances.SAFETY) & (still <= delta + tolerances.SAFETY)
                  & (expected == BLOCKED)) > 20


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4)])
def test_the_kernel_probes_equal_the_numpy_probes(seed: int, fingers: int) -> None:
    bodies, centres, normals, radius, _, _ = random_cells(seed, fingers)
    reference, compiled = both(lambda: disk_depth.any_free(bodies, centres, normals, radius, 8))
    assert np.array_equal(reference, compiled)
    assert 0 < compiled.sum() < len(compiled)


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4)])
def test_the_kernel_depths_equal_the_numpy_depths(seed: int, fingers: int) -> None:
    bodies, centres, normals, radius, _, _ = random_cells(seed, fingers)
    palm = DiskBodies(bodies.starts, bodies.ends, bodies.finger_radius, bodies.edge_normals,
                      bodies.apothem, bodies.edge_starts, bodies.edge_ends)
    for with_palm in (palm, None):
        reference, compiled = both(lambda p=with_palm: disk_depth.disk_depth(
            bodies, p, centres, normals, radius))
        assert np.max(np.abs(reference - compiled)) < 1e-15
        assert np.count_nonzero(reference > 0.0) > 100


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (2, 5)])
def test_links_far_above_or_below_the_disk_leave_the_kernel_classes_numpy_s(seed: int,
                                                                          fingers: int) -> None:
    """Cells whose disk cuts the palm's plane (never free) and has a link on
    one side of its plane, at least the blocking threshold r_f − Δ away from
    it though nearer its centre than r + r_f − Δ: the kernel skips that link's
    search by its height; the classes stay numpy's, also where the height is
    within 0.1 mm of the threshold."""
    bodies, centres, normals, radius, delta, turn = random_cells(seed, fingers)
    threshold = bodies.finger_radius - delta - tolerances.SAFETY  # (M,) r_f − Δ [m]
    # Heights (M, K) of each link's ends over each disk's plane, and the
    # distance of each link from each disk's centre, computed here.
    heights = [np.einsum("mkj,mj->mk", ends[None] - centres[:, None], normals)
               for ends in (bodies.starts, bodies.ends)]
    one_side = heights[0] * heights[1] > 0.0
    height = np.where(one_side, np.minimum(np.abs(heights[0]), np.abs(heights[1])), 0.0)
    along = bodies.ends - bodies.starts
    t = np.clip(np.einsum("mkj,kj->mk", centres[:, None] - bodies.starts[None], along)
                / np.sum(along * along, axis=1), 0.0, 1.0)
    feet = bodies.starts[None] + t[..., None] * along[None]
    near = np.linalg.norm(centres[:, None] - feet, axis=2) - radius < threshold[:, None]
    tilt = np.linalg.norm(normals[:, :2], axis=1)
    cuts_palm = np.abs(centres[:, 2]) < radius * tilt
    skipped = cuts_palm[:, None] & near & (height >= threshold[:, None])
    close = skipped & (height < threshold[:, None] + 1e-4)
    assert skipped.any(axis=1).sum() > 500 and close.any(axis=1).sum() >= 3
    numpy_classes, kernel_classes = both(
        lambda: disk_depth.classify_cells(bodies, centres, normals, radius, delta, turn))
    assert np.array_equal(numpy_classes, kernel_classes)


def test_a_link_parallel_to_the_disk_blocks_it_on_both_paths_just_below_the_threshold() -> None:
    """Disks cutting the palm's plane, each with one link parallel to it, over
    its inside, at a height within 50 µm of the blocking threshold r_f − Δ:
    the link's distance is that height, so it blocks exactly below the
    threshold; the kernel, which skips links by their height, gives numpy's
    classes on both sides of it."""
    bodies, _, _, _, _, _ = random_cells(1, 4, 1)
    rng = np.random.default_rng(7)
    count, radius = 6000, 0.06
    link = rng.integers(len(bodies.starts), size=count)
    along = bodies.ends[link] - bodies.starts[link]
    normals = np.cross(along, rng.normal(size=(count, 3)))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals[normals[:, 2] < 0.0] *= -1.0
    delta = rng.uniform(0.0, 0.5 * bodies.finger_radius, count)
    offset = rng.uniform(-5e-5, 5e-5, count)
    height = bodies.finger_radius - delta - tolerances.SAFETY + offset
    side = rng.choice([-1.0, 1.0], count)[:, None]
    centres = 0.5 * (bodies.starts[link] + bodies.ends[link]) - side * height[:, None] * normals
    inside = 0.5 * np.linalg.norm(along, axis=1) < radius  # the link's ends over the disk
    cuts_palm = np.abs(centres[:, 2]) < radius * np.linalg.norm(normals[:, :2], axis=1)
    keep = inside & cuts_palm
    assert keep.sum() > 1500
    centres, normals, delta, offset = centres[keep], normals[keep], delta[keep], offset[keep]
    numpy_classes, kernel_classes = both(
        lambda: disk_depth.classify_cells(bodies, centres, normals, radius, delta))
    assert np.array_equal(numpy_classes, kernel_classes)
    # The threshold decides: blocked cells just below it, open ones just above.
    assert np.sum((offset < -1e-6) & (kernel_classes == BLOCKED)) > 500
    assert np.sum((offset > 1e-6) & (kernel_classes == MIXED)) > 150


def test_the_kernels_carry_the_tolerances_of_the_geometry() -> None:
    from cageopt.kernels import disk

    assert disk.DEGENERATE == tolerances.DEGENERATE
    assert disk.PARALLEL == tolerances.PARALLEL
    assert disk.BLOCKED == BLOCKED and disk.FREE == FREE and disk.OPEN == MIXED


def test_the_centre_flood_is_the_same_on_both_paths() -> None:
    # The lid box of tests/test_flood_fast.py: a jammed disk, caged.
    hand = Hand(8, np.array([0.05, 0.1]), 0.1, 0.03, np.array([[0.0, math.pi]] * 2))
    theta = [0.5 * math.pi, 0.5 * math.pi]
    reference, compiled = both(lambda: disk_flood(hand, theta, 0.062, np.array([0, 0, 0.01]),
                                                  np.array([0.0, 0.0, 1.0])))
    assert reference.verdict == compiled.verdict == Verdict.CAGED
    assert reference.details.cells == compiled.details.cells
    assert reference.details.walls == compiled.details.walls
    assert reference.details.cubes == compiled.details.cubes


def test_a_process_starts_on_numpy_and_switches_after_its_warm_cells(monkeypatch,
                                                                     fresh_kernels) -> None:
    assert not kernels.compiled(kernels.WARM_CELLS - 1)
    assert not kernels.compiled(1)
    assert kernels.compiled(1)
    monkeypatch.setenv(kernels.SWITCH, "numpy")
    assert not kernels.compiled(1)
    monkeypatch.setenv(kernels.SWITCH, "numba")
    monkeypatch.setitem(kernels._state, "numpy_cells", 0)
    assert kernels.compiled(1)


def random_cubes(seed: int, fingers: int, count: int = 24):
    """A hand, its bodies and ``count`` random cubes of the flood's size (half
    the finger radius) around it: a quarter centred on the links' axes (most
    blocked), a quarter astride the palm's plane, a quarter at the height
    r sin 30° (the rim of a disk tilted 30° from the start axis grazing the
    palm's plane), the rest near the links but two far above the hand."""
    bodies, _, _, _, _, _ = random_cells(seed, fingers, 1)
    rng = np.random.default_rng(100 + seed)
    side = 0.5 * bodies.finger_radius
    radius = float(rng.uniform(10.0, 20.0)) * side
    link = rng.integers(len(bodies.starts), size=count)
    along = rng.uniform(0.1, 0.9, count)[:, None]
    centres = bodies.starts[link] + along * (bodies.ends[link] - bodies.starts[link])
    quarter = count // 4
    centres[quarter:] += rng.normal(0.0, 3.0 * side, (count - quarter, 3))
    centres[quarter:2 * quarter, 2] = rng.uniform(-0.5, 0.5, quarter) * side
    centres[2 * quarter:3 * quarter, 2] = radius * 0.5 + rng.uniform(-0.5, 0.5, quarter) * side
    centres[-2:] = [0.0, 0.0, 0.4]  # far above the hand: free
    return bodies, centres, side, radius


@pytest.mark.parametrize(("seed", "fingers", "finest"),
                         [(0, 3, 0.05), (1, 4, 2.0), (2, 5, 0.05), (3, 6, 2.0)])
def test_the_cube_kernel_decides_every_cube_as_the_numpy_search(seed: int, fingers: int,
                                                                finest: float) -> None:
    """The same blocked cubes and the same cells per cube, on either path;
    the smallest Δ ``finest`` (in cube sides) small enough that cubes are
    decided by their cells' classes, or large enough that cells stay open at it."""
    from cageopt.proofs import disk_cubes

    bodies, centres, side, radius = random_cubes(seed, fingers)
    start_axis, finest = np.array([0.0, 0.0, 1.0]), finest * side
    reference, compiled = both(lambda: blocked_cubes(
        bodies, centres, side, radius, start_axis, finest, CellBudget(10 ** 8)))
    assert np.array_equal(reference, compiled)
    blocked, spent, capped = disk_cubes.cube_search(bodies, centres, side, radius, start_axis,
                                                    finest)
    kernel_blocked, kernel_spent, kernel_capped = disk_cubes._compiled(
        bodies, centres, side, radius, start_axis, finest)
    assert np.array_equal(blocked, reference) and np.array_equal(kernel_blocked, reference)
    assert np.array_equal(spent, kernel_spent) and np.array_equal(capped, kernel_capped)
    assert not (capped & blocked).any()
    # Every way a cube is decided is reached: blocked, passable by a probe,
    # passable by its cells.
    by_probe = spent == disk_cubes.PROBES
    assert blocked.sum() >= 1 and (by_probe & ~blocked).sum() >= 1
    assert (~by_probe & ~blocked).sum() >= 1
    # With fewer cells a cube, both paths run out of them on the same cubes.
    few = int(np.median(spent[~by_probe])) - disk_cubes.PROBES
    searches = [search(bodies, centres, side, radius, start_axis, finest, few)
                for search in (disk_cubes.cube_search, disk_cubes._compiled)]
    (numpy_blocked, numpy_spent, numpy_capped), (kernel_blocked, _, kernel_capped) = searches
    assert numpy_capped.any() and np.array_equal(numpy_capped, kernel_capped)
    assert np.array_equal(numpy_blocked, kernel_blocked)
    assert (numpy_spent <= disk_cubes.PROBES + few).all()


def test_the_slides_the_kernels_reject_are_slides_the_straight_slide_rejects() -> None:
    """A slide with a sample the kernels call blocked (Δ = 0) has a sample
    whose clearance bound (the straight slide's own, DiskBounds) is not
    positive: dropping it first changes no slide's fate. Poses around the
    paper disk's hand at random; both kinds of slide occur."""
    from cageopt import load_problem
    from cageopt.geometry.rotations import rotation_between
    from cageopt.objects import Pose
    from cageopt.proofs import centre_flood, paths
    from cageopt.proofs.bounds import DiskBounds

    problem = load_problem("problems/paper_disk.toml")
    hand, radius = problem.hand, problem.object.reach
    rng = np.random.default_rng(7)
    directions = np.array([d / np.linalg.norm(d) for d in
                           [(1, 0, 0), (0, 1, 0), (0, 0, 1), (-1, -1, 0), (1, 1, 1), (0, -1, -1)]])
    dropped = kept = 0
    for _ in range(8):
        theta = rng.uniform(0.3, 1.4, len(hand.link_lengths))
        bodies = DiskBodies.of(hand, hand.joint_positions(theta))
        bounds = DiskBounds(centre_flood.HandShape.of(hand, theta), radius)
        far = paths.Exits(bounds).far
        axis = rng.normal(size=3)
        pose = Pose(rng.uniform(-0.05, 0.05, 3) + np.array([0.0, 0.0, 0.08]),
                    rotation_between(np.array([0.0, 0.0, 1.0]), axis / np.linalg.norm(axis)))
        collide = centre_flood._slides_collide(bodies, far, pose, directions, radius)
        samples = (pose.position + paths.SLIDE_SAMPLES[None, :, None] * far
                   * directions[:, None, :]).reshape(-1, 3)
        lower = bounds.lower(samples, np.broadcast_to(pose.rotation, (len(samples), 3, 3)),
                             1e-4).reshape(len(directions), -1)
        rejected = ~np.all(lower > 0.0, axis=1)
        assert np.all(rejected[collide])
        dropped, kept = dropped + int(collide.sum()), kept + int((~collide).sum())
    assert dropped >= 5 and kept >= 5


def test_the_counterexample_slides_out_on_both_paths() -> None:
    """The disk of problems/disk_counterexample.toml slides out along
    (cos 45°, sin 45°, 0) (docs/reference.md), found with the kernels'
    rejection of slides first and without it."""
    from cageopt import load_problem
    from cageopt.objects import Pose
    from cageopt.proofs import prove_disk_cage

    problem = load_problem("problems/disk_counterexample.toml")
    pose = Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION))
    reference, compiled = both(lambda: prove_disk_cage(problem, CEX_THETA, pose))
    for proof in (reference, compiled):
        assert proof.verdict is Verdict.ESCAPES
        assert np.allclose(proof.details.point, [math.sqrt(0.5), math.sqrt(0.5), 0.0])


def test_a_sweep_worker_of_disks_uses_the_kernels_from_its_first_cell(monkeypatch) -> None:
    """solve_chunk preloads the kernels for a chunk of disk designs (the
    worker then proves every disk compiled), not for a chunk of spheres; and
    CAGEOPT_KERNELS=numpy still wins."""
    from cageopt import load_problem
    from cageopt.sweep.run import solve_chunk

    monkeypatch.delitem(sys.modules, "numba", raising=False)
    monkeypatch.delenv(kernels.SWITCH, raising=False)
    monkeypatch.setattr(kernels, "_state", {**kernels._state, "numpy_cells": 0})
    monkeypatch.setattr("cageopt.sweep.run._solve_design",
                        lambda *args: ({"status": "caged"}, None))

    def task(shape: str) -> dict:
        data = load_problem(f"problems/paper_{shape}.toml").to_dict()
        return {"settings": {}, "designs": [{"key": "k", "problem": data, "name": "d"}]}

    solve_chunk(task("sphere"))
    assert not kernels.compiled(0)
    solve_chunk(task("disk"))
    assert kernels.compiled(0)
    monkeypatch.setenv(kernels.SWITCH, "numpy")
    assert not kernels.compiled(0)


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4), (2, 5)])
def test_the_kernel_classes_equal_the_numpy_classes_beside_the_links(seed: int,
                                                                     fingers: int) -> None:
    """Cells whose centre disks pass the links closely: disks free by less
    than 3 mm, and disks a link blocks by less than 2 mm beyond Δ, are where
    the kernel's searches stop early; every such cell's class is numpy's."""
    bodies, _, _, radius, _, _ = random_cells(seed, fingers, 1)
    rng = np.random.default_rng(200 + seed)
    count = 3000
    link = rng.integers(len(bodies.starts), size=count)
    along = rng.uniform(0.0, 1.0, count)[:, None]
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    centres = (bodies.starts[link] + along * (bodies.ends[link] - bodies.starts[link])
               + rng.uniform(0.0, radius + 2.0 * bodies.finger_radius, (count, 1)) * direction)
    centres[:, 2] = np.abs(centres[:, 2]) + radius  # clear of the palm: only the links count
    normals = rng.normal(size=(count, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    delta = rng.uniform(0.0, bodies.finger_radius, count)
    turn = delta * rng.uniform(0.0, 1.0, count)
    numpy_classes, kernel_classes = both(
        lambda: disk_depth.classify_cells(bodies, centres, normals, radius, delta, turn))
    assert np.array_equal(numpy_classes, kernel_classes)
    lower, upper = disk_depth.pair_bounds(bodies.starts, bodies.ends, centres, normals, radius,
                                          bodies.finger_radius)
    clear = lower.min(axis=1) - bodies.finger_radius
    beyond = bodies.finger_radius - upper.min(axis=1) - delta
    assert np.sum((numpy_classes == FREE) & (clear < 0.003)) >= 20
    assert np.sum((numpy_classes == BLOCKED) & (beyond > 0.0) & (beyond < 0.002)) >= 20


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4), (2, 5), (3, 2)])
def test_the_cells_bounds_of_a_disk_are_the_same_on_both_paths(seed: int, fingers: int) -> None:
    """The cell engine's disk bounds compiled (the depth test first, then the
    distances and crossings of cageopt.kernels.disk_cells): the same blocked
    cells as the numpy bounds, and the same clearance bounds to rounding
    wherever a cell is not blocked (a blocked cell's bound is −∞ there, which
    bounds any clearance from below); so the same free cells at every Δ."""
    from scipy.spatial.transform import Rotation

    from cageopt.geometry.hand_shape import HandShape
    from cageopt.proofs.bounds import DiskBounds

    rng = np.random.default_rng(300 + seed)
    hand = Hand(fingers, np.array([0.06, 0.05, 0.04]), 0.06, 0.008,
                np.array([[-0.3, 1.8]] * 3))
    theta = rng.uniform(0.4, 1.5, 3)
    radius = float(rng.uniform(0.04, 0.09))
    bounds = DiskBounds(HandShape.of(hand, theta), radius)
    count = 1500
    positions = rng.uniform(-0.1, 0.1, (count, 3))
    positions[:, 2] = np.where(rng.random(count) < 0.33, rng.uniform(-0.01, 0.01, count),
                               rng.uniform(-0.05, 0.15, count))
    rotations = Rotation.random(count, random_state=seed).as_matrix()
    delta = rng.uniform(0.0, 0.02, count)
    (lower_n, blocked_n), (lower_k, blocked_k) = both(
        lambda: bounds.classify(positions, rotations, delta, 1e-4))
    assert np.array_equal(blocked_n, blocked_k)
    np.testing.assert_allclose(lower_k[~blocked_k], lower_n[~blocked_n], rtol=0.0, atol=1e-15)
    assert np.all((np.abs(lower_k - lower_n) <= 1e-15) | (blocked_k & (lower_k == -np.inf)))
    free = ~blocked_n & (lower_n > delta + tolerances.SAFETY)
    assert np.array_equal(free, ~blocked_k & (lower_k > delta + tolerances.SAFETY))
    # Both classes are common, and so are blocked cells whose bound the numpy path
    # leaves above −∞ (the ones the compiled depth test takes from it).
    assert min(int(blocked_n.sum()), int((~blocked_n).sum())) > 100
    assert int(np.sum(blocked_n & np.isfinite(lower_n))) > 100


@pytest.mark.parametrize(("seed", "fingers"), [(0, 3), (1, 4), (2, 5), (3, 6)])
def test_the_class_of_a_cell_does_not_depend_on_the_order_its_links_are_tried(
        seed: int, fingers: int) -> None:
    """The cell kernel tries the links in the order it is given and moves
    the one whose search showed the cell blocked to the front (tried first on
    the next cell): every order gives the numpy class, the order stays a
    permutation, and the moved link alone (a hand of that link, the same
    palm) shows the cell blocked by its own search (``hit`` 0)."""
    from cageopt.kernels import disk

    bodies, centres, normals, radius, delta, turn = random_cells(seed, fingers, 3000)
    expected, _ = both(lambda: disk_depth.classify_cells(bodies, centres, normals, radius, delta,
                                                         turn))
    starts, ends, fr, edge_normals, apothem, edge_starts, edge_ends = disk_depth.kernel_bodies(
        bodies)
    rng = np.random.default_rng(seed)
    hit = np.empty(1, dtype=np.int64)
    reported = later = 0
    for m in range(len(centres)):
        order = rng.permutation(len(starts))
        need = float(delta[m]) + tolerances.SAFETY
        args = (fr, edge_normals, apothem, edge_starts, edge_ends, centres[m], normals[m],
                radius, need, float(turn[m]), disk_depth.STEPS, disk_depth.CHORD_STEPS,
                tolerances.SAFETY)
        tried = order.copy()
        kind = disk._classify_one(starts, ends, *args, order, hit)
        assert kind == expected[m]
        if hit[0] < 0:
            assert np.array_equal(order, tried)
            continue
        link = tried[hit[0]]
        assert order[0] == link and np.array_equal(order[1:], np.delete(tried, hit[0]))
        later += hit[0] > 0
        alone = disk._classify_one(starts[link:link + 1], ends[link:link + 1], *args,
                                   np.zeros(1, dtype=np.int64), hit)
        assert alone == BLOCKED and hit[0] == 0
        reported += 1
    assert reported > 5 and later > 3


def test_the_kernels_cache_is_removed_once_a_kernel_source_changes(tmp_path) -> None:
    """numba keys a cache on its function's own file only: after any kernel
    source changes, the machine code of every kernel is compiled again."""
    sources, cache = tmp_path / "kernels", tmp_path / "cache"
    sources.mkdir()
    for name, text in (("disk.py", "a = 1\n"), ("cubes.py", "b = 2\n"), ("__init__.py", "")):
        (sources / name).write_text(text)

    def cached() -> int:
        for name in ("cubes.blocked_cubes-1.py311.nbi", "cubes.blocked_cubes-1.py311.1.nbc"):
            (cache / name).touch(exist_ok=True)
        return sum(p.suffix in (".nbi", ".nbc") for p in cache.iterdir())

    assert kernels._stale_cache_removed(sources, cache)  # no record of the sources yet
    assert cached() == 2
    assert not kernels._stale_cache_removed(sources, cache)  # the same sources: kept
    assert cached() == 2
    (sources / "__init__.py").write_text("# no compiled code\n")
    assert not kernels._stale_cache_removed(sources, cache)
    (sources / "disk.py").write_text("a = 3\n")  # only the callee's file changed
    assert kernels._stale_cache_removed(sources, cache)
    assert not any(p.suffix in (".nbi", ".nbc") for p in cache.iterdir())
    assert not kernels._stale_cache_removed(sources, cache)
    # Bytes moved from the end of one file to the start of the next: other sources.
    (sources / "cubes.py").write_text("b = 2\na")
    (sources / "disk.py").write_text(" = 3\n")
    assert kernels._stale_cache_removed(sources, cache)


def test_the_first_kernel_a_process_loads_checks_numbas_own_cache_folder(monkeypatch) -> None:
    from pathlib import Path

    checked = []
    monkeypatch.setattr(kernels, "_loaded", {})
    monkeypatch.setattr(kernels, "_stale_cache_removed",
                        lambda sources, cache: checked.append((sources, cache)))
    kernels.kernel("disk", "depth")
    kernels.kernel("disk", "depth")
    kernels.kernel("disk", "classify")
    from cageopt.kernels import disk

    folder = Path(disk.depth._cache._cache_path)  # numba's choice of folder
    assert checked == [(Path(kernels.__file__).parent, folder)]
