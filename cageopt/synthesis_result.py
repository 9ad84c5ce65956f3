"""What :func:`cageopt.synthesis.synthesize` returns: a status, the cage (or
the best candidate) with its certificate, and every start's record."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from cageopt._validate import FloatArray
from cageopt.capture import CaptureChoice
from cageopt.certificate import Certificate
from cageopt.exit_codes import ExitCode
from cageopt.nlp import SolverStatus
from cageopt.objects import Pose


class Status(StrEnum):
    """Outcome of a synthesis (cvxpy-style taxonomy; equal to its value:
    ``Status.CAGED == "caged"``)."""

    CAGED = "caged"  #: a certified cage; the best margin found
    #: no cage found: every start converged to a margin ≤ 0, or a solver reported the
    #: program infeasible (see ``blocking``). The solvers are local, so this is
    #: strong evidence, not a proof that no cage exists.
    NO_CAGE = "no_cage"
    NOT_CERTIFIED = "not_certified"  #: the solver found candidates; certify refused all
    SOLVER_FAILED = "solver_failed"  #: no start converged
    #: (``solve --gravity``) no cage, but a posture proven to hold under gravity:
    #: every escape lifts the object's centre (:mod:`cageopt.holding`)
    HELD = "held"

    @property
    def exit_code(self) -> ExitCode:
        """``cageopt solve``'s exit code: 0 caged (or held, with gravity), 1 otherwise."""
        return ExitCode.answer(self in (Status.CAGED, Status.HELD))


@dataclass(frozen=True)
class StartRecord:
    """Statistics of one start.

    Attributes:
        index: start number (0: midpoint of the joint limits; warm start: -1;
            polish: -2).
        solver: the method, ``"sqp"`` or ``"ipopt"``.
        status / solver_status: normalised and raw solver outcome.
        iterations: solver iterations; time_s: solve time [s].
        margin: the solver's margin t [m] (certified or not).
        certified: True/False when certify was asked, None otherwise.
    """

    index: int
    solver: str
    status: SolverStatus
    solver_status: str
    iterations: int
    time_s: float
    margin: float
    certified: bool | None = None

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "solver": self.solver, "status": self.status.value,
                "solver_status": self.solver_status, "iterations": self.iterations,
                "time_s": self.time_s, "margin": self.margin, "certified": self.certified}


@dataclass(frozen=True)
class SynthesisResult:
    """What :func:`synthesize` found.

    Attributes:
        status: see :class:`Status`.
        theta: (L,) the cage configuration [rad] (best candidate otherwise, or None).
        object_pose: the object's pose (or None).
        margin: certified caging margin [m] (NaN without a candidate).
        clearance: certified object–hand clearance [m] (NaN without a candidate).
        certificate: the certificate of ``theta`` (None without a candidate).
        binding: constraints active at the optimum (conditions at the margin,
            joint limits at a bound, the clearance when it is the required one).
        blocking: for NO_CAGE, the constraint family that rules cages out; for
            SOLVER_FAILED, the family whose relaxation lets the solver converge.
        starts: per-start statistics; polish: the polish solve, when run.
        time_s: total wall time, certificates included [s].
        interrupted: True when Ctrl-C stopped the starts early (the result is
            then built from the starts that finished).
        proofs_skipped: disk candidate points that passed every other check but
            were certified without the disk proof (so never caged): repeats of
            a point whose proof failed, and points after ``disk_proof_attempts``
            candidates whose proof ran out of cells.
        hints: without a cage, sentences on what looks like a slip of units
            in the problem (:mod:`cageopt.hints`).
        capture_choice: a cage's second objective: the cages within the margin
            tolerance, their proven capture regions, which was chosen and why
            (:mod:`cageopt.capture`); None when it is off or there is no cage.
    """

    status: Status
    theta: FloatArray | None
    object_pose: Pose | None
    margin: float
    clearance: float
    certificate: Certificate | None
    binding: tuple[str, ...]
    blocking: str | None
    starts: tuple[StartRecord, ...]
    polish: StartRecord | None
    time_s: float
    interrupted: bool = False
    proofs_skipped: int = 0
    hints: tuple[str, ...] = ()
    capture_choice: CaptureChoice | None = None

    @property
    def caged(self) -> bool:
        return self.status is Status.CAGED

    def to_json(self) -> dict[str, Any]:
        """The JSON object of docs/reference.md plus the synthesis fields."""
        payload: dict[str, Any] = self.certificate.to_json() if self.certificate else {
            "caged": False, "theta": None, "margin": None, "clearance": None,
            "object_pose": None, "conditions": {}, "enclosure": None}
        payload.update({
            "caged": self.caged,
            "status": self.status.value,
            "binding": list(self.binding),
            "blocking": self.blocking,
            "starts": [s.to_json() for s in self.starts],
            "polish": self.polish.to_json() if self.polish else None,
            "time_s": self.time_s,
            "interrupted": self.interrupted,
            "proofs_skipped": self.proofs_skipped,
            "hints": list(self.hints),
            "capture_choice": (None if self.capture_choice is None
                               else self.capture_choice.to_json()),
        })
        return payload
