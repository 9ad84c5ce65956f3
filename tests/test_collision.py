"""Exact swept-sphere distances, where fcl's GJK is not to be trusted, and the
optimiser's finger-separation factor — checked against brute force and hand
derivations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt.collision import Body, SweptSphere, pair_distances, segment_distances
from cageopt.nlp.program import joint_radius_factor

coords = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


def gap(a: SweptSphere, b: SweptSphere) -> float:
    """Signed distance of two swept spheres as certify measures it (pair_distances)."""
    return float(pair_distances([(Body(0, 0, None, a), Body(1, 0, None, b))])[0])


def brute(p1, q1, p2, q2, n=601):
    s = np.linspace(0.0, 1.0, n)
    a = p1 + s[:, None] * (q1 - p1)
    b = p2 + s[:, None] * (q2 - p2)
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))


@settings(max_examples=200, deadline=None)
@given(coords, coords, coords, coords, st.booleans())
def test_segment_distance_is_the_minimum_over_both_segments(p1, q1, p2, q2, point):
    if point:
        q2 = p2.copy()
    exact = float(segment_distances(p1[None], q1[None], p2[None], q2[None])[0])
    sampled = brute(p1, q1, p2, q2)
    # Sampling can only overestimate, by at most half a sample step of each segment.
    step = (np.linalg.norm(q1 - p1) + np.linalg.norm(q2 - p2)) / 600
    assert exact <= sampled + 1e-12
    assert sampled - exact <= step + 1e-12


def test_segment_distances_of_a_batch_are_those_of_each_row_alone():
    # A batch with points on either side takes the general branch; rows alone
    # take the shortcuts (no point, every second one a point): the same bits.
    rng = np.random.default_rng(3)
    p1, q1, p2, q2 = (rng.normal(size=(40, 3)) for _ in range(4))
    q2[::3] = p2[::3]
    q1[::5] = p1[::5]
    batch = segment_distances(p1, q1, p2, q2)
    alone = [segment_distances(p1[k:k + 1], q1[k:k + 1], p2[k:k + 1], q2[k:k + 1])[0]
             for k in range(40)]
    assert batch.tobytes() == np.array(alone).tobytes()


def test_sphere_sunk_into_a_capsule_end_cap_is_penetration():
    # Capsule of radius 0.01 along x from the origin to (0.1, 0, 0); a sphere of
    # radius 0.1 whose centre is 0.109 from the end cap at the origin, behind it:
    # the bodies overlap by 0.001 (fcl's GJK reported such cases as ~+1e-18).
    link = SweptSphere(np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.01)
    centre = np.array([-0.109 / math.sqrt(2), 0.109 / math.sqrt(2), 0.0])
    sphere = SweptSphere(centre, centre, 0.1)
    assert gap(sphere, link) == pytest.approx(-0.001, abs=1e-12)


def test_capsules_overlapping_at_their_caps():
    a = SweptSphere(np.zeros(3), np.array([0.0, 0.0, 0.1]), 0.01)
    b = SweptSphere(np.array([0.015, 0.0, 0.1 + 0.005]), np.array([0.2, 0.0, 0.3]), 0.01)
    expected = math.hypot(0.015, 0.005) - 0.02  # cap centre to cap centre
    assert gap(a, b) == pytest.approx(expected, abs=1e-12)
    assert gap(a, b) < 0


@pytest.mark.parametrize("fingers,expected", [
    (2, 3.0),  # opposite finger: a tip crossed by r_f leaves rho_b - r_f >= 2 r_f
    (3, (1.0 + math.sqrt(13.0)) / 2.0),  # 1 + rho^2 - rho >= 4 at 120 degrees
    (4, 3.0),  # the opposite finger again
])
def test_joint_radius_factor_by_hand(fingers, expected):
    assert joint_radius_factor(fingers) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("fingers", [2, 3, 4, 5, 6, 8])
def test_joint_radius_factor_keeps_fingers_apart(fingers):
    # Any point at signed radius in [-1, 1/sin(pi/N)] (units of r_f) in one finger's
    # plane, and any point at radius >= k_N in another's, are >= 2 r_f apart.
    k = joint_radius_factor(fingers)
    rng = np.random.default_rng(fingers)
    rho_a = rng.uniform(-1.0, 1.0 / math.sin(math.pi / fingers), 20000)
    rho_b = k + rng.exponential(0.5, 20000)
    phi = 2.0 * math.pi * rng.integers(1, fingers, 20000) / fingers
    gap = np.sqrt(rho_a ** 2 + rho_b ** 2 - 2.0 * rho_a * rho_b * np.cos(phi))
    assert gap.min() >= 2.0 - 1e-9
