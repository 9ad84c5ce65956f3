"""The paper's RRT caging planner (Makita & Maeda, Sec. V), as the baseline.

Faithful to the paper's procedure:

1. the tree starts at θ_ini = ``start.theta`` (the open hand);
2. θ_rand is drawn uniformly within the joint limits;
3. θ_near is the tree node nearest to it in the Euclidean norm;
4. θ_cand lies on the segment θ_near → θ_rand, at most ``step_size`` from θ_near;
5. the hand is checked for collision with the object along θ_near → θ_cand
   (python-fcl; see :mod:`cageopt.planners.motion` for the resolution and why
   it is enough);
6. a collision-free θ_cand becomes θ_new and joins the tree;
7. repeat until θ_new satisfies the sufficient condition — here *with*
   enclosure, and accepted by :func:`cageopt.certify`
   (:mod:`cageopt.planners.goal`).

Then, beyond the paper: a cage is reported only with a path proven
collision-free with the *exact* bodies (:func:`~cageopt.planners.motion.
certified_path`). With the exact geometry the inflated edge checks already
prove it; the paper's polyhedra are inscribed, hence optimistic, and their
paths can cut through the true object (−6.6 mm on the ring), so a path that
fails the proof is repaired with the exact bodies
(:func:`~cageopt.planners.repair.repair_path`), or the run ends as
PATH_NOT_CERTIFIED (the final configuration may still be a certified cage:
``PlanResult.goal_certified``).

The object stays fixed relative to the palm (:func:`~cageopt.planners.motion.
default_pose` when the problem does not fix it). No goal bias: the paper knows
no goal configuration. The run is seeded and bounded by an iteration and a
time budget; Ctrl-C returns what was found so far (status INTERRUPTED).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.planners.goal import GoalCounters
from cageopt.planners.model import PlanningModel, ShapePlanning
from cageopt.planners.motion import (
    EXACT,
    GEOMETRIES,
    PAPER,
    certified_path,
    edge_states,
    joints_batch,
    motion_weights,
    path_length,
)
from cageopt.planners.repair import repair_path
from cageopt.planners.result import PlanResult, PlanStats, PlanStatus
from cageopt.problem import Problem

#: Progress callback: (iterations, nodes, elapsed seconds).
Progress = Callable[[int, int, float], None]
#: Seconds between two progress calls: by time, since an iteration costs from
#: microseconds (a sphere) to a tenth of a second (a disk's edge checks).
PROGRESS_INTERVAL = 2.0
#: The clock of the budget and of the progress calls [s].
clock = time.perf_counter


@dataclass(frozen=True)
class RRTOptions:
    """Budgets and resolution of the RRT.

    Attributes:
        max_iterations: samples drawn before giving up.
        time_limit: wall time before giving up [s].
        step_size: largest joint-space step from θ_near (Euclidean) [rad].
        resolution: motion bound between two checked configurations of an
            edge [m]; None: half the finger radius.
        geometry: ``"exact"`` (certify's bodies) or ``"paper"`` (polyhedra,
            cylinder fingers, Sec. VI).
        inflate: added to the finger radius in edge checks [m]; None: half the
            resolution for ``exact`` (continuous freedom, see motion.py), 0 for
            ``paper`` (the paper's own bodies).
        verify_path: with the exact geometry, re-prove the final path with
            :func:`certified_path` (reported in the stats, not timed in
            ``time_s``; the inflated edge checks already prove it). With the
            paper's geometry the proof always runs (and is timed): no cage is
            reported on an unproven path.
        repair: re-plan, with the exact bodies, a path that fails the proof
            (:func:`~cageopt.planners.repair.repair_path`, budget
            ``max_iterations`` / ``time_limit`` again); False: report
            PATH_NOT_CERTIFIED straight away.
        min_margin: accept only cages of at least this margin [m] (0: any
            cage, as in the paper); for "how long to a cage as good as X".
    """

    max_iterations: int = 20000
    time_limit: float = 60.0
    step_size: float = 0.1
    resolution: float | None = None
    geometry: str = EXACT
    inflate: float | None = None
    verify_path: bool = True
    repair: bool = True
    min_margin: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, int) \
                or self.max_iterations < 0:
            raise ProblemError("max_iterations", "must be an integer >= 0")
        for name in ("time_limit", "step_size"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ProblemError(name.replace("_", "-"),
                                   f"must be a positive number, got {value}")
        for name in ("resolution", "inflate", "min_margin"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ProblemError(name, f"must be a number >= 0, got {value}")
        if self.resolution is not None and self.resolution <= 0:
            raise ProblemError("resolution", "must be positive")
        if self.geometry not in GEOMETRIES:
            raise ProblemError("geometry", f"expected one of {', '.join(GEOMETRIES)}")

    def edge_resolution(self, finger_radius: float) -> float:
        """δ [m]."""
        return self.resolution if self.resolution is not None else 0.5 * finger_radius

    def edge_inflation(self, finger_radius: float) -> float:
        """The finger-radius inflation of the edge checks [m]."""
        if self.inflate is not None:
            return self.inflate
        return 0.5 * self.edge_resolution(finger_radius) if self.geometry == EXACT else 0.0


def rrt(problem: Problem, *, seed: int = 0, options: RRTOptions | None = None,
        object_pose: Pose | None = None, progress: Progress | None = None,
        model: PlanningModel | None = None) -> PlanResult:
    """Grow the paper's RRT from ``start.theta`` until a certified cage.

    Args:
        problem: hand, object, start; the object's pose is ``object_pose``, or
            the problem's fixed pose, or :func:`default_pose`.
        seed: seed of the sampler (same seed, same tree).
        options: budgets and resolution (:class:`RRTOptions`).
        progress: called every :data:`PROGRESS_INTERVAL` seconds of the search.
        model: the object's collision model and goal test (default: the
            problem's sphere, disk or ring, :class:`~cageopt.planners.model.ShapePlanning`).

    Returns:
        A :class:`PlanResult` with status CAGED (certified cage, path proven
        free with the exact bodies), PATH_NOT_CERTIFIED, NO_CAGE_WITHIN_BUDGET,
        START_IN_COLLISION or INTERRUPTED.
    """
    options = options or RRTOptions()
    model = model or ShapePlanning(problem)
    if options.geometry not in model.geometries:
        raise ProblemError("geometry", f"{problem.object.shape} objects are planned with "
                           f"{', '.join(model.geometries)} only")
    started = clock()
    hand = problem.paper_hand("plan")
    pose = object_pose or model.default_pose()
    resolution = options.edge_resolution(hand.finger_radius)
    collider = model.collider(pose, options.geometry, options.edge_inflation(hand.finger_radius))
    weights = motion_weights(hand)
    lower, upper = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
    rng = np.random.default_rng(seed)
    counters = GoalCounters()
    goal = model.goal(pose, counters, options.min_margin)

    capacity = min(options.max_iterations, 1 << 16) + 1
    nodes = np.empty((capacity, hand.links))
    parents = np.empty(capacity, dtype=np.int64)
    nodes[0], parents[0], count = problem.start_theta, -1, 1

    def finish(status: PlanStatus, last: int, certificate: object = None) -> PlanResult:
        path = _branch(nodes, parents, last)
        elapsed = clock() - started
        stats = PlanStats(iterations=iterations, nodes=count,
                          collision_checks=collider.states, pair_queries=collider.pair_queries,
                          goal_checks=counters.checks, certify_calls=counters.certify_calls,
                          proofs=counters.proofs, proofs_skipped=counters.skipped,
                          time_s=elapsed, path_length=path_length(path),
                          extra={"step_size": options.step_size, "resolution": resolution,
                                 "inflate": options.edge_inflation(hand.finger_radius),
                                 "seed": seed})
        if status is PlanStatus.CAGED and (options.verify_path or options.geometry != EXACT):
            status, path, stats = _prove_path(problem, model, pose, path, stats, options, rng)
            if options.geometry != EXACT:  # the proof is part of finding a cage here
                stats = replace(stats, time_s=clock() - started)
        return PlanResult(status, "rrt", path, certificate, pose, stats,  # type: ignore[arg-type]
                          options.geometry)

    iterations, reported = 0, started
    if collider.collides(joints_batch(hand, nodes[:1])[0]):
        return finish(PlanStatus.START_IN_COLLISION, 0)
    certificate = goal(nodes[0])
    if certificate is not None:
        return finish(PlanStatus.CAGED, 0, certificate)
    try:
        while iterations < options.max_iterations:
            now = clock()
            if now - started > options.time_limit:
                break
            if progress is not None and now - reported >= PROGRESS_INTERVAL:
                progress(iterations, count, now - started)
                reported = now
            iterations += 1
            sample = rng.uniform(lower, upper)                                # step 2
            gaps = np.linalg.norm(nodes[:count] - sample, axis=1)              # step 3
            near = int(np.argmin(gaps))
            if gaps[near] <= options.step_size:                               # step 4
                candidate = sample
            else:
                candidate = nodes[near] + (options.step_size / gaps[near]) * (sample - nodes[near])
            states = edge_states(nodes[near], candidate, weights, resolution)  # step 5
            if collider.first_collision(joints_batch(hand, states)) >= 0:
                continue
            if count == len(nodes):                                           # step 6
                nodes = np.concatenate([nodes, np.empty_like(nodes)])
                parents = np.concatenate([parents, np.empty_like(parents)])
            nodes[count], parents[count] = candidate, near
            count += 1
            certificate = goal(candidate)                                     # step 7
            if certificate is not None:
                return finish(PlanStatus.CAGED, count - 1, certificate)
    except KeyboardInterrupt:
        return finish(PlanStatus.INTERRUPTED, count - 1)
    return finish(PlanStatus.NO_CAGE_WITHIN_BUDGET, 0)


def _branch(nodes: FloatArray, parents: np.ndarray, last: int) -> FloatArray:
    """(K, L) the tree branch from the root to node ``last``."""
    branch = []
    while last >= 0:
        branch.append(nodes[last])
        last = int(parents[last])
    return np.array(branch[::-1])


def _prove_path(problem: Problem, model: PlanningModel, pose: Pose, path: FloatArray,
                stats: PlanStats, options: RRTOptions, rng: np.random.Generator
                ) -> tuple[PlanStatus, FloatArray, PlanStats]:
    """Prove ``path`` free with the exact bodies, else repair it, else give
    up: (CAGED or PATH_NOT_CERTIFIED, the path, ``stats`` with the proof's
    numbers)."""
    started = time.perf_counter()
    check = certified_path(model.collider(pose), problem.paper_hand("plan"), path)
    extra = dict(stats.extra)
    status, final = PlanStatus.CAGED, path
    if not check.free:
        extra.update(unrepaired_min_clearance=check.min_clearance, path_repaired=False)
        status = PlanStatus.PATH_NOT_CERTIFIED
        if options.repair:
            fixed = repair_path(problem, pose, path, rng=rng, step_size=options.step_size,
                                max_iterations=options.max_iterations,
                                time_limit=options.time_limit, model=model)
            extra.update(repair_dropped_states=fixed.dropped_states,
                         repair_replanned_edges=fixed.replanned_edges,
                         repair_iterations=fixed.iterations, repair_time_s=fixed.time_s)
            if fixed.path is not None:
                recheck = certified_path(model.collider(pose), problem.paper_hand("plan"),
                                         fixed.path)
                if recheck.free:  # proven edge by edge already; checked once more as a whole
                    status, final, check = PlanStatus.CAGED, fixed.path, recheck
                    extra["path_repaired"] = True
    return status, final, replace(stats, path_certified=check.free,
                                  path_min_clearance=check.min_clearance,
                                  path_length=path_length(final),
                                  verify_time_s=time.perf_counter() - started, extra=extra)


__all__ = ["PAPER", "PROGRESS_INTERVAL", "Progress", "RRTOptions", "rrt"]
