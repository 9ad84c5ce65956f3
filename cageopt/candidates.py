"""The certificates of one synthesis' candidates, and when a disk proof is run.

:func:`cageopt.synthesis.synthesize` certifies its candidates best first, each
at its polished point and, when that is refused, at its own point. For a disk
every certificate whose other requirements hold runs the centre-flood proof
(:mod:`cageopt.proofs.centre_flood`), 5–10 s when its cells run out without a verdict.
:class:`CandidateCertifier` decides where that proof runs:

* starts that reach one optimum mostly polish to one point, so a point within
  :data:`SAME_CONFIGURATION` of one whose proof failed is not proven again,
  and neither is that candidate's own point;
* after :data:`DISK_PROOF_ATTEMPTS` candidates with a proof that ran out of
  cells or time (and proved no escape either), no later point is proven;
* each proof has a deadline, :data:`PROOF_SECONDS` unless the synthesis
  gives another (then it ran out of time: ``out_of_time``, never caged); the
  cells after an undecided flood (:mod:`cageopt.certificate`) run within
  what the flood left of it. Sweeps synthesise their designs, so they
  inherit it;
* the cells run after undecided floods until :data:`ESCALATIONS` of them
  decided nothing; later undecided floods stay undecided at once (cells that
  prove a cage or an escape do not count).

A point not proven is certified with ``prove=False`` (``unproven``, never
caged), so these rules can only refuse cages, never accept one. Spheres and
rings have no disk proof: for them nothing here changes a certificate.
"""

from __future__ import annotations

import numpy as np

from cageopt._validate import FloatArray
from cageopt.certificate import Certificate, CertificateStatus, certify
from cageopt.formulation import Formulation
from cageopt.nlp import SolveOutcome
from cageopt.problem import Problem
from cageopt.proofs import Budget
from cageopt.proofs.budget import PROOF_SECONDS

#: A synthesis stops proving disk candidates once this many had a proof that
#: ran out of cells. On the 60 random disks of
#: ``benchmarks/disk_proof_attempts.py`` no proof runs out (38 of 38 decided),
#: so no limit loses a cage there; it bounds the designs beyond them.
DISK_PROOF_ATTEMPTS = 3

#: A synthesis stops running the cells after an undecided flood once this many
#: decided nothing: a design's candidates are alike, and each undecided run
#: costs the whole deadline (on the 60 random disks of
#: ``benchmarks/disk_proof_attempts.py`` every flood decides: the cells run on none).
ESCALATIONS = 1

#: Two configurations closer than this in every joint [rad] and placement
#: coordinate [m] are one for the disk proof: a failed proof is not repeated.
SAME_CONFIGURATION = 1e-6


def point_of(outcome: SolveOutcome) -> FloatArray:
    """(L + P,) θ̄ [rad] and placement [m] of a solve."""
    return np.concatenate([outcome.theta, outcome.placement])


class CandidateCertifier:
    """The certificates of one synthesis' candidates: the points whose disk
    proof failed, and how many more candidates' proofs may run out of cells
    (``attempts_left``, None: no limit), each proof's deadline
    (``proof_seconds`` [s] from its start), and how many more runs of the cells
    after an undecided flood may decide nothing (``escalations_left``).
    ``proofs_skipped`` counts the points certified without the proof."""

    def __init__(self, problem: Problem, formulation: Formulation,
                 disk_proof_attempts: int | None, proof_seconds: float = PROOF_SECONDS) -> None:
        self.problem, self.formulation = problem, formulation
        self.attempts_left = disk_proof_attempts
        self.proof_seconds = proof_seconds
        self.escalations_left = ESCALATIONS
        self.proofs_skipped = 0
        self._failed: list[FloatArray] = []

    def repeats(self, point: FloatArray) -> bool:
        """Whether a disk proof already failed within :data:`SAME_CONFIGURATION`
        of ``point`` (:func:`point_of`)."""
        return any(float(np.max(np.abs(point - failed))) <= SAME_CONFIGURATION
                   for failed in self._failed)

    def certify_candidate(self, points: list[SolveOutcome]
                          ) -> tuple[SolveOutcome, Certificate]:
        """The first of a candidate's ``points`` (polished, then its own) that
        is certified caged, else the last tried; with its certificate. When
        the first point repeats a failed proof, or is not proven, the others
        are not tried (they could not be caged). A candidate with a proof that
        ran out of cells or time without a proven escape spends one attempt."""
        ran_out = False
        repeat = bool(self._failed) and self.repeats(point_of(points[0]))
        for point in points[:1] if repeat else points:
            certificate = self.certify(point)
            ran_out = ran_out or certificate.disk_ran_out
            if certificate.caged or certificate.status is CertificateStatus.UNPROVEN:
                break
        if ran_out and self.attempts_left is not None:
            self.attempts_left -= 1
        return point, certificate

    def certify(self, outcome: SolveOutcome) -> Certificate:
        """The certificate of ``outcome``'s θ̄ and pose; the disk proof only
        while attempts are left and the point is not a repeat. (Spheres and
        rings never fill the failed points: they pay no distance test.)"""
        point = point_of(outcome) if self._failed else None
        prove = ((self.attempts_left is None or self.attempts_left > 0)
                 and (point is None or not self.repeats(point)))
        certificate = certify(self.problem, outcome.theta,
                              self.formulation.pose(outcome.placement), prove=prove,
                              budget=Budget().within(self.proof_seconds) if prove else None,
                              escalate=self.escalations_left > 0)
        cells = certificate.disk_cells
        if cells is not None and not cells.verdict.decided:
            self.escalations_left -= 1
        proof = certificate.disk_proof
        if certificate.status is CertificateStatus.UNPROVEN:
            self.proofs_skipped += 1
        elif proof is not None and not certificate.caged:
            self._failed.append(point_of(outcome) if point is None else point)
        return certificate
