"""The second objective of a synthesis preferring the capture (``prefer="capture"``):
among cages within the margin tolerance, the largest proven capture region
(cageopt.capture; the default preference, the opening, is tests/test_prefer_opening.py).

Expected margins are computed here from the paper's formulas in a finger's
plane (tests/test_certify_paper.py's hand computations); the captures are
recomputed by the public ``cageopt.verify`` at each compared cage.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output
from test_certify_paper import profile, sphere_thresholds

import cageopt.capture_choice as choice_module
from cageopt import load_problem, problem_from_dict, verify
from cageopt.capture import MARGIN_TOLERANCE, ChosenBy
from cageopt.errors import ProblemError
from cageopt.synthesis import synthesize

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
SPHERE = PROBLEMS / "paper_sphere.toml"


def hand_margin(theta: Any) -> float:
    """The paper sphere's margin at θ̄ [m], from eqs. (11)–(14) by hand."""
    chain = profile(0.1412 / math.sqrt(2.0), [0.1] * 3, list(theta))
    return 0.1 - max(sphere_thresholds(chain, [0.1] * 3, 4, 0.1).values())


@pytest.fixture(scope="module")
def sphere_result() -> Any:
    return synthesize(load_problem(SPHERE), prefer="capture")


def test_the_paper_sphere_is_chosen_by_its_capture_among_equal_margins(sphere_result) -> None:
    result = sphere_result
    choice = result.capture_choice
    assert choice is not None and choice.chosen_by is ChosenBy.CAPTURE
    assert choice.tolerance == MARGIN_TOLERANCE
    margins = [hand_margin(c.theta) for c in choice.candidates]
    for candidate, margin in zip(choice.candidates, margins, strict=True):
        assert candidate.margin == pytest.approx(margin, abs=1e-9)
        assert margin >= (1.0 - MARGIN_TOLERANCE) * max(margins) - 1e-9
    # The max-margin cage is not unique: θ₃ is free over half a radian.
    third = [c.theta[2] for c in choice.candidates]
    assert max(third) - min(third) > 0.5
    problem = load_problem(SPHERE)
    translations = []
    for candidate in choice.candidates:
        report = verify(problem, candidate.theta, candidate.object_pose)
        assert report.caged
        translations.append(report.capture.translation)
        assert candidate.proven.capture.translation == pytest.approx(translations[-1])
    assert choice.capture.translation == pytest.approx(max(translations))
    assert max(translations) > 1.5 * min(translations)  # the choice matters
    chosen = choice.candidates[choice.chosen]
    np.testing.assert_array_equal(result.theta, chosen.theta)
    assert result.margin == pytest.approx(hand_margin(result.theta), abs=1e-9)


def test_the_ring_takes_the_cage_of_larger_capture() -> None:
    result = synthesize(load_problem(PROBLEMS / "paper_ring.toml"), prefer="capture")
    choice = result.capture_choice
    assert choice is not None and choice.chosen_by is ChosenBy.CAPTURE
    translations = [c.proven.capture.translation for c in choice.candidates]
    assert choice.capture.translation == max(translations) > translations[0]
    assert choice.chosen != 0  # not the first (max-margin) cage


def test_off_is_the_max_margin_cage_alone() -> None:
    problem = load_problem(SPHERE)
    off = synthesize(problem, margin_tolerance=None)
    assert off.capture_choice is None
    assert len(off.starts) < 8  # the early stop of the max-margin synthesis
    exact = synthesize(problem, margin_tolerance=0.0)
    assert exact.capture_choice is not None and len(exact.capture_choice.candidates) > 1


@pytest.mark.parametrize("bad", [-0.1, 1.0, "x", float("nan")])
def test_a_bad_tolerance_is_refused(bad: Any) -> None:
    with pytest.raises(ProblemError) as error:
        synthesize(load_problem(SPHERE), margin_tolerance=bad)
    assert error.value.field == "margin_tolerance"


