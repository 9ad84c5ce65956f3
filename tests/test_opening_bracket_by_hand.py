"""The opening bracket's tests worked by hand (cageopt.proofs.threshold.
opening_bracket): the cascade is replaced by a verdict that is a step in the
scale s (escapes below s = 0.3, caged above), the start's clearance by a
function of s, so every scale tried and every end of the bracket is known
from the bisection over [0, 1] done on paper."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cageopt import Pose, load_problem
from cageopt.geometry.tolerances import START_ACCURACY
from cageopt.proofs import Verdict, threshold
from cageopt.proofs.cascade import Task

THETA = np.array([1.0, 0.5, 0.25])  # θ̄ [rad]: s is read back as θ[0] / θ̄[0]
WIDTH = 1.0 / 64.0


def step(scale: float) -> Verdict:
    """Escapes below s = 0.3, caged from there on."""
    return Verdict.ESCAPES if scale < 0.3 else Verdict.CAGED


def stubbed(monkeypatch: pytest.MonkeyPatch, verdict: Callable[[float], Verdict] = step,
            clearance: Callable[[float], float] = lambda scale: 1.0
            ) -> tuple[Task, list[float], list[float]]:
    """The paper sphere's task with the cascade and the start clearance
    replaced; returns (task, scales decided, accuracies the clearance was asked)."""
    decided: list[float] = []
    accuracies: list[float] = []

    def decide(task: Task) -> SimpleNamespace:
        scale = float(task.theta[0] / THETA[0])
        decided.append(scale)
        return SimpleNamespace(verdict=verdict(scale))

    def clearance_bound(theta: np.ndarray, obj: object, pose: object, accuracy: float) -> float:
        accuracies.append(accuracy)
        return clearance(float(theta[0] / THETA[0]))

    monkeypatch.setattr(threshold, "decide", decide)
    monkeypatch.setattr(threshold, "clearance_bound", clearance_bound)
    monkeypatch.setattr(threshold, "HandShape", SimpleNamespace(of=lambda hand, theta: theta))
    problem = load_problem(Path(__file__).resolve().parent.parent / "problems"
                           / "paper_sphere.toml")
    task = Task(problem, THETA, Pose(np.array([0.0, 0.0, 0.45])), 0.005)
    return task, decided, accuracies


#: Bisection of [0, 1] against the step at 0.3, width 1/64: 0.5 caged, 0.25
#: escapes, 0.375, 0.3125 caged, 0.28125, 0.296875 escape; the gap
#: 0.3125 − 0.296875 = 1/64, exactly the width, ends it.
BISECTED = ((1.0, Verdict.CAGED), (0.5, Verdict.CAGED), (0.25, Verdict.ESCAPES),
            (0.375, Verdict.CAGED), (0.3125, Verdict.CAGED), (0.28125, Verdict.ESCAPES),
            (0.296875, Verdict.ESCAPES))


def test_a_first_cage_is_bisected_over_the_whole_unit_scale(
        monkeypatch: pytest.MonkeyPatch) -> None:
    task, decided, accuracies = stubbed(monkeypatch)
    found = threshold.opening_bracket(task, WIDTH)
    assert found.tests == BISECTED
    assert (found.lo, found.hi, found.interrupted) == (0.296875, 0.3125, False)
    assert decided == [s for s, _ in BISECTED[1:]]
    assert accuracies and all(a == START_ACCURACY for a in accuracies)


@pytest.mark.parametrize("least", [1.0, 1.0 - WIDTH])
def test_a_least_threshold_at_or_above_one_less_the_width_is_not_tried_first(
        monkeypatch: pytest.MonkeyPatch, least: float) -> None:
    """least + width ≥ 1 (1 − 1/64 + 1/64 = 1 exactly): the first test is the
    bisection's 0.5, not a scale at or above 1."""
    task, decided, _ = stubbed(monkeypatch)
    found = threshold.opening_bracket(task, WIDTH, least=least)
    assert found.tests == BISECTED
    assert decided[0] == 0.5


def test_a_start_touching_the_hand_is_unknown_without_a_proof(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Clearance exactly 0 at s ≤ 0.5: those scales are unknown and the
    cascade is never asked there, so no escape is proven (lo is None)."""
    task, decided, _ = stubbed(monkeypatch, clearance=lambda s: 0.0 if s <= 0.5 else 1.0)
    found = threshold.opening_bracket(task, WIDTH)
    assert all(s > 0.5 for s in decided)
    assert (0.5, Verdict.UNKNOWN) in found.tests
    assert found.lo is None


def test_a_cage_not_caged_at_the_least_plus_the_width_stops_there(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """least = 0.2: tested at 0.2 + 1/64, where the step escapes: lo is that
    scale, hi stays 1, nothing else is tried."""
    task, decided, _ = stubbed(monkeypatch)
    found = threshold.opening_bracket(task, WIDTH, least=0.2)
    top = 0.2 + WIDTH
    assert decided == [top]
    assert found.tests == ((1.0, Verdict.CAGED), (top, Verdict.ESCAPES))
    assert (found.lo, found.hi) == (top, 1.0)
    assert found.interrupted is False


@pytest.mark.parametrize("verdict", [Verdict.UNKNOWN, Verdict.INTERRUPTED])
def test_unknown_or_interrupted_at_the_least_plus_the_width_proves_no_escape(
        monkeypatch: pytest.MonkeyPatch, verdict: Verdict) -> None:
    task, _, _ = stubbed(monkeypatch, verdict=lambda s: verdict)
    found = threshold.opening_bracket(task, WIDTH, least=0.5)
    top = 0.5 + WIDTH
    assert found.tests == ((1.0, Verdict.CAGED), (top, verdict))
    assert (found.lo, found.hi) == (None, 1.0)
    assert found.interrupted is (verdict is Verdict.INTERRUPTED)


def test_a_cage_caged_at_the_least_plus_the_width_is_bisected_below_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """least = 0.5: caged at 0.5 + 1/64 = 0.515625, then
    [0, 0.515625] is bisected: 0.2578125 escapes, 0.38671875 caged,
    0.322265625 caged, 0.2900390625 escapes, 0.30615234375 caged: gap
    0.30615234375 − 0.2900390625 = 0.01611328125 > 1/64, so 0.298095703125
    escapes, and 0.30615234375 − 0.298095703125 ≈ 0.00806 ends it."""
    task, decided, _ = stubbed(monkeypatch)
    found = threshold.opening_bracket(task, WIDTH, least=0.5)
    top = 0.515625
    expected = (0.2578125, 0.38671875, 0.322265625, 0.2900390625, 0.30615234375,
                0.298095703125)
    assert decided == [top, *expected]
    assert found.tests[0] == (top, Verdict.CAGED)
    assert [s for s, _ in found.tests[1:]] == list(expected)
    assert (found.lo, found.hi) == (0.298095703125, 0.30615234375)
