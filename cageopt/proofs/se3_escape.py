"""An escape planner for a rigid object in SE(3): RRT-Connect (:mod:`.rrt_connect`)
with a collision test handed in by the caller (python-fcl, through
:mod:`cageopt.verify`), and the dense re-check with distances of our own.

Poses are (position, unit quaternion); the distance between two poses is
``δ = |Δp| + ρ φ``, ρ the object's radius about its origin and φ the rotation
angle between them: a bound on how far any object point moves along the
interpolation (positions linear, orientations by slerp).

**Why the resolution is enough.** Collision checks use the object grown by
``ε/2`` (:func:`cageopt.collision.grown_object_body`), with ε the resolution —
by default half the finger radius, and never more than the start's clearance
(nor less than a quarter of the resolution). An edge is checked every ε of
point motion. A check that passes means a clearance above ε/2 at that pose;
between two such poses no object point is farther than ε/2 from where it was
at one of them, so the clearance stays positive along the whole edge: nothing
— not a finger of radius r_f ≥ 2ε, nor a gap narrower than ε — is jumped over.
That argument rests on fcl and on the ring mesh containing the ring, so it is
not trusted: the path is re-checked.

**The re-check** (:func:`.paths.recheck`) uses :mod:`cageopt.geometry` only
(no fcl): between two poses whose clearance lower bounds c_a, c_b satisfy
``c_a + c_b > δ``, every intermediate pose is collision-free, since each point
moves by s·δ from one end and (1 − s)·δ from the other. Segments where this
fails are bisected until it holds (or the depth limit refuses the path).

The goal is the region outside the hand's bounding ball grown by ρ, where the
object cannot touch the hand; the goal tree grows from poses on its boundary.
A start in near-contact (clearance below ε/2) first backs off along the
clearance's gradient by proven-free translations. Finding nothing within the
budget proves nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.rotations import random_quaternions, rotation_angle
from cageopt.geometry.tolerances import CONTACT_ACCURACY, DEGENERATE
from cageopt.hand import AnyHand
from cageopt.objects import CageObject, Pose
from cageopt.proofs.budget import clock
from cageopt.proofs.paths import (
    ClearanceBound,
    State,
    clearance_bound,
    interpolate,
    motion,
    recheck,
    retreat,
)
from cageopt.proofs.result import Method, Proof, Reason, Verdict
from cageopt.proofs.rrt_connect import rrt_connect, shortcut

#: ``collision_test(hand, theta, obj, grow)``: a test ``collides(pose) -> bool`` of
#: the object grown by ``grow`` [m] against the hand at θ̄ (the caller's, e.g. fcl).
CollisionTest = Callable[[AnyHand, FloatArray, CageObject, float], Callable[[Pose], bool]]
#: Random shortcuts tried on a found path.
SHORTCUTS = 60


@dataclass(frozen=True)
class PlannerDetails:
    """The escape planner's numbers (the counts of a restarted search summed
    over its runs, :func:`restarted`).

    Attributes:
        start_clearance: clearance lower bound of the start pose [m].
        iterations: RRT-Connect iterations run.
        nodes: (start tree, goal tree) sizes.
        collision_checks: poses checked with the collision test.
        recheck_evaluations: clearance bounds computed by the dense re-check.
        recheck_failed: a planner path the re-check refused (in any run).
        seed: of the sampler (of the last run).
        runs: searches run, each with the next seed.
    """

    start_clearance: float
    iterations: int = 0
    nodes: tuple[int, int] = (0, 0)
    collision_checks: int = 0
    recheck_evaluations: int = 0
    recheck_failed: bool = False
    seed: int = 0
    runs: int = 1

    def summary(self, proof: Proof) -> str:
        found = "an escape, re-checked" if proof.verdict is Verdict.ESCAPES else "no escape"
        runs = f" over {self.runs} runs" if self.runs > 1 else ""
        return (f"{found} in {self.iterations} iterations{runs} (trees {self.nodes[0]}+"
                f"{self.nodes[1]} nodes)")

    def to_json(self, proof: Proof) -> dict[str, Any]:
        return {"start_clearance": self.start_clearance, "path_clearance": proof.path_clearance,
                "iterations": self.iterations, "nodes": list(self.nodes),
                "collision_checks": self.collision_checks,
                "recheck_evaluations": self.recheck_evaluations,
                "recheck_failed": self.recheck_failed, "interrupted": proof.interrupted,
                "seed": self.seed, "runs": self.runs}


class _Poses:
    """SE(3) as the RRT-Connect's space: states are (7,) position and
    quaternion; the distance is the point-motion bound δ."""

    def __init__(self, hand: AnyHand, theta: FloatArray, obj: CageObject, resolution: float,
                 collides: Callable[[Pose], bool]) -> None:
        self.collides = collides
        self.rho = obj.reach
        self.eps = resolution
        self.step = max(4.0 * resolution, 0.25 * self.rho)
        self.partial: float | None = resolution
        self.hub, reach = HandShape.of(hand, theta).bounding_sphere()
        self.escape_radius = reach + self.rho + resolution
        self.checks = 0

    @staticmethod
    def state(pose: State) -> FloatArray:
        return np.concatenate([pose.p, pose.q])

    @staticmethod
    def pose(state: FloatArray) -> State:
        return State(state[:3].copy(), state[3:].copy())

    def free(self, state: State) -> bool:
        self.checks += 1
        return not self.collides(Pose(state.p, state.q))

    def free_part(self, a: FloatArray, b: FloatArray) -> float:
        start, end = self.pose(a), self.pose(b)
        count = max(1, math.ceil(motion(start, end, self.rho) / self.eps))
        for k in range(1, count + 1):
            if not self.free(interpolate(start, end, k / count)):
                return (k - 1) / count
        return 1.0

    def sample(self, rng: np.random.Generator) -> FloatArray:
        box = self.escape_radius + self.step
        return np.concatenate([self.hub + rng.uniform(-box, box, 3),
                               random_quaternions(rng, 1)[0]])

    def distances(self, state: FloatArray, states: FloatArray) -> FloatArray:
        return (np.linalg.norm(states[:, :3] - state[:3], axis=1)
                + self.rho * rotation_angle(state[3:], states[:, 3:]))

    def interpolate(self, a: FloatArray, b: FloatArray, s: float) -> FloatArray:
        return self.state(interpolate(self.pose(a), self.pose(b), s))

    def escaped(self, state: FloatArray) -> bool:
        return float(np.linalg.norm(state[:3] - self.hub)) > self.escape_radius


def _start_clearance(bound: ClearanceBound, start: Pose, resolution: float) -> float:
    """The start's clearance bound [m], tighter near contact."""
    start_c = -math.inf
    for tolerance in (resolution / 8.0, resolution / 800.0, CONTACT_ACCURACY):
        start_c = bound(start, tolerance)
        if start_c > 0.0:
            break
    return start_c


