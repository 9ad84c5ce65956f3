"""Independent cage verification: a second opinion that does not rely on the
paper's sufficient conditions (issue 5).

* Sphere — the sound voxel test of :mod:`.sphere_voxels` in the 3-D C-space of
  the centre: ``caged`` and ``escapes`` are both proofs (at the resolution the
  test reached); ``--threshold`` brackets the true escape radius
  (:mod:`.threshold`) beside the certified r*.
* Disk, ring — RRT-Connect in SE(3) (:mod:`.se3_escape`): an escape found is
  re-checked densely and is a proof; **finding none is never called a proof**:
  the verdict is then ``unknown`` (``caged`` is reserved for proofs, which only
  the sphere test gives). For a ring the linking number of its core with the
  hand loop is computed as well (:mod:`.linking`).

Distances come from :mod:`.geometry` (numpy, ours), except for the planner's
collision checks (python-fcl through :mod:`cageopt.collision`), whose paths are
then re-checked with ours.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cageopt.conditions import Profile, paper_conditions
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.objects import Disk, Pose, Sphere, SweptCircleRing
from cageopt.placement import place_object
from cageopt.problem import Problem
from cageopt.verify.geometry import HandShape
from cageopt.verify.linking import ring_linking_number
from cageopt.verify.report import EXIT_CODES, EscapeReport, Method, Verdict
from cageopt.verify.se3_escape import plan_escape
from cageopt.verify.sphere_voxels import voxel_verdict
from cageopt.verify.threshold import escape_radius

__all__ = [
    "DEFAULT_SE3_BUDGET",
    "DEFAULT_VOXEL_BUDGET",
    "EXIT_CODES",
    "EscapeReport",
    "Method",
    "Verdict",
    "default_resolution",
    "verify",
]

#: Default budget of the voxel test: the most voxels in one grid.
DEFAULT_VOXEL_BUDGET = 1 << 24
#: Default budget of the SE(3) planner: RRT-Connect iterations.
DEFAULT_SE3_BUDGET = 2000


def default_resolution(problem: Problem) -> float:
    """Default resolution [m]: the finest voxel edge for a sphere (r / 40), the
    largest point motion between collision checks for disk and ring (half the
    finger radius, so that no finger can be passed through unseen)."""
    if isinstance(problem.object, Sphere):
        return problem.object.radius / 40.0
    return 0.5 * problem.hand.finger_radius


def verify(problem: Problem, theta: Any, object_pose: Pose | None = None, *,
           resolution: float | None = None, budget: int | None = None, seed: int = 0,
           threshold: bool = False, progress: Callable[[str], None] | None = None
           ) -> EscapeReport:
    """Verify independently whether the object is caged at θ̄ (L,) [rad].

    Args:
        problem: the hand and the object.
        theta: (L,) joint angles [rad].
        object_pose: the object's pose; default the problem's fixed pose, else
            :func:`cageopt.placement.place_object`.
        resolution: [m], see :func:`default_resolution`.
        budget: voxels per grid (sphere) or RRT-Connect iterations (disk, ring).
        seed: of the planner's sampler (disk, ring).
        threshold: bracket the escape radius (sphere only).
        progress: called with lines of progress text, or None.
    """
    began = time.perf_counter()
    hand = problem.hand
    theta = hand.check_theta(theta)
    if resolution is not None and not (np.isfinite(resolution) and resolution > 0.0):
        raise ProblemError("resolution", f"must be positive, got {resolution!r}")
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int)
                               or budget < 1):
        raise ProblemError("budget", f"must be a positive integer, got {budget!r}")
    obj = problem.object
    if not isinstance(obj, Sphere | Disk | SweptCircleRing):
        raise UnsupportedProblemError(
            f"verify handles spheres, disks and swept-circle rings, not {obj.shape!r}")
    pose = object_pose or problem.fixed_pose
    if pose is None:
        pose = place_object(problem, hand.joint_positions(theta))
    resolution = default_resolution(problem) if resolution is None else float(resolution)
    # r* of the paper's conditions: size − margin (conventions.md, "Margin").
    conditions = paper_conditions(obj.shape, Profile.of(hand, theta), hand, obj.size)
    certified = obj.size - min(c.residual() for c in conditions if c.in_margin)

    if isinstance(obj, Sphere):
        shape = HandShape.of(hand, theta)
        voxels = voxel_verdict(shape, obj.radius, pose.position, resolution=resolution,
                               budget=budget or DEFAULT_VOXEL_BUDGET, progress=progress)
        path = tuple(Pose(p, pose.quaternion) for p in voxels.path)
        stats = voxels.stats()
        bracket: tuple[float | None, float | None] | None = None
        if threshold:
            found = escape_radius(shape, pose.position, obj.radius, voxels.verdict,
                                  resolution=resolution, budget=budget or DEFAULT_VOXEL_BUDGET,
                                  progress=progress)
            bracket = (found.lo, found.hi)
            stats["threshold_tests"] = [[r, v.value] for r, v in found.tests]
            stats["interrupted"] = found.interrupted
        return EscapeReport(voxels.verdict, Method.SPHERE_VOXELS, voxels.voxel, pose, path,
                            bracket, certified, None,
                            time.perf_counter() - began, stats)

    planned = plan_escape(hand, theta, obj, pose, resolution=resolution,
                          budget=budget or DEFAULT_SE3_BUDGET, seed=seed, progress=progress)
    linking = (ring_linking_number(hand, theta, obj, pose)
               if isinstance(obj, SweptCircleRing) else None)
    stats = {
        "start_clearance": planned.start_clearance,
        "path_clearance": planned.path_clearance,
        "iterations": planned.iterations,
        "nodes": list(planned.nodes),
        "collision_checks": planned.collision_checks,
        "recheck_evaluations": planned.recheck_evaluations,
        "recheck_failed": planned.recheck_failed,
        "interrupted": planned.interrupted,
        "seed": seed,
    }
    if threshold:
        stats["threshold"] = "the escape radius is bracketed for spheres only"
    verdict = Verdict.ESCAPES if planned.found else Verdict.UNKNOWN
    return EscapeReport(verdict, Method.SE3_RRT_CONNECT, planned.resolution, pose, planned.path,
                        None, certified, linking, time.perf_counter() - began, stats)
