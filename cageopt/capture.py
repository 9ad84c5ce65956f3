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
0.93 rad) and its capture region varies several-fold among the optima. Among
the certified cages whose margin is within :data:`MARGIN_TOLERANCE` of the
best (a fraction of it), a synthesis keeps the one whose proven capture is
largest: translation first, then rotation (:func:`capture_key`). A cage
whose capture is not proven within :data:`CAPTURE_SECONDS` ranks below every
proven one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from cageopt._validate import FloatArray
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs import Budget, Verdict
from cageopt.proofs.cascade import Task, decide, kind
from cageopt.proofs.cells import default_resolution
from cageopt.proofs.result import Capture

#: Cages whose margin is at least (1 − this) × the best margin are compared by
#: their proven capture region (a fraction; 0: exact ties only).
MARGIN_TOLERANCE = 0.01

#: The deadline of one cage's capture proof [s].
CAPTURE_SECONDS = 10.0

#: Distinct cages compared at most (the best margin's first).
CAPTURE_CANDIDATES = 8

#: Two cages closer than this in every joint [rad] and placement coordinate
#: [m] are one (starts that reach one optimum polish to within about 1e-5).
DISTINCT = 1e-4


class ChosenBy(StrEnum):
    """Why a synthesis reports its cage."""

    #: the largest margin: one cage was within the tolerance, or no capture
    #: was proven
    MARGIN = "margin"
    #: the largest proven capture among several cages within the tolerance
    CAPTURE = "capture"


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
    object's pose, its certified margin [m] and its proven capture."""

    theta: FloatArray
    object_pose: Pose
    margin: float
    proven: ProvenCapture

    def to_json(self) -> dict[str, Any]:
        return {"theta": [float(v) for v in self.theta],
                "object_pose": self.object_pose.to_json(), "margin": self.margin,
                **self.proven.to_json()}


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
    """

    chosen_by: ChosenBy
    tolerance: float
    capture: Capture | None
    chosen: int
    candidates: tuple[CandidateCapture, ...]
    time_s: float
    interrupted: bool = False

    def to_json(self) -> dict[str, Any]:
        return {"chosen_by": self.chosen_by.value, "tolerance": self.tolerance,
                "capture": None if self.capture is None else self.capture.to_json(),
                "chosen": self.chosen, "candidates": [c.to_json() for c in self.candidates],
                "time_s": self.time_s, "interrupted": self.interrupted}


def choose(candidates: list[CandidateCapture], tolerance: float, began: float,
           interrupted: bool = False) -> CaptureChoice:
    """The candidate with the largest :func:`capture_key` (the first, of the
    best margin, on a tie); chosen by capture when several were compared and
    one capture at least is proven."""
    assert candidates, "at least the max-margin cage"
    keys = [capture_key(c.proven.capture) for c in candidates]
    chosen = max(range(len(candidates)), key=lambda i: (keys[i], -i))
    compared = len(candidates) > 1 and any(c.proven.capture is not None for c in candidates)
    return CaptureChoice(ChosenBy.CAPTURE if compared else ChosenBy.MARGIN,
                         tolerance, candidates[chosen].proven.capture, chosen,
                         tuple(candidates), time.perf_counter() - began, interrupted)


__all__ = ["CAPTURE_CANDIDATES", "CAPTURE_SECONDS", "DISTINCT", "MARGIN_TOLERANCE",
           "CandidateCapture", "CaptureChoice", "ChosenBy", "ProvenCapture", "capture_key",
           "choose", "proven_capture"]
