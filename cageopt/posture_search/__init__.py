"""Caging postures of a hand written finger by finger, found by a
derivative-free search and judged by the prover (docs/hands.md).

The paper's conditions hold for its symmetric hand alone; for any other hand
the search maximises a *gap score* generalising them, and every candidate it
ranks is handed to the prover (:func:`cageopt.verify.verify`): only a proof
makes a cage. The score of a sphere of radius r at joint angles θ̄ is

    min(r − opening(θ̄), clearance(θ̄) − clearance_min)   [m]

* ``opening``: half the largest gap between neighbouring fingers (their
  joints at the same level, 2 … L+1, less both capsule radii; the paper's
  d_j of eq. (11)), or the fingertips' opening (the largest distance of a
  tip from the tips' centroid less its radius, the paper's r_c of eq. (14)),
  whichever is larger;
* ``clearance``: the sphere's clearance at its best height on the vertical
  through the palm's centroid among the heights inside the cage surface
  (winding number, :mod:`cageopt.enclosure`; exact clearances,
  :meth:`HandShape.sphere_clearance`).

Starts: every finger at the same angles on a grid (when the fingers have the
same joints), the problem's start and seeded random postures; the best are
refined by a compass search (each coordinate ± a step, halved when nothing
improves), then proven best first.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from cageopt import progress
from cageopt._validate import FloatArray
from cageopt.enclosure import cage_surface, winding_numbers
from cageopt.errors import UnsupportedProblemError
from cageopt.exit_codes import ExitCode
from cageopt.geometry import HandShape
from cageopt.hand_model import HandModel
from cageopt.objects import IDENTITY_QUATERNION, Pose, Sphere
from cageopt.problem import Problem
from cageopt.proofs import Verdict
from cageopt.verify import VerifyReport, verify

#: Heights scanned for the sphere's placement.
HEIGHTS = 40
#: Grid values per joint of the shared-angle starts.
GRID = 5
#: Random starts.
RANDOM_STARTS = 64
#: Starts refined, and candidates proven at most.
REFINED, PROVEN = 4, 8
#: The clearance [m] a placement outside the cage surface counts as at most.
_OUTSIDE = -1.0
#: First and last step of the compass search [rad].
FIRST_STEP, LAST_STEP = 0.1, 5e-3


class SearchStatus(StrEnum):
    """How a search ended."""

    CAGED = "caged"  #: a candidate proven caged
    NOT_PROVEN = "not-proven"  #: no candidate proven caged
    INTERRUPTED = "interrupted"

    @property
    def exit_code(self) -> ExitCode:
        if self is SearchStatus.INTERRUPTED:
            return ExitCode.INTERRUPTED
        return ExitCode.answer(self is SearchStatus.CAGED)


@dataclass(frozen=True)
class Candidate:
    """A posture the search ranked: θ̄ (C,) [rad], the sphere's pose, its gap
    score [m] and clearance [m] (module docstring)."""

    theta: FloatArray
    pose: Pose
    score: float
    clearance: float


@dataclass(frozen=True)
class SearchResult:
    """The search's answer.

    Attributes:
        status: caged (proven), not proven, or interrupted.
        candidate: the proven cage, or else the best-scored candidate (None if
            interrupted before any).
        report: the prover's report on ``candidate`` (None if it was not proven).
        proven: how many candidates were handed to the prover.
        evaluations: gap scores computed.
        time_s: wall time [s].
    """

    status: SearchStatus
    candidate: Candidate | None
    report: VerifyReport | None
    proven: int
    evaluations: int
    time_s: float

    found_by = "search"

    @property
    def caged(self) -> bool:
        return self.status is SearchStatus.CAGED

    @property
    def interrupted(self) -> bool:
        return self.status is SearchStatus.INTERRUPTED

    @property
    def theta(self) -> FloatArray | None:
        return None if self.candidate is None else self.candidate.theta

    @property
    def object_pose(self) -> Pose | None:
        return None if self.candidate is None else self.candidate.pose

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``cageopt solve --json`` for such a hand."""
        c, report = self.candidate, self.report
        return {
            "caged": self.caged, "status": self.status.value, "found_by": self.found_by,
            "theta": None if c is None else c.theta.tolist(),
            "object_pose": None if c is None else c.pose.to_json(),
            "gap_score": None if c is None else c.score,
            "clearance": None if c is None else c.clearance,
            "proof": None if report is None else report.to_json(),
            "proven": self.proven, "evaluations": self.evaluations,
            "interrupted": self.interrupted, "time_s": self.time_s,
        }


