"""Hands written finger by finger: ``[[hand.finger]]`` tables.

Expected values come from the paper's own problems (their ``[hand]`` tables,
read by the symmetric hand's code) and from geometry worked out here: the
finger tables of the paper's hands are written in this file from the paper's
numbers (bases R_p (cos φ_i, sin φ_i, 0), φ_i = 2π i / N).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2

from cageopt import api
from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.geometry import HandShape
from cageopt.hand import Hand
from cageopt.hand_model import HandModel
from cageopt.problem import load_problem, problem_from_dict
from cageopt.proofs import Verdict
from cageopt.verify import verify

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"


def finger_rows(fingers: int, palm_radius: float, lengths: list[float], radius: float,
                limits: list[list[float]]) -> list[dict[str, Any]]:
    """The paper's fingers as tables: finger i at R_p u_i, pointing along u_i,
    curling towards +z."""
    rows = []
    for i in range(fingers):
        phi = 2.0 * math.pi * i / fingers
        u = [math.cos(phi), math.sin(phi), 0.0]
        rows.append({"base": [palm_radius * c for c in u], "direction": u,
                     "normal": [0.0, 0.0, 1.0], "link_lengths": lengths,
                     "finger_radius": radius, "joint_limits": limits})
    return rows


def as_fingers(name: str, coupling: str) -> dict[str, Any]:
    """The paper's problem ``name`` with its ``[hand]`` written finger by finger."""
    data = tomllib.loads((PROBLEMS / f"{name}.toml").read_text())
    hand = data["hand"]
    n = hand["fingers"]
    if "palm_side" in hand:
        palm_radius = hand["palm_side"] / (2.0 * math.sin(math.pi / n))
    else:
        palm_radius = 0.5 * hand["palm_length"]
    data["hand"] = {"coupling": coupling, "finger": finger_rows(
        n, palm_radius, hand["link_lengths"], hand["finger_radius"], hand["joint_limits"])}
    if coupling == "independent":
        data["start"]["theta"] = data["start"]["theta"] * n
    return data


@pytest.mark.parametrize("name", ["paper_sphere", "paper_disk", "paper_ring"])
def test_paper_problems_as_shared_fingers_solve_alike(name: str) -> None:
    """Same margins, θ̄ and proofs as the ``[hand]`` table."""
    paper = load_problem(PROBLEMS / f"{name}.toml")
    fingers = problem_from_dict(as_fingers(name, "shared"), name=name)
    assert isinstance(fingers.hand, Hand)
    assert fingers.hand.fingers == paper.hand.fingers
    assert math.isclose(fingers.hand.palm_radius, paper.hand.palm_radius, rel_tol=1e-12)
    ours, theirs = api.synthesize(fingers), api.synthesize(paper)
    assert ours.caged and theirs.caged
    assert ours.margin == pytest.approx(theirs.margin, abs=1e-9)
    np.testing.assert_allclose(ours.theta, theirs.theta, atol=1e-7)
    proof_ours = verify(fingers, ours.theta, ours.object_pose)
    proof_theirs = verify(paper, theirs.theta, theirs.object_pose)
    assert proof_ours.verdict is proof_theirs.verdict is Verdict.CAGED
    assert proof_ours.to_json()["method"] == proof_theirs.to_json()["method"]


def test_independent_paper_fingers_are_proven_alike() -> None:
    """Every joint its own coordinate: not the paper's hand, but at the paper's
    θ̄ on every finger the prover sees the same bodies and gives the same proof."""
    paper = load_problem(PROBLEMS / "paper_sphere.toml")
    fingers = problem_from_dict(as_fingers("paper_sphere", "independent"))
    assert isinstance(fingers.hand, HandModel)
    theta = np.array([1.063, 0.994, 0.402])
    tiled = np.tile(theta, 4)
    ours, theirs = HandShape.of(fingers.hand, tiled), HandShape.of(paper.hand, theta)
    np.testing.assert_allclose(ours.starts, theirs.starts, atol=1e-15)
    np.testing.assert_allclose(ours.ends, theirs.ends, atol=1e-15)
    pose = verify(paper, theta).object_pose
    a, b = verify(fingers, tiled, pose), verify(paper, theta, pose)
    assert a.verdict is b.verdict
    assert a.to_json()["stats"]["cells_visited"] == b.to_json()["stats"]["cells_visited"]


def test_round_trip() -> None:
    problem = load_problem(PROBLEMS / "thumb_sphere.toml")
    again = problem_from_dict(problem.to_dict())
    assert isinstance(again.hand, HandModel)
    for a, b in zip(again.hand.digits, problem.hand.digits, strict=True):
        np.testing.assert_array_equal(a.base, b.base)
        np.testing.assert_array_equal(a.link_lengths, b.link_lengths)
        assert a.radius == b.radius


def _thumb() -> dict[str, Any]:
    return tomllib.loads((PROBLEMS / "thumb_sphere.toml").read_text())


