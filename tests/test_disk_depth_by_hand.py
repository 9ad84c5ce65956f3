"""The centre flood's cell classes on the numpy path, on placements computed by
hand (cageopt.proofs.disk_depth): a pierced capsule blocks exactly deeper than
Δ + 10⁻⁹ m, its penetration depth with no turn is the whole disk's, and a disk
whose rim reaches the palm's plane from below is not provably free however
large its clearance bound."""

from __future__ import annotations

import numpy as np
import pytest

from cageopt import kernels
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.tolerances import SAFETY
from cageopt.proofs.disk_depth import (
    BLOCKED,
    OPEN,
    DiskBodies,
    classify_cells,
    penetration,
    provably_free,
)

#: A square palm of half side 1 cm in z = 0, counter-clockwise about +z.
SQUARE = np.array([[0.01, -0.01, 0.0], [0.01, 0.01, 0.0], [-0.01, 0.01, 0.0],
                   [-0.01, -0.01, 0.0]])


def pierced_capsule() -> DiskBodies:
    """A vertical link (r_f = 5 mm) from (1.5 cm, 0, −2 cm) to (1.5 cm, 0, 5 cm)
    and the square palm."""
    palm = PalmPolygon(SQUARE)
    return DiskBodies(np.array([[0.015, 0.0, -0.02]]), np.array([[0.015, 0.0, 0.05]]), 0.005,
                      -palm.inward, palm.apothem, palm.starts, palm.ends)


def test_a_pierced_capsule_blocks_exactly_deeper_than_delta_on_the_numpy_path() -> None:
    """A vertical link (r_f = 5 mm) from z = −2 to 5 cm through a flat disk
    (r = 3 cm) 1.5 cm from its centre: pierced r_f + min(1.5 cm to the rim,
    2 cm to the nearer end) = 2 cm deep (the palm: the disk lies in its plane,
    no chord). Blocked with Δ 1.5 SAFETY below 2 cm, open 0.5 SAFETY below."""
    bodies = pierced_capsule()
    centres, normals = np.zeros((2, 3)), np.array([[0.0, 0.0, 1.0]] * 2)
    delta = np.array([0.02 - 1.5 * SAFETY, 0.02 - 0.5 * SAFETY])
    try:
        kernels.use_compiled(False)
        classes = classify_cells(bodies, centres, normals, 0.03, delta)
    finally:
        kernels.use_compiled(None)
    assert classes.tolist() == [BLOCKED, OPEN]


def test_the_penetration_depth_without_a_turn_is_the_whole_disk_s() -> None:
    """The pierced capsule above, its turn left out: no turn, the whole
    disk's depth r_f + min(1.5 cm, 2 cm) = 2 cm, as with a turn of 0."""
    bodies = pierced_capsule()
    centre, normal = np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]])
    for depth, _ in (penetration(bodies, centre, normal, 0.03),
                     penetration(bodies, centre, normal, 0.03, np.zeros(1))):
        assert depth[0] == pytest.approx(0.02, abs=1e-12)


def test_a_disk_whose_rim_reaches_the_palm_plane_from_below_is_not_provably_free() -> None:
    """Flat disks centred at z = 0 and at z = −SAFETY/2 (their rims in or
    within SAFETY of the palm's plane), and one at z = −2 SAFETY, all with a
    clearance bound of 1 m from the links and edges: only the last is free."""
    centres = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.5 * SAFETY], [0.0, 0.0, -2.0 * SAFETY]])
    normals = np.array([[0.0, 0.0, 1.0]] * 3)
    free = provably_free(centres, normals, 0.03, np.ones(3))
    assert free.tolist() == [False, False, True]
