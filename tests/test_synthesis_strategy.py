"""The fast synthesis strategy: fewer solves, the same answer as every start.

Pinned by counts (the result's ``starts`` and ``polish`` records), never by
time; the reference margin is computed independently: every one of the 8
starts solved explicitly with the program, the best converged margin taken.
The early stop is the max-margin synthesis' (``margin_tolerance=None``): the
second objective solves every start (tests/test_capture_choice.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cageopt import certify, load_problem
from cageopt.errors import ProblemError
from cageopt.formulation import formulate
from cageopt.nlp import cage_program
from cageopt.nlp.outcome import SolveOutcome, SolverStatus
from cageopt.synthesis import Status, _settled_at, initial_guesses, synthesize

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def paper(shape: str):
    return load_problem(PROBLEMS / f"paper_{shape}.toml")


MAX_MARGIN = {"margin_tolerance": None}


def best_of_all_starts(problem, starts: int = 8) -> float:
    """The best converged margin over every start, each solved here with SQP [m]."""
    formulation = formulate(problem)
    program = cage_program(problem.object.shape, problem.hand.fingers, problem.hand.links)
    margins = []
    for _, theta0, place0 in initial_guesses(formulation, starts, 0, None):
        outcome = program.solve(formulation.parameters, theta0, place0,
                                formulation.theta_bounds, formulation.placement_bounds)
        if outcome.status.converged:
            margins.append(outcome.margin)
    return max(margins)


def solves(result) -> int:
    return len(result.starts) + (result.polish is not None)


@pytest.mark.parametrize("shape", ["sphere", "ring"])
def test_paper_problem_in_few_solves_with_the_margin_of_every_start(shape):
    problem = paper(shape)
    result = synthesize(problem, **MAX_MARGIN)
    assert result.status is Status.CAGED
    assert solves(result) <= 3  # 2 agreeing starts (ring: 1 at the bound) and the polish
    # The polish holds the margin within 1e-7 m of the optimum.
    assert abs(result.margin - best_of_all_starts(problem)) <= 1e-6
    assert certify(problem, result.theta, result.object_pose).caged


def test_paper_disk_in_three_solves():
    result = synthesize(paper("disk"), **MAX_MARGIN)
    assert result.status is Status.CAGED
    assert solves(result) <= 3
    assert abs(result.margin - best_of_all_starts(paper("disk"))) <= 1e-6


def test_fast_and_exhaustive_agree_on_the_paper_sphere():
    fast = synthesize(paper("sphere"), **MAX_MARGIN)
    exhaustive = synthesize(paper("sphere"), strategy="exhaustive", **MAX_MARGIN)
    assert len(exhaustive.starts) == 8 and len(fast.starts) < 8
    assert abs(fast.margin - exhaustive.margin) <= 1e-6
    assert fast.status is exhaustive.status


def test_ring_polish_needs_few_iterations():
    result = synthesize(paper("ring"), **MAX_MARGIN)
    assert result.polish is not None and result.polish.status.converged
    assert result.polish.iterations <= 30  # 53 with the margin solves' SQP
    exhaustive = synthesize(paper("ring"), strategy="exhaustive", **MAX_MARGIN)
    assert abs(result.clearance - exhaustive.clearance) <= 1e-6  # the same polished cage


def test_without_a_cage_every_start_runs():
    data = paper("sphere").to_dict()
    data["object"]["radius"] = 0.02  # far too small for this hand
    from cageopt import problem_from_dict

    result = synthesize(problem_from_dict(data, name="small"))
    assert result.status is Status.NO_CAGE
    assert len(result.starts) == 8  # no early stop without a positive margin


def _outcome(margin: float, converged: bool = True) -> SolveOutcome:
    status = SolverStatus.OPTIMAL if converged else SolverStatus.ERROR
    return SolveOutcome(status, "", "sqp", 1, 0.0, np.zeros(2), margin, np.zeros(1), np.zeros(3))


def test_settled_rule():
    settled = _settled_at(0.1, agree=True)
    assert not settled([(0, _outcome(0.02))])
    assert settled([(0, _outcome(0.02)), (1, _outcome(0.02 + 1e-9))])
    assert not settled([(0, _outcome(0.02)), (1, _outcome(0.019))])  # disagree
    assert not settled([(0, _outcome(-0.01)), (1, _outcome(-0.01))])  # no margin: no stop
    assert not settled([(0, _outcome(0.03, False)), (1, _outcome(0.03))])  # one converged
    assert not settled([(0, _outcome(0.03)), (1, _outcome(0.02)), (2, _outcome(0.02))])
    assert settled([(0, _outcome(0.1))])  # the upper bound
    assert not _settled_at(0.1, agree=False)([(0, _outcome(0.02)), (1, _outcome(0.02))])


def test_unknown_strategy_is_refused():
    with pytest.raises(ProblemError, match="strategy"):
        synthesize(paper("sphere"), strategy="greedy")


def test_warm_sweep_gives_the_statuses_and_margins_of_cold_calls():
    from cageopt import problem_from_dict
    from cageopt.sweep import sweep

    base = paper("sphere")
    grid = {"hand.palm_side": [0.10, 0.14], "object.radius": [0.06, 0.10]}
    frame = sweep(base, grid, executor="serial", progress=False)  # default budgets
    assert frame["warm"].sum() == 3  # every design but the first warm-started from a neighbour
    data = base.to_dict()
    for _, row in frame.iterrows():
        data["hand"].pop("palm_circumradius", None)
        data["hand"]["palm_side"] = float(row["hand.palm_side"])
        data["object"]["radius"] = float(row["object.radius"])
        cold = synthesize(problem_from_dict(data, name="cold"))
        assert row["status"] == cold.status.value
        if cold.caged:
            assert row["margin"] >= cold.margin - 1e-6


def test_sweep_passes_the_strategy_on():
    from cageopt.sweep import sweep

    grid = {"hand.palm_side": [0.14], "object.radius": [0.10]}
    fast = sweep(paper("sphere"), grid, executor="serial", progress=False)
    exhaustive = sweep(paper("sphere"), grid, executor="serial", progress=False,
                       strategy="exhaustive")
    assert fast["solves"].tolist() == [3] and exhaustive["solves"].tolist() == [9]
    assert abs(fast["margin"].iloc[0] - exhaustive["margin"].iloc[0]) <= 1e-6
    with pytest.raises(ProblemError, match="strategy"):
        sweep(paper("sphere"), grid, executor="serial", progress=False, strategy="greedy")
