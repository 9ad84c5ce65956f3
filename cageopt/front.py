"""The front of margin against proven capture region: ``cageopt pareto``.

Every point of the front is a cage proven twice: its margin [m] is the
certificate's (the paper's conditions, every requirement but the disk proof
re-checked, :func:`cageopt.certificate.certify`), and its capture region (the
pose error it forgives: ``translation`` [m], ``rotation`` [rad]) is the
prover's (:func:`cageopt.capture.proven_capture`, whose ``caged`` is itself
a proof of the cage).

**How the front is traced.** The max-margin synthesis gives the best margin
m* and its equal-margin cages (the second objective's candidates, each with
its proven capture). Then, for each level m_k = f_k m* of a ladder of
fractions (:data:`LEVELS`), the compass search of :mod:`cageopt.compass`
maximises the proven capture (translation, then rotation) over θ̄ among the
postures whose margin is at least m_k, from the best point found so far that
meets the level; the object is placed as ``certify`` places it. Every proven
point scored is kept, and the front is its non-dominated subset: no other
point has at least its margin, translation and rotation, and more of one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, instance, integer
from cageopt.capture import CAPTURE_SECONDS, capture_key, proven_capture
from cageopt.certificate import CertificateStatus, certify
from cageopt.compass import compass_search
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.exit_codes import ExitCode
from cageopt.hand import Hand
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs import Verdict
from cageopt.proofs.cascade import kind
from cageopt.proofs.result import Capture

#: The margin levels, as fractions of the best margin (descending).
LEVELS = (1.0, 0.9, 0.75, 0.5, 0.25)
#: Postures scored per level at most.
EVALUATIONS = 24
#: Objectives equal to this many decimals (1e-9 m or rad: the safety margin of
#: every comparison) are equal on the front.
DIGITS = 9
#: The compass search's first step [rad] and the step it stops below [rad].
FIRST_STEP, LAST_STEP = 0.2, 0.0125


@dataclass(frozen=True)
class FrontPoint:
    """A proven cage on (or offered to) the front.

    Attributes:
        theta: (L,) the posture [rad].
        object_pose: the object's pose.
        margin: the certified margin [m].
        verdict: the prover's verdict (always caged on the front).
        capture: the proven capture region.
        proof_s: the capture proof's wall time [s].
        level: the margin floor [m] of the search that found it (for the
            synthesis' own cages, its tolerance's floor).
    """

    theta: FloatArray
    object_pose: Pose
    margin: float
    verdict: Verdict
    capture: Capture
    proof_s: float
    level: float

    @property
    def translation(self) -> float:
        """[m] the capture's translation."""
        return self.capture.translation

    @property
    def rotation(self) -> float:
        """[rad] the capture's rotation (0 for a sphere, which has none)."""
        return self.capture.rotation or 0.0

    @property
    def objectives(self) -> tuple[float, float, float]:
        """(margin [m], translation [m], rotation [rad]) to :data:`DIGITS`
        decimals (the optimiser's equal margins differ in the 14th)."""
        return (round(self.margin, DIGITS), round(self.translation, DIGITS),
                round(self.rotation, DIGITS))

    def dominates(self, other: FrontPoint) -> bool:
        """At least as good in every objective, better in one."""
        mine, theirs = self.objectives, other.objectives
        return all(a >= b for a, b in zip(mine, theirs, strict=True)) and mine != theirs

    def to_json(self) -> dict[str, Any]:
        return {"theta": [float(v) for v in self.theta],
                "object_pose": self.object_pose.to_json(), "margin": self.margin,
                "verdict": self.verdict.value, "translation": self.translation,
                "rotation": self.capture.rotation, "capture": self.capture.to_json(),
                "proof_s": self.proof_s, "level": self.level}


def non_dominated(points: Sequence[FrontPoint]) -> tuple[FrontPoint, ...]:
    """The points no other point dominates (of equal ones, the first), by
    margin descending then translation descending."""
    kept: list[FrontPoint] = []
    for i, p in enumerate(points):
        if any(q.dominates(p) for q in points):
            continue
        if any(q.objectives == p.objectives for q in points[:i]):
            continue
        kept.append(p)
    return tuple(sorted(kept, key=lambda p: tuple(-v for v in p.objectives)))


@dataclass(frozen=True)
class ParetoFront:
    """The traced front.

    Attributes:
        points: the non-dominated proven cages, margin descending.
        best_margin: the synthesis' best margin m* [m] (NaN without a cage).
        levels: the margin floors searched [m].
        evaluations: postures scored (certified, and proven when they met the level).
        proven: proven cages among them (the front's candidates).
        time_s: wall time [s].
        interrupted: Ctrl-C ended the tracing (the points so far are kept).
    """

    points: tuple[FrontPoint, ...]
    best_margin: float
    levels: tuple[float, ...]
    evaluations: int
    proven: int
    time_s: float
    interrupted: bool = False

    @property
    def exit_code(self) -> ExitCode:
        """``cageopt pareto``'s: 130 interrupted, 0 with a point, 1 without."""
        if self.interrupted:
            return ExitCode.INTERRUPTED
        return ExitCode.answer(bool(self.points))

    def to_json(self) -> dict[str, Any]:
        return {"points": [p.to_json() for p in self.points],
                "best_margin": None if math.isnan(self.best_margin) else self.best_margin,
                "levels": list(self.levels), "evaluations": self.evaluations,
                "proven": self.proven, "time_s": self.time_s, "interrupted": self.interrupted}


