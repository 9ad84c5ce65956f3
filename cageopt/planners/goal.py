"""The planners' goal test: the paper's sufficient condition *with* enclosure,
accepted only when :func:`cageopt.certify` agrees.

The paper stops its RRT when the new node satisfies the sufficient condition
for the shape (Sec. V, step 7). Those inequalities alone also hold where the
object escapes (docs/reference.md, "Enclosure"), so the test here is, in order of
cost: every condition's residual ≥ 0 (eqs. 11–18), then the winding or
linking number, then the certificate without its proof (clearance, the
self-collision of the hand, the joint limits, everything recomputed), and
only then the proof (a disk's centre flood, without the cells that
``certify`` runs after an undecided one).

**Which candidates are proven.** The first nodes that satisfy the conditions
are mostly loose cages, and a loose cage's proof is costly: on the paper's
disk most of them need more than 2 M cells, while the ones proven need
0.1–0.3 M (most of them under 0.25 M), and those have the larger margins.
A proof is therefore given :data:`GOAL_PROOF_CELLS` and run
only for a candidate whose margin exceeds that of every candidate whose
proof failed (a record); the others are counted as skipped, and every
:data:`RETRY_EVERY`-th of them is proven anyway, so that a failed record
cannot stop the search. Without a margin floor the first candidate is not
proven at all: its margin is the first record (:data:`UNPROVEN_FIRST`), and
it counts as the first skipped one. The first candidate may be the search's
start (then the search goes on past it), and a mesh's disk primitive follows
the same rule, measured on the paper's disk alone. The
first node where the conditions hold lies where they only just hold, the
loosest cage the search meets: on the paper's disk, 6 of the first candidates
of 20 seeds have a proof within the budget, against 81 of the 140 candidates
after them, which follow every 2–3 ms of the search. With a margin floor the
candidates are rare, and each is proven: on the paper's disk with 80 % of the
optimiser's margin, skipping the first left 2 and 7 of 10 seeds without a cage
in 20,000 iterations (two runs). This only chooses which candidates are proven: a cage is
still accepted only with its proof.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from cageopt._validate import FloatArray
from cageopt.certificate import Certificate, CertificateStatus, certify
from cageopt.conditions import Profile, paper_conditions
from cageopt.objects import Pose
from cageopt.placement import encloses, enclosure_number
from cageopt.problem import Problem
from cageopt.proofs import Budget

#: The disk proof's cell budget at a goal candidate (module docstring): with
#: 0.25 M cells every search of 20 seeds of the paper's disk ends caged, in a
#: mean time a quarter below that with 0.4 M (a failed proof costs the whole
#: budget, so the smaller budget pays for the extra proofs it causes).
GOAL_PROOF_CELLS = 250_000
#: Of the candidates skipped for their margin, every this many is proven.
RETRY_EVERY = 8
#: The candidates taken as failed records without a proof when the goal has no
#: margin floor (module docstring):
#: on the paper's disk the search's median falls from 0.24 to 0.14 s over seeds
#: 0–19 and from 0.31 to 0.22 s over seeds 20–39 (20/20 caged each).
UNPROVEN_FIRST = 1


@dataclass
class GoalCounters:
    """How often the cheap test ran, how often it reached certify, how many
    candidates passed it (needing a proof), how many proofs ran, how many
    candidates were skipped for their margin (or for being first), and the
    largest margin [m] of a candidate whose proof failed or was not run."""

    checks: int = 0
    certify_calls: int = 0
    candidates: int = 0
    proofs: int = 0
    skipped: int = 0
    failed_margin: float = -math.inf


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
        unproven = certify(problem, theta, pose, prove=False)
        if unproven.caged:  # no proof needed (a sphere or a ring)
            return unproven if unproven.margin >= min_margin else None
        if unproven.status is not CertificateStatus.UNPROVEN or unproven.margin < min_margin:
            return None
        counters.candidates += 1
        if min_margin <= 0.0 and counters.candidates <= UNPROVEN_FIRST:
            counters.skipped += 1
            counters.failed_margin = max(counters.failed_margin, unproven.margin)
            return None
        if unproven.margin <= counters.failed_margin:
            counters.skipped += 1
            if counters.skipped % RETRY_EVERY:
                return None
        counters.proofs += 1
        # The flood alone (no cells after an undecided flood): the search goes on to
        # candidates of larger margin, which the flood proves within the budget;
        # on the paper's disk, seeds 0–4, the cells decided none of the failed
        # proofs and doubled the search's time.
        certificate = certify(problem, theta, pose, budget=Budget(cells=GOAL_PROOF_CELLS),
                              escalate=False)
        if certificate.caged:
            return certificate
        counters.failed_margin = max(counters.failed_margin, unproven.margin)
        return None

    return goal