def _backed_off(shape: HandShape, obj: CageObject, start: Pose, start_c: float,
                resolution: float, given: ClearanceBound | None) -> tuple[list[State], float]:
    """Proven-free translations up the clearance's gradient from the start until
    the clearance reaches half the resolution (:func:`.paths.retreat`): the
    states from the start, and the clearance bound of the last."""
    q = np.array(start.quaternion, dtype=float)
    bound = _bound(shape, obj, given)

    def clearance(points: FloatArray, tolerance: float) -> FloatArray:
        return np.array([bound(Pose(p, q), tolerance) for p in points])

    def proven(p: FloatArray, there: FloatArray, tolerance: float) -> bool:
        value, _ = recheck(shape, obj, [State(p, q), State(there, q)], obj.reach, tolerance,
                           given)
        return value > 0.0

    def accuracy(c: float) -> float:
        return max(min(resolution / 8.0, c / 4.0), CONTACT_ACCURACY)

    points, root_c = retreat(clearance, proven, np.array(start.position, float), start_c,
                             0.5 * resolution, accuracy, resolution / 8.0)
    return [State(p, q.copy()) for p in points], root_c


def _bound(shape: HandShape, obj: CageObject, given: ClearanceBound | None) -> ClearanceBound:
    """The clearance bound given, else :func:`.paths.clearance_bound` of the object."""
    if given is not None:
        return given
    return lambda pose, tolerance: clearance_bound(shape, obj, pose, tolerance)


