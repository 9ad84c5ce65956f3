"""Budgets by time: a deadline in ``Budget``, ``verify --time-limit``, and
proofs that say which budget ran out (cells or time) and how far they got."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output
from internals import disk_flood

from cageopt import load_problem
from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.proofs import Budget, Reason, Verdict
from cageopt.proofs.budget import clock
from cageopt.verify import verify

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
DISK = str(PROBLEMS / "paper_disk.toml")
PAPER_DISK_THETA = [0.991, 1.240, 1.276]


def lid_box() -> tuple[Hand, list[float]]:
    """The eight-post box under a lid of tests/test_flood_fast.py (a jammed disk)."""
    hand = Hand(8, np.array([0.05, 0.1]), 0.1, 0.03, np.array([[0.0, math.pi]] * 2))
    return hand, [0.5 * math.pi, 0.5 * math.pi]


def test_a_budget_within_seconds_has_a_deadline_that_passes() -> None:
    before = clock()
    budget = Budget(cells=10).within(0.05)
    assert budget.cells == 10
    assert budget.deadline is not None and before + 0.05 <= budget.deadline
    assert not budget.expired()
    time.sleep(0.06)
    assert budget.expired()
    # A second, later limit keeps the earlier deadline.
    assert budget.within(100.0).deadline == budget.deadline
    assert Budget().within(None) == Budget()


@pytest.mark.parametrize("seconds", [0, -1.0, math.nan, "3", True])
def test_a_time_limit_that_is_not_a_positive_number_is_refused(seconds: object) -> None:
    with pytest.raises(ProblemError, match="time_limit"):
        Budget().within(seconds)  # type: ignore[arg-type]


def test_a_deadline_that_is_not_a_number_is_refused() -> None:
    with pytest.raises(ProblemError, match=r"budget\.deadline"):
        Budget(deadline="soon")  # type: ignore[arg-type]


def test_the_centre_flood_past_its_deadline_says_time_not_cells() -> None:
    hand, theta = lid_box()
    proof = disk_flood(hand, theta, 0.062, np.array([0.0, 0.0, 0.01]), np.array([0, 0, 1.0]),
                       deadline=clock() - 1.0)
    assert proof.verdict is Verdict.UNKNOWN
    assert proof.reason is Reason.TIME
    assert proof.ran_out
    assert proof.details.status(proof) == "out_of_time"
    assert "deadline" in proof.details.summary(proof)
    # With time to spare the same flood proves the cage (the deadline decided above).
    caged = disk_flood(hand, theta, 0.062, np.array([0.0, 0.0, 0.01]), np.array([0, 0, 1.0]),
                       deadline=clock() + 600.0)
    assert caged.verdict is Verdict.CAGED


def test_verify_past_its_time_limit_is_unknown_by_time_with_its_levels() -> None:
    problem = load_problem(DISK)
    report = verify(problem, PAPER_DISK_THETA, time_limit=1e-3)
    assert report.verdict is Verdict.UNKNOWN
    proof = report.outcome.proof
    assert proof is not None and proof.reason is Reason.TIME
    payload = report.to_json()
    assert payload["cells"]["reason"] == "time"
    assert payload["stats"]["reason"] == "time"
    assert isinstance(payload["stats"]["levels"], list)  # how far it got, level by level


def test_verify_time_limit_on_the_command_line(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = main_output(capsys, "verify", DISK, "--theta", "0.991,1.240,1.276",
                                   "--time-limit", "0.001", "--json")
    assert code == 1
    assert isinstance(payload, dict)
    assert payload["verdict"] == "unknown"
    assert payload["cells"]["reason"] == "time"


@pytest.mark.parametrize("value", ["0", "-2", "soon"])
def test_a_bad_time_limit_is_one_line_exit_2(capsys: pytest.CaptureFixture[str],
                                             value: str) -> None:
    code = main(["verify", DISK, "--theta", "0.991,1.240,1.276", "--time-limit", value])
    assert "--time-limit" in main_exit_2(capsys, code)
