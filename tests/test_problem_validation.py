"""Problem files: every bad input is a ProblemError naming the dotted field and
the file; good input round-trips through ``Problem.to_dict``."""

from __future__ import annotations

import copy
import math
import string
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cageopt import ProblemError, load_problem, problem_from_dict
from cageopt.problem import Problem

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
LIMITS = [[0.0, 1.5708]] * 3


def sphere_dict() -> dict[str, Any]:
    return {
        "hand": {"fingers": 4, "link_lengths": [0.1, 0.1, 0.1], "palm_side": 0.1412,
                 "finger_radius": 0.01, "joint_limits": copy.deepcopy(LIMITS)},
        "object": {"shape": "sphere", "radius": 0.1},
        "start": {"theta": [0.0, 0.0, 0.0]},
    }


def ring_dict() -> dict[str, Any]:
    return {
        "hand": {"fingers": 2, "link_lengths": [0.1, 0.1, 0.1], "palm_length": 0.2,
                 "finger_radius": 0.01, "joint_limits": copy.deepcopy(LIMITS)},
        "object": {"shape": "ring", "outer_diameter": 0.3, "inner_diameter": 0.1,
                   "quaternion": [0.7071068, 0.0, 0.7071068, 0.0]},
        "start": {"theta": [0.0, 0.0, 0.0]},
    }


# --- a minimal TOML writer (tables of scalars and arrays), enough for problem files ----------

def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(type(value))


def to_toml(data: dict[str, Any]) -> str:
    lines: list[str] = []
    for table, body in data.items():
        if not isinstance(body, dict):
            lines.insert(0, f"{table} = {_toml_value(body)}")
            continue
        lines.append(f"[{table}]")
        lines += [f"{key} = {_toml_value(value)}" for key, value in body.items()]
    return "\n".join(lines) + "\n"


def load_dict(data: dict[str, Any], directory: Path) -> Problem:
    path = directory / "problem.toml"
    path.write_text(to_toml(data))
    return load_problem(path)


def expect_error(data: dict[str, Any], directory: Path, field: str) -> ProblemError:
    """Load ``data`` from a file; the error must name ``field`` and the file, on one line."""
    with pytest.raises(ProblemError) as caught:
        load_dict(data, directory)
    message = str(caught.value)
    assert field in message, message
    assert str(directory / "problem.toml") in message, message
    assert "\n" not in message
    return caught.value


def set_path(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    out = copy.deepcopy(data)
    table, key = dotted.split(".")
    out[table][key] = value
    return out


def drop_path(data: dict[str, Any], dotted: str) -> dict[str, Any]:
    out = copy.deepcopy(data)
    table, key = dotted.split(".")
    del out[table][key]
    return out


# --- explicit cases ------------------------------------------------------------------------

def test_paper_problems_load() -> None:
    sphere = load_problem(PROBLEMS / "paper_sphere.toml")
    assert sphere.hand.fingers == 4 and sphere.object.shape == "sphere"
    assert sphere.hand.palm_radius == pytest.approx(0.1412 / math.sqrt(2.0), rel=1e-12)
    disk = load_problem(PROBLEMS / "paper_disk.toml")
    assert disk.object.shape == "disk" and disk.hand.link_lengths.tolist() == [0.08] * 3
    ring = load_problem(PROBLEMS / "paper_ring.toml")
    assert ring.hand.fingers == 2 and ring.hand.palm_radius == pytest.approx(0.1)
    assert ring.object.tube_diameter == pytest.approx(0.1)  # type: ignore[attr-defined]


@pytest.mark.parametrize("dotted", ["hand.fingers", "hand.link_lengths", "hand.finger_radius",
                                    "hand.joint_limits", "object.radius", "start.theta"])
def test_missing_key(dotted: str, tmp_path: Path) -> None:
    error = expect_error(drop_path(sphere_dict(), dotted), tmp_path, dotted)
    assert "missing" in str(error)


@pytest.mark.parametrize("table", ["hand", "object", "start"])
def test_missing_table(table: str, tmp_path: Path) -> None:
    data = sphere_dict()
    del data[table]
    expect_error(data, tmp_path, table)


def test_missing_palm_size(tmp_path: Path) -> None:
    expect_error(drop_path(sphere_dict(), "hand.palm_side"), tmp_path, "hand.palm_side")


def test_missing_shape(tmp_path: Path) -> None:
    expect_error(drop_path(sphere_dict(), "object.shape"), tmp_path, "object.shape")


def test_unknown_shape(tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), "object.shape", "cube"), tmp_path, "object.shape")


