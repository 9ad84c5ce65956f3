"""What the planners need of a problem's object (:class:`PlanningModel`): the
state-validity test of the hand against it (a :class:`~cageopt.planners.motion.
Collider` at a fixed pose), the goal test (a configuration ↦ its certificate when
it is a proven cage), the pose to plan at when the problem leaves it free, and
the optimiser's proven cage (:class:`Optimum`) that ``plan --method optimise``
approaches.

:class:`ShapePlanning` is the model of spheres, disks and rings (certify's exact
bodies or the paper's polyhedra, and :func:`~cageopt.planners.goal.caging_goal`); a
mesh's model lives with the mesh (:mod:`cageopt.mesh.planning`), which builds on
the planners. The RRT, the path repair and the approach paths take either.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from cageopt._validate import FloatArray
from cageopt.objects import Pose
from cageopt.planners.goal import GoalCounters, caging_goal
from cageopt.planners.motion import EXACT, GEOMETRIES, Collider, collider_for, default_pose
from cageopt.planners.result import GoalCertificate, PlanStatus
from cageopt.problem import Problem

#: The goal test: θ̄ (L,) [rad] ↦ its certificate when it is a proven cage, else None.
Goal = Callable[[FloatArray], GoalCertificate | None]


@dataclass(frozen=True)
class Optimum:
    """The optimiser's answer to a planning problem, before any approach path.

    Attributes:
        status: CAGED when ``theta`` is a proven cage; else why there is none
            (NO_CAGE, GOAL_NOT_PROVEN).
        theta: (L,) the cage [rad], or None without one.
        pose: the object's pose (the optimiser's, else the default).
        certificate: the final configuration's certificate, or None.
        synthesis: what the optimiser returned (its JSON is the plan's ``synthesis``).
        extra: its numbers for the plan's statistics (``synthesis_time_s`` [s], of
            which ``capture_choice_time_s`` [s] chose among equal-margin cages, …).
    """

    status: PlanStatus
    theta: FloatArray | None
    pose: Pose
    certificate: GoalCertificate | None
    synthesis: Any
    extra: dict[str, object] = field(default_factory=dict)


class PlanningModel(Protocol):
    """A problem's object as the planners see it (module docstring)."""

    @property
    def geometries(self) -> tuple[str, ...]:
        """The collision models it has (:data:`~cageopt.planners.motion.GEOMETRIES`)."""

    def collider(self, pose: Pose, geometry: str = EXACT, inflate: float = 0.0) -> Collider:
        """The hand against the object at ``pose``, fingers inflated by ``inflate`` [m]."""

    def goal(self, pose: Pose, counters: GoalCounters, min_margin: float = 0.0) -> Goal:
        """The goal test at ``pose`` (cages of margin ≥ ``min_margin`` [m])."""

    def default_pose(self) -> Pose:
        """The object's pose when neither the caller nor the problem fixes it."""

    def optimise(self, starts: int, seed: int) -> Optimum:
        """The optimiser's cage, proven (``starts`` multi-starts, ``seed``)."""


@dataclass(frozen=True)
class ShapePlanning:
    """The planning model of a sphere, a disk or a ring."""

    problem: Problem
    geometries: tuple[str, ...] = GEOMETRIES

    def collider(self, pose: Pose, geometry: str = EXACT, inflate: float = 0.0) -> Collider:
        return collider_for(self.problem, pose, geometry, inflate)

    def goal(self, pose: Pose, counters: GoalCounters, min_margin: float = 0.0) -> Goal:
        return caging_goal(self.problem, pose, counters, min_margin)

    def default_pose(self) -> Pose:
        return default_pose(self.problem)

    def optimise(self, starts: int, seed: int) -> Optimum:
        from cageopt.synthesis import synthesize  # casadi loads only when it is needed

        started = time.perf_counter()
        synthesis = synthesize(self.problem, starts=starts, seed=seed)
        choice = synthesis.capture_choice
        extra: dict[str, object] = {"synthesis_status": synthesis.status.value,
                                    "synthesis_time_s": time.perf_counter() - started,
                                    "capture_choice_time_s": choice.time_s if choice else 0.0,
                                    "seed": seed}
        if not synthesis.caged or synthesis.theta is None or synthesis.object_pose is None:
            return Optimum(PlanStatus.NO_CAGE, None, synthesis.object_pose or self.default_pose(),
                           synthesis.certificate, synthesis, extra)
        return Optimum(PlanStatus.CAGED, synthesis.theta, synthesis.object_pose,
                       synthesis.certificate, synthesis, extra)


__all__ = ["Goal", "Optimum", "PlanningModel", "ShapePlanning"]
