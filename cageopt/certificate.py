"""Certificates: every requirement of a cage, re-checked from scratch.

A configuration is *caged* only when all of these hold (conventions.md):

1. the paper's sufficient conditions for the shape (residual ≥ 0 each);
2. eq. (7): the object's pose is collision-free, clearance > 0 (python-fcl);
3. enclosure: winding number ≠ 0 (sphere, disk), linking number ±1 (ring);
4. no self-collision of the hand (fingertip contact excepted);
5. θ̄ within the joint limits.

``certify`` trusts nothing an optimiser or planner says: it recomputes all of
it from the problem and θ̄.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import clearance as object_clearance
from cageopt.collision import hand_bodies, self_clearance
from cageopt.conditions import Profile, paper_conditions
from cageopt.errors import UnsupportedProblemError
from cageopt.objects import Pose
from cageopt.placement import encloses, enclosure_number, place_object
from cageopt.problem import Problem

#: Names of the requirements that are not one of the paper's inequalities.
ENCLOSURE, SELF_COLLISION, JOINT_LIMITS, COLLISION_FREE = (
    "enclosure", "self_collision", "joint_limits", "eq7")


@dataclass(frozen=True)
class Certificate:
    """The verdict on one configuration, with every number behind it.

    Attributes:
        caged: True only when every requirement holds.
        theta: (L,) the configuration [rad].
        object_pose: the object's pose checked.
        pose_chosen: True when the problem left the position free and
            ``certify`` placed the object (see :mod:`cageopt.placement`).
        margin: caging margin [m] (conventions.md): how much the object's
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
    """

    caged: bool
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

    def to_json(self) -> dict[str, Any]:
        """The JSON object of conventions.md (plus a few explanatory fields)."""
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
            "enclosure": self.enclosure if np.isfinite(self.enclosure) else None,
            "failures": list(self.failures),
            "time_s": self.time_s,
        }


def certify(problem: Problem, theta: Any, object_pose: Pose | None = None) -> Certificate:
    """Check every caging requirement at θ̄ (L,) [rad] and the object's pose.

    The pose is, in order: ``object_pose``; the problem's fixed pose; or, when
    the problem leaves the position free, the best enclosed pose on the palm
    axis (:func:`cageopt.placement.place_object`).
    """
    started = time.perf_counter()
    if problem.object.shape not in ("sphere", "disk", "ring"):
        raise UnsupportedProblemError(
            f"object.shape: certify checks spheres, disks and rings, not {problem.object.shape!r} "
            "(meshes: cageopt.composite.certify_composite)")
    hand = problem.hand
    theta = hand.check_theta(theta)
    joints = hand.joint_positions(theta)
    bodies = hand_bodies(hand, joints)  # built once: placement and both clearances
    pose = object_pose or problem.fixed_pose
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

    return Certificate(
        caged=not failures, theta=theta, object_pose=pose, pose_chosen=chosen,
        margin=margin, binding=binding, clearance=gap, clearance_body=body,
        self_clearance=selfc.distance, tip_contact=selfc.tip_contact,
        conditions=residuals, enclosure=round(enclosure, 6) + 0.0, failures=tuple(failures),
        time_s=time.perf_counter() - started,
    )
