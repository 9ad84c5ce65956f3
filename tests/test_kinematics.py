"""Forward kinematics of the symmetric hand (docs/reference.md, eqs. 9–10).

Expected values come from an independent forward kinematics written here with
3-D rotations (Rodrigues, via scipy) rather than the code's planar profile, and
from the check values published in docs/reference.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from cageopt.hand import Hand

E_Z = np.array([0.0, 0.0, 1.0])


def reference_joints(fingers: int, lengths: list[float], palm_radius: float,
                     theta: list[float]) -> np.ndarray:
    """(N, L+1, 3) joints: finger i's link j is u_i·l_j rotated by ψ_j about
    the axis u_i × e_z (which turns u_i towards e_z for positive angles)."""
    out = np.zeros((fingers, len(lengths) + 1, 3))
    for i in range(fingers):
        phi = 2.0 * math.pi * i / fingers
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        axis = np.cross(u, E_Z)
        point, psi = palm_radius * u, 0.0
        out[i, 0] = point
        for j, (angle, length) in enumerate(zip(theta, lengths, strict=True)):
            psi += angle
            point = point + Rotation.from_rotvec(psi * axis).apply(length * u)
            out[i, j + 1] = point
    return out


def make_hand(fingers: int, lengths: list[float], palm_radius: float) -> Hand:
    limits = [[-math.pi, math.pi]] * len(lengths)
    # Thin fingers: the hand refuses bases closer than two finger radii.
    finger_radius = min(0.01, 0.4 * palm_radius * math.sin(math.pi / fingers))
    return Hand(fingers, np.array(lengths), palm_radius, finger_radius, np.array(limits))


def radial_height(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finger 1's (ρ, z): its plane is the x–z plane, u_1 = e_x."""
    return joints[0, :, 0], joints[0, :, 2]


# --- check values of docs/reference.md -------------------------------------------------------

SPHERE_THETA = [1.063, 0.994, 0.402]
DISK_THETA = [0.991, 1.240, 1.276]
RING_THETA = [0.914, 1.069, 0.669]


def test_sphere_check_values() -> None:
    palm_radius = 0.1412 / (2.0 * math.sin(math.pi / 4))
    ours = reference_joints(4, [0.1] * 3, palm_radius, SPHERE_THETA)
    rho, z = radial_height(ours)
    published = np.array([(0.0998, 0.0), (0.1485, 0.0874), (0.1017, 0.1758), (0.0241, 0.2389)])
    np.testing.assert_allclose(rho, published[:, 0], atol=1e-4)
    np.testing.assert_allclose(z, published[:, 1], atol=1e-4)

    hand = make_hand(4, [0.1] * 3, palm_radius)
    np.testing.assert_allclose(hand.joint_positions(SPHERE_THETA), ours, atol=1e-12)
    code_rho, code_z = hand.profile(SPHERE_THETA)
    np.testing.assert_allclose(code_rho, rho, atol=1e-12)
    np.testing.assert_allclose(code_z, z, atol=1e-12)


def test_disk_check_values() -> None:
    palm_radius = 0.113 / (2.0 * math.sin(math.pi / 4))
    ours = reference_joints(4, [0.08] * 3, palm_radius, DISK_THETA)
    tip_rho = ours[0, -1, 0]
    assert abs(tip_rho) < 1e-4  # eq. (15): r_c ≈ 0
    # Every pair of joints (same finger, adjacent fingers) is closer than 2 r_disk.
    for a in range(4):
        for b in (a, (a + 1) % 4):
            gaps = np.linalg.norm(ours[a][:, None] - ours[b][None, :], axis=-1)
            assert gaps.max() < 0.2
    hand = make_hand(4, [0.08] * 3, palm_radius)
    np.testing.assert_allclose(hand.joint_positions(DISK_THETA), ours, atol=1e-12)


def test_ring_check_values() -> None:
    ours = reference_joints(2, [0.1] * 3, 0.1, RING_THETA)
    gap = float(np.linalg.norm(ours[0, -1] - ours[1, -1]))
    assert gap == pytest.approx(0.0655, abs=1e-3)
    assert gap < 0.1  # eq. (18) with d_ring = 0.1
    hand = make_hand(2, [0.1] * 3, 0.1)
    np.testing.assert_allclose(hand.joint_positions(RING_THETA), ours, atol=1e-12)


# --- properties -------------------------------------------------------------------------------