@pytest.mark.parametrize(("dotted", "typo"), [
    ("hand.palm_side", "palm_sde"), ("hand.fingers", "fingres"),
    ("hand.link_lengths", "link_length"), ("object.radius", "raduis"),
    ("object.shape", "shap"), ("start.theta", "thetaa"),
])
def test_misspelt_key(dotted: str, typo: str, tmp_path: Path) -> None:
    data = sphere_dict()
    table, key = dotted.split(".")
    data[table][typo] = data[table].pop(key)
    error = expect_error(data, tmp_path, f"{table}.{typo}:")
    assert "did you mean" in str(error) and repr(key) in str(error)


def test_misspelt_table(tmp_path: Path) -> None:
    data = sphere_dict()
    data["hnad"] = data.pop("hand")
    error = expect_error(data, tmp_path, "hnad")
    assert "did you mean 'hand'" in str(error)


def test_misspelt_option(tmp_path: Path) -> None:
    data = sphere_dict()
    data["options"] = {"clearence_min": 0.001}
    error = expect_error(data, tmp_path, "options.clearence_min")
    assert "did you mean 'clearance_min'" in str(error)


@pytest.mark.parametrize(("dotted", "value"), [
    ("hand.fingers", "4"), ("hand.fingers", True), ("hand.fingers", 4.0),
    ("hand.link_lengths", "0.1"), ("hand.link_lengths", [0.1, "0.1", 0.1]),
    ("hand.link_lengths", [0.1, True, 0.1]), ("hand.link_lengths", 0.1),
    ("hand.finger_radius", "0.01"), ("hand.finger_radius", True),
    ("hand.palm_side", "wide"), ("hand.palm_side", False),
    ("hand.joint_limits", "none"), ("hand.joint_limits", [[0.0, 1.0]] * 2),
    ("object.radius", "0.1"), ("object.radius", True),
    ("object.position", "origin"), ("object.position", [0.0, 0.1]),
    ("object.quaternion", [1.0, 0.0, 0.0]), ("object.quaternion", [True, 0, 0, 0]),
    ("start.theta", "0,0,0"), ("start.theta", [False, 0.0, 0.0]),
])
def test_wrong_type_or_shape(dotted: str, value: Any, tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), dotted, value), tmp_path, dotted)


@pytest.mark.parametrize(("dotted", "value"), [
    ("hand.link_lengths", [0.1, 0.0, 0.1]), ("hand.link_lengths", [-0.1, 0.1, 0.1]),
    ("hand.link_lengths", []), ("hand.finger_radius", 0.0), ("hand.finger_radius", -0.01),
    ("hand.palm_side", 0.0), ("hand.palm_side", -0.1), ("object.radius", 0.0),
    ("object.radius", -1.0),
])
def test_non_positive_lengths(dotted: str, value: Any, tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), dotted, value), tmp_path, dotted)


@pytest.mark.parametrize(("dotted", "value"), [
    ("object.outer_diameter", 0.0), ("object.inner_diameter", -0.1),
    ("object.inner_diameter", 0.3), ("hand.palm_length", 0.0),
])
def test_bad_ring_sizes(dotted: str, value: Any, tmp_path: Path) -> None:
    expect_error(set_path(ring_dict(), dotted, value), tmp_path, dotted)


