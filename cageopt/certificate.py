"""Certificates: every requirement of a cage, re-checked from scratch.

A configuration is *caged* only when all of these hold (docs/reference.md):

1. the paper's sufficient conditions for the shape (residual ≥ 0 each);
2. eq. (7): the object's pose is collision-free, clearance > 0 (python-fcl);
3. enclosure: winding number ≠ 0 (sphere, disk), linking number ±1 (ring);
4. no self-collision of the hand (fingertip contact excepted);
5. θ̄ within the joint limits;
6. disks only: the centre-flood proof of :mod:`cageopt.proofs.centre_flood` — the
   paper's (15)–(17) with the centre's winding number are not sufficient for a
   disk (docs/reference.md), so a disk is caged only when that proof holds.

When the centre flood ends undecided (its cells ran out, or it reached the
outside of the hand's reach), the disk proof escalates to the last cells of
``verify``'s disk cascade (:data:`cageopt.proofs.cascade.LAST_DISK_CELLS`,
the cell decomposition of :mod:`cageopt.proofs.cells` in position ×
orientation, at its default resolution) within the same deadline and cells
(default :data:`cageopt.proofs.cascade.DISK_CELLS`; with no deadline given,
:data:`cageopt.proofs.budget.PROOF_SECONDS` from their start, since an
undecided disk's cells run minutes): a cage they prove is
caged (``proof`` "cells"); an escape they prove (a chain of cells, its path
re-checked) is a proof that the disk is not caged (``disk_cells``, with its
path); else the proof stays undecided. A proven cage never reaches them, so
its cost is the flood's alone.

Which argument makes the verdict a proof is named in ``proof``: "conditions"
(sphere: the paper's (11), (12), (14) and the winding number), "linking"
(ring: linking number ±1, the tip gap (18) and collision-freeness; see
docs/ring-certificate.md) or "centre_flood" (disk; "cells" when the cells
after the flood decided it; docs/disk-certificate.md).

``certify(..., prove=False)`` is the fast path for sweeps: it skips the disk
proof, and a disk for which everything else holds is then UNPROVEN, never
CAGED. ``certify`` trusts nothing an optimiser or planner says: it recomputes
all of it from the problem and θ̄.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from cageopt import progress
from cageopt._validate import FloatArray, boolean, instance, integer
from cageopt.collision import clearance as object_clearance
from cageopt.collision import hand_bodies, self_clearance
from cageopt.conditions import Profile, paper_conditions
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.hints import unit_hints
from cageopt.objects import Pose, as_pose
from cageopt.placement import encloses, enclosure_number, place_object
from cageopt.problem import Problem
from cageopt.proofs import Budget, Proof, Reason, Verdict, centre_flood
from cageopt.proofs.budget import PROOF_SECONDS
from cageopt.proofs.cascade import LAST_DISK_CELLS, Task
from cageopt.proofs.cells import default_resolution

#: Names of the requirements that are not one of the paper's inequalities.
ENCLOSURE, SELF_COLLISION, JOINT_LIMITS, COLLISION_FREE, DISK_PROOF = (
    "enclosure", "self_collision", "joint_limits", "eq7", "disk_proof")

#: The argument that makes a CAGED verdict a proof, by shape.
PROOFS = {"sphere": "conditions", "ring": "linking", "disk": "centre_flood"}
#: A disk's argument when the cells after an undecided flood decided it.
CELLS = "cells"


class CertificateStatus(StrEnum):
    """A certificate's verdict (equal to its value:
    ``CertificateStatus.CAGED == "caged"``)."""

    CAGED = "caged"  #: every requirement holds, the shape's proof included
    NOT_CAGED = "not_caged"  #: some requirement fails (see ``failures``)
    #: every requirement checked holds, but the disk proof was skipped (prove=False)
    UNPROVEN = "unproven"


@dataclass(frozen=True)
class Certificate:
    """The verdict on one configuration, with every number behind it.

    Attributes:
        theta: (L,) the configuration [rad].
        object_pose: the object's pose checked.
        pose_chosen: True when the problem left the position free and
            ``certify`` placed the object (see :mod:`cageopt.placement`).
        margin: caging margin [m] (docs/reference.md): how much the object's
            defining size could shrink with the conditions still holding.
        binding: the condition that sets the margin.
        clearance: smallest object–hand distance [m] (> 0: collision-free).
        clearance_body: the hand body at that distance.
        self_clearance: smallest distance between hand bodies that must not
            touch [m].
        tip_contact: whether fingertips of different fingers touch.
        conditions: residual of every condition by name [m] (≥ 0: holds),
            including ``eq7`` (= clearance).
        enclosure: winding number (sphere, disk) or linking number (ring).
        failures: the requirements that fail, by name (empty when caged).
        time_s: wall time of the certification [s].
        status: the verdict; :attr:`caged` is True when it is CAGED.
        proof: the argument behind a CAGED verdict (:data:`PROOFS`).
        disk_proof: disks: the centre-flood proof (its details:
            :class:`~cageopt.proofs.centre_flood.FloodDetails`; None when skipped,
            when another requirement failed first, or for other shapes).
        disk_cells: disks: the cells' proof after an undecided centre flood
            (module docstring; its details:
            :class:`~cageopt.proofs.cells.CellDetails`, its path when it
            escapes); None when the flood decided, ran out of time or did not run.
        hints: sentences on what looks like a slip of units behind a failure
            (:mod:`cageopt.hints`; empty when caged).
    """

    theta: FloatArray
    object_pose: Pose
    pose_chosen: bool
    margin: float
    binding: str
    clearance: float
    clearance_body: str
    self_clearance: float
    tip_contact: bool
    conditions: dict[str, float]
    enclosure: float
    failures: tuple[str, ...]
    time_s: float
    status: CertificateStatus
    proof: str = "conditions"
    disk_proof: Proof | None = None
    hints: tuple[str, ...] = ()
    disk_cells: Proof | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.status, CertificateStatus):
            raise TypeError(f"status must be a CertificateStatus, got {self.status!r}")
        names = {*PROOFS.values(), CELLS}
        if self.proof not in names:
            raise ValueError(f"proof must be one of {sorted(names)}, got {self.proof!r}")

    @property
    def caged(self) -> bool:
        """True only when every requirement holds (the shape's proof included)."""
        return self.status is CertificateStatus.CAGED

    @property
    def disk_verdict(self) -> Verdict | None:
        """Disks: what the disk proof established — caged (by the flood or the
        cells), escapes (the flood's straight slide or the cells' path, both
        re-checked), unknown or interrupted; None when no disk proof ran."""
        if self.disk_cells is not None and self.disk_cells.verdict.decided:
            return self.disk_cells.verdict
        return None if self.disk_proof is None else self.disk_proof.verdict

    @property
    def disk_ran_out(self) -> bool:
        """Disks: the flood or the cells after it ran out of cells or time, and
        neither a cage nor an escape is proven."""
        ran_out = any(p is not None and p.ran_out for p in (self.disk_proof, self.disk_cells))
        return ran_out and self.disk_verdict is Verdict.UNKNOWN

    def to_json(self) -> dict[str, Any]:
        """The JSON object of docs/reference.md (plus a few explanatory fields)."""
        return {
            "caged": self.caged,
            "theta": [float(v) for v in self.theta],
            "margin": self.margin,
            "binding": self.binding,
            "clearance": self.clearance,
            "clearance_body": self.clearance_body,
            "self_clearance": self.self_clearance,
            "tip_contact": self.tip_contact,
            "object_pose": self.object_pose.to_json(),
            "pose_chosen": self.pose_chosen,
            "conditions": dict(self.conditions),
            "enclosure": integral(self.enclosure),
            "failures": list(self.failures),
            "status": self.status.value,
            "proof": self.proof,
            "disk_proof": None if self.disk_proof is None else self.disk_proof.details_json(),
            "disk_cells": None if self.disk_cells is None else _cells_json(self.disk_cells),
            "time_s": self.time_s,
            "hints": list(self.hints),
        }


def _cells_json(cells: Proof) -> dict[str, Any]:
    """The cells' proof as JSON: its verdict, why undecided, its numbers, the
    resolution [m] and the escape path (poses, empty unless it escapes)."""
    return {"verdict": cells.verdict.value,
            "reason": None if cells.reason is None else cells.reason.value,
            "summary": cells.summary, **cells.details_json(), "resolution": cells.resolution,
            "time_s": cells.time_s, "path": [pose.to_json() for pose in cells.path]}


def integral(value: float) -> int | float | None:
    """``value`` for JSON: an int when it is a whole number (a winding or
    linking number), None when it is not finite."""
    if not np.isfinite(value):
        return None
    return int(value) if float(value).is_integer() else float(value)


def certify(problem: Problem, theta: Any, object_pose: Pose | None = None, *,
            prove: bool = True, budget: Budget | int | None = None,
            time_limit: float | None = None, escalate: bool = True) -> Certificate:
    """Check every caging requirement at θ̄ (L,) [rad] and the object's pose.

    The pose is, in order: ``object_pose``; the problem's fixed pose; or, when
    the problem leaves the position free, the best enclosed pose on the palm
    axis (:func:`cageopt.placement.place_object`).

    Args:
        object_pose: a :class:`~cageopt.objects.Pose` or a ``(position,
            quaternion)`` pair, or None.
        prove: disks: run the centre-flood proof (when every other requirement
            holds). False skips it (the sweep's fast path): the verdict is then
            UNPROVEN at best, never CAGED.
        budget: the disk proof's cells (a :class:`~cageopt.proofs.Budget`, or an
            integer; default :data:`cageopt.proofs.centre_flood.DEFAULT_CELLS`);
            running out fails the proof. A Budget's ``cells`` bound the cells
            after an undecided flood too (default
            :data:`cageopt.proofs.cascade.DISK_CELLS`), its ``deadline`` both.
        time_limit: [s] the disk proof's deadline from now (the earlier of it
            and the budget's): a proof still running then ends undecided
            (``out_of_time``), never caged. None: the budget's deadline alone,
            and for the cells after an undecided flood at most
            :data:`cageopt.proofs.budget.PROOF_SECONDS`.
        escalate: disks: after an undecided flood, run the cells (module
            docstring); False leaves the proof undecided at once.
    """
    started = time.perf_counter()
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if problem.object.shape not in ("sphere", "disk", "ring"):
        raise UnsupportedProblemError(
            f"object.shape: this certificate checks spheres, disks and rings, not "
            f"{problem.object.shape!r} (cageopt.certify takes every shape)")
    prove, budget = boolean("prove", prove), _budget(budget, time_limit)
    escalate = boolean("escalate", escalate)
    hand = problem.paper_hand("certify (the paper's conditions)")
    theta = hand.check_theta(theta)
    joints = hand.joint_positions(theta)
    bodies = hand_bodies(hand, joints)  # built once: placement and both clearances
    pose = as_pose(object_pose) or problem.fixed_pose
    chosen = pose is None
    if pose is None:
        pose = place_object(problem, joints, bodies)

    conditions = paper_conditions(
        problem.object.shape, Profile.of(hand, theta), hand, problem.object.size
    )
    residuals = {c.name: c.residual() for c in conditions}
    margin, binding = min((residuals[c.name], c.name) for c in conditions if c.in_margin)

    gap, body = object_clearance(hand, joints, problem.object, pose, bodies)
    residuals[COLLISION_FREE] = gap
    enclosure = enclosure_number(problem, joints, pose)
    selfc = self_clearance(hand, joints, bodies)

    failures = [name for name, value in residuals.items() if name != COLLISION_FREE and value < 0]
    if gap <= 0.0:
        failures.append(COLLISION_FREE)
    if not encloses(problem, enclosure):
        failures.append(ENCLOSURE)
    if selfc.distance <= 0.0:
        failures.append(SELF_COLLISION)
    if not hand.within_limits(theta):
        failures.append(JOINT_LIMITS)
    status = CertificateStatus.NOT_CAGED if failures else CertificateStatus.CAGED
    proof = cells = None
    if problem.object.shape == "disk" and not failures:
        status, proof = _disk_verdict(problem, theta, pose, prove, budget)
        cells = _cells_after(problem, theta, pose, proof, budget) if escalate else None
        if cells is not None and cells.proven:
            status = CertificateStatus.CAGED
        if status is CertificateStatus.NOT_CAGED:
            failures.append(DISK_PROOF)

    return Certificate(
        theta=theta, object_pose=pose, pose_chosen=chosen,
        margin=margin, binding=binding, clearance=gap, clearance_body=body,
        self_clearance=selfc.distance, tip_contact=selfc.tip_contact,
        conditions=residuals, enclosure=round(enclosure, 6) + 0.0, failures=tuple(failures),
        time_s=time.perf_counter() - started,
        status=status, disk_proof=proof,
        proof=CELLS if cells is not None and cells.verdict.decided
        else PROOFS[problem.object.shape],
        hints=unit_hints(problem, theta, pose) if failures else (), disk_cells=cells,
    )


def _budget(budget: Budget | int | None, time_limit: float | None) -> Budget:
    """The disk proof's budget: a Budget, an integer number of cells, or None
    (every default), with the deadline ``time_limit`` [s] from now."""
    if budget is None or isinstance(budget, Budget):
        return (budget or Budget()).within(time_limit)
    if isinstance(budget, bool) or not isinstance(budget, int):
        raise ProblemError("budget", f"expected a Budget or a number of cells, got {budget!r}")
    return Budget(cells=integer("budget", budget, minimum=1)).within(time_limit)


def _disk_verdict(problem: Problem, theta: FloatArray, pose: Pose, prove: bool,
                  budget: Budget | None) -> tuple[CertificateStatus, Proof | None]:
    """The disk proof's verdict (every other requirement holds already)."""
    if not prove:
        return CertificateStatus.UNPROVEN, None
    with progress.step("disk proof"):
        proof = centre_flood.prove_disk_cage(problem, theta, pose, budget=budget)
    if proof.interrupted:  # Ctrl-C: no certificate either way
        raise KeyboardInterrupt
    return (CertificateStatus.CAGED if proof.proven else CertificateStatus.NOT_CAGED), proof


def _cells_after(problem: Problem, theta: FloatArray, pose: Pose, flood: Proof | None,
                 budget: Budget) -> Proof | None:
    """The cells' proof after an undecided centre flood (module docstring),
    within ``budget``; None when the flood decided, did not run, or ran out of
    time (the cells would stop before their first one)."""
    if flood is None or flood.verdict is not Verdict.UNKNOWN or flood.reason is Reason.TIME:
        return None
    if budget.deadline is None:  # unbounded, the cells of an undecided disk take minutes
        budget = budget.within(PROOF_SECONDS)
    with progress.step("disk cells"):
        cells = LAST_DISK_CELLS.decide(Task(problem, theta, pose, default_resolution(problem),
                                            budget))
    if cells.interrupted:  # Ctrl-C: no certificate either way
        raise KeyboardInterrupt
    return cells
