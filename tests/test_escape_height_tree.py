"""The escape height's lower bound on cells refined where the floods leak
(cageopt.proofs.height_tree), against an escape search of the tests' own.

The tests' search: voxels of the sphere centre's space whose own exact
clearance (tests/own_geometry.py) exceeds their half-diagonal are wholly free
and convex, so the segment between the centres of two 26-adjacent ones is
free; a chain of them from the start's voxel to a side of a box that holds
the grown hand is an escape (beyond a side the sphere moves off level, never
touching the hand). Its rise is the highest centre on the chain, and the least
such rise is found layer by layer (connected components under a ceiling). A
sound lower bound never exceeds it.

And the must-show case: the paper's sphere hand opened to 0.83 of the
optimiser's θ̄, palm up, at the default cells: h is the rise over the pass
between two adjacent fingertips (from the hand's geometry), bracketed within
the cell decomposition's cube edge r / 40.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from cageopt import Pose
from cageopt.proofs.escape_height import escape_height
from cageopt.proofs.height_result import Hold, gravity_vector
from tests import reach
from tests.own_geometry import OwnHand, paper_sphere_hand
from tests.test_escape_height import (
    OPTIMISER_THETA,
    START,
    paper_sphere,
    path_is_free,
    rise_of,
    tip_pass_rise,
)

#: The tests' own voxels [m] (coarse: the search is an upper bound whatever its size).
VOXEL = 0.006


def own_least_rise(hand: OwnHand, radius: float, start: np.ndarray) -> float:
    """The least rise [m] over the tests' own voxel escapes (module docstring),
    ∞ when none reaches a side of the box; gravity along −z."""
    grown = hand.reach + radius + 2.0 * VOXEL
    top = float(hand.joints[..., 2].max()) + hand.finger_radius + radius + 2.0 * VOXEL
    xs = np.arange(-grown, grown + VOXEL, VOXEL)
    zs = np.arange(start[2] - 0.5 * radius, top + VOXEL, VOXEL)
    grid = np.stack(np.meshgrid(xs, xs, zs, indexing="ij"), axis=-1)
    clearance = hand.sphere_clearance(grid.reshape(-1, 3), radius).reshape(grid.shape[:3])
    free = clearance > 0.5 * math.sqrt(3.0) * VOXEL
    at = tuple(int(np.argmin(np.abs(axis - value))) for axis, value in zip((xs, xs, zs), start,
                                                                           strict=True))
    if not free[at] or float(np.max(np.abs(grid[at] - start))) > 0.5 * VOXEL:
        return math.inf
    for layer in range(at[2], len(zs)):
        labels, _ = ndimage.label(free[:, :, :layer + 1], structure=np.ones((3, 3, 3)))
        own = labels[at]
        sides = np.concatenate([labels[0].ravel(), labels[-1].ravel(), labels[:, 0].ravel(),
                                labels[:, -1].ravel()])
        if own in sides:
            return max(float(zs[layer]), float(grid[at][2])) - float(start[2])
    return math.inf


def test_the_refined_lower_bound_never_exceeds_the_tests_own_escape() -> None:
    """Random cups, palm up: lower ≤ the tests' own least voxel rise, with the
    tree refined below its first level (counted) and the sphere held."""
    reached = reach.counter("test_escape_height_tree: own escape")

    @settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.floats(1.2, 1.45), st.floats(0.1, 0.35), st.floats(0.0, 0.3),
           st.floats(0.09, 0.105), st.floats(-0.01, 0.01))
    def check(theta1: float, theta2: float, theta3: float, radius: float, side: float) -> None:
        theta = [theta1, theta2, theta3]
        hand = paper_sphere_hand(theta)
        centre = np.array([side, 0.0, radius + 0.01])
        assume(hand.sphere_clearance(centre[None], radius)[0] > 0.002)
        found = escape_height(paper_sphere(radius), theta, Pose(centre),
                              gravity_vector("palm-up"), resolution=radius / 16.0,
                              budget=150_000)
        reached["cases"] += 1
        own = own_least_rise(hand, radius, centre)
        assert found.lower <= own + 1e-12, (found.lower, own)
        if 0.0 < found.cell_size <= radius / 8.0:  # leaves below the first levels reached
            reached["refined"] += 1
        if 0.0 < found.lower < math.inf:
            reached["held"] += 1

    check()
    reach.require(reached, "refined", "held")


def test_opened_hand_palm_up_is_bracketed_within_a_cell_around_the_pass() -> None:
    theta = list(0.83 * np.array(OPTIMISER_THETA))
    rise = tip_pass_rise(theta, float(START.position[2]))
    found = escape_height(paper_sphere(), theta, START, gravity_vector("palm-up"))
    cell = paper_sphere().object.reach / 40.0
    assert found.hold is Hold.HELD
    assert found.lower <= rise <= found.upper
    assert found.upper - found.lower <= cell
    assert rise_of(found.path, found.gravity) == pytest.approx(found.upper, abs=1e-12)
    assert path_is_free(paper_sphere_hand(theta), paper_sphere().object.reach, found.path)