@pytest.mark.parametrize("shape", ["sphere", "disk"])
def test_sphere_and_disk_need_three_fingers(shape: str, tmp_path: Path) -> None:
    data = sphere_dict()
    data["object"]["shape"] = shape
    data["hand"]["fingers"] = 2
    data["hand"]["palm_length"] = data["hand"].pop("palm_side")
    error = expect_error(data, tmp_path, "hand.fingers")
    assert "3" in str(error)
    # With a palm_side (which needs N >= 3) the error still names a hand field.
    data = set_path(sphere_dict(), "hand.fingers", 2)
    data["object"]["shape"] = shape
    expect_error(data, tmp_path, "hand.")


@pytest.mark.parametrize("fingers", [3, 4, 6])
def test_ring_needs_two_fingers(fingers: int, tmp_path: Path) -> None:
    data = ring_dict()
    data["hand"]["fingers"] = fingers
    data["hand"]["palm_side"] = data["hand"].pop("palm_length")
    expect_error(data, tmp_path, "hand.fingers")


@pytest.mark.parametrize("fingers", [0, 1, -3])
def test_too_few_fingers(fingers: int, tmp_path: Path) -> None:
    data = set_path(sphere_dict(), "hand.fingers", fingers)
    data["hand"]["palm_circumradius"] = data["hand"].pop("palm_side")
    expect_error(data, tmp_path, "hand.fingers")


def test_two_palm_sizes(tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), "hand.palm_circumradius", 0.1), tmp_path, "hand.palm")


@pytest.mark.parametrize("theta", [[0.0, 0.0], [0.0] * 4, [], [[0.0, 0.0, 0.0]]])
def test_start_theta_wrong_length(theta: list[Any], tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), "start.theta", theta), tmp_path, "start.theta")


def test_start_theta_outside_limits(tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), "start.theta", [0.0, 2.0, 0.0]), tmp_path,
                 "start.theta")


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(("dotted", "template"), [
    ("hand.link_lengths", [0.1, "X", 0.1]), ("hand.finger_radius", "X"),
    ("hand.palm_side", "X"), ("hand.joint_limits", [[0.0, "X"], [0.0, 1.0], [0.0, 1.0]]),
    ("object.radius", "X"), ("object.position", [0.0, "X", 0.1]),
    ("object.quaternion", [1.0, "X", 0.0, 0.0]), ("start.theta", [0.0, "X", 0.0]),
    ("options.clearance_min", "X"),
])
def test_nan_and_inf(bad: float, dotted: str, template: Any, tmp_path: Path) -> None:
    def fill(value: Any) -> Any:
        if value == "X":
            return bad
        if isinstance(value, list):
            return [fill(v) for v in value]
        return value

    data = sphere_dict()
    data.setdefault("options", {})
    error = expect_error(set_path(data, dotted, fill(template)), tmp_path, dotted)
    assert "finite" in str(error) or "positive" in str(error), str(error)


def test_toml_nan_literal_is_written_as_such_and_refused(tmp_path: Path) -> None:
    data = set_path(sphere_dict(), "object.radius", math.nan)
    assert "radius = nan" in to_toml(data)  # the file really holds TOML's nan
    error = expect_error(data, tmp_path, "object.radius")
    assert "finite" in str(error) or "positive" in str(error), str(error)


@pytest.mark.parametrize("joint", [0, 2])
def test_inverted_joint_limits(joint: int, tmp_path: Path) -> None:
    data = sphere_dict()
    data["hand"]["joint_limits"][joint] = [1.0, 0.5]
    data["start"]["theta"] = [0.7, 0.7, 0.7]
    error = expect_error(data, tmp_path, "hand.joint_limits")
    assert f"joint {joint + 1}" in str(error)


@pytest.mark.parametrize("quaternion", [[2.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0],
                                        [0.7, 0.0, 0.7, 0.0], [1.0, 1.0, 1.0, 1.0]])
def test_non_unit_quaternion(quaternion: list[float], tmp_path: Path) -> None:
    expect_error(set_path(sphere_dict(), "object.quaternion", quaternion), tmp_path,
                 "object.quaternion")


def test_negative_clearance_min(tmp_path: Path) -> None:
    data = sphere_dict()
    data["options"] = {"clearance_min": -0.001}
    expect_error(data, tmp_path, "options.clearance_min")


