"""Hands as fingers on a palm (cageopt.hand_model).

Expected values: the paper's kinematics as its own formula gives them
(tests/own_geometry.py, written without cageopt), 3-D rotations written here
(Rodrigues, via scipy) for fingers with any base, orientation and abduction,
and ``solve --json`` of the paper's three problems as the symmetric hand's own
code printed them before that hand was built from fingers
(tests/data/paper_solve/, times left out).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import reach
from cli_checks import main_output
from hypothesis import given
from hypothesis import strategies as st
from own_geometry import hand_joints
from scipy.spatial.transform import Rotation

from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.hand_model import Finger, HandModel

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "data" / "paper_solve"


def _without_times(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if k != "time_s"}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


@pytest.mark.parametrize("name", ["paper_sphere", "paper_disk", "paper_ring"])
def test_paper_solve_unchanged(capsys: Any, name: str) -> None:
    code, out, _ = main_output(capsys, "solve", str(ROOT / "problems" / f"{name}.toml"), "--json")
    assert code == 0
    golden = json.loads((GOLDEN / f"{name}.json").read_text())
    assert json.dumps(_without_times(out)) == json.dumps(golden)


def _paper_joints(fingers: int, palm_radius: float, lengths: list[float], theta: list[float]
                  ) -> np.ndarray:
    """Eq. (9) summed as the symmetric hand's code always summed it: ρ_j from
    R_p one link at a time, then ρ_j u_i + z_j e_z."""
    rho, z, psi = [palm_radius], [0.0], 0.0
    for angle, length in zip(theta, lengths, strict=True):
        psi = psi + angle
        rho.append(rho[-1] + length * math.cos(psi))
        z.append(z[-1] + length * math.sin(psi))
    phi = 2.0 * np.pi * np.arange(fingers) / fingers
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    return (np.array(rho)[None, :, None] * u[:, None, :]
            + np.array(z)[None, :, None] * np.array([0.0, 0.0, 1.0]))


@given(fingers=st.integers(2, 7), links=st.integers(1, 5), data=st.data())
def test_paper_hand_from_fingers_is_exact(fingers: int, links: int, data: Any) -> None:
    """The symmetric hand's joints, built from its fingers, are the paper's
    formula's own numbers, to the bit."""
    lengths = data.draw(st.lists(st.floats(0.01, 0.2), min_size=links, max_size=links))
    theta = data.draw(st.lists(st.floats(-3.0, 3.0), min_size=links, max_size=links))
    hand = Hand(fingers, lengths, 0.1, 0.001, [[-3.1, 3.1]] * links)
    expected = _paper_joints(fingers, 0.1, lengths, theta)
    np.testing.assert_allclose(expected, hand_joints(fingers, 0.1, lengths, theta), atol=1e-15)
    assert np.array_equal(hand.joint_positions(theta), expected)
    starts, ends, radii = hand.segments(theta)
    assert np.array_equal(starts, expected[:, :-1].reshape(-1, 3))
    assert np.array_equal(ends, expected[:, 1:].reshape(-1, 3))
    assert np.all(radii == 0.001)


def _rotated_joints(base: np.ndarray, direction: np.ndarray, normal: np.ndarray,
                    lengths: list[float], abduction: float, flexion: list[float]) -> np.ndarray:
    """The finger by rotations: the straight finger along ``direction``, turned
    by the abduction about ``normal``; link j along that direction turned by
    ψ_j about (turned direction) × normal."""
    turned = Rotation.from_rotvec(abduction * normal).apply(direction)
    axis = np.cross(turned, normal)
    points, psi = [base], 0.0
    for angle, length in zip(flexion, lengths, strict=True):
        psi += angle
        points.append(points[-1] + Rotation.from_rotvec(psi * axis).apply(length * turned))
    return np.array(points)


unit = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array).filter(
    lambda v: np.linalg.norm(v) > 0.1).map(lambda v: v / np.linalg.norm(v))


