"""The pose error a cage forgives, as the prover proves it, and the second
objective of a synthesis.

**The proven capture.** :func:`proven_capture` runs the cascade of
:mod:`cageopt.proofs.cascade` (the provers ``verify`` runs, without the
escape planner: only a cage has a capture region) at θ̄ and the object's
pose, with a deadline, and returns its verdict and capture region
(:class:`~cageopt.proofs.result.Capture`: ``translation`` [m], ``rotation``
[rad], inner bounds of the pose error every collision-free pose of which is
still caged).

**The second objective.** The max-margin cage is often not unique (the paper's
sphere: θ₃ is free, and eight starts reach one margin at θ₃ from 0.33 to
0.93 rad). Among the certified cages whose margin is within
:data:`MARGIN_TOLERANCE` of the best (a fraction of it), a synthesis keeps
one by a :class:`Prefer`:

* ``opening`` (the default): the smallest proven opening threshold, the
  smallest scale s for which the hand at s·θ̄ is still proven caged
  (:func:`cageopt.proofs.threshold.opening_bracket`, each proof within
  :data:`OPENING_SECONDS`); thresholds within the bracket's width tie, and
  the ties go to the largest capture. It ranks the paper sphere's cages as
  MuJoCo's shake does (docs/results.md), where the capture does not: for a
  clamp (start clearance 1e-5 m) the capture region's cells are mostly
  colliding poses, not a pose error the cage forgives.
  The bisection runs for spheres only, whose cells decide each scale in
  milliseconds (:func:`opening_applies`); a disk's or a torus's opened hand
  takes seconds a proof, so those are compared by their capture.
* ``capture``: the largest proven capture region, translation first, then
  rotation (:func:`capture_key`). A cage whose capture is not proven within
  :data:`CAPTURE_SECONDS` ranks below every proven one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import Any

from cageopt._validate import FloatArray
from cageopt.geometry.tolerances import RELATIVE
from cageopt.objects import Pose, Sphere
from cageopt.problem import Problem
from cageopt.proofs import Budget, Verdict
from cageopt.proofs.cascade import Task, decide, kind
from cageopt.proofs.cells import default_resolution
from cageopt.proofs.result import Capture
from cageopt.proofs.threshold import OPENING_WIDTH, Bracket, opening_bracket

#: Cages whose margin is at least (1 − this) × the best margin are compared by
#: their proven capture region (a fraction; 0: exact ties only).
MARGIN_TOLERANCE = 0.01

#: The deadline of one cage's capture proof [s].
CAPTURE_SECONDS = 10.0

#: The deadline of each proof of an opening threshold's bisection [s].
OPENING_SECONDS = 2.0

#: Distinct cages compared at most (the best margin's first).
CAPTURE_CANDIDATES = 8

#: Two cages closer than this in every joint [rad] and placement coordinate
#: [m] are one (starts that reach one optimum polish to within about 1e-5).
DISTINCT = 1e-4


class Prefer(StrEnum):
    """Which second objective ranks the cages near the best margin (module
    docstring)."""

    #: the smallest proven opening threshold, ties by the capture
    OPENING = "opening"
    #: the largest proven capture region
    CAPTURE = "capture"


class ChosenBy(StrEnum):
    """Why a synthesis reports its cage."""

    #: the largest margin: one cage was within the tolerance, or no capture
    #: was proven
    MARGIN = "margin"
    #: the largest proven capture among several cages within the tolerance
    CAPTURE = "capture"
    #: the smallest proven opening threshold among several cages within the tolerance
    OPENING = "opening"


@dataclass(frozen=True)
class ProvenCapture:
    """The prover's verdict on a cage and its capture region.

    Attributes:
        verdict: the cascade's verdict (caged is a proof; ``unknown`` when the
            deadline or the cells ran out).
        capture: the capture region of a proven cage, else None.
        time_s: the proof's wall time [s].
    """

    verdict: Verdict
    capture: Capture | None
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {"verdict": self.verdict.value, "time_s": self.time_s,
                "capture": None if self.capture is None else self.capture.to_json()}


def proven_capture(problem: Problem, theta: FloatArray, pose: Pose,
                   seconds: float = CAPTURE_SECONDS) -> ProvenCapture:
    """The cascade's verdict and capture region of the object at ``pose`` with
    the hand at θ̄ (L,) [rad], the proof stopped after ``seconds`` [s]. A ring
    that is not a torus has only the escape planner: no capture (unknown)."""
    began = time.perf_counter()
    if kind(problem) == "ring":
        return ProvenCapture(Verdict.UNKNOWN, None, 0.0)
    task = Task(problem, theta, pose, default_resolution(problem),
                Budget().within(seconds), want_path=False)
    outcome = decide(task)
    if outcome.interrupted:
        raise KeyboardInterrupt
    proof = outcome.proof
    verdict = Verdict.UNKNOWN if proof is None else proof.verdict
    capture = proof.capture if proof is not None and verdict is Verdict.CAGED else None
    return ProvenCapture(verdict, capture, time.perf_counter() - began)


def capture_key(capture: Capture | None) -> tuple[float, float, float]:
    """The order of capture regions: proven before unproven, then translation
    [m], then rotation [rad] (a sphere's, None, counts as 0)."""
    if capture is None:
        return (0.0, 0.0, 0.0)
    return (1.0, capture.translation, capture.rotation or 0.0)


@dataclass(frozen=True)
class CandidateCapture:
    """One certified cage compared by the second objective: θ̄ (L,) [rad], the
    object's pose, its certified margin [m], its proven capture and, when the
    preference is ``opening`` and several cages are compared, its opening
    bracket (scales of θ̄: ``hi`` the smallest proven caged)."""

    theta: FloatArray
    object_pose: Pose
    margin: float
    proven: ProvenCapture
    opening: Bracket | None = None

    def to_json(self) -> dict[str, Any]:
        opening = None if self.opening is None else {
            "lo": self.opening.lo, "hi": self.opening.hi,
            "tests": [[s, v.value] for s, v in self.opening.tests]}
        return {"theta": [float(v) for v in self.theta],
                "object_pose": self.object_pose.to_json(), "margin": self.margin,
                **self.proven.to_json(), "opening": opening}


def with_opening(problem: Problem, candidate: CandidateCapture,
                 least: float | None = None) -> CandidateCapture:
    """The candidate with its opening bracket, each test within
    :data:`OPENING_SECONDS`; ``least``: the smallest threshold of the cages
    compared before it (its bisection then stops once it cannot win or tie).
    Ctrl-C inside it is a KeyboardInterrupt."""
    task = Task(problem, candidate.theta, candidate.object_pose, default_resolution(problem),
                Budget().within(OPENING_SECONDS), want_path=False)
    found = opening_bracket(task, least=least)
    if found.interrupted:
        raise KeyboardInterrupt
    return replace(candidate, opening=found)


def opening_applies(problem: Problem) -> bool:
    """Whether ``prefer="opening"`` bisects the problem's cages (spheres: module
    docstring)."""
    return isinstance(problem.object, Sphere)


def opening_key(candidate: CandidateCapture) -> float:
    """The smallest scale of θ̄ proven caged (1: the cage itself, when no
    bracket was computed)."""
    if candidate.opening is None or candidate.opening.hi is None:
        return 1.0
    return candidate.opening.hi


@dataclass(frozen=True)
class CaptureChoice:
    """How a synthesis chose its cage among those near the best margin.

    Attributes:
        chosen_by: :class:`ChosenBy`.
        tolerance: the margin tolerance used (a fraction of the best margin).
        capture: the chosen cage's proven capture region (None: not proven).
        chosen: the index of the chosen cage in ``candidates``.
        candidates: every cage compared, best margin first.
        time_s: the wall time of the comparison [s].
        interrupted: Ctrl-C ended the comparison (the cages compared so far count).
        prefer: the preference asked for (:class:`Prefer`).
    """

    chosen_by: ChosenBy
    tolerance: float
    capture: Capture | None
    chosen: int
    candidates: tuple[CandidateCapture, ...]
    time_s: float
    interrupted: bool = False
    prefer: Prefer = Prefer.OPENING

    def to_json(self) -> dict[str, Any]:
        return {"chosen_by": self.chosen_by.value, "prefer": self.prefer.value,
                "tolerance": self.tolerance,
                "capture": None if self.capture is None else self.capture.to_json(),
                "chosen": self.chosen, "candidates": [c.to_json() for c in self.candidates],
                "time_s": self.time_s, "interrupted": self.interrupted}


def choose(candidates: list[CandidateCapture], tolerance: float, began: float,
           interrupted: bool = False, prefer: Prefer = Prefer.OPENING) -> CaptureChoice:
    """The cage ``prefer`` ranks first (module docstring; the first, of the
    best margin, on a tie); chosen by that preference when several were
    compared and one capture or opening bracket at least is proven."""
    assert candidates, "at least the max-margin cage"
    keys = [capture_key(c.proven.capture) for c in candidates]
    several = len(candidates) > 1
    if prefer is Prefer.OPENING and several and any(c.opening is not None for c in candidates):
        least = min(opening_key(c) for c in candidates)
        tied = [i for i, c in enumerate(candidates)
                if opening_key(c) <= least + OPENING_WIDTH * (1.0 + RELATIVE)]
        chosen = max(tied, key=lambda i: (keys[i], -i))
        chosen_by = ChosenBy.OPENING
    else:
        chosen = max(range(len(candidates)), key=lambda i: (keys[i], -i))
        compared = several and any(c.proven.capture is not None for c in candidates)
        chosen_by = ChosenBy.CAPTURE if compared else ChosenBy.MARGIN
    return CaptureChoice(chosen_by, tolerance, candidates[chosen].proven.capture, chosen,
                         tuple(candidates), time.perf_counter() - began, interrupted, prefer)


__all__ = ["CAPTURE_CANDIDATES", "CAPTURE_SECONDS", "DISTINCT", "MARGIN_TOLERANCE",
           "OPENING_SECONDS", "CandidateCapture", "CaptureChoice", "ChosenBy", "Prefer",
           "ProvenCapture", "capture_key", "choose", "opening_applies", "opening_key",
           "proven_capture", "with_opening"]