def test_not_a_table(tmp_path: Path) -> None:
    data = sphere_dict()
    data["start"] = 3
    expect_error(data, tmp_path, "start")


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.toml"
    with pytest.raises(ProblemError) as caught:
        load_problem(path)
    assert str(path) in str(caught.value) and "not found" in str(caught.value)


def test_invalid_toml(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("[hand\nfingers = 4\n")
    with pytest.raises(ProblemError) as caught:
        load_problem(path)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)


# --- properties ------------------------------------------------------------------------------

KEYS = [("hand", k) for k in ("fingers", "link_lengths", "palm_side", "finger_radius",
                              "joint_limits")] + [("object", "shape"), ("object", "radius"),
                                                  ("start", "theta")]


@st.composite
def misspellings(draw: st.DrawFn) -> tuple[str, str, str]:
    table, key = draw(st.sampled_from(KEYS))
    position = draw(st.integers(0, len(key) - 1))
    letter = draw(st.sampled_from(string.ascii_lowercase))
    kind = draw(st.sampled_from(["replace", "delete", "insert", "swap"]))
    if kind == "replace":
        typo = key[:position] + letter + key[position + 1:]
    elif kind == "delete":
        typo = key[:position] + key[position + 1:]
    elif kind == "insert":
        typo = key[:position] + letter + key[position:]
    else:
        position = min(position, len(key) - 2)
        typo = key[:position] + key[position + 1] + key[position] + key[position + 2:]
    assume(typo != key)
    return table, key, typo


_SETTINGS = settings(max_examples=40, deadline=None,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])


@_SETTINGS
@given(misspellings())
def test_any_one_letter_typo_is_named(case: tuple[str, str, str]) -> None:
    table, key, typo = case
    data = sphere_dict()
    data[table][typo] = data[table].pop(key)
    with tempfile.TemporaryDirectory() as directory:
        error = expect_error(data, Path(directory), f"{table}.{typo}:")
    assert "unknown key" in str(error) and "did you mean" in str(error)


@_SETTINGS
@given(st.sampled_from(["hand.finger_radius", "hand.palm_side", "object.radius"]),
       st.one_of(st.floats(max_value=0.0), st.just(math.nan), st.just(math.inf),
                 st.text(string.ascii_letters + string.digits + " .-", max_size=5),
                 st.booleans()))
def test_bad_scalar_is_named(dotted: str, value: Any) -> None:
    with tempfile.TemporaryDirectory() as directory:
        expect_error(set_path(sphere_dict(), dotted, value), Path(directory), dotted)


@_SETTINGS
@given(st.integers(0, 2), st.one_of(st.floats(max_value=0.0), st.just(math.nan),
                                    st.just(-math.inf), st.just(math.inf)))
def test_bad_link_length_is_named(index: int, value: float) -> None:
    lengths: list[float] = [0.1, 0.1, 0.1]
    lengths[index] = value
    with tempfile.TemporaryDirectory() as directory:
        expect_error(set_path(sphere_dict(), "hand.link_lengths", lengths), Path(directory),
                     "hand.link_lengths")


@_SETTINGS
@given(st.integers(0, 6).filter(lambda n: n != 3))
def test_wrong_theta_length_is_named(length: int) -> None:
    with tempfile.TemporaryDirectory() as directory:
        expect_error(set_path(sphere_dict(), "start.theta", [0.0] * length), Path(directory),
                     "start.theta")