def check_levels(levels: Any, field: str = "levels") -> tuple[float, ...]:
    """Fractions of the best margin in (0, 1], at least one (ProblemError naming ``field``)."""
    try:
        values = tuple(float(v) for v in levels)
    except (TypeError, ValueError):
        raise ProblemError(field, f"expected numbers in (0, 1], got {levels!r}") from None
    if not values or not all(math.isfinite(v) and 0.0 < v <= 1.0 for v in values):
        raise ProblemError(field, f"expected numbers in (0, 1], got {list(values)}")
    return tuple(sorted(set(values), reverse=True))


def _check_problem(problem: Any) -> Problem:
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    if not isinstance(problem.hand, Hand) or kind(problem) not in ("sphere", "disk", "torus"):
        raise UnsupportedProblemError("the pareto front is traced for the paper's hand with a "
                                      "sphere, a disk or a torus")
    return problem


class _Scorer:
    """Scores postures for one level: the certificate's margin, then the
    proven capture; keeps every proven cage (``proven``)."""

    def __init__(self, problem: Problem, seconds: float,
                 progress: Callable[[str], None] | None) -> None:
        self.problem, self.seconds, self.progress = problem, seconds, progress
        self.proven: list[FrontPoint] = []
        self.count = 0
        self._cache: dict[tuple[float, ...], FrontPoint | None] = {}

    def point(self, theta: FloatArray, level: float) -> FrontPoint | None:
        """The proven cage at θ̄ with margin ≥ ``level`` [m], or None."""
        key = tuple(np.round(theta, 12))
        if key in self._cache:
            found = self._cache[key]
            return found if found is not None and found.margin >= level else None
        self.count += 1
        certificate = certify(self.problem, theta, prove=False)
        found = None
        ok = certificate.status in (CertificateStatus.CAGED, CertificateStatus.UNPROVEN)
        if ok and certificate.margin >= level:
            proven = proven_capture(self.problem, theta, certificate.object_pose, self.seconds)
            if proven.capture is not None:
                found = FrontPoint(np.array(theta, dtype=float), certificate.object_pose,
                                   certificate.margin, proven.verdict, proven.capture,
                                   proven.time_s, level)
                self.proven.append(found)
        if ok and certificate.margin < level:
            return None  # not cached: a lower level may take it
        self._cache[key] = found
        return found


def pareto(problem: Problem, *, levels: Sequence[float] = LEVELS,
           evaluations: int = EVALUATIONS, starts: int = 8, seed: int = 0,
           capture_seconds: float = CAPTURE_SECONDS,
           progress: Callable[[str], None] | None = None) -> ParetoFront:
    """The front of margin against proven capture region (module docstring).

    Args:
        problem: the paper's hand with a sphere, a disk or a torus.
        levels: margin floors as fractions of the best margin, in (0, 1].
        evaluations: postures scored per level at most (≥ 1).
        starts, seed: the synthesis' (:func:`cageopt.synthesis.synthesize`).
        capture_seconds: each capture proof's deadline [s].
        progress: called with lines of progress text, or None.

    Ctrl-C returns the front of the points proven so far (``interrupted``).
    """
    from cageopt.synthesis import synthesize  # CasADi: only to trace a front

    began = time.perf_counter()
    problem = _check_problem(problem)
    fractions = check_levels(levels)
    integer("evaluations", evaluations, minimum=1)
    scorer = _Scorer(problem, capture_seconds, progress)
    floors: list[float] = []
    best_margin, interrupted = float("nan"), False
    try:
        # The front is of the capture: the synthesis compares the cages by it.
        result = synthesize(problem, starts=starts, seed=seed, prefer="capture")
        interrupted = result.interrupted
        if result.caged and result.capture_choice is not None:
            choice = result.capture_choice
            best_margin = max(c.margin for c in choice.candidates)
            floor = best_margin * (1.0 - choice.tolerance)  # the synthesis' own
            for c in choice.candidates:
                if c.proven.capture is not None:
                    scorer.proven.append(FrontPoint(c.theta, c.object_pose, c.margin,
                                                    c.proven.verdict, c.proven.capture,
                                                    c.proven.time_s, min(floor, c.margin)))
        for fraction in fractions if not interrupted and scorer.proven else ():
            floors.append(fraction * best_margin)
            interrupted = _trace_level(problem, scorer, floors[-1], evaluations, progress)
            if interrupted:
                break
    except KeyboardInterrupt:
        interrupted = True
    return ParetoFront(non_dominated(scorer.proven), best_margin, tuple(floors), scorer.count,
                       len(scorer.proven), time.perf_counter() - began, interrupted)


def _trace_level(problem: Problem, scorer: _Scorer, floor: float, evaluations: int,
                 progress: Callable[[str], None] | None) -> bool:
    """One level's compass search from the best proven point meeting ``floor``
    [m]; returns whether Ctrl-C ended it."""
    meeting = [p for p in scorer.proven if p.margin >= floor]
    seeds = [max(meeting, key=lambda p: capture_key(p.capture)).theta]

    def score(theta: FloatArray) -> tuple[float, float, float]:
        found = scorer.point(theta, floor)
        return capture_key(None if found is None else found.capture)

    def report(count: int, best: tuple[float, float, float]) -> None:
        if progress is not None:
            progress(f"pareto: margin >= {floor * 1e3:.2f} mm, {count} postures, "
                     f"capture {best[1] * 1e3:.1f} mm")

    limits = np.asarray(problem.hand.joint_limits, dtype=float)
    found = compass_search(score, lambda a, b: a > b, seeds, limits, first_step=FIRST_STEP,
                           last_step=LAST_STEP, evaluations=evaluations, report=report)
    return found.interrupted


__all__ = ["EVALUATIONS", "LEVELS", "FrontPoint", "ParetoFront", "check_levels",
           "non_dominated", "pareto"]
