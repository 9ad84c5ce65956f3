"""The cell prover's capture region, pinned to values computed here.

A sphere in a closed box of four posts under a lid (the hand of
tests/test_verify_cspace.py's box): its configuration space is its centre's
position, and a cube of edge h is blocked exactly when the sphere at the
cube's centre is deeper than Δ = (√3/2) h inside a body (the clearance is
1-Lipschitz in the centre). So the proven component is the start cube's
face-connected set of cubes that are not blocked, and from it the capture's
translation (the distance from the start to the nearest cube outside it) and
its position volume follow exactly: computed here with the tests' own
distances (tests/own_geometry.py) on the prover's grid, which is the one input
taken from the prover (the lattice of cubes, not what it says about them).
The geometry alone brackets the translation too: the start clears the posts
and the lid by s = 0.1 − r − 0.01, every cube holding a point more than 2Δ deep
is blocked, so s ≤ translation ≤ s + 2Δ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from internals import bounds_of, levels, prove
from own_geometry import OwnHand

from cageopt import Pose
from cageopt.problem import problem_from_dict
from cageopt.verify import Verdict

THETA = [math.pi / 2, math.pi / 2]
START = np.array([0.0, 0.0, 0.1])
FACES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])


def box(radius: float):
    return problem_from_dict({
        "hand": {"fingers": 4, "link_lengths": [0.2, 0.1], "palm_circumradius": 0.1,
                 "finger_radius": 0.01, "joint_limits": [[0.0, math.pi], [0.0, math.pi]]},
        "object": {"shape": "sphere", "radius": radius},
        "start": {"theta": THETA}}, name="box_sphere")


def own_component(hand: OwnHand, radius: float, origin: np.ndarray, edge: float,
                  counts: np.ndarray) -> set[tuple[int, int, int]]:
    """The start cube's face-connected cubes of the grid whose centre's sphere is
    not more than Δ (+ 1e-9 m) inside a body, by a flood of our own."""
    delta = 0.5 * math.sqrt(3.0) * edge
    start = tuple(int(v) for v in np.floor((START - origin) / edge))
    seen, component, frontier = {start}, {start}, np.array([start])
    while len(frontier):
        around = np.unique((frontier[:, None] + FACES[None]).reshape(-1, 3), axis=0)
        around = around[np.all((around >= 0) & (around < counts), axis=1)]
        around = np.array([c for c in around if tuple(c) not in seen]).reshape(-1, 3)
        seen.update(map(tuple, around))  # blocked cubes are seen, never expanded
        clear = hand.sphere_clearance(origin + edge * (around + 0.5), radius)
        frontier = around[clear >= -delta - 1e-9]
        component.update(map(tuple, frontier))
    return component


def nearest_missing(cubes: set[tuple[int, int, int]], origin: np.ndarray, edge: float
                    ) -> float:
    """The distance [m] from the start to the nearest closed cube not in ``cubes``
    (every cube outside their bounding box is farther than one of its outer layer)."""
    have = np.array(sorted(cubes))
    low, high = have.min(axis=0) - 1, have.max(axis=0) + 1
    grid = np.stack(np.meshgrid(*[np.arange(a, b + 1) for a, b in zip(low, high, strict=True)],
                                indexing="ij"), axis=-1).reshape(-1, 3)
    missing = grid[[tuple(c) not in cubes for c in grid]]
    lo = origin + edge * missing
    gap = np.maximum(np.maximum(lo - START, START - (lo + edge)), 0.0)
    return float(np.linalg.norm(gap, axis=1).min())


@pytest.mark.parametrize("radius", [0.065, 0.075])
def test_sphere_capture_in_the_closed_box_is_the_exact_distance_to_the_walls(
        radius: float) -> None:
    problem = box(radius)
    proof = prove(problem, THETA, Pose(START), resolution=0.004)
    assert proof.verdict is Verdict.CAGED and proof.capture is not None
    bounds = bounds_of(problem, THETA)
    grid = next(g for g in levels(bounds, 0.004) if g.edge == proof.details.cell_size)
    hand = OwnHand(4, 0.1, [0.2, 0.1], 0.01, THETA)
    cubes = own_component(hand, radius, np.asarray(grid.origin), grid.edge,
                          np.asarray(grid.counts))
    h = grid.edge
    assert proof.capture.translation == pytest.approx(
        nearest_missing(cubes, np.asarray(grid.origin), h), abs=1e-12)
    assert proof.capture.position_volume == pytest.approx(len(cubes) * h ** 3, rel=1e-12)
    assert proof.capture.rotation is None and proof.capture.orientation_solid_angle is None
    # The geometry's bracket, with no grid at all.
    play = 0.1 - radius - 0.01
    assert play <= proof.capture.translation <= play + math.sqrt(3.0) * h
