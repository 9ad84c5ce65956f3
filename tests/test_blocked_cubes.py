"""The centre flood's blocked cubes, called directly, on cubes where the
probe finds nothing: every probe disk collides, so the verdict rests on the
cells alone.

The hand: three fingers of one 0.2 m link standing straight up (θ = π/2) on
the palm's corners at 0.1 m, vertical capsules of radius r_f. Cubes sit
8–13 cm up a finger, clear of the palm and of the other fingers. What each
cube holds comes from the tests' own geometry (tests/own_geometry.py):

* A cube reaching more than r_f from the finger's axis holds a free pose: a
  disk standing in a plane that misses the capsule (found here by the tests'
  own sampled search, its clearance bound > 0). It must never be called
  blocked.
* A cube whose corners all lie inside one capsule is blocked: every disk
  centred in it has its centre inside the (convex) capsule.
* Each cube's probe disks (centre and octant centres, axes within 30° of the
  start axis) collide: a sampled point of each lies inside the finger's capsule.
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np
import pytest
from internals import CellBudget, DiskBodies, blocked_cubes
from own_geometry import Body, OwnHand, plane_basis, point_segment

from cageopt.hand import Hand

UP = np.array([0.0, 0.0, 1.0])
LINK, PALM = 0.2, 0.1


def posts(finger_radius: float) -> tuple[DiskBodies, OwnHand]:
    """The three upright fingers, as the proof sees them and as the tests do."""
    hand = Hand(3, np.array([LINK]), PALM, finger_radius, np.array([[0.0, math.pi]]))
    theta = [0.5 * math.pi]
    return (DiskBodies.of(hand, hand.joint_positions(theta)),
            OwnHand(3, PALM, [LINK], finger_radius, theta))


def foot(own: OwnHand, finger: int) -> np.ndarray:
    """(3,) where ``finger`` stands on the palm [m]."""
    return np.asarray(own.joints[finger, 0], dtype=float)


def probes_collide(own: OwnHand, finger: int, centre: np.ndarray, side: float, radius: float
                   ) -> bool:
    """Whether every disk centred at the cube's centre or an octant centre,
    its axis within 30° of +z (0°, 15°, 30° at 12 azimuths), surely meets the
    finger's capsule: one of its sampled points (8 radii × 60 angles) lies inside."""
    points = centre + 0.25 * side * np.array([(0, 0, 0), *product((-1, 1), repeat=3)], float)
    axes = [UP] + [np.array([math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t)])
                   for t in np.radians([15.0, 30.0]) for a in np.radians(np.arange(0, 360, 30))]
    where = np.repeat(points, len(axes), axis=0)
    e1, e2 = plane_basis(np.tile(np.array(axes), (len(points), 1)))
    angles = np.linspace(0.0, 2.0 * math.pi, 60, endpoint=False)
    ring = np.cos(angles)[None, :, None] * e1[:, None] + np.sin(angles)[None, :, None] * e2[:, None]
    samples = np.concatenate([where[:, None] + r * ring for r in np.linspace(0.0, radius, 8)],
                             axis=1)
    a, b = own.joints[finger, 0], own.joints[finger, 1]
    inside = point_segment(samples.reshape(-1, 3), a, b) < own.finger_radius
    return bool(inside.reshape(len(where), -1).any(axis=1).all())


def holds_free_pose(own: OwnHand, centre: np.ndarray, side: float, radius: float) -> bool:
    """Whether the tests' own search finds a collision-free disk centred in the
    cube: centres at its corners, edge and face midpoints and centre (farthest
    from the centre first), horizontal axes at 36 azimuths."""
    offsets = np.array(list(product((-0.5, 0.0, 0.5), repeat=3))) * side
    azimuths = np.radians(np.arange(0, 360, 10))
    axes = np.stack([np.cos(azimuths), np.sin(azimuths), np.zeros_like(azimuths)], axis=1)
    for offset in sorted(offsets, key=lambda o: -float(o @ o)):
        where = np.repeat((centre + offset)[None], len(axes), axis=0)
        if np.any(Body("disk", radius).clearance(own, where, axes) > 0.0):
            return True
    return False


def inside_one_capsule(own: OwnHand, centre: np.ndarray, side: float) -> bool:
    """Whether the cube's eight corners lie inside one link's capsule."""
    corners = centre + 0.5 * side * np.array(list(product((-1, 1), repeat=3)), float)
    return any(bool(np.all(point_segment(corners, a, b) < own.finger_radius))
               for a, b in own.segments)


