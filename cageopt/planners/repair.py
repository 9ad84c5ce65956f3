"""Repair of a path with the exact bodies: what turns a path planned against
an approximate model (the paper's polyhedra) into one proven collision-free.

The paper's polyhedra have their vertices on the true surface, so they are
*inscribed* and optimistic: a finger can pass through a sliver of the true
sphere or torus between two vertices that the polyhedron does not have (a
path of the paper's ring went 6.6 mm into the true torus). A path found with them is
therefore only a candidate. :func:`repair_path` keeps the states that are
free with the exact bodies, keeps every edge between them that
:func:`~cageopt.planners.motion.certified_segment` proves free, and re-plans
the rest with RRT-Connect whose every edge is proven the same way — so the
result, when there is one, is proven free with the exact bodies edge by edge.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.objects import Pose
from cageopt.planners.connect import rrt_connect
from cageopt.planners.model import PlanningModel, ShapePlanning
from cageopt.planners.motion import certified_segment, joints_batch, motion_weights
from cageopt.problem import Problem


@dataclass(frozen=True)
class RepairResult:
    """Outcome of :func:`repair_path`.

    Attributes:
        path: (K, L) proven free with the exact bodies, from the same start to
            the same end [rad]; None when the budget ran out or an end is not
            free with the exact bodies.
        dropped_states: states of the input with exact clearance ≤ 0, removed.
        replanned_edges: edges that RRT-Connect re-planned.
        iterations: RRT-Connect samples over all re-planned edges.
        time_s: wall time [s].
    """

    path: FloatArray | None
    dropped_states: int
    replanned_edges: int
    iterations: int
    time_s: float


def repair_path(problem: Problem, pose: Pose, path: FloatArray, *, rng: np.random.Generator,
                step_size: float = 0.1, max_iterations: int = 20000,
                time_limit: float = 60.0, model: PlanningModel | None = None) -> RepairResult:
    """Make the (K, L) path [rad] provably collision-free with the exact bodies.

    The first and last states are kept (they must be free with the exact
    bodies, else there is nothing to repair towards: None). ``max_iterations``
    and ``time_limit`` [s] bound all re-planning together. ``model``: the
    object's exact collision model (default: the problem's sphere, disk or ring).
    """
    started = time.perf_counter()
    hand = problem.paper_hand("plan")
    collider = (model or ShapePlanning(problem)).collider(pose)
    weights = motion_weights(hand)
    path = np.asarray(path, dtype=float)
    gaps = [collider.clearance(joints_batch(hand, state[None])[0]) for state in path]
    lower, upper = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
    iterations = replanned = 0

    def done(result: FloatArray | None) -> RepairResult:
        return RepairResult(result, sum(g <= 0.0 for g in gaps), replanned, iterations,
                            time.perf_counter() - started)

    if gaps[0] <= 0.0 or gaps[-1] <= 0.0:
        return done(None)
    kept = [state for state, gap in zip(path, gaps, strict=True) if gap > 0.0]

    def edge_free(a: FloatArray, b: FloatArray) -> bool:
        return certified_segment(collider, hand, weights, a, b).free

    out = [kept[0]]
    for a, b in itertools.pairwise(kept):
        if edge_free(a, b):
            out.append(b)
            continue
        elapsed = time.perf_counter() - started
        if iterations >= max_iterations or elapsed >= time_limit:
            return done(None)
        found = rrt_connect(a, b, edge_free, lower, upper, rng=rng, step_size=step_size,
                            max_iterations=max_iterations - iterations,
                            time_limit=time_limit - elapsed)
        iterations += found.iterations
        replanned += 1
        if found.path is None:
            return done(None)
        out.extend(found.path[1:])
    return done(np.array(out))


__all__ = ["RepairResult", "repair_path"]