def plan_escape(hand: AnyHand, theta: FloatArray, obj: CageObject, start: Pose, *,
                resolution: float, budget: int, collision: CollisionTest, seed: int = 0,
                progress: Callable[[str], None] | None = None,
                deadline: float | None = None,
                clearance: ClearanceBound | None = None) -> Proof:
    """Look for an escape of ``obj`` from ``start`` with the hand at θ̄ (L,) [rad]:
    ``escapes`` with a re-checked path, or ``unknown`` (finding none proves nothing).

    Args:
        resolution: ε [m], the largest point motion between collision checks
            (shrunk to the start's clearance when that is smaller).
        budget: RRT-Connect iterations.
        collision: the collision test (:data:`CollisionTest`).
        seed: of the random sampler.
        progress: called with a line of text every few seconds.
        deadline: a :func:`~.budget.clock` reading [s] that ends the search
            (``unknown``, reason ``time``).
        clearance: the re-check's clearance bound, for an object that
            :func:`.paths.clearance_bound` does not know (a mesh).
    """
    began = time.perf_counter()
    theta = np.asarray(theta, dtype=float)
    shape = HandShape.of(hand, theta)
    details: dict[str, Any] = {"start_clearance": -math.inf, "seed": seed}

    def proof(verdict: Verdict, reason: Reason | None, eps: float,
              path: Sequence[State] = (), clearance: float | None = None) -> Proof:
        return Proof(verdict, Method.SE3_RRT_CONNECT, eps, PlannerDetails(**details),
                     tuple(s.pose() for s in path), clearance, reason=reason,
                     time_s=time.perf_counter() - began)

    try:
        details["start_clearance"] = start_c = _start_clearance(_bound(shape, obj, clearance),
                                                                start, resolution)
        if start_c <= 0.0:  # touching or penetrating: nothing to plan from
            return proof(Verdict.UNKNOWN, Reason.START_COLLIDES, resolution)
        # Near contact the planner's grown model would collide at once: back off first.
        prefix, root_c = _backed_off(shape, obj, start, start_c, resolution, clearance)
        # Steps no finer than a quarter of the resolution (else a wedged start costs a
        # fortune); near the root the planner's checks are then no guarantee, but
        # the re-check below is.
        eps = max(min(resolution, root_c), 0.25 * resolution)
        space = _Poses(hand, theta, obj, eps, collision(hand, theta, obj, 0.5 * eps))
        goals = [space.state(State(space.hub + (space.escape_radius + eps) * d, prefix[-1].q))
                 for d in np.concatenate([np.eye(3), -np.eye(3)])]

        def shown(iterations: int, starts: int, ends: int) -> None:
            if progress is not None:
                progress(f"RRT-Connect: {iterations}/{budget} iterations, trees "
                         f"{starts}+{ends} nodes")

        rng = np.random.default_rng(seed)
        time_limit = math.inf if deadline is None else deadline - clock()
        search = rrt_connect(space, [space.state(prefix[-1])], goals, rng=rng,
                             max_iterations=budget, time_limit=time_limit,
                             reached=space.escaped, progress=shown)
        details.update(iterations=search.iterations, nodes=search.nodes)
        details["collision_checks"] = space.checks
        if search.interrupted:
            return proof(Verdict.INTERRUPTED, None, eps)
        if search.path is None:
            return proof(Verdict.UNKNOWN, Reason.NOT_FOUND if search.iterations >= budget
                         else Reason.TIME, eps)
        return _finish(shape, obj, space, search.path, prefix, start_c, rng, details, proof,
                       clearance)
    except KeyboardInterrupt:
        return proof(Verdict.INTERRUPTED, None, resolution)


def _finish(shape: HandShape, obj: CageObject, space: _Poses, found: list[FloatArray],
            prefix: list[State], start_c: float, rng: np.random.Generator,
            details: dict[str, Any], proof: Any, given: ClearanceBound | None) -> Proof:
    """Leave radially, shortcut, and re-check the planner's path."""
    last = found[-1]
    away = last[:3] - space.hub
    away = away / max(float(np.linalg.norm(away)), DEGENERATE)
    exit_state = np.concatenate([space.hub + away * 1.5 * (space.escape_radius + space.eps),
                                 last[3:]])
    found = shortcut([*found, exit_state], lambda a, b: space.free_part(a, b) == 1.0, rng,
                     SHORTCUTS)
    path = [space.pose(s) for s in found]
    details["collision_checks"] = space.checks
    # The retreat was proven with tighter bounds; the rest is re-checked here.
    clearance, evaluations = recheck(shape, obj, path, space.rho, space.eps / 8.0, given)
    details.update(recheck_evaluations=evaluations, recheck_failed=not clearance > 0.0)
    if not clearance > 0.0:
        return proof(Verdict.UNKNOWN, Reason.NOT_FOUND, space.eps)
    return proof(Verdict.ESCAPES, None, space.eps, prefix[:-1] + path, min(clearance, start_c))


def restarted(runs: Sequence[Proof]) -> Proof:
    """The last of a search's runs (:func:`plan_escape` from the same start,
    each with the next seed) with its numbers summed over them all: iterations,
    tree nodes, collision checks, re-check evaluations, runs and wall time [s];
    a path the re-check refused in any run is reported."""
    planned = [p.details for p in runs if isinstance(p.details, PlannerDetails)]
    assert len(planned) == len(runs)
    details = replace(planned[-1], iterations=sum(d.iterations for d in planned),
                      nodes=(sum(d.nodes[0] for d in planned), sum(d.nodes[1] for d in planned)),
                      collision_checks=sum(d.collision_checks for d in planned),
                      recheck_evaluations=sum(d.recheck_evaluations for d in planned),
                      recheck_failed=any(d.recheck_failed for d in planned),
                      runs=sum(d.runs for d in planned))
    return replace(runs[-1], details=details, time_s=sum(p.time_s for p in runs))


__all__ = ["CollisionTest", "PlannerDetails", "plan_escape", "restarted"]