def test_the_cli_reports_the_choice(capsys: Any) -> None:
    code, out, _ = main_output(capsys, "solve", str(SPHERE), "--json", "--prefer", "capture")
    assert code == 0
    choice = out["capture_choice"]
    assert choice["chosen_by"] == "capture" and choice["prefer"] == "capture"
    assert out["theta"] == choice["candidates"][choice["chosen"]]["theta"]
    assert choice["capture"]["translation"] == max(
        c["capture"]["translation"] for c in choice["candidates"])
    code, out, _ = main_output(capsys, "solve", str(SPHERE), "--json",
                               "--margin-tolerance", "off")
    assert code == 0 and out["capture_choice"] is None


@pytest.mark.parametrize("bad", ["2", "-1", "lots"])
def test_the_cli_refuses_a_bad_tolerance(capsys: Any, bad: str) -> None:
    from cageopt.cli import main

    line = main_exit_2(capsys, main(["solve", str(SPHERE), "--margin-tolerance", bad]))
    assert "--margin-tolerance" in line


def interrupt_call(monkeypatch: Any, name: str, call: int) -> None:
    """Ctrl-C at the ``call``-th call of ``cageopt.capture_choice``'s ``name``."""
    calls = {"n": 0}
    real = getattr(choice_module, name)

    def interrupting(*args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == call:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(choice_module, name, interrupting)


def test_ctrl_c_in_the_comparison_keeps_the_cages_compared(monkeypatch: Any) -> None:
    interrupt_call(monkeypatch, "proven_capture", 3)
    result = synthesize(load_problem(SPHERE), prefer="capture")
    assert result.interrupted and result.caged
    choice = result.capture_choice
    assert choice.interrupted and len(choice.candidates) == 2
    np.testing.assert_array_equal(result.theta, choice.candidates[choice.chosen].theta)


def test_the_chosen_and_the_curled_cage_in_mujoco(sphere_result) -> None:
    """What a physics engine says about two equal-margin cages: the cage of
    the largest capture, and the most curled of those compared (θ₃ largest).
    Both stay at their θ̄; opened to 0.85 θ̄ the curled one still holds."""
    pytest.importorskip("mujoco")
    from cageopt.sim.shake import ShakeSettings, shake

    problem = load_problem(SPHERE)
    choice = sphere_result.capture_choice
    curled = max(choice.candidates, key=lambda c: c.theta[2])
    chosen = choice.candidates[choice.chosen]
    assert curled.theta[2] > chosen.theta[2] + 0.4
    for cage in (chosen, curled):
        assert shake(problem, cage.theta, cage.object_pose,
                     ShakeSettings(seed=0)).verdict.value == "stayed"
    opened = shake(problem, 0.85 * curled.theta, curled.object_pose, ShakeSettings(seed=0))
    assert opened.verdict.value == "stayed"


def test_the_tolerance_decides_which_cages_are_compared() -> None:
    """A three-fingered hand whose starts reach two cages 2.7 % apart in
    margin, the lower one with the larger capture: within 1 % only the best
    margin is a candidate; within 5 % the other is compared and chosen."""
    data = load_problem(SPHERE).to_dict()
    data["hand"].update(fingers=3, link_lengths=[0.0936, 0.1044],
                        joint_limits=[[0.0, 1.5708]] * 2)
    data["start"]["theta"] = [0.0, 0.0]
    data["object"]["radius"] = 0.0929
    problem = problem_from_dict(data, name="three fingers")
    narrow = synthesize(problem).capture_choice
    best = narrow.candidates[0].margin
    assert narrow.chosen_by is ChosenBy.MARGIN and len(narrow.candidates) == 1
    wide = synthesize(problem, margin_tolerance=0.05, prefer="capture").capture_choice
    assert wide.chosen_by is ChosenBy.CAPTURE and len(wide.candidates) == 2
    lower = wide.candidates[wide.chosen]
    assert 0.95 * best <= lower.margin < 0.99 * best
    assert lower.proven.capture.translation > wide.candidates[0].proven.capture.translation
