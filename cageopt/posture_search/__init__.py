"""Caging postures of a hand written finger by finger, proposed by the
optimiser or by a derivative-free search and judged by the prover
(docs/hands.md).

The paper's conditions hold for its symmetric hand alone. For any other hand
the optimiser (:mod:`cageopt.nlp.fingers`) maximises the margin of the same
gap conditions generalised to neighbouring fingers, from the best-scored
starts; when none of its candidates is proven, a compass search (each
coordinate ± a step, halved when nothing improves) maximises the *gap score*
below from the same starts. Every candidate goes to the prover
(:func:`cageopt.verify.verify`), best first: only a proof makes a cage, and
the result says which of the two proposed it. The gap score of a sphere of
radius r at joint angles θ̄ is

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
same joints), the problem's start and seeded random postures.

A chain-of-bodies hand (an MJCF file's, :class:`cageopt.serial_hand.SerialHand`)
has no finger chains for the gap program: the search alone proposes, scored
by a coarse escape threshold about the problem's position
(:mod:`cageopt.posture_search.serial`); its starts add every coordinate at
one fraction of its range (GRID fractions from open to closed). Its torus
has a search of its own (:mod:`cageopt.posture_search.ring`: a pinch, the
ring threaded on it).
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
from cageopt.objects import IDENTITY_QUATERNION, Pose, Sphere, Torus
from cageopt.problem import Problem
from cageopt.proofs import Verdict
from cageopt.serial_hand import SerialHand
from cageopt.verify import VerifyReport, verify

#: Heights scanned for the sphere's placement.
HEIGHTS = 40
#: Grid values per joint of the shared-angle starts.
GRID = 5
#: Random starts.
RANDOM_STARTS = 64
#: Starts the optimiser solves from, starts the search refines, candidates proven
#: at most (of each).
OPTIMISED, REFINED, PROVEN = 4, 4, 8
#: The clearance [m] a placement outside the cage surface counts as at most.
_OUTSIDE = -1.0
#: The deadline of each candidate's proof for a serial hand [s].
PROOF_TIME = 20.0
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
        found_by: ``"optimiser"`` or ``"search"``: which proposed the proven
            cage (None without one).
    """

    status: SearchStatus
    candidate: Candidate | None
    report: VerifyReport | None
    proven: int
    evaluations: int
    time_s: float
    found_by: str | None = None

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


class _SerialCandidates:
    """Candidates of a serial hand, scored by :class:`SerialScorer`."""

    def __init__(self, problem: Problem) -> None:
        from cageopt.posture_search.serial import SerialScorer

        self.scorer = SerialScorer(problem)

    @property
    def evaluations(self) -> int:
        return self.scorer.evaluations

    def candidate(self, theta: FloatArray) -> Candidate:
        pose, score, clearance = self.scorer.score(theta)
        return Candidate(theta, pose, score, clearance)

    def centred(self, candidate: Candidate) -> Candidate:
        """The candidate with its sphere moved to the most clearance nearby."""
        pose, clearance = self.scorer.centred(candidate.theta, candidate.pose.position)
        return Candidate(candidate.theta, pose, candidate.score, clearance)


Scorer = _Scorer | _SerialCandidates


def _starts(problem: Problem, seed: int) -> list[FloatArray]:
    """Shared-angle grid postures, the problem's start and random postures (C,) [rad]."""
    hand = problem.hand
    assert isinstance(hand, HandModel | SerialHand)
    limits = hand.coordinate_limits
    rng = np.random.default_rng(seed)
    starts = [np.asarray(problem.start_theta, dtype=float)]
    if isinstance(hand, SerialHand):  # one closing fraction for every coordinate
        starts += [limits[:, 0] + t * (limits[:, 1] - limits[:, 0])
                   for t in np.linspace(0.0, 1.0, GRID)]
    joints = {f.joints for f in hand.digits}
    if isinstance(hand, HandModel) and hand.coupling is None and len(joints) == 1:
        per_finger = np.split(limits, hand.fingers)
        lower = np.max([part[:, 0] for part in per_finger], axis=0)
        upper = np.min([part[:, 1] for part in per_finger], axis=0)
        if np.all(lower <= upper):
            axes = [np.linspace(lo, hi, GRID) for lo, hi in zip(lower, upper, strict=True)]
            for point in np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes)):
                starts.append(np.tile(point, hand.fingers))
    starts += list(rng.uniform(limits[:, 0], limits[:, 1], (RANDOM_STARTS, len(limits))))
    return starts


def _refine(scorer: Scorer, start: Candidate, limits: FloatArray) -> Candidate:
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
    if isinstance(problem.hand, SerialHand) and isinstance(problem.object, Torus):
        if problem.position is not None:  # the ring's own search (:mod:`.ring`) places it
            raise UnsupportedProblemError("object.position: the ring search of a serial hand "
                                          "places the ring itself, on a pinch")
        return
    if (not isinstance(problem.hand, HandModel | SerialHand)
            or not isinstance(problem.object, Sphere)):
        raise UnsupportedProblemError("object.shape: the posture search cages spheres with "
                                      "hands written finger by finger or read from MJCF")
    if isinstance(problem.hand, SerialHand):
        if problem.position is None:
            raise UnsupportedProblemError("object.position: the posture search of a serial "
                                          "hand cages the sphere where the problem puts it")
    elif problem.position is not None:
        raise UnsupportedProblemError("object.position: the posture search places the sphere "
                                      "itself, on the vertical through the palm's centroid")


