"""Hints for unit slips, where the verdict is explained (text and JSON): joint
angles in degrees (the rule that refuses joint limits in degrees), an object
larger than the hand can reach, an object at or below the palm. Expected
numbers (radians of the degrees, the hand's reach) are computed here."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import pytest
from cli_checks import main_output
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt import certify, load_problem, problem_from_dict
from cageopt.errors import ProblemError

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")
#: The paper sphere hand's reach [m]: a square palm of side 0.1412 (circumradius
#: side / √2) and three links of 0.1 m.
REACH = 0.1412 / math.sqrt(2.0) + 0.3


def variant(tmp_path: Path, name: str, **object_fields: object) -> str:
    """The paper sphere problem with some ``[object]`` fields changed, as a file."""
    data = load_problem(SPHERE).to_dict()
    data["object"].update(object_fields)
    lines = []
    for table, fields in data.items():
        lines.append(f"[{table}]")
        lines += [f"{key} = {value!r}".replace("'", '"') for key, value in fields.items()]
    path = tmp_path / f"{name}.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def test_degrees_for_radians_are_named_in_text_and_json(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, text, _ = main_output(capsys, "check", SPHERE, "--theta", "60,57,23")
    assert code == 1
    hint = next(line for line in text.splitlines() if line.startswith("  hint: "))
    radians = [f"{math.radians(v):.4g}" for v in (60, 57, 23)]
    assert "degrees?" in hint and ", ".join(radians) + " rad" in hint
    assert text.splitlines()[1] == hint  # right under the verdict it explains
    _, payload, _ = main_output(capsys, "check", SPHERE, "--theta", "60,57,23", "--json")
    assert payload["hints"] == [hint.removeprefix("  hint: ")]


def test_joint_limits_in_degrees_get_the_same_rule() -> None:
    data = load_problem(SPHERE).to_dict()
    data["hand"]["joint_limits"] = [[0, 90], [0, 90], [0, 90]]
    with pytest.raises(ProblemError, match="degrees") as refused:
        problem_from_dict(data)
    assert f"{math.radians(90):.4g} rad" in str(refused.value)


def test_a_degrees_hint_exactly_when_an_angle_is_beyond_a_full_turn() -> None:
    problem = load_problem(SPHERE)
    reached: Counter[str] = Counter()
    angle = st.one_of(st.floats(-6.28, 6.28), st.floats(-100.0, 100.0))

    @settings(max_examples=80, deadline=None)
    @given(st.lists(angle, min_size=3, max_size=3))
    def check(theta: list[float]) -> None:
        certificate = certify(problem, theta)
        beyond = any(abs(v) > 2.0 * math.pi for v in theta)
        hinted = any("degrees?" in hint for hint in certificate.hints)
        if certificate.caged:  # a cage needs no explanation
            assert certificate.hints == ()
            reached["caged"] += 1
            return
        reached[f"beyond: {beyond}"] += 1
        assert hinted is beyond

    check()
    assert reached["beyond: True"] and reached["beyond: False"]
    assert certify(problem, [0.0, 0.0, 0.0]).hints == ()  # fails, within a turn, above the palm


def test_an_object_larger_than_the_hand_can_reach(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    big = variant(tmp_path, "big", radius=100)
    code, text, _ = main_output(capsys, "solve", big)
    assert code == 1
    lines = text.splitlines()
    assert lines[1] == "  blocked by: enclosure"
    assert lines[2].startswith("  hint: ") and f"reaches {REACH:.4g} m" in lines[2]
    assert "radius is 100 m" in lines[2] and "millimetres" in lines[2]
    _, payload, _ = main_output(capsys, "solve", big, "--json")
    assert payload["hints"] == [lines[2].removeprefix("  hint: ")]
    small = variant(tmp_path, "small", radius=0.01)  # too small: no cage, but no slip
    _, payload, _ = main_output(capsys, "solve", small, "--json")
    assert payload["status"] == "no_cage" and payload["hints"] == []


def test_an_object_below_the_palm(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    below = variant(tmp_path, "below", position=[0.0, 0.0, -0.5])
    code, text, _ = main_output(capsys, "solve", below)
    assert code == 1
    assert "  hint: the object is at z = -0.5 m, at or below the palm" in text
    code, payload, _ = main_output(capsys, "check", below, "--theta", "1.469,0.1018,0.416",
                                   "--json")
    assert code == 1 and len(payload["hints"]) == 1 and "z = -0.5 m" in payload["hints"][0]
    above = variant(tmp_path, "above", position=[0.0, 0.0, 0.5])  # too high, but above
    _, payload, _ = main_output(capsys, "check", above, "--theta", "1.469,0.1018,0.416",
                                "--json")
    assert payload["caged"] is False and payload["hints"] == []


def test_a_cage_has_no_hints(capsys: pytest.CaptureFixture[str]) -> None:
    _, payload, _ = main_output(capsys, "solve", SPHERE, "--json")
    assert payload["caged"] is True and payload["hints"] == []
