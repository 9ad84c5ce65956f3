"""``plan`` of a mesh object: the planners' model of a mesh
(:class:`MeshPlanning`, a :class:`cageopt.planners.model.PlanningModel`).

* **State validity.** The hand against the mesh solid at its fixed pose, with
  the exact mesh distances of :class:`cageopt.collision.MeshClearance` (fcl's
  BVH of the mesh's triangles against the hand's link segments and palm, a
  sound lower bound on the true distance): :class:`cageopt.collision.
  MeshHandCollider`. The RRT's edge checks inflate the fingers by half their
  resolution, and every edge of a returned path is proven free by the motion
  bound (:mod:`cageopt.planners.motion`) with that same clearance.
* **The goal.** The optimiser proposes, the prover certifies: a configuration
  is the plan's goal when the composite certificate holds
  (:func:`cageopt.mesh.composite.certify_composite`: the contained primitive
  caged, containment, the whole mesh free) *and* the mesh's verify cascade
  (:mod:`cageopt.mesh.verification`) proves it caged. The RRT tests the
  primitive's own conditions and enclosure first
  (:func:`cageopt.planners.goal.caging_goal` on the primitive at the pose the
  mesh puts it in), the certificate and the cascade only after.
* **The optimiser.** :func:`cageopt.mesh.composite.synthesize_composite`.
* **The pose.** The problem's fixed pose, else the primitive's default pose
  (:func:`cageopt.planners.motion.default_pose`) carried to the mesh, raised
  when the mesh reaches lower until its lowest point is a finger's diameter
  above the palm (clear of fingers lying flat on it).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import MeshHandCollider
from cageopt.mesh.design import MeshGoal, optimise_cage, prove_cage
from cageopt.mesh.fitting import (
    fit_primitive,
    mesh_object_of,
    mesh_pose,
    object_orientation,
    primitive_pose_of,
    primitive_problem,
)
from cageopt.mesh.primitives import FittedPrimitive
from cageopt.objects import Pose
from cageopt.planners.goal import GoalCounters, caging_goal
from cageopt.planners.model import Goal, Optimum
from cageopt.planners.motion import EXACT, default_pose
from cageopt.planners.result import PlanStatus
from cageopt.problem import Problem


@dataclass(frozen=True)
class MeshPlanning:
    """The planning model of a mesh object (module docstring)."""

    problem: Problem
    geometries: tuple[str, ...] = (EXACT,)

    @classmethod
    def of(cls, problem: Problem) -> MeshPlanning:
        """The model of ``problem``'s mesh (a ProblemError unless it is one)."""
        mesh_object_of(problem)
        return cls(problem)

    @cached_property
    def fitted(self) -> FittedPrimitive:
        """The primitive, fitted as ``solve`` fits it (the optimiser fits its own)."""
        return fit_primitive(self.problem)

    def collider(self, pose: Pose, geometry: str = EXACT, inflate: float = 0.0
                 ) -> MeshHandCollider:
        mesh = mesh_object_of(self.problem).mesh
        return MeshHandCollider(self.problem.paper_hand("plan"), np.asarray(mesh.vertices),
                                np.asarray(mesh.faces), pose, inflate)

    def default_pose(self) -> Pose:
        fixed = self.problem.fixed_pose
        if fixed is not None:
            return fixed
        orientation = object_orientation(self.problem, self.fitted)
        primitive = default_pose(primitive_problem(self.problem, self.fitted, orientation))
        pose = mesh_pose(primitive, self.fitted, orientation)
        # Raised, when it reaches lower, to a finger's diameter above the palm: clear of
        # fingers lying flat on the palm's plane, which a wide flat base would cover.
        vertices = np.asarray(mesh_object_of(self.problem).mesh.vertices, dtype=float)
        lowest = float(pose.apply(vertices)[:, 2].min())
        lift = max(0.0, 2.0 * float(self.problem.paper_hand("plan").finger_radius) - lowest)
        return Pose(np.asarray(pose.position) + np.array([0.0, 0.0, lift]), pose.quaternion)

    def goal(self, pose: Pose, counters: GoalCounters, min_margin: float = 0.0) -> Goal:
        orientation = np.asarray(pose.quaternion, dtype=float)
        primitive = caging_goal(primitive_problem(self.problem, self.fitted, orientation),
                                primitive_pose_of(pose, self.fitted), counters, min_margin)

        def goal(theta: FloatArray) -> MeshGoal | None:
            if primitive(theta) is None:
                return None
            found = prove_cage(self.problem, theta, pose, self.fitted)
            return found if found.caged else None

        return goal

    def optimise(self, starts: int, seed: int) -> Optimum:
        found = optimise_cage(self.problem, starts=starts, seed=seed)
        result, goal = found.result, found.goal
        extra: dict[str, object] = {"synthesis_status": result.status.value,
                                    "synthesis_time_s": found.synthesis_time_s, "seed": seed}
        if goal is None or result.theta is None or result.object_pose is None:
            return Optimum(PlanStatus.NO_CAGE, None, result.object_pose or self.default_pose(),
                           None, result, extra)
        extra.update(goal_verdict=None if goal.verdict is None else goal.verdict.value,
                     goal_time_s=found.proof_time_s)
        status = PlanStatus.CAGED if goal.caged else PlanStatus.GOAL_NOT_PROVEN
        return Optimum(status, result.theta if goal.caged else None, result.object_pose,
                       goal, result, extra)


__all__ = ["MeshPlanning"]
