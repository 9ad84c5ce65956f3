"""Plans for the hands other than the paper's: hands written finger by finger
(:class:`cageopt.hand_model.HandModel`) and chains of bodies read from an MJCF
file (:class:`cageopt.serial_hand.SerialHand`).

**The goal.** The posture search (:func:`cageopt.posture_search.search_cage`)
proposes the cage and the prover (:func:`cageopt.verify.verify`) proves it;
without a proof there is no goal and no plan. The paper's RRT, which grows at
random until a node passes its sufficient conditions, has no such test for
these hands (the conditions are the symmetric hand's, and a proof per node is
far too dear), so ``method = "rrt"`` grows RRT-Connect
(:func:`~cageopt.planners.connect.rrt_connect`) from ``start.theta`` to the
proven cage, and ``"optimise"`` tries the straight joint-space segment first.

**The bodies.** The state-validity test is the hand's own bodies
(:func:`cageopt.collision.bodies_at`) against the object at its fixed pose:
every capsule, and the palm face. A chain-of-bodies hand's capsules stand for
the file's geoms from the inside (a box by the largest capsule along its
longest axis, :mod:`cageopt.mjcf.serial`), which is right for a proof of
caging but not for a path: each moving capsule is grown by its
:attr:`~cageopt.serial_hand.SerialHand.excess`, so that it contains its geom.
The palm's bodies do not move relative to the object: the path leaves the
palm's clearance as it is at the start (the palm face and the palm's inner
capsules are checked; the palm's own boxes are the placement's, as in
``simulate``).

**The motion bound.** Joint j turns every body beyond it about its axis, and
a point at distance ρ from the axis moves ρ per radian. With W_j an upper
bound on that distance over every posture, a straight joint-space step Δθ̄
moves each joint by |(C Δθ̄)_j| (C the coupling: joints = C θ̄) and every
point of finger i by at most

    D(Δθ̄) = max_i Σ_{j ∈ i} W_j |(C Δθ̄)_j|   [m].

A finger written finger by finger turns about joint j at its joint point:
W_j is the length of the links beyond it (an abduction joint's the whole
finger). A chain-of-bodies link m turns about the line through its frame's
``anchor``; the origin of each later link k lies within |position_k| +
2 |anchor_k| of the one before it (the joint moves the frame by the anchor's
rotation, at most twice its length), so every capsule point of link k ≥ m is
within |anchor_m| + Σ_{m<i≤k} (|position_i| + 2 |anchor_i|) + |x| of the axis,
x its farthest end point in link k's frame. A configuration of clearance d
keeps every configuration within D < d clear, and
:func:`~cageopt.planners.motion.certified_walk` proves each edge with that.

As in the paper (Sec. V), a path is checked between hand and object; the
hand's self-contacts are the file's (an MJCF hand collides with itself only
through its explicit pairs).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from cageopt import progress as report
from cageopt._validate import FloatArray
from cageopt.collision import bodies_at, clearance, real_growth
from cageopt.hand_model import HandModel
from cageopt.objects import Pose
from cageopt.planners.connect import rrt_connect
from cageopt.planners.motion import certified_walk, certified_walk_path, path_length
from cageopt.planners.result import PlanResult, PlanStats, PlanStatus
from cageopt.planners.rrt import Progress, RRTOptions
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand
from cageopt.verify import VerifyReport

#: The hands this module plans for.
OtherHand = HandModel | SerialHand


def lever_arms(hand: OtherHand) -> tuple[FloatArray, np.ndarray]:
    """(J,) W_j [m/rad] of every joint, finger by finger, and (J,) the finger
    each joint belongs to (module docstring)."""
    arms: list[float] = []
    fingers: list[int] = []
    digits: tuple[Any, ...] = hand.digits
    for i, finger in enumerate(digits):
        if isinstance(hand, SerialHand):
            arms += _chain_arms(finger.links)
        else:
            lengths = np.asarray(finger.link_lengths, dtype=float)
            tails = np.cumsum(lengths[::-1])[::-1]
            arms += ([float(tails[0])] if finger.abduction else []) + [float(t) for t in tails]
        fingers += [i] * finger.joints
    return np.asarray(arms, dtype=float), np.asarray(fingers, dtype=int)


def _chain_arms(links: Any) -> list[float]:
    """W of each jointed link of a chain of bodies, base to tip."""
    def farthest(link: Any) -> float:
        ends = np.concatenate([link.starts, link.ends])
        return float(np.linalg.norm(ends, axis=1).max()) if len(ends) else 0.0

    arms = []
    for m, link in enumerate(links):
        if link.axis is None:
            continue
        reach, chain = farthest(link), 0.0
        for later in links[m + 1:]:
            chain += float(np.linalg.norm(later.position) + 2.0 * np.linalg.norm(later.anchor))
            reach = max(reach, chain + farthest(later))
        arms.append(float(np.linalg.norm(link.anchor)) + reach)
    return arms


@dataclass(frozen=True)
class HandMotion:
    """The motion bound D(Δθ̄) of a hand (module docstring).

    Attributes:
        arms: (J,) every joint's W_j [m/rad].
        fingers: (J,) the finger of each joint.
        coupling: (J, C) joints = coupling @ θ̄, or None (every joint a coordinate).
    """

    arms: FloatArray
    fingers: np.ndarray
    coupling: FloatArray | None

    @classmethod
    def of(cls, hand: OtherHand) -> HandMotion:
        arms, fingers = lever_arms(hand)
        return cls(arms, fingers, hand.coupling)

    def bound(self, delta: FloatArray) -> float:
        """D(Δθ̄) [m] of a joint-space step Δθ̄ (C,) [rad]."""
        delta = np.asarray(delta, dtype=float)
        joints = delta if self.coupling is None else self.coupling @ delta
        return float(np.bincount(self.fingers, self.arms * np.abs(joints)).max())


class HandClearance:
    """θ̄ ↦ the clearance [m] of the hand's bodies (moving capsules grown to
    contain their geoms) from the object at ``pose``; ``states`` counts calls."""

    def __init__(self, problem: Problem, pose: Pose) -> None:
        self.hand, self.obj, self.pose = problem.hand, problem.object, pose
        self.grow = real_growth(problem.hand)
        self.states = 0

    def __call__(self, theta: FloatArray) -> float:
        self.states += 1
        bodies = bodies_at(self.hand, theta, self.grow)
        return clearance(self.hand, np.zeros((0, 1, 3)), self.obj, self.pose, bodies)[0]


@dataclass(frozen=True)
class ProvenGoal:
    """A plan's goal for these hands: θ̄ (C,) [rad] proven caged by ``report``
    (:func:`cageopt.verify.verify`), proposed by ``found_by``."""

    theta: FloatArray
    report: VerifyReport
    found_by: str | None

    @property
    def caged(self) -> bool:
        return self.report.caged

    @property
    def hints(self) -> tuple[str, ...]:
        return ()

    def to_json(self) -> dict[str, Any]:
        return {"theta": [float(v) for v in self.theta], "margin": None, "clearance": None,
                "object_pose": self.report.object_pose.to_json(), "found_by": self.found_by,
                "proof": self.report.to_json()}


def plan_hand(problem: Problem, method: str, seed: int, options: RRTOptions,
              object_pose: Pose | None, progress: Progress | None = None) -> PlanResult:
    """A proven cage of ``problem``'s hand and a path to it from ``start.theta``
    whose every edge is proven free (module docstring); ``object_pose`` fixes
    the object's pose (default the problem's); ``progress`` as the paper's
    RRT's, from the RRT-Connect approach."""
    from cageopt.posture_search import search_cage  # the gap program's CasADi only when needed

    started = time.perf_counter()
    if object_pose is not None:
        problem = replace(problem, position=object_pose.position,
                          quaternion=object_pose.quaternion)
    start = np.asarray(problem.start_theta, dtype=float)
    with report.step("the posture search"):
        found = search_cage(problem, seed=seed)
    extra: dict[str, object] = {"search_time_s": found.time_s, "search_evaluations":
                                found.evaluations, "found_by": found.found_by, "seed": seed}
    candidate = found.candidate
    if not found.caged or candidate is None or found.report is None:
        status = PlanStatus.INTERRUPTED if found.interrupted else PlanStatus.NO_CAGE
        pose = candidate.pose if candidate is not None else Pose(np.zeros(3))
        return PlanResult(status, method, start[None], None, pose,
                          PlanStats(time_s=time.perf_counter() - started, extra=extra))
    goal = ProvenGoal(candidate.theta, found.report, found.found_by)
    return _approach(problem, method, seed, options, goal, started, extra, progress)


