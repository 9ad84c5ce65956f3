"""The second objective of a synthesis: which cage, among those within a
margin tolerance of the best, it returns (:mod:`cageopt.capture` proves each
one's capture region and opening threshold; this module compares them).

The max-margin cage and the other converged optima whose margin is within the
tolerance are each polished, certified and, when caged, their capture region
proven; at most :data:`~cageopt.capture.CAPTURE_CANDIDATES` distinct cages
(:data:`~cageopt.capture.DISTINCT` apart). To prefer the opening, each one's
opening bracket follows, the first cage's threshold bounding the others'
(:func:`~cageopt.capture.with_opening`). Ctrl-C keeps the cages compared so far.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from cageopt import progress as report
from cageopt.candidates import CandidateCertifier, point_of
from cageopt.capture import (
    CAPTURE_CANDIDATES,
    DISTINCT,
    CandidateCapture,
    CaptureChoice,
    Prefer,
    ProvenCapture,
    choose,
    opening_applies,
    opening_key,
    proven_capture,
    with_opening,
)
from cageopt.certificate import Certificate
from cageopt.nlp import SolveOutcome
from cageopt.problem import Problem
from cageopt.proofs import Verdict

#: A converged optimum ↦ the point to certify (its polish, or itself).
Polish = Callable[[SolveOutcome], SolveOutcome]


@dataclass(frozen=True)
class _Compared:
    """One cage compared by the second objective: its certificate and its candidate."""

    certificate: Certificate
    candidate: CandidateCapture


def choose_by_capture(outcomes: list[tuple[int, SolveOutcome]],
                      best: tuple[SolveOutcome, Certificate], polish: Polish,
                      verdicts: CandidateCertifier, objective: tuple[float, Prefer],
                      agree: float) -> tuple[Certificate, CaptureChoice]:
    """The cage the second objective chooses (module docstring) among the
    max-margin ``best`` (its optimum and certificate) and the other
    ``outcomes`` (start index, optimum); ``objective``: the margin tolerance (a
    fraction of the best margin) and the preference; margins within ``agree``
    [m] of the floor count. Returns the chosen cage's certificate and the choice."""
    began = time.perf_counter()
    tolerance, prefer = objective
    floor = best[1].margin * (1.0 - tolerance) - agree
    compared: list[_Compared] = []
    try:
        compared.append(_Compared(best[1], _candidate(best[1], verdicts.problem)))
        _gather(compared, outcomes, best, polish, verdicts, floor)
        if (prefer is Prefer.OPENING and len(compared) > 1
                and opening_applies(verdicts.problem)):
            _open(compared, verdicts.problem)
    except KeyboardInterrupt:
        if not compared:  # the max-margin cage, its capture not proven
            compared.append(_Compared(best[1], CandidateCapture(
                best[1].theta, best[1].object_pose, best[1].margin,
                ProvenCapture(Verdict.INTERRUPTED, None, 0.0))))
        chosen = choose([pair.candidate for pair in compared], tolerance, began,
                        interrupted=True, prefer=prefer)
        return compared[chosen.chosen].certificate, chosen
    chosen = choose([pair.candidate for pair in compared], tolerance, began, prefer=prefer)
    return compared[chosen.chosen].certificate, chosen


def _gather(compared: list[_Compared], outcomes: list[tuple[int, SolveOutcome]],
            best: tuple[SolveOutcome, Certificate], polish: Polish,
            verdicts: CandidateCertifier, floor: float) -> None:
    """Append to ``compared`` the distinct cages of ``outcomes`` whose certified
    margin is at least ``floor`` [m], best margin first."""
    seen = [point_of(best[0])]
    for _, outcome in sorted(((i, o) for i, o in outcomes if o.status.converged),
                             key=lambda item: -item[1].margin):
        if len(compared) >= CAPTURE_CANDIDATES or outcome.margin < floor:
            break
        point = polish(outcome)
        if any(float(np.max(np.abs(point_of(point) - p))) <= DISTINCT for p in seen):
            continue
        seen.append(point_of(point))
        with report.step(f"capture of cage {len(compared) + 1}"):
            certificate = verdicts.certify(point)
            if not certificate.caged or certificate.margin < floor:
                continue
            compared.append(_Compared(certificate, _candidate(certificate, verdicts.problem)))


def _open(compared: list[_Compared], problem: Problem) -> None:
    """Each compared cage's opening bracket, in place; a cage that cannot beat
    the least threshold so far stops early."""
    least: float | None = None
    for k, pair in enumerate(compared):
        with report.step(f"opening of cage {k + 1}"):
            compared[k] = replace(pair, candidate=with_opening(problem, pair.candidate, least))
        key = opening_key(compared[k].candidate)
        least = key if least is None else min(least, key)


def _candidate(certificate: Certificate, problem: Problem) -> CandidateCapture:
    """A certified cage with its proven capture."""
    return CandidateCapture(certificate.theta, certificate.object_pose, certificate.margin,
                            proven_capture(problem, certificate.theta, certificate.object_pose))


__all__ = ["Polish", "choose_by_capture"]
