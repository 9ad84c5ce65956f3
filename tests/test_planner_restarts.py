"""The disk's longer escape search (``cascade.PlannerProver`` with restarts):
the proof it returns counts every run, not only the last. The planner is
wrapped or replaced here, so each run's numbers are the test's own record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cageopt import Pose, load_problem
from cageopt.placement import place_object
from cageopt.proofs import cascade
from cageopt.proofs.result import Method, Proof, Reason, Verdict
from cageopt.proofs.se3_escape import PlannerDetails

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: The paper's disk cage [rad].
DISK_THETA = [0.991, 1.240, 1.276]
#: Iterations each wrapped run is cut to (a caged disk: each runs them all).
SHORT = 40


def longer_search() -> cascade.PlannerProver:
    return cascade.PlannerProver(search=cascade.DISK_PLANNER, restarts=cascade.DISK_RESTARTS)


def disk_task(collision: object = None) -> cascade.Task:
    from cageopt.verify import fcl_collision

    paper = load_problem(PROBLEMS / "paper_disk.toml")
    pose = place_object(paper, paper.hand.joint_positions(DISK_THETA))
    return cascade.Task(paper, np.asarray(DISK_THETA), pose, 0.002, seed=7,
                        collision=fcl_collision if collision is None else collision)


def test_the_runs_of_a_caged_disk_are_summed(monkeypatch) -> None:
    """The paper's disk cage: no run escapes, so all three run, with seeds 7, 8,
    9 and a third of the search's iterations each (cut here to 40). The proof
    is the last run's (its seed) with the iterations (3 × 40), tree nodes,
    collision checks, re-check evaluations and times of the three summed."""
    real = cascade.plan_escape
    calls: list[dict] = []
    seen: list[Proof] = []

    def shortened(*args, **kwargs):
        calls.append({"budget": kwargs["budget"], "seed": kwargs["seed"]})
        seen.append(real(*args, **{**kwargs, "budget": SHORT}))
        return seen[-1]

    monkeypatch.setattr(cascade, "plan_escape", shortened)
    proof = longer_search().decide(disk_task())
    third = cascade.DISK_PLANNER // cascade.DISK_RESTARTS
    assert calls == [{"budget": third, "seed": 7 + k} for k in range(3)]
    assert [p.reason for p in seen] == [Reason.NOT_FOUND] * 3
    details = proof.details
    assert isinstance(details, PlannerDetails)
    assert proof.verdict is Verdict.UNKNOWN and proof.reason is Reason.NOT_FOUND
    assert details.iterations == 3 * SHORT and details.runs == 3 and details.seed == 9
    each = [p.details for p in seen]
    assert details.nodes == (sum(d.nodes[0] for d in each), sum(d.nodes[1] for d in each))
    assert details.collision_checks == sum(d.collision_checks for d in each) > 0
    assert details.recheck_evaluations == sum(d.recheck_evaluations for d in each)
    assert proof.time_s == pytest.approx(sum(p.time_s for p in seen), rel=1e-12)
    assert proof.time_s > seen[-1].time_s
    assert proof.details_json()["iterations"] == 3 * SHORT
    assert proof.details_json()["runs"] == 3
    assert "120 iterations over 3 runs" in proof.summary


def planned(verdict: Verdict, reason: Reason | None, iterations: int, seed: int,
            refused: bool = False) -> Proof:
    """A run's proof as the planner gives it: ``iterations`` run, as many nodes
    in each tree, twice as many collision checks, 1 s."""
    path = (Pose(np.zeros(3)), Pose(np.ones(3))) if verdict is Verdict.ESCAPES else ()
    details = PlannerDetails(0.01, iterations, (iterations, iterations), 2 * iterations,
                             5, refused, seed)
    return Proof(verdict, Method.SE3_RRT_CONNECT, 0.002, details, path, 0.001 if path else None,
                 reason=reason, time_s=1.0)


@pytest.mark.parametrize(("ends", "runs"), [
    ([(Verdict.UNKNOWN, Reason.NOT_FOUND)] * 2 + [(Verdict.ESCAPES, None)], 3),
    ([(Verdict.UNKNOWN, Reason.NOT_FOUND), (Verdict.ESCAPES, None)], 2),
    ([(Verdict.UNKNOWN, Reason.NOT_FOUND), (Verdict.UNKNOWN, Reason.TIME)], 2),
    ([(Verdict.INTERRUPTED, None)], 1),
    ([(Verdict.UNKNOWN, Reason.START_COLLIDES)], 1)])
def test_the_runs_stop_at_the_first_that_did_not_run_through(monkeypatch, ends, runs) -> None:
    """Runs go on only after one that ran all its iterations and found nothing
    (the first run's path was refused by the re-check here, and is reported).
    The proof is the stopping run's verdict and path, with the counts of the
    runs made: run k ran 100 · (k + 1) iterations."""
    made: list[int] = []

    def fake(*args, **kwargs):
        k = len(made)
        made.append(kwargs["seed"])
        return planned(*ends[k], 100 * (k + 1), kwargs["seed"], refused=k == 0)

    monkeypatch.setattr(cascade, "plan_escape", fake)
    proof = longer_search().decide(disk_task(collision=lambda *_: None))
    assert made == [7 + k for k in range(runs)]
    iterations = sum(100 * (k + 1) for k in range(runs))
    details = proof.details
    assert isinstance(details, PlannerDetails)
    assert (proof.verdict, proof.reason) == ends[-1]
    assert details.iterations == iterations and details.nodes == (iterations, iterations)
    assert details.collision_checks == 2 * iterations
    assert details.recheck_evaluations == 5 * runs and details.recheck_failed
    assert details.runs == runs and details.seed == 6 + runs
    assert proof.time_s == pytest.approx(float(runs))
    assert len(proof.path) == (2 if proof.verdict is Verdict.ESCAPES else 0)