def _approach(problem: Problem, method: str, seed: int, options: RRTOptions, goal: ProvenGoal,
              started: float, extra: dict[str, object],
              progress: Progress | None = None) -> PlanResult:
    """The path from ``start.theta`` to the proven ``goal``: the straight
    segment (``optimise``) or RRT-Connect, each edge proven free, and the whole
    path proven once more."""
    entered = time.perf_counter()
    hand, pose = problem.hand, goal.report.object_pose
    assert isinstance(hand, HandModel | SerialHand)
    gap, motion = HandClearance(problem, pose), HandMotion.of(hand)
    start, end = np.asarray(problem.start_theta, dtype=float), goal.theta
    step = hand.finger_radius

    def edge_free(a: FloatArray, b: FloatArray) -> bool:
        return certified_walk(gap, motion.bound, step, a, b).free

    def result(status: PlanStatus, path: FloatArray, iterations: int = 0, nodes: int = 0,
               **more: object) -> PlanResult:
        now = time.perf_counter()
        stats = PlanStats(iterations=iterations, nodes=nodes, collision_checks=gap.states,
                          proofs=1, time_s=now - started,
                          path_length=path_length(path),
                          extra={**extra, "approach_time_s": now - entered, **more})
        if status is PlanStatus.CAGED:
            check = certified_walk_path(HandClearance(problem, pose), motion.bound, step, path)
            stats = replace(stats, path_certified=check.free,
                            path_min_clearance=check.min_clearance,
                            verify_time_s=time.perf_counter() - now)
            if not check.free:  # every edge was proven: a failure here is a bug
                status = PlanStatus.PATH_NOT_CERTIFIED
        return PlanResult(status, method, path, goal, pose, stats)

    if gap(start) <= 0.0:
        return result(PlanStatus.START_IN_COLLISION, start[None])
    if method == "optimise" and edge_free(start, end):
        return result(PlanStatus.CAGED, np.array([start, end]), approach="straight")
    limits = hand.coordinate_limits
    try:
        with report.step("approach path (RRT-Connect)"):
            found = rrt_connect(start, end, edge_free, limits[:, 0], limits[:, 1],
                                rng=np.random.default_rng(seed), step_size=options.step_size,
                                max_iterations=options.max_iterations,
                                time_limit=options.time_limit, progress=progress)
    except KeyboardInterrupt:
        return result(PlanStatus.INTERRUPTED, start[None])
    more = {"approach": "rrt_connect", "connect_edge_checks": found.edge_checks}
    if found.path is None:
        return result(PlanStatus.NO_PATH_WITHIN_BUDGET, start[None], found.iterations,
                      found.nodes, **more)
    return result(PlanStatus.CAGED, found.path, found.iterations, found.nodes, **more)


__all__ = ["HandClearance", "HandMotion", "OtherHand", "ProvenGoal", "lever_arms", "plan_hand"]