@st.composite
def valid_problems(draw: st.DrawFn) -> dict[str, Any]:
    shape = draw(st.sampled_from(["sphere", "disk", "ring"]))
    fingers = 2 if shape == "ring" else draw(st.integers(3, 8))
    links = draw(st.integers(1, 4))
    size = st.floats(0.001, 1.0)
    lows = draw(st.lists(st.floats(-3.0, 0.0), min_size=links, max_size=links))
    widths = draw(st.lists(st.floats(0.0, 3.0), min_size=links, max_size=links))
    limits = [[lo, lo + w] for lo, w in zip(lows, widths, strict=True)]
    start = [draw(st.floats(lo, hi)) for lo, hi in limits]
    hand: dict[str, Any] = {"fingers": fingers,
                            "link_lengths": draw(st.lists(size, min_size=links,
                                                          max_size=links)),
                            # thin enough for any palm and link drawn (the hand refuses
                            # bases closer than two finger radii)
                            "finger_radius": draw(st.floats(1e-4, 3e-4)),
                            "joint_limits": limits}
    if shape == "ring":
        inner = draw(size)
        obj: dict[str, Any] = {"shape": "ring", "inner_diameter": inner,
                               "outer_diameter": inner + draw(size)}
        hand["palm_length"] = draw(size)
    else:
        obj = {"shape": shape, "radius": draw(size)}
        hand[draw(st.sampled_from(["palm_side", "palm_circumradius"]))] = draw(size)
    if draw(st.booleans()):
        obj["position"] = draw(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
    if draw(st.booleans()):
        q = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
        assume(np.linalg.norm(q) > 0.1)
        obj["quaternion"] = (q / np.linalg.norm(q)).tolist()
    data = {"hand": hand, "object": obj, "start": {"theta": start}}
    if draw(st.booleans()):
        data["options"] = {"clearance_min": draw(st.floats(0.0, 0.01))}
    return data


def assert_same_problem(a: Problem, b: Problem) -> None:
    assert a.hand.fingers == b.hand.fingers
    np.testing.assert_array_equal(a.hand.link_lengths, b.hand.link_lengths)
    assert a.hand.palm_radius == pytest.approx(b.hand.palm_radius, rel=1e-12)
    assert a.hand.finger_radius == b.hand.finger_radius
    np.testing.assert_array_equal(a.hand.joint_limits, b.hand.joint_limits)
    assert a.object == b.object
    np.testing.assert_array_equal(a.start_theta, b.start_theta)
    for left, right in ((a.position, b.position), (a.quaternion, b.quaternion)):
        assert (left is None) == (right is None)
        if left is not None and right is not None:
            np.testing.assert_allclose(left, right, rtol=0.0, atol=1e-15)
    assert a.clearance_min == b.clearance_min


@settings(max_examples=80, deadline=None)
@given(valid_problems())
def test_round_trip(data: dict[str, Any]) -> None:
    original = problem_from_dict(data)
    # The loaded values are the file's values.
    assert original.hand.link_lengths.tolist() == data["hand"]["link_lengths"]
    assert original.start_theta.tolist() == data["start"]["theta"]
    if "palm_circumradius" in data["hand"]:
        assert original.hand.palm_radius == data["hand"]["palm_circumradius"]
    elif "palm_length" in data["hand"]:
        assert original.hand.palm_radius == pytest.approx(0.5 * data["hand"]["palm_length"])
    else:
        side = data["hand"]["palm_side"]
        assert original.hand.palm_radius == pytest.approx(
            side / (2 * math.sin(math.pi / data["hand"]["fingers"])), rel=1e-12)
    assert_same_problem(problem_from_dict(original.to_dict()), original)


@pytest.mark.parametrize("name", ["paper_sphere", "paper_disk", "paper_ring"])
def test_round_trip_paper_problems(name: str, tmp_path: Path) -> None:
    original = load_problem(PROBLEMS / f"{name}.toml")
    assert_same_problem(problem_from_dict(original.to_dict()), original)
    # And through a file written from the dict.
    assert_same_problem(load_dict(original.to_dict(), tmp_path), original)


@pytest.mark.parametrize("edit,field", [
    (lambda d: d["object"].update(radius=1e300), "object.radius"),
    (lambda d: d["hand"].update(link_lengths=[1e-5] * 3), "hand.link_lengths"),
    (lambda d: d["hand"].update(fingers=100000), "hand.fingers"),
    (lambda d: d["hand"].update(palm_side=0.015), "hand.finger_radius"),  # bases 0.015 < 0.02
    (lambda d: d["object"].update(shape=["sphere"]), "object.shape"),
])
def test_degenerate_sizes_and_types_are_refused(edit, field):
    data = sphere_dict()
    edit(data)
    with pytest.raises(ProblemError) as error:
        problem_from_dict(data)
    assert error.value.field == field


@pytest.mark.parametrize(("lengths", "refused"), [
    (np.array([True, True, True]), "a boolean"),
    (np.array(["0.1", "0.1", "0.1"]), "a string"),
    ([0.1, np.True_, 0.1], "a boolean"),
    (np.array([0.1, True, 0.1], dtype=object), "a boolean"),
    ([0.1, np.str_("0.1"), 0.1], "a string"),
])
def test_arrays_of_booleans_or_text_are_not_read_as_numbers(lengths: Any, refused: str) -> None:
    # np.array(..., dtype=float) would read True as 1.0 and "0.1" as 0.1.
    data = sphere_dict()
    data["hand"]["link_lengths"] = lengths
    with pytest.raises(ProblemError) as raised:
        problem_from_dict(data)
    assert raised.value.field == "hand.link_lengths" and refused in str(raised.value)


def test_numeric_arrays_and_integer_lists_are_numbers() -> None:
    data = sphere_dict()
    data["hand"]["link_lengths"] = np.array([0.1, 0.1, 0.1], dtype=np.float32)
    data["start"]["theta"] = [0, 1, 0]
    problem = problem_from_dict(data)
    assert problem.hand.link_lengths.tolist() == pytest.approx([0.1, 0.1, 0.1])
    assert problem.start_theta.tolist() == [0.0, 1.0, 0.0]


def test_dataframe_columns_of_text_or_dates_are_not_read_as_numbers() -> None:
    import pandas as pd

    for column, refused in ((pd.Series(["0.1", "0.1", "0.1"]), "a string"),
                            (pd.Series([True, False, True]), "a boolean"),
                            (pd.Series(pd.to_datetime(["2026-01-01"] * 3)), "a date")):
        data = sphere_dict()
        data["hand"]["link_lengths"] = column
        with pytest.raises(ProblemError) as raised:
            problem_from_dict(data)
        assert raised.value.field == "hand.link_lengths" and refused in str(raised.value)
    data = sphere_dict()
    data["hand"]["link_lengths"] = pd.Series([0.1, 0.1, 0.1])
    assert problem_from_dict(data).hand.link_lengths.tolist() == pytest.approx([0.1] * 3)


PAPER_SPHERE = Path(__file__).resolve().parent.parent / "problems" / "paper_sphere.toml"


@pytest.mark.parametrize("content", [
    b"# caf\xe9 (Latin-1)\n" + PAPER_SPHERE.read_bytes(),  # a Latin-1 comment
    bytes(range(128, 256)) * 3,                            # random high bytes
    b"ply\nformat binary_little_endian 1.0\nend_header\n\x00\x80\xff\xfe",  # a binary PLY
])
def test_not_utf8_problem_file_names_the_file(content: bytes, tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    with pytest.raises(ProblemError, match="not UTF-8") as error:
        load_problem(path)
    assert error.value.field == "problem" and error.value.source == str(path)


def test_mesh_given_as_the_problem_says_so(tmp_path: Path) -> None:
    path = tmp_path / "mug.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nend_header\n\x00\x80\xff")
    with pytest.raises(ProblemError, match=r"\.ply file given as the problem"):
        load_problem(path)
    with pytest.raises(ProblemError, match="is a folder"):
        load_problem(tmp_path)


@pytest.mark.parametrize("limits", [[0.0, 10.0], [-3.2, 3.2], [-1.0, 2 * math.pi]])
def test_joint_limits_wider_than_a_turn(limits: list[float], tmp_path: Path) -> None:
    data = set_path(sphere_dict(), "hand.joint_limits", [limits] * 3)
    data = set_path(data, "start.theta", [max(limits[0], 0.0)] * 3)
    error = expect_error(data, tmp_path, "hand.joint_limits")
    assert "2π" in error.reason


def test_joint_limits_of_a_full_turn_are_accepted(tmp_path: Path) -> None:
    data = set_path(sphere_dict(), "hand.joint_limits", [[-math.pi, math.pi]] * 3)
    assert load_dict(data, tmp_path).hand.joint_limits[0, 1] == math.pi