class _Scorer:
    """The gap score of one problem's hand and sphere (module docstring)."""

    def __init__(self, problem: Problem) -> None:
        hand, sphere = problem.hand, problem.object
        assert isinstance(hand, HandModel) and isinstance(sphere, Sphere)
        self.hand, self.radius = hand, float(sphere.radius)
        self.clearance_min = float(problem.clearance_min)
        self.radii = np.array([f.radius for f in hand.digits])
        self.link_radii = hand.link_radii
        self.axis = hand.palm.mean(axis=0)
        top = hand.reach + 2.0 * self.radius
        self.heights = np.linspace(0.0, top, HEIGHTS)
        self.evaluations = 0

    def candidate(self, theta: FloatArray) -> Candidate:
        self.evaluations += 1
        joints = self.hand.joint_positions(theta)  # (N, L+1, 3)
        shape = HandShape(joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3),
                          float(self.link_radii.max()), self.hand.palm, self.link_radii)
        centres = self.axis + np.outer(self.heights, [0.0, 0.0, 1.0])
        clearances = shape.sphere_clearance(centres, self.radius)
        # Only heights inside the cage surface compete: outside, the largest
        # clearance is far from the hand.
        inside = np.abs(winding_numbers(centres, cage_surface(joints))) > 0.5
        clearances = np.where(inside, clearances, np.minimum(clearances, _OUTSIDE))
        best = int(np.argmax(clearances))
        pose = Pose(centres[best], np.array(IDENTITY_QUATERNION))
        neighbours = np.roll(joints, -1, axis=0)
        pair_radii = self.radii + np.roll(self.radii, -1)
        gaps = (np.linalg.norm(joints[:, 1:] - neighbours[:, 1:], axis=2)
                - pair_radii[:, None])
        tips = joints[:, -1]
        tip_opening = np.linalg.norm(tips - tips.mean(axis=0), axis=1) - self.radii
        opening = max(0.5 * float(gaps.max()), float(tip_opening.max()))
        clearance = float(clearances[best])
        score = min(self.radius - opening, clearance - self.clearance_min)
        return Candidate(theta, pose, score, clearance)


def _starts(problem: Problem, seed: int) -> list[FloatArray]:
    """Shared-angle grid postures, the problem's start and random postures (C,) [rad]."""
    hand = problem.hand
    assert isinstance(hand, HandModel)
    limits = hand.coordinate_limits
    rng = np.random.default_rng(seed)
    starts = [np.asarray(problem.start_theta, dtype=float)]
    joints = {f.joints for f in hand.digits}
    if hand.coupling is None and len(joints) == 1:
        per_finger = np.split(limits, hand.fingers)
        lower = np.max([part[:, 0] for part in per_finger], axis=0)
        upper = np.min([part[:, 1] for part in per_finger], axis=0)
        if np.all(lower <= upper):
            axes = [np.linspace(lo, hi, GRID) for lo, hi in zip(lower, upper, strict=True)]
            for point in np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes)):
                starts.append(np.tile(point, hand.fingers))
    starts += list(rng.uniform(limits[:, 0], limits[:, 1], (RANDOM_STARTS, len(limits))))
    return starts


def _refine(scorer: _Scorer, start: Candidate, limits: FloatArray) -> Candidate:
    """A compass search from ``start``: the best gap score within the limits."""
    best, step = start, FIRST_STEP
    while step >= LAST_STEP:
        improved = False
        for k in range(len(best.theta)):
            for sign in (1.0, -1.0):
                theta = best.theta.copy()
                theta[k] = np.clip(theta[k] + sign * step, limits[k, 0], limits[k, 1])
                trial = scorer.candidate(theta)
                if trial.score > best.score:
                    best, improved = trial, True
        if not improved:
            step *= 0.5
    return best


def searchable(problem: Problem) -> None:
    """UnsupportedProblemError unless the search can take ``problem``."""
    if not isinstance(problem.hand, HandModel) or not isinstance(problem.object, Sphere):
        raise UnsupportedProblemError("object.shape: the posture search cages spheres with "
                                      "hands written finger by finger")
    if problem.position is not None:
        raise UnsupportedProblemError("object.position: the posture search places the sphere "
                                      "itself, on the vertical through the palm's centroid")


def search_cage(problem: Problem, *, seed: int = 0) -> SearchResult:
    """A proven caging posture of ``problem``'s hand about its sphere (module
    docstring), or the best candidate and why it is not one."""
    began = time.perf_counter()
    searchable(problem)
    assert isinstance(problem.hand, HandModel)
    scorer = _Scorer(problem)
    limits = problem.hand.coordinate_limits
    ranked: list[Candidate] = []
    proven, report = 0, None
    try:
        with progress.step("scoring starts"):
            scored = sorted((scorer.candidate(t) for t in _starts(problem, seed)),
                            key=lambda c: -c.score)
        with progress.step("refining"):
            for k, start in enumerate(scored[:REFINED]):
                progress.count(k, REFINED, "starts")
                ranked.append(_refine(scorer, start, limits))
        ranked.sort(key=lambda c: -c.score)
        with progress.step("proving"):
            for candidate in ranked[:PROVEN]:
                if candidate.clearance <= 0.0:
                    continue
                proven += 1
                report = verify(problem, candidate.theta, candidate.pose)
                if report.verdict is Verdict.CAGED:
                    return SearchResult(SearchStatus.CAGED, candidate, report, proven,
                                        scorer.evaluations, time.perf_counter() - began)
                if report.verdict is Verdict.INTERRUPTED:
                    raise KeyboardInterrupt
    except KeyboardInterrupt:
        return SearchResult(SearchStatus.INTERRUPTED, ranked[0] if ranked else None, None,
                            proven, scorer.evaluations, time.perf_counter() - began)
    best = ranked[0] if ranked else None
    return SearchResult(SearchStatus.NOT_PROVEN, best, None, proven, scorer.evaluations,
                        time.perf_counter() - began)


__all__ = ["Candidate", "SearchResult", "SearchStatus", "search_cage", "searchable"]
