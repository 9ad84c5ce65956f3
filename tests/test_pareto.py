"""``cageopt pareto`` and ``cageopt.pareto``: the front of margin against the
proven capture region.

Checked here without the code under test: the front is non-dominated (the
comparison written out below), each point's margin is the paper's formula
computed in a finger's plane (tests/test_certify_paper.py's hand
computations), and each point is tried by the tests' own escape search
(tests/own_geometry.py: random walks proven collision-free step by step),
which must find no way out of a proven cage.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output
from own_geometry import Body, OwnHand, paper_sphere_hand, random_walks
from test_certify_paper import profile, sphere_thresholds

import cageopt.front as front_module
from cageopt import load_problem, pareto, problem_from_dict
from cageopt.cli import main
from cageopt.errors import ProblemError, UnsupportedProblemError

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SPHERE = PROBLEMS / "paper_sphere.toml"
RING = PROBLEMS / "paper_ring.toml"


def sphere_margin(theta: Any) -> float:
    chain = profile(0.1412 / math.sqrt(2.0), [0.1] * 3, list(theta))
    return 0.1 - max(sphere_thresholds(chain, [0.1] * 3, 4, 0.1).values())


def ring_margin(theta: Any) -> float:
    """Eq. (18) for two mirrored fingers: half of (d_ring − the tip gap)."""
    tip = profile(0.1, [0.1] * 3, list(theta))[-1]
    return (0.1 - 2.0 * abs(tip.real)) / 2.0


def dominated(values: list[tuple[float, float, float]], i: int, eps: float = 1e-9) -> bool:
    """Whether another point is at least as good in all three, better in one."""
    return any(all(b >= a - eps for a, b in zip(values[i], other, strict=True))
               and any(b > a + eps for a, b in zip(values[i], other, strict=True))
               for j, other in enumerate(values) if j != i)


PROGRESS: list[str] = []


@pytest.fixture(scope="module")
def ring_front() -> Any:
    return pareto(load_problem(RING), levels=(1.0, 0.75, 0.5), evaluations=12,
                  progress=PROGRESS.append)


@pytest.fixture(scope="module")
def sphere_front() -> Any:
    return pareto(load_problem(SPHERE), levels=(1.0, 0.5), evaluations=10)


def test_the_ring_front_is_non_dominated_with_hand_margins(ring_front) -> None:
    front = ring_front
    assert not front.interrupted and len(front.points) >= 2
    assert any(line.startswith("pareto: margin >=") for line in PROGRESS)
    values = [(p.margin, p.translation, p.rotation) for p in front.points]
    assert not any(dominated(values, i) for i in range(len(values)))
    for point in front.points:
        assert point.verdict.value == "caged"
        assert point.margin == pytest.approx(ring_margin(point.theta), abs=1e-7)
        assert point.margin >= point.level - 1e-12  # the level it was found for
        assert point.margin >= min(front.levels) - 1e-12
    margins = [p.margin for p in front.points]
    assert margins == sorted(margins, reverse=True)
    assert front.best_margin == pytest.approx(max(margins))
    # Lower margins buy a larger capture: the front is a trade-off.
    assert front.points[-1].translation > front.points[0].translation


def test_the_sphere_front_has_hand_margins(sphere_front) -> None:
    front = sphere_front
    assert front.points
    for point in front.points:
        assert point.margin == pytest.approx(sphere_margin(point.theta), abs=1e-9)
        assert point.capture.rotation is None


@pytest.mark.parametrize("which", ["sphere", "ring"])
def test_our_escape_search_finds_no_way_out_of_a_front_point(which: str, sphere_front,
                                                              ring_front) -> None:
    front = sphere_front if which == "sphere" else ring_front
    walked = 0
    for k, point in enumerate(front.points):
        if which == "sphere":
            hand = paper_sphere_hand(list(point.theta))
            body, axis = Body("sphere", 0.1), np.array([0.0, 0.0, 1.0])
        else:
            hand = OwnHand(2, 0.1, [0.1] * 3, 0.01, list(point.theta))
            body = Body("torus", 0.1, 0.05 - 1e-3)  # a thinner tube: our bound is looser
            w, x, y, z = point.object_pose.quaternion
            axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
        start = body.clearance(hand, point.object_pose.position[None], axis[None])[0]
        assert start > 0.0
        walks = random_walks(hand, body, point.object_pose.position, axis, seed=k)
        walked += 1
        assert len(walks.centres) > 1000 and not walks.escaped
    assert walked == len(front.points) > 0


def test_a_front_point_is_proven_by_verify(ring_front) -> None:
    from cageopt import verify

    problem = load_problem(RING)
    for point in ring_front.points:
        report = verify(problem, point.theta, point.object_pose)
        assert report.caged
        assert report.capture.translation == pytest.approx(point.translation)


@pytest.mark.parametrize(("levels", "evaluations", "field"), [
    ((), 4, "levels"), ((0.0,), 4, "levels"), ((1.5,), 4, "levels"), (("x",), 4, "levels"),
    ((1.0,), 0, "evaluations")])
def test_bad_arguments_are_refused(levels: Any, evaluations: Any, field: str) -> None:
    with pytest.raises(ProblemError) as error:
        pareto(load_problem(SPHERE), levels=levels, evaluations=evaluations)
    assert error.value.field == field


def test_other_hands_and_objects_are_refused() -> None:
    for name in ("mug", "thumb_sphere"):
        with pytest.raises(UnsupportedProblemError):
            pareto(load_problem(PROBLEMS / f"{name}.toml"))


def test_no_cage_is_an_empty_front_and_exit_1(capsys: Any) -> None:
    data = load_problem(SPHERE).to_dict()
    data["object"]["radius"] = 0.02  # far too small for this hand
    front = pareto(problem_from_dict(data, name="small"), levels=(1.0,), evaluations=2)
    assert front.points == () and front.exit_code == 1 and math.isnan(front.best_margin)


def test_the_cli_prints_json_and_draws_the_front(capsys: Any, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    picture = tmp_path / "plots" / "front.png"
    code, out, _ = main_output(capsys, "pareto", str(RING), "--levels", "1,0.5",
                                 "--evaluations", "4", "--json", "--progress", "-o",
                                 str(picture))
    assert code == 0
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out["points"] and out["levels"] == [pytest.approx(out["best_margin"]),
                                               pytest.approx(0.5 * out["best_margin"])]
    for point in out["points"]:
        assert set(point) >= {"theta", "margin", "translation", "rotation", "proof_s",
                              "verdict", "object_pose", "capture"}
        assert point["verdict"] == "caged"


@pytest.mark.parametrize("argv", [
    ["--levels", "0,2"], ["--levels", "a"], ["--evaluations", "0"], ["--starts", "0"],
    ["-o", "front.txt"]])
def test_the_cli_refuses_bad_input_in_one_line(capsys: Any, argv: list[str]) -> None:
    line = main_exit_2(capsys, main(["pareto", str(SPHERE), *argv]))
    assert argv[0] in line


def test_ctrl_c_keeps_the_points_so_far(capsys: Any, monkeypatch: Any) -> None:
    def interrupted(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    # The synthesis' own cages are proven first; the levels' search is stopped.
    monkeypatch.setattr(front_module, "proven_capture", interrupted)
    code, out, err = main_output(capsys, "pareto", str(SPHERE), "--json")
    assert code == 130
    assert out["interrupted"] and out["points"]
    assert "interrupted" in err
