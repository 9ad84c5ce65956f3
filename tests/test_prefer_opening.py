"""The default second objective of a synthesis, ``prefer="opening"``: among
cages within the margin tolerance, the smallest proven opening threshold s
(the hand at s·θ̄ still proven caged), ties within the bracket's width to the
largest capture (cageopt.capture, cageopt.proofs.threshold.opening_bracket).

Expected values: the margins from the paper's formulas by hand
(tests/test_capture_choice.py), each opening bracket's ends re-proven by the
public ``cageopt.verify`` at s·θ̄, and MuJoCo's shake of the opened hand.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output
from test_capture_choice import hand_margin, interrupt_call

from cageopt import load_problem, verify
from cageopt.capture import (
    MARGIN_TOLERANCE,
    CandidateCapture,
    ChosenBy,
    Prefer,
    ProvenCapture,
    choose,
)
from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.proofs import Verdict
from cageopt.proofs.result import Capture
from cageopt.proofs.threshold import OPENING_WIDTH, Bracket
from cageopt.synthesis import synthesize

SPHERE = Path(__file__).resolve().parents[1] / "problems" / "paper_sphere.toml"


@pytest.fixture(scope="module")
def sphere_result() -> Any:
    return synthesize(load_problem(SPHERE))


def test_the_paper_sphere_default_is_the_most_curled_cage(sphere_result) -> None:
    choice = sphere_result.capture_choice
    assert choice.prefer is Prefer.OPENING and choice.chosen_by is ChosenBy.OPENING
    margins = [hand_margin(c.theta) for c in choice.candidates]
    assert min(margins) >= (1.0 - MARGIN_TOLERANCE) * max(margins) - 1e-9
    chosen = choice.candidates[choice.chosen]
    assert chosen.theta[2] == max(c.theta[2] for c in choice.candidates)
    assert chosen.theta[2] == pytest.approx(0.93, abs=0.01)
    np.testing.assert_array_equal(sphere_result.theta, chosen.theta)
    assert sphere_result.margin == pytest.approx(hand_margin(chosen.theta), abs=1e-9)
    # The chosen cage's bracket is whole; every other cage is proven to escape
    # at a scale where the chosen one is proven caged (its bisection stops there).
    assert chosen.opening.lo < chosen.opening.hi <= chosen.opening.lo + OPENING_WIDTH + 1e-12
    for candidate in choice.candidates:
        if candidate is not chosen:
            assert candidate.opening.lo >= chosen.opening.hi
            assert candidate.opening.hi > chosen.opening.hi + OPENING_WIDTH


def test_the_brackets_ends_are_proofs(sphere_result) -> None:
    """``verify`` proves the chosen cage caged at its ``hi``·θ̄ and escaping at
    its ``lo``·θ̄; the least curled cage, at the chosen one's ``hi``, is not caged."""
    problem = load_problem(SPHERE)
    choice = sphere_result.capture_choice
    chosen = choice.candidates[choice.chosen]
    pose = chosen.object_pose
    assert verify(problem, chosen.opening.hi * chosen.theta, pose).verdict is Verdict.CAGED
    assert verify(problem, chosen.opening.lo * chosen.theta, pose).verdict is Verdict.ESCAPES
    loose = min(choice.candidates, key=lambda c: c.theta[2])
    assert loose.theta[2] < 0.4
    opened = verify(problem, chosen.opening.hi * loose.theta, loose.object_pose)
    assert opened.verdict is Verdict.ESCAPES


def test_the_default_cage_holds_in_mujoco_opened_to_085(sphere_result) -> None:
    pytest.importorskip("mujoco")
    from cageopt.sim.shake import ShakeSettings, shake

    chosen = sphere_result.capture_choice.candidates[sphere_result.capture_choice.chosen]
    opened = shake(load_problem(SPHERE), 0.85 * chosen.theta, chosen.object_pose,
                   ShakeSettings(seed=0))
    assert opened.verdict.value == "stayed"


def _cage(hi: float, translation: float) -> CandidateCapture:
    """A made-up compared cage: opening proven caged at ``hi``, escaping one
    width below, and a proven capture of ``translation`` [m]."""
    proven = ProvenCapture(Verdict.CAGED, Capture(translation, None, 0.0, 0.0), 0.0)
    opening = Bracket(hi - OPENING_WIDTH, hi, ((1.0, Verdict.CAGED),))
    return CandidateCapture(np.zeros(3), Pose(np.zeros(3)), 0.02, proven, opening)


@pytest.mark.parametrize(("his", "translations", "expected"), [
    ((0.9, 0.85, 0.95), (0.03, 0.01, 0.04), 1),  # the smallest threshold, whatever its capture
    ((0.86, 0.85, 0.95), (0.03, 0.01, 0.04), 0),  # a tie within the width: the larger capture
    ((0.85, 0.85), (0.02, 0.02), 0),  # a full tie: the best margin's (the first)
])
def test_the_smallest_threshold_wins_and_ties_go_to_the_capture(
        his: tuple[float, ...], translations: tuple[float, ...], expected: int) -> None:
    cages = [_cage(h, t) for h, t in zip(his, translations, strict=True)]
    found = choose(cages, 0.01, time.perf_counter())
    assert (found.chosen, found.chosen_by) == (expected, ChosenBy.OPENING)
    by_capture = choose(cages, 0.01, time.perf_counter(), prefer=Prefer.CAPTURE)
    assert by_capture.chosen == int(np.argmax(translations))
    assert by_capture.chosen_by is ChosenBy.CAPTURE


def test_capture_reproduces_the_capture_choice(capsys: Any) -> None:
    """``--prefer capture``: θ₃ = 0.416 rad, the largest capture (35.6 mm), no
    opening brackets run."""
    code, out, _ = main_output(capsys, "solve", str(SPHERE), "--json", "--prefer", "capture")
    assert code == 0
    choice = out["capture_choice"]
    assert choice["prefer"] == "capture" and choice["chosen_by"] == "capture"
    assert out["theta"][2] == pytest.approx(0.416, abs=1e-3)
    assert all(c["opening"] is None for c in choice["candidates"])


def test_a_bad_preference_is_refused(capsys: Any) -> None:
    from cageopt.cli import main

    with pytest.raises(ProblemError) as error:
        synthesize(load_problem(SPHERE), prefer="curl")
    assert error.value.field == "prefer"
    line = main_exit_2(capsys, main(["solve", str(SPHERE), "--prefer", "curl"]))
    assert "--prefer" in line


def test_ctrl_c_in_the_openings_keeps_the_cages_compared(monkeypatch: Any) -> None:
    interrupt_call(monkeypatch, "with_opening", 2)
    result = synthesize(load_problem(SPHERE))
    assert result.interrupted and result.caged
    choice = result.capture_choice
    assert choice.interrupted and len(choice.candidates) > 1
    assert choice.candidates[0].opening is not None and choice.candidates[1].opening is None
    np.testing.assert_array_equal(result.theta, choice.candidates[choice.chosen].theta)
