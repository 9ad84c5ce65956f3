"""What the escape-size bracket is asked (cageopt.proofs.threshold.
escape_size_bracket): from the object's own size and verdict, up to the
largest size whose start is still free (the tests' own clearance of the
paper's sphere), and for a torus below its core radius. The bisection itself
is replaced by a recorder here (tests/test_threshold_bracket.py tests it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from own_geometry import OwnHand

from cageopt import Pose, Problem, load_problem
from cageopt.geometry.tolerances import RELATIVE, START_ACCURACY
from cageopt.proofs import Verdict, threshold
from cageopt.proofs.cascade import Task


def paper_problem(name: str) -> Problem:
    return load_problem(Path(__file__).resolve().parent.parent / "problems" / f"paper_{name}.toml")


def asked(monkeypatch: pytest.MonkeyPatch, task: Task, verdict: Verdict
          ) -> tuple[float, Verdict, float]:
    """The (size, verdict, top) the bracket is asked for ``task``."""
    seen: list[tuple[float, Verdict, float]] = []

    def record(test, size, given, top, **options):  # type: ignore[no-untyped-def]
        seen.append((size, given, top))
        return None

    monkeypatch.setattr(threshold, "bracket", record)
    threshold.escape_size_bracket(task, verdict)
    (found,) = seen
    return found


def test_the_bracket_starts_from_the_own_verdict_and_ends_at_the_largest_free_size(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The paper's sphere 0.2 m above its hand (the tests' own clearance of its
    centre, less its radius, is the start's clearance): the bracket is asked
    from the sphere's radius and its verdict up to radius + that clearance,
    within the start bound's accuracy."""
    problem = paper_problem("sphere")
    theta, pose = np.array([1.063, 0.994, 0.402]), Pose(np.array([0.0, 0.0, 0.45]))
    hand = problem.hand
    own = OwnHand(hand.fingers, hand.palm_radius, list(hand.link_lengths), hand.finger_radius,
                  list(theta))
    radius = problem.object.size
    clear = float(own.sphere_clearance(pose.position[None], radius)[0])
    assert 0.0 < clear < 1.0
    size, given, top = asked(monkeypatch, Task(problem, theta, pose, 0.005), Verdict.ESCAPES)
    assert size == radius and given is Verdict.ESCAPES
    assert radius + clear - START_ACCURACY - 1e-12 <= top <= radius + clear + 1e-12


def test_a_torus_far_from_the_hand_is_bracketed_below_its_core(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The paper's ring 1 m above its hand: its start clearance exceeds its core
    radius R, and the bracket's top is R (1 − RELATIVE)."""
    problem = paper_problem("ring")
    theta = np.array([1.2533237814256855, 0.6349440413218076, 1.253325631246345])
    task = Task(problem, theta, Pose(np.array([0.0, 0.0, 1.0])), 0.005)
    _, given, top = asked(monkeypatch, task, Verdict.CAGED)
    assert given is Verdict.CAGED
    assert top == problem.object.core_radius * (1.0 - RELATIVE)
