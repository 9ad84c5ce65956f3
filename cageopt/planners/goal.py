"""The planners' goal test: the paper's sufficient condition *with* enclosure,
accepted only when :func:`cageopt.certify` agrees.

The paper stops its RRT when the new node satisfies the sufficient condition
for the shape (Sec. V, step 7). Those inequalities alone also hold where the
object escapes (docs/reference.md, "Enclosure"), so the test here is, in order of
cost: every condition's residual ≥ 0 (eqs. 11–18), then the winding or
linking number, then the full certificate (which adds clearance, the
self-collision of the hand and the joint limits, and recomputes everything).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from cageopt._validate import FloatArray
from cageopt.certificate import Certificate, certify
from cageopt.conditions import Profile, paper_conditions
from cageopt.objects import Pose
from cageopt.placement import encloses, enclosure_number
from cageopt.problem import Problem
from cageopt.proofs import Budget

#: The disk proof's cell budget at a goal candidate: the first candidates are
#: loose cages, costly to prove; a refused one lets the search go on to tighter ones
#: (the paper-geometry RRT's first proven goal, seed 2, needs 61,449 cells).
GOAL_PROOF_CELLS = 100_000


@dataclass
class GoalCounters:
    """How often the cheap test ran and how often it reached certify."""

    checks: int = 0
    certify_calls: int = 0


def conditions_hold(problem: Problem, theta: FloatArray, min_margin: float = 0.0) -> bool:
    """Whether every sufficient condition of the paper holds at θ̄ (L,) [rad]
    (the size thresholds with ``min_margin`` [m] to spare)."""
    hand = problem.paper_hand("plan")
    conditions = paper_conditions(problem.object.shape, Profile.of(hand, theta), hand,
                                  problem.object.size)
    return all(c.residual() >= (min_margin if c.in_margin else 0.0) for c in conditions)


def caging_goal(problem: Problem, pose: Pose, counters: GoalCounters | None = None,
                min_margin: float = 0.0) -> Callable[[FloatArray], Certificate | None]:
    """A goal test for the object at ``pose``: θ̄ ↦ its certificate when it is
    a cage (of margin ≥ ``min_margin`` [m]), else None."""
    counters = counters if counters is not None else GoalCounters()

    def goal(theta: FloatArray) -> Certificate | None:
        counters.checks += 1
        if not conditions_hold(problem, theta, min_margin):
            return None
        joints = problem.hand.joint_positions(theta)
        if not encloses(problem, enclosure_number(problem, joints, pose)):
            return None
        counters.certify_calls += 1
        certificate = certify(problem, theta, pose, budget=Budget(cells=GOAL_PROOF_CELLS))
        return certificate if certificate.caged and certificate.margin >= min_margin else None

    return goal
