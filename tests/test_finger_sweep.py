"""Every field of a hand written finger by finger can be swept:
``hand.finger.2.link_lengths.0`` (or ``hand.finger[2].link_lengths[0]``).

Expected values: the problem file's own numbers (problems/thumb_sphere.toml,
read here with tomllib) with the one varied entry changed.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from cageopt.errors import ProblemError
from cageopt.problem import load_problem
from cageopt.sweep import sweep
from cageopt.sweep.grid import expand

THUMB = Path(__file__).resolve().parent.parent / "problems" / "thumb_sphere.toml"
RAW = tomllib.loads(THUMB.read_text())


@pytest.mark.parametrize("name", ["hand.finger.2.link_lengths.0",
                                  "hand.finger[2].link_lengths[0]"])
def test_one_entry_of_one_finger(name: str) -> None:
    designs = expand(load_problem(THUMB), {name: [0.03, 0.05]}, {})
    assert [d.values[name] for d in designs] == [0.03, 0.05]
    for design, value in zip(designs, [0.03, 0.05], strict=True):
        fingers = design.problem["hand"]["finger"]
        expected = [RAW["hand"]["finger"][k]["link_lengths"] for k in range(3)]
        expected[2] = [value, *expected[2][1:]]
        assert [f["link_lengths"] for f in fingers] == expected


def test_a_whole_list_and_a_scalar_broadcast() -> None:
    problem = load_problem(THUMB)
    designs = expand(problem, {"hand.finger.0.link_lengths": [0.03],
                               "hand.finger.1.finger_radius": [0.004, 0.006]}, {})
    assert designs[0].problem["hand"]["finger"][0]["link_lengths"] == [0.03] * 3
    assert [d.problem["hand"]["finger"][1]["finger_radius"] for d in designs] == [0.004, 0.006]
    limits = expand(problem, {"hand.finger.1.joint_limits": [1.2]}, {})[0]
    assert limits.problem["hand"]["finger"][1]["joint_limits"] == [[0.0, 1.2]] * 3


@pytest.mark.parametrize(("name", "field"), [
    ("hand.finger.5.link_lengths.0", "hand.finger.5.link_lengths.0"),
    ("hand.finger.1.link_length.0", "hand.finger.1.link_length.0"),
    ("hand.finger.1.link_lengths.7", "hand.finger.1.link_lengths.7"),
    ("hand.finger.1.finger_radius.0", "hand.finger.1.finger_radius.0"),
])
def test_bad_finger_fields_are_named(name: str, field: str) -> None:
    with pytest.raises(ProblemError) as error:
        expand(load_problem(THUMB), {name: [0.03]}, {})
    assert error.value.field == field


def test_a_bad_value_names_the_finger_field() -> None:
    with pytest.raises(ProblemError) as error:
        expand(load_problem(THUMB), {"hand.finger.1.link_lengths.0": [-0.01]}, {})
    assert error.value.field == "hand.finger.1.link_lengths"


def test_a_design_is_solved_by_the_search() -> None:
    frame = sweep(load_problem(THUMB), {"hand.finger.1.link_lengths.0": [0.042]},
                  executor="serial", progress=False)
    row = frame.iloc[0]
    assert bool(row["caged"]) and row["status"] == "caged" and row["margin"] > 0.0
    assert len(row["theta"]) == 9