def judged(finger_radius: float, side: float, radius: float,
           cubes: list[tuple[int, tuple[float, float, float]]], finest: float, cells: int
           ) -> tuple[np.ndarray, list[bool]]:
    """The proof's blocked cubes, and the tests' own verdict on each (blocked
    exactly when inside one capsule; every other cube holds a free pose)."""
    bodies, own = posts(finger_radius)
    centres = np.array([foot(own, finger) + np.array(offset) for finger, offset in cubes])
    truth = []
    for (finger, _), centre in zip(cubes, centres, strict=True):
        assert probes_collide(own, finger, centre, side, radius)
        blocked = inside_one_capsule(own, centre, side)
        assert blocked != holds_free_pose(own, centre, side, radius)
        truth.append(blocked)
    found = blocked_cubes(bodies, centres, side, radius, UP, finest, CellBudget(cells))
    return found, truth


@pytest.mark.parametrize("finest", [1e-3, 0.2])
def test_a_cube_around_a_finger_holds_a_free_pose_the_probe_misses(finest: float) -> None:
    """A 6 cm cube centred on a finger of 1 cm radius, disk radius 5 cm: the
    finger pierces every probe disk, yet a disk standing 1.5 cm beside it is
    free. Called passable within 1500 cells, by a free cell found among the
    cells (finest Δ 1 mm) or by a cell still open at the finest Δ (20 cm: the
    root cells already)."""
    found, truth = judged(0.01, 0.06, 0.05, [(0, (0.0, 0.0, 0.1))], finest, 1500)
    assert truth == [False]
    assert found.tolist() == truth


@pytest.mark.parametrize(("finger_radius", "side", "radius", "cubes"), [
    # Two cubes beside the second finger, each holding a disk standing clear of it.
    (0.017, 0.02, 0.052, [(1, (-0.011, 0.003, 0.087)), (1, (0.003, 0.005, 0.118))]),
    (0.007, 0.016, 0.041, [(1, (-0.001, -0.003, 0.088)), (1, (0.006, 0.003, 0.106))]),
    # Inside the capsules (2.5 cm) of the first and third fingers: blocked; beside the
    # second: free.
    (0.025, 0.016, 0.021, [(0, (0.008, -0.004, 0.077)), (0, (-0.002, 0.002, 0.093)),
                           (1, (0.015, -0.014, 0.124)), (2, (0.01, 0.005, 0.09))]),
])
def test_cubes_beside_and_inside_the_fingers_are_judged_by_their_cells(
        finger_radius: float, side: float, radius: float,
        cubes: list[tuple[int, tuple[float, float, float]]]) -> None:
    """Cubes whose cells take both kinds of split (the cube into 8, the axis
    triangle into 4): every cell the search leaves open is searched, in
    whichever order, so a cube holding a free pose is never called blocked,
    and a cube inside a capsule is."""
    found, truth = judged(finger_radius, side, radius, cubes, 1e-3, 40000)
    assert found.tolist() == truth


def test_five_cubes_beside_a_finger_fill_more_than_one_batch() -> None:
    """Five like cubes beside the first finger (r_f 1.8 cm, 1.7 cm cubes, disk
    radius 4.4 cm), each reaching 2.6 cm from its axis, searched together
    (the numpy search's generations hold the cells of all five): every cube
    still holds a free pose the cells find."""
    cubes = [(0, (0.002, 0.015, 0.08 + 0.01125 * k)) for k in range(5)]
    found, truth = judged(0.018, 0.017, 0.044, cubes, 1e-3, 40000)
    assert truth == [False] * 5
    assert found.tolist() == truth


def test_a_cube_left_waiting_below_cubes_already_passable_is_still_searched() -> None:
    """Twelve like cubes beside the first finger (r_f 2.9 cm, 2.1 cm cubes,
    disk radius 6 cm), each reaching 3.1 cm from its axis: once some cubes
    are passable their remaining cells are skipped, not the others' search:
    the last cube too holds a free pose and is called passable."""
    cubes = [(0, (-0.006, -0.016, 0.08 + 0.045 * k / 11)) for k in range(12)]
    found, truth = judged(0.029, 0.021, 0.06, cubes, 1e-3, 60000)
    assert truth == [False] * 12
    assert found.tolist() == truth
