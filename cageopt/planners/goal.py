"""The planners' goal test: the paper's sufficient condition *with* enclosure,
accepted only when :func:`cageopt.certify` agrees.

The paper stops its RRT when the new node satisfies the sufficient condition
for the shape (Sec. V, step 7). Those inequalities alone also hold where the
object escapes (docs/reference.md, "Enclosure"), so the test here is, in order of
cost: every condition's residual ≥ 0 (eqs. 11–18), then the winding or
linking number, then the certificate without its proof (clearance, the
self-collision of the hand, the joint limits, everything recomputed), and
only then the proof (a disk's centre flood).

**Which candidates are proven.** The first nodes that satisfy the conditions
are mostly loose cages, and a loose cage's proof is costly: on the paper's
disk most of them need more than 2 M cells, while the ones proven need
0.12–0.25 M. A proof is therefore given :data:`GOAL_PROOF_CELLS` and run only
for a candidate tighter than every candidate whose proof failed (a record),
tightness measured by the disk's slide room (:func:`slide_room`): how far it
can slide from its pose along the 26 grid directions before it surely
collides. The room tells the two kinds apart better than the margin (on the
paper's disk, 135–316 mm for the candidates proven within the budget,
172–529 mm for those whose proofs ran out), and it costs one batch of
cells of Δ = 0. The others are counted as skipped, and every
:data:`RETRY_EVERY`-th of them is proven anyway, so that a failed record
cannot stop the search. This only chooses which candidates are proven: a
cage is still accepted only with its proof.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.certificate import Certificate, CertificateStatus, certify
from cageopt.conditions import Profile, paper_conditions
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.objects import Pose
from cageopt.placement import encloses, enclosure_number
from cageopt.problem import Problem
from cageopt.proofs import Budget
from cageopt.proofs.centre_flood import default_cube
from cageopt.proofs.disk_depth import BLOCKED, DiskBodies, classify_cells

#: The disk proof's cell budget at a goal candidate (module docstring): with
#: 0.25 M cells every search of 20 seeds of the paper's disk ends caged, in a
#: mean time a quarter below that with 0.4 M (a failed proof costs the whole
#: budget, so the smaller budget pays for the extra proofs it causes).
GOAL_PROOF_CELLS = 250_000
#: Of the candidates skipped for their room, every this many is proven.
RETRY_EVERY = 8
#: The slide room's samples along each direction, and their spacing in
#: fifths of the centre flood's cube side (1 mm on the paper's disk).
ROOM_SAMPLES, ROOM_STEP = 80, 0.2


@dataclass
class GoalCounters:
    """How often the cheap test ran, how often it reached certify, how many
    proofs ran, how many candidates were skipped for their room, and the
    smallest slide room [m] of a candidate whose proof failed."""

    checks: int = 0
    certify_calls: int = 0
    proofs: int = 0
    skipped: int = 0
    failed_room: float = math.inf


def conditions_hold(problem: Problem, theta: FloatArray, min_margin: float = 0.0) -> bool:
    """Whether every sufficient condition of the paper holds at θ̄ (L,) [rad]
    (the size thresholds with ``min_margin`` [m] to spare)."""
    hand = problem.paper_hand("plan")
    conditions = paper_conditions(problem.object.shape, Profile.of(hand, theta), hand,
                                  problem.object.size)
    return all(c.residual() >= (min_margin if c.in_margin else 0.0) for c in conditions)


def slide_room(problem: Problem, theta: FloatArray, pose: Pose) -> float:
    """How far [m] the disk of ``problem`` can slide from ``pose`` keeping its
    axis, summed over the 26 grid directions (:func:`slide_distances`). Not a
    proof of anything: the goal test's measure of how loose a cage is."""
    return float(slide_distances(problem, theta, pose).sum())


def slide_distances(problem: Problem, theta: FloatArray, pose: Pose) -> FloatArray:
    """(26,) along each grid direction (:data:`~cageopt.geometry.grids.NEIGHBOURS`
    order), the distance [m] from ``pose`` to the first of :data:`ROOM_SAMPLES`
    samples, every :data:`ROOM_STEP` of the flood's cube, where the disk
    surely collides with the hand at θ̄ (L,) [rad] (its cell of Δ = 0
    blocked), or one step past the last sample."""
    hand, radius = problem.paper_hand("the goal's slide room"), problem.object.reach
    step = ROOM_STEP * default_cube(hand, radius)
    directions = NEIGHBOURS / np.linalg.norm(NEIGHBOURS, axis=1, keepdims=True)
    along = step * np.arange(1, ROOM_SAMPLES + 1)
    centres = (np.asarray(pose.position, dtype=float)
               + along[None, :, None] * directions[:, None, :]).reshape(-1, 3)
    axes = np.ascontiguousarray(np.broadcast_to(pose.rotation[:, 2], centres.shape))
    bodies = DiskBodies.of(hand, hand.joint_positions(theta))
    blocked = (classify_cells(bodies, centres, axes, radius, np.zeros(len(centres)))
               == BLOCKED).reshape(len(directions), ROOM_SAMPLES)
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1) + 1, ROOM_SAMPLES + 1)
    return step * first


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
        room = slide_room(problem, theta, pose)
        if room >= counters.failed_room:
            counters.skipped += 1
            if counters.skipped % RETRY_EVERY:
                return None
        counters.proofs += 1
        certificate = certify(problem, theta, pose, budget=Budget(cells=GOAL_PROOF_CELLS))
        if certificate.caged:
            return certificate
        counters.failed_room = min(counters.failed_room, room)
        return None

    return goal