@st.composite
def hands_and_angles(draw: st.DrawFn) -> tuple[Hand, list[float], list[float], float]:
    fingers = draw(st.integers(2, 8))
    links = draw(st.integers(1, 5))
    lengths = draw(st.lists(st.floats(0.005, 0.5), min_size=links, max_size=links))
    palm_radius = draw(st.floats(0.005, 0.5))
    theta = draw(st.lists(st.floats(-math.pi, math.pi), min_size=links, max_size=links))
    return make_hand(fingers, lengths, palm_radius), lengths, theta, palm_radius


@settings(max_examples=60, deadline=None)
@given(hands_and_angles())
def test_matches_reference(case: tuple[Hand, list[float], list[float], float]) -> None:
    hand, lengths, theta, palm_radius = case
    expected = reference_joints(hand.fingers, lengths, palm_radius, theta)
    np.testing.assert_allclose(hand.joint_positions(theta), expected, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(hands_and_angles())
def test_fingers_rotationally_symmetric(case: tuple[Hand, list[float], list[float], float]
                                        ) -> None:
    hand, _, theta, _ = case
    joints = hand.joint_positions(theta)
    turn = Rotation.from_rotvec(2.0 * math.pi / hand.fingers * E_Z)
    for i in range(hand.fingers):
        np.testing.assert_allclose(turn.apply(joints[i]), joints[(i + 1) % hand.fingers],
                                   atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(hands_and_angles())
def test_link_lengths_preserved(case: tuple[Hand, list[float], list[float], float]) -> None:
    hand, lengths, theta, _ = case
    joints = hand.joint_positions(theta)
    links = np.linalg.norm(np.diff(joints, axis=1), axis=-1)
    np.testing.assert_allclose(links, np.broadcast_to(lengths, links.shape), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(hands_and_angles())
def test_fingers_in_their_half_planes(case: tuple[Hand, list[float], list[float], float]
                                      ) -> None:
    hand, lengths, theta, palm_radius = case
    joints = hand.joint_positions(theta)
    # Signed radial coordinate of every joint, from the planar chain ρ + i z.
    chain = palm_radius + np.concatenate(
        [[0.0], np.cumsum(np.array(lengths) * np.exp(1j * np.cumsum(theta)))])
    for i in range(hand.fingers):
        phi = 2.0 * math.pi * i / hand.fingers
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        normal = np.cross(E_Z, u)
        np.testing.assert_allclose(joints[i] @ normal, 0.0, atol=1e-12)  # in the plane
        np.testing.assert_allclose(joints[i] @ u, chain.real, atol=1e-12)
        np.testing.assert_allclose(joints[i] @ E_Z, chain.imag, atol=1e-12)
        # In the half-plane (ρ ≥ 0) wherever the planar chain is.
        assert np.all(joints[i][chain.real >= 1e-12] @ u >= 0.0)
    np.testing.assert_allclose(joints[:, 0], palm_radius * np.stack(
        [np.cos(2 * np.pi * np.arange(hand.fingers) / hand.fingers),
         np.sin(2 * np.pi * np.arange(hand.fingers) / hand.fingers),
         np.zeros(hand.fingers)], axis=1), atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(hands_and_angles())
def test_zero_is_flat_open_hand(case: tuple[Hand, list[float], list[float], float]) -> None:
    hand, lengths, _, palm_radius = case
    joints = hand.joint_positions(np.zeros(len(lengths)))
    np.testing.assert_allclose(joints[..., 2], 0.0, atol=1e-15)
    tips = np.linalg.norm(joints[:, -1, :2], axis=1)
    np.testing.assert_allclose(tips, palm_radius + sum(lengths), rtol=1e-12)
    # Straight out: every joint radially outward along u_i, in order.
    radial = np.linalg.norm(joints[..., :2], axis=-1)
    np.testing.assert_allclose(radial[0], palm_radius + np.concatenate(
        [[0.0], np.cumsum(lengths)]), rtol=1e-12)


def test_first_link_vertical_at_half_pi() -> None:
    hand = make_hand(3, [0.1, 0.05], 0.08)
    joints = hand.joint_positions([math.pi / 2, 0.0])
    np.testing.assert_allclose(joints[:, 2, :2], joints[:, 0, :2], atol=1e-15)
    np.testing.assert_allclose(joints[:, 2, 2], 0.15, atol=1e-15)