@given(direction=unit, other=unit, abduct=st.booleans(), data=st.data())
def test_finger_against_rotations(direction: np.ndarray, other: np.ndarray, abduct: bool,
                                  data: Any) -> None:
    counts = test_finger_against_rotations.counts
    normal = other - (other @ direction) * direction
    if np.linalg.norm(normal) < 0.1:
        return
    normal /= np.linalg.norm(normal)
    links = data.draw(st.integers(1, 4))
    lengths = data.draw(st.lists(st.floats(0.01, 0.1), min_size=links, max_size=links))
    angles = data.draw(st.lists(st.floats(-2.0, 2.0), min_size=links + abduct,
                                max_size=links + abduct))
    origin = np.array(data.draw(st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3)))
    offset = data.draw(st.floats(0.0, 0.1))
    finger = Finger(origin, offset, direction, normal, lengths, 0.01,
                    [[-2.0, 2.0]] * (links + abduct), abduction=abduct)
    expected = _rotated_joints(origin + offset * direction, direction, normal, lengths,
                               angles[0] if abduct else 0.0, angles[abduct:])
    counts["cases"] += 1
    counts["abduction"] += abduct
    np.testing.assert_allclose(finger.joint_positions(np.array(angles)), expected, atol=1e-12)


test_finger_against_rotations.counts = reach.counter("finger_against_rotations")  # type: ignore[attr-defined]


def test_finger_reach_counts() -> None:
    reach.require(test_finger_against_rotations.counts, "abduction")  # type: ignore[attr-defined]


def _finger(name: str = "finger", **changes: Any) -> Finger:
    fields: dict[str, Any] = {"origin": [0.05, 0.0, 0.0], "offset": 0.0,
                              "direction": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0],
                              "link_lengths": [0.05, 0.04], "radius": 0.01,
                              "limits": [[0.0, 1.5], [0.0, 1.5]], "name": name}
    fields.update(changes)
    return Finger(**fields)


def test_coupling_maps_coordinates_to_joints() -> None:
    """A synergy of one coordinate curling both fingers' two joints, the second
    at half the first's angle: joints by hand."""
    coupling = [[1.0], [0.5], [1.0], [0.5]]
    hand = HandModel((_finger(), _finger(origin=[-0.05, 0.0, 0.0], direction=[-1.0, 0.0, 0.0])),
                     np.array([[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]]), coupling, [[0.0, 1.0]])
    second, first = hand.chains([math.pi / 2])
    np.testing.assert_allclose(second, [[0.05, 0, 0], [0.05, 0, 0.05],
                                        [0.05 - 0.04 * math.sin(math.pi / 4), 0,
                                         0.05 + 0.04 * math.cos(math.pi / 4)]], atol=1e-15)
    np.testing.assert_allclose(first[1], [-0.05, 0.0, 0.05], atol=1e-15)
    assert hand.within_limits(np.array([1.0]))
    assert not hand.within_limits(np.array([1.01]))  # beyond the coordinate's limit
    tight = HandModel(hand.digits, hand.palm, coupling, [[0.0, 2.0]])
    assert not tight.within_limits(np.array([1.6]))  # beyond the first joints' limits


@pytest.mark.parametrize(("changes", "field"), [
    ({"direction": [1.0, 0.1, 0.0]}, "finger.direction"),
    ({"normal": [0.0995037190, 0.0, 0.9950371902]}, "finger.normal"),
    ({"link_lengths": [0.05, -0.01]}, "finger.link_lengths"),
    ({"radius": 0.0}, "finger.finger_radius"),
    ({"limits": [[0.0, 1.5]]}, "finger.joint_limits"),
    ({"limits": [[0.0, 1.5], [1.0, 0.5]]}, "finger.joint_limits"),
])
def test_bad_finger_names_field(changes: dict[str, Any], field: str) -> None:
    with pytest.raises(ProblemError) as error:
        _finger(**changes)
    assert error.value.field == field
