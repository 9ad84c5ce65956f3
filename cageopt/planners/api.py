"""``plan(problem, method=...)``: a caging configuration and a collision-free
joint-space path to it from ``start.theta``.

* ``"rrt"`` — the paper's RRT (:mod:`cageopt.planners.rrt`), the baseline.
* ``"optimise"`` — the max-margin cage of :func:`cageopt.synthesis.synthesize`,
  then an approach path from the open hand with the object at the pose the
  optimiser chose: the straight joint-space segment when it is free,
  otherwise RRT-Connect (:mod:`cageopt.planners.connect`). Every edge of the
  returned path is proven collision-free with the exact bodies
  (:func:`cageopt.planners.motion.certified_segment`), down to the optimum's
  own small clearance.

A hand written finger by finger or read from an MJCF file is planned by
:mod:`cageopt.planners.hands` (the posture search's proven cage, the hand's own
bodies, its own motion bound).

As in the paper (Sec. V) a path is checked between hand and object only; the
fingers' self-collision is checked at the final configuration (by certify).
What the object is to the planners (its collision test, goal test, optimiser)
is its :class:`~cageopt.planners.model.PlanningModel`; a mesh's comes from
:mod:`cageopt.mesh.planning` (:func:`cageopt.api.plan` chooses it).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from cageopt import progress as report
from cageopt._validate import instance, integer, optional_callable
from cageopt.errors import ProblemError
from cageopt.hand_model import HandModel
from cageopt.objects import Pose, as_pose
from cageopt.planners.connect import rrt_connect
from cageopt.planners.model import Optimum, PlanningModel, ShapePlanning
from cageopt.planners.motion import (
    EXACT,
    certified_path,
    certified_segment,
    joints_batch,
    motion_weights,
    path_length,
)
from cageopt.planners.result import PlanResult, PlanStats, PlanStatus
from cageopt.planners.rrt import Progress, RRTOptions, rrt
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand

METHODS = ("optimise", "rrt")
#: Other spellings of :data:`METHODS`.
METHOD_ALIASES = {"optimize": "optimise"}


def plan(problem: Problem, method: str = "optimise", seed: int = 0, *,
         max_iterations: int = 20000, time_limit: float = 60.0, step_size: float = 0.1,
         geometry: str = EXACT, object_pose: Pose | None = None, starts: int = 8,
         progress: Progress | None = None,
         model: Callable[[Problem], PlanningModel] = ShapePlanning) -> PlanResult:
    """A certified cage of ``problem`` and a path to it from ``start.theta``.

    Args:
        method: ``"optimise"`` (or ``"optimize"``) or ``"rrt"``.
        seed: seed of the random samples (RRT, RRT-Connect, optimiser starts).
        max_iterations, time_limit: budget of the RRT, or of RRT-Connect for
            the approach path [s].
        step_size: largest joint-space step of a tree edge [rad].
        geometry: collision model of the RRT (``"exact"`` or ``"paper"``);
            approach paths always use the exact bodies.
        object_pose: the object's pose, a Pose or a ``(position, quaternion)``
            pair (default: the problem's fixed pose;
            when the problem leaves it free, the RRT uses
            :func:`~cageopt.planners.motion.default_pose` and ``optimise`` the
            pose the optimiser chooses). For ``optimise`` a given pose becomes
            the problem's fixed pose: the optimiser cages the object there.
        starts: optimiser multi-starts.
        progress: RRT progress callback ``(iterations, nodes, elapsed)``, by
            time (:data:`cageopt.planners.rrt.PROGRESS_INTERVAL`; for a hand
            written finger by finger or read from MJCF, its RRT-Connect
            approach's, every :data:`cageopt.proofs.rrt_connect.PROGRESS_EVERY`).
        model: the problem ↦ its object's planning model
            (:class:`~cageopt.planners.model.PlanningModel`: collisions, goal,
            optimiser); a mesh's is :class:`cageopt.mesh.planning.MeshPlanning`.

    An argument of the wrong type or value is a ProblemError naming it.
    """
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    method = METHOD_ALIASES.get(method, method) if isinstance(method, str) else method
    integer("seed", seed, minimum=0)
    integer("starts", starts, minimum=1)
    optional_callable("progress", progress)
    object_pose = as_pose(object_pose)
    if method in METHODS and isinstance(problem.hand, HandModel | SerialHand):
        from cageopt.planners.hands import plan_hand  # the posture search's imports

        if geometry != EXACT:
            raise ProblemError("geometry", "the paper's polyhedra are for the paper's hand")
        return plan_hand(problem, method, seed, RRTOptions(
            max_iterations=max_iterations, time_limit=time_limit, step_size=step_size),
            object_pose, progress)
    if method == "rrt":
        options = RRTOptions(max_iterations=max_iterations, time_limit=time_limit,
                             step_size=step_size, geometry=geometry)
        with report.step("the paper's RRT"):
            return rrt(problem, seed=seed, options=options, object_pose=object_pose,
                       progress=progress, model=model(problem))
    if method != "optimise":
        raise ProblemError("method", f"expected one of {', '.join(METHODS)}, got {method!r}")
    options = RRTOptions(max_iterations=max_iterations, time_limit=time_limit,
                         step_size=step_size)
    if object_pose is not None:  # synthesize optimises the placement unless the problem fixes it
        problem = replace(problem, position=object_pose.position,
                          quaternion=object_pose.quaternion)
    return _optimise(problem, seed, options, starts, model(problem))


def _optimise(problem: Problem, seed: int, options: RRTOptions, starts: int,
              model: PlanningModel) -> PlanResult:
    started = time.perf_counter()
    with report.step("optimising the cage"):
        optimum = model.optimise(starts, seed)
    if optimum.theta is None or optimum.status is not PlanStatus.CAGED:
        stats = PlanStats(time_s=time.perf_counter() - started, extra=optimum.extra)
        start = np.asarray(problem.start_theta, dtype=float)
        return PlanResult(optimum.status, "optimise", start[None], optimum.certificate,
                          optimum.pose, stats, EXACT, optimum.synthesis)
    return approach(model, problem, optimum, started, options, seed)


def approach(model: PlanningModel, problem: Problem, optimum: Optimum, started: float,
             options: RRTOptions, seed: int) -> PlanResult:
    """The optimiser's plan once its cage is proven: an approach path from
    ``start.theta`` whose every edge is proven free against ``model``'s exact
    collider (the straight segment, else RRT-Connect), and the whole path proven
    once more. ``started``: the run's start on :func:`time.perf_counter`."""
    entered = time.perf_counter()
    assert optimum.theta is not None
    start, goal = (np.asarray(problem.start_theta, dtype=float),
                   np.asarray(optimum.theta, dtype=float))
    pose, certificate, extra = optimum.pose, optimum.certificate, optimum.extra
    hand = problem.paper_hand("plan")
    collider = model.collider(pose)
    weights = motion_weights(hand)

    def edge_free(a: np.ndarray, b: np.ndarray) -> bool:
        return certified_segment(collider, hand, weights, a, b).free

    def result(status: PlanStatus, path: np.ndarray, **more: object) -> PlanResult:
        now = time.perf_counter()
        stats = PlanStats(collision_checks=collider.states, pair_queries=collider.pair_queries,
                          time_s=now - started, path_length=path_length(path),
                          extra={**extra, "approach_time_s": now - entered, **more})
        if status is PlanStatus.CAGED:  # every edge was proven free; report the proof's numbers
            verified = time.perf_counter()
            check = certified_path(model.collider(pose), hand, path)
            stats = replace(stats, path_certified=check.free,
                            path_min_clearance=check.min_clearance,
                            verify_time_s=time.perf_counter() - verified)
        return PlanResult(status, "optimise", path, certificate, pose, stats, EXACT,
                          optimum.synthesis)

    if collider.clearance(joints_batch(hand, start[None])[0]) <= 0.0:
        return result(PlanStatus.START_IN_COLLISION, start[None])
    if edge_free(start, goal):
        return result(PlanStatus.CAGED, np.array([start, goal]), approach="straight")
    lower, upper = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
    with report.step("approach path (RRT-Connect)"):
        found = rrt_connect(start, goal, edge_free, lower, upper,
                            rng=np.random.default_rng(seed), step_size=options.step_size,
                            max_iterations=options.max_iterations,
                            time_limit=options.time_limit)
    more = {"approach": "rrt_connect", "connect_iterations": found.iterations,
            "connect_nodes": found.nodes, "connect_edge_checks": found.edge_checks}
    if found.path is None:
        return result(PlanStatus.NO_PATH_WITHIN_BUDGET, start[None], **more)
    return result(PlanStatus.CAGED, found.path, **more)
