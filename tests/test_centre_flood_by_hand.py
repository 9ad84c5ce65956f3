"""The centre flood's grid and its first straight slide
(cageopt/proofs/centre_flood.py), on numbers worked by hand.

* The grid: cubes of side s, ``span`` layers each side of the start's cube:
  ceil((|c − b| + R) / s) reaches the farthest point of the ball B (centre b,
  radius R) from the start's centre c, plus two layers (one for the lift of
  up to half a side, one to spare). The lift puts the palm's plane z = 0 on
  cube faces, within (−s/2, s/2]: a start on a face plane gets the cube above it.
* The slide: tried only from a start whose clearance bound is positive (the
  slide's accuracy is a quarter of that clearance).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cageopt import Pose, Problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import Hand
from cageopt.objects import Disk
from cageopt.proofs import centre_flood
from cageopt.proofs.bounds import DiskBounds
from cageopt.proofs.disk_depth import DiskBodies


@pytest.mark.parametrize(("start_z", "lift"), [
    (0.5, 0.125),     # two sides up: its cube spans 0.5 to 0.75 (the tie goes up)
    (0.3, 0.075),     # its cube spans 0.25 to 0.5
    (0.45, -0.075),   # its cube spans 0.25 to 0.5
])
def test_the_grid_covers_the_ball_and_puts_the_palm_on_cube_faces(start_z: float,
                                                                  lift: float) -> None:
    """Cubes of 0.25 m, B of radius 0.5 m centred 1 m from the start along x:
    its farthest point is 1.5 m = 6 sides away, so 8 layers each side."""
    centre = np.array([0.0, 0.0, start_z])
    span, got_lift, origin = centre_flood._grid(centre, 0.25,
                                                (centre + np.array([1.0, 0.0, 0.0]), 0.5))
    assert span == 8
    assert got_lift == pytest.approx(lift, abs=1e-12)
    np.testing.assert_allclose(origin, [0.0, 0.0, start_z + lift], atol=1e-12)


def lidless_box() -> tuple[Problem, HandShape, Pose, DiskBodies]:
    """Eight posts of radius 3 cm, 10 cm tall on a circle of 0.1 m, a disk of
    radius 6.2 cm lying level 1 cm over the palm's centre: it slides straight up."""
    hand = Hand(8, np.array([0.05, 0.1]), 0.1, 0.03, np.array([[0.0, math.pi]] * 2))
    theta = np.array([0.5 * math.pi, 0.0])
    problem = Problem(hand, Disk(0.062), theta)
    pose = Pose(np.array([0.0, 0.0, 0.01]), np.array([1.0, 0.0, 0.0, 0.0]))
    return (problem, HandShape.of(hand, theta), pose,
            DiskBodies.of(hand, hand.joint_positions(theta)))


@pytest.mark.parametrize("start_bound", [None, 0.0, -1e-3])
def test_a_slide_is_tried_only_from_a_start_of_positive_clearance_bound(
        monkeypatch: pytest.MonkeyPatch, start_bound: float | None) -> None:
    """The lidless box's disk slides straight up; with the start's clearance
    bound replaced by 0 or a negative value (the bounds of every other pose
    left as they are) no slide is tried."""
    problem, shape, pose, bodies = lidless_box()

    class StartBound(DiskBounds):
        def lower(self, positions, rotations, tolerance):  # type: ignore[no-untyped-def]
            out = super().lower(positions, rotations, tolerance)
            at_start = len(positions) == 1 and np.array_equal(positions[0], pose.position)
            return np.full(1, start_bound) if at_start and start_bound is not None else out

    monkeypatch.setattr(centre_flood, "DiskBounds", StartBound)
    slide = centre_flood._slide(problem, shape, pose, bodies)
    if start_bound is None:
        assert slide is not None
        np.testing.assert_allclose(slide[0], [0.0, 0.0, 1.0], atol=1e-12)
    else:
        assert slide is None