class _Run:
    """What a search has done so far: candidates ranked, proofs run."""

    def __init__(self, problem: Problem, scorer: Scorer) -> None:
        self.problem, self.scorer = problem, scorer
        self.began = time.perf_counter()
        self.best: Candidate | None = None
        self.proven = 0
        # A real hand's unknowns can take long: each proof gets a deadline.
        self.time_limit = PROOF_TIME if isinstance(problem.hand, SerialHand) else None

    def result(self, status: SearchStatus, candidate: Candidate | None = None,
               report: VerifyReport | None = None, found_by: str | None = None
               ) -> SearchResult:
        return SearchResult(status, candidate or self.best, report, self.proven,
                            self.scorer.evaluations, time.perf_counter() - self.began,
                            found_by)

    def prove(self, candidates: list[Candidate], found_by: str) -> SearchResult | None:
        """The first of ``candidates`` (best score first) the prover proves caged."""
        for candidate in sorted(candidates, key=lambda c: -c.score)[:PROVEN]:
            if self.best is None or candidate.score > self.best.score:
                self.best = candidate
            if candidate.clearance <= 0.0:
                continue
            self.proven += 1
            progress.note(f"proving a candidate of gap score {candidate.score * 1e3:.2f} mm")
            report = verify(self.problem, candidate.theta, candidate.pose,
                            time_limit=self.time_limit)
            if report.verdict is Verdict.CAGED:
                return self.result(SearchStatus.CAGED, candidate, report, found_by)
            if report.verdict is Verdict.INTERRUPTED:
                raise KeyboardInterrupt
        return None


def _optimised(problem: Problem, scorer: Scorer, starts: list[Candidate]) -> list[Candidate]:
    """The max-margin program (:mod:`cageopt.nlp.fingers`) from each start: its
    converged solutions with a positive margin, as candidates."""
    from cageopt.nlp.fingers import GapProgram  # CasADi: only to solve
    from cageopt.nlp.outcome import STRICT

    hand = problem.hand
    assert isinstance(hand, HandModel) and isinstance(scorer, _Scorer)
    program = GapProgram(hand, scorer.radius, problem.clearance_min + STRICT)
    found = []
    for k, start in enumerate(starts):
        progress.count(k, len(starts), "starts")
        solution = program.solve(start.theta, float(start.pose.position[2] - scorer.axis[2]))
        if solution.converged and solution.margin > 0.0:
            shape = HandShape.of(hand, solution.theta)
            clearance = float(shape.sphere_clearance(solution.centre[None], scorer.radius)[0])
            found.append(Candidate(solution.theta, Pose(solution.centre), solution.margin,
                                   clearance))
    return found


def search_cage(problem: Problem, *, seed: int = 0, optimiser: bool = True) -> SearchResult:
    """A proven caging posture of ``problem``'s hand about its sphere (module
    docstring), or the best candidate and why it is not one; ``optimiser=False``
    leaves the derivative-free search alone."""
    searchable(problem)
    assert isinstance(problem.hand, HandModel | SerialHand)
    serial = isinstance(problem.hand, SerialHand)
    if serial and isinstance(problem.object, Torus):
        from cageopt.posture_search.ring import search_ring

        return search_ring(problem, seed=seed)
    scorer: Scorer = _SerialCandidates(problem) if serial else _Scorer(problem)
    run = _Run(problem, scorer)
    limits = problem.hand.coordinate_limits
    optimiser = optimiser and not serial  # the gap program needs finger chains
    try:
        with progress.step("scoring starts"):
            scored = sorted((scorer.candidate(t) for t in _starts(problem, seed)),
                            key=lambda c: -c.score)
        if optimiser:
            with progress.step("optimising"):
                optimised = _optimised(problem, scorer, scored[:OPTIMISED])
            with progress.step("proving the optimiser's candidates"):
                done = run.prove(optimised, "optimiser")
            if done is not None:
                return done
        with progress.step("derivative-free search"):
            refined = []
            for k, start in enumerate(scored[:REFINED]):
                progress.count(k, REFINED, "starts")
                refined.append(_refine(scorer, start, limits))
        if isinstance(scorer, _SerialCandidates):
            refined = [scorer.centred(c) for c in refined]
        with progress.step("proving the search's candidates"):
            done = run.prove(refined, "search")
        if done is not None:
            return done
    except KeyboardInterrupt:
        return run.result(SearchStatus.INTERRUPTED)
    return run.result(SearchStatus.NOT_PROVEN)


__all__ = ["Candidate", "SearchResult", "SearchStatus", "search_cage", "searchable"]