def _set(data: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    node: Any = data
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if key.isdigit() else node[key]
    if value is None:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return data


@pytest.mark.parametrize(("path", "value", "field"), [
    ("hand.finger.1.base", None, "hand.finger.1.base"),
    ("hand.finger.1.bse", [0.0, 0.0, 0.0], "hand.finger.1.bse"),
    ("hand.finger.2.normal", [1.0, 0.0, 1.0], "hand.finger.2.normal"),
    ("hand.finger.0.direction", [0.0, 0.0, 0.0], "hand.finger.0.direction"),
    ("hand.finger.2.link_lengths", [0.04, -0.04, 0.03], "hand.finger.2.link_lengths"),
    ("hand.finger.1.joint_limits", [[0.0, 1.0], [0.0, 1.0]], "hand.finger.1.joint_limits"),
    ("hand.finger.1.finger_radius", -0.01, "hand.finger.1.finger_radius"),
    ("hand.finger.0.abduction", "yes", "hand.finger.0.abduction"),
    ("hand.coupling", "tied", "hand.coupling"),
    ("hand.palm", [[0.04, 0.0, 0.0], [-0.02, -0.04, 0.0], [-0.02, 0.04, 0.0]], "hand.palm"),
    ("hand.palm", [[0.04, 0.0, 0.01], [-0.02, 0.04, 0.0], [-0.02, -0.04, 0.0]], "hand.palm"),
    ("start.theta", [0.0] * 3, "start.theta"),
])
def test_bad_field_is_one_line_exit_2(tmp_path: Path, capsys: Any, path: str, value: Any,
                                      field: str) -> None:
    data = _set(_thumb(), path, value)
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == field
    file = tmp_path / "bad.toml"
    file.write_text(_toml(data))
    message = main_exit_2(capsys, main(["check", str(file), "--theta", "0"]))
    assert field in message


def test_unequal_link_counts_are_named() -> None:
    data = _thumb()
    data["hand"]["finger"][2].update(link_lengths=[0.04, 0.04],
                                     joint_limits=[[0.0, 1.0], [0.0, 1.0]])
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == "hand.finger.2.link_lengths"


def test_bases_not_convex_are_named(capsys: Any) -> None:
    data = _thumb()
    data["hand"]["finger"].reverse()  # clockwise seen from +z
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == "hand.finger"


def _toml(data: dict[str, Any]) -> str:
    """A tiny TOML writer for the tables of a problem (numbers, strings, lists)."""
    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = []
    for table, entries in data.items():
        rows = entries.get("finger", []) if table == "hand" else []
        lines.append(f"[{table}]")
        lines += [f"{k} = {value(v)}" for k, v in entries.items() if k != "finger"]
        for row in rows:
            lines.append("[[hand.finger]]")
            lines += [f"{k} = {value(v)}" for k, v in row.items()]
    return "\n".join(lines) + "\n"


def test_a_tilted_finger_is_not_the_paper_hand() -> None:
    data = as_fingers("paper_sphere", "shared")
    data["hand"]["finger"][1]["direction"] = [0.01, 1.0, 0.0]
    problem = problem_from_dict(data)
    assert isinstance(problem.hand, HandModel) and problem.hand.coordinates == 3
    data = as_fingers("paper_sphere", "shared")
    data["hand"]["finger"][2]["finger_radius"] = 0.011
    assert isinstance(problem_from_dict(data).hand, HandModel)


def test_a_synergy_matrix_drives_the_joints() -> None:
    """Three coordinates, one per finger, curling its joints at 1 : 0.5 : 0.25."""
    data = _thumb()
    matrix = np.kron(np.eye(3), np.array([[1.0], [0.5], [0.25]]))
    data["hand"].update(coupling=matrix.tolist(), coordinate_limits=[[0.0, 1.5]] * 3)
    data["start"]["theta"] = [0.0, 0.0, 0.0]
    problem = problem_from_dict(data)
    assert isinstance(problem.hand, HandModel) and problem.hand.coordinates == 3
    angles = problem.hand.joint_angles([1.2, 0.4, 0.8])
    np.testing.assert_allclose(angles[1], [0.4, 0.2, 0.1])
    again = problem_from_dict(problem.to_dict())
    np.testing.assert_array_equal(again.hand.coupling, matrix)
    del data["hand"]["coordinate_limits"]
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == "hand.coordinate_limits"


def test_joint_names_are_kept() -> None:
    data = _thumb()
    names = [f"{f}_{j}" for f in ("th", "ix", "md") for j in (1, 2, 3)]
    data["hand"]["joint_names"] = names
    problem = problem_from_dict(data)
    assert problem.hand.joint_names == tuple(names)
    assert problem_from_dict(problem.to_dict()).hand.joint_names == tuple(names)
    data["hand"]["joint_names"] = [*names[:-1], names[0]]
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == "hand.joint_names"
