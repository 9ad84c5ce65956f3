"""The report of ``cageopt verify``: the cascade's answer for the CLI and the API."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.proofs.cascade import Outcome
from cageopt.proofs.cells import CellDetails
from cageopt.proofs.height_result import EscapeHeight
from cageopt.proofs.result import Capture, Method, Proof, Verdict
from cageopt.proofs.threshold import Bracket

#: What each method's numbers are called in the report's ``stats``.
_STATS_KEYS = {Method.CENTRE_FLOOD: "centre_flood", Method.LINKING: "linking",
               Method.SE3_RRT_CONNECT: "se3", Method.SPHERE_VOXELS: "voxels",
               Method.CONTAINED_PRIMITIVE: "primitive"}
#: The phase each method is, in the report of an interruption.
PHASES = {Method.CSPACE_CELLS: "cells", Method.SPHERE_VOXELS: "voxels",
          Method.SE3_RRT_CONNECT: "planner", Method.CENTRE_FLOOD: "centre flood",
          Method.LINKING: "linking", Method.CONTAINED_PRIMITIVE: "primitive"}


@dataclass(frozen=True)
class VerifyReport:
    """The result of :func:`cageopt.verify.verify`.

    Attributes:
        verdict: caged (proof), escapes (proof), unknown, or interrupted (Ctrl-C).
        object_pose: the object's start pose.
        outcome: every attempt of the cascade (:class:`~cageopt.proofs.cascade.Outcome`).
        resolution: the finest cell edge, voxel edge or point motion between
            collision checks of the deciding proof [m] (the one asked for when
            the proof has none of its own).
        certified_radius: the smallest size the paper's sufficient conditions
            certify at this θ̄, ``size − margin`` [m]: r* for sphere and disk,
            the tube radius d_ring/2 − margin for a ring.
        linking_number: the ring's core linked with the hand loop (ring), or None
            when not a ring or degenerate (core through the loop).
        bracket: the escape-size bracket (``--threshold``), or None.
        time_s: wall time of the verification [s].
        interrupted_in: the phase Ctrl-C stopped (``cells``, ``planner``,
            ``centre flood``, ``voxels``, ``linking``, ``threshold``,
            ``escape height``), or None.
        note: why a requested bracket was not made, or None.
        escape_height: the escape height bracket under gravity (``gravity``
            given), or None.
    """

    verdict: Verdict
    object_pose: Pose
    outcome: Outcome
    resolution: float
    certified_radius: float | None = None
    linking_number: int | None = None
    bracket: Bracket | None = None
    time_s: float = 0.0
    interrupted_in: str | None = None
    note: str | None = None
    escape_height: EscapeHeight | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.verdict, Verdict):
            raise ProblemError("verdict", f"expected a Verdict, got {self.verdict!r}")
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise ProblemError("resolution", f"must be positive, got {self.resolution!r}")
        if (self.verdict is Verdict.INTERRUPTED) != (self.interrupted_in is not None):
            raise ProblemError("interrupted_in", "a phase is given exactly when interrupted")

    @property
    def proof(self) -> Proof | None:
        """The deciding proof (or the principal one when nothing decided)."""
        return self.outcome.proof

    @property
    def decided(self) -> Verdict:
        """The cascade's verdict (when interrupted during the bracket, what it had decided)."""
        proof = self.proof
        return Verdict.UNKNOWN if proof is None else proof.verdict

    @property
    def caged(self) -> bool:
        """True only for a proof of the cage."""
        return self.verdict is Verdict.CAGED

    @property
    def method(self) -> Method | None:
        return None if self.proof is None else self.proof.method

    @property
    def escape_path(self) -> tuple[Pose, ...]:
        """Object poses from the start to far outside the hand (escapes only);
        every segment (linear in position, slerp in orientation) re-checked."""
        proof = self.proof
        return proof.path if proof is not None and proof.verdict is Verdict.ESCAPES else ()

    @property
    def capture(self) -> Capture | None:
        """The proven capture region (caged by the cells, the centre flood or the
        linking argument)."""
        proof = self.proof
        return None if proof is None else proof.capture

    @property
    def escape_radius(self) -> tuple[float | None, float | None] | None:
        """``(lo, hi)`` [m] of the bracket: the largest size proven to escape and the
        smallest proven caged (either None when never proven), or None."""
        return None if self.bracket is None else (self.bracket.lo, self.bracket.hi)

    @property
    def cells(self) -> Proof | None:
        """The last attempt of the cell decomposition, or None when it did not run."""
        return next((p for p in reversed(self.outcome.attempts) if p.method is Method.CSPACE_CELLS),
                    None)

    def attempt(self, method: Method) -> Proof | None:
        """The last attempt of ``method``, or None."""
        return next((p for p in reversed(self.outcome.attempts) if p.method is method), None)

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``cageopt verify --json``."""
        proof = self.proof
        capture = self.capture
        return {
            "verdict": self.verdict.value,
            "decided": self.decided.value,
            "interrupted_in": self.interrupted_in,
            "method": None if proof is None else proof.method.value,
            "resolution": self.resolution,
            "object_pose": self.object_pose.to_json(),
            "escape_path": [pose.to_json() for pose in self.escape_path],
            "escape_radius": None if self.bracket is None else [self.bracket.lo,
                                                                self.bracket.hi],
            "certified_radius": self.certified_radius,
            "linking_number": self.linking_number,
            "time_s": self.time_s,
            "stats": self._stats(),
            "cells": self._cells(),
            "capture": None if capture is None else capture.to_json(),
            "escape_height": (None if self.escape_height is None
                              else self.escape_height.to_json()),
        }

    def _cells(self) -> dict[str, Any] | None:
        cells = self.cells
        if cells is None:
            return None
        details = cells.details
        assert isinstance(details, CellDetails)
        reason = (cells.reason.value if cells.reason is not None
                  else "interrupted" if cells.interrupted else None)
        return {"visited": details.visited, "blocked": details.blocked, "free": details.free,
                "mixed": details.mixed, "cell_size": details.cell_size,
                "cell_angle": details.cell_angle, "memory_bytes": details.memory_bytes,
                "reason": reason}

    def _stats(self) -> dict[str, Any]:
        """Every attempt's numbers: the cells' at the top, the others by method."""
        proof = self.proof
        stats: dict[str, Any] = {}
        if proof is not None and proof.method is Method.SE3_RRT_CONNECT and self.cells is None:
            stats.update(proof.details.to_json(proof))  # a ring's planner stands alone
        else:
            for attempt in self.outcome.attempts:
                if attempt.method is Method.CSPACE_CELLS:
                    stats.update(self._cells_stats(attempt))
                else:
                    stats[_STATS_KEYS[attempt.method]] = attempt.details.to_json(attempt)
            if proof is not None and proof.path_clearance is not None:
                stats["path_clearance"] = proof.path_clearance
        if self.bracket is not None:
            stats["threshold_tests"] = [[r, v.value] for r, v in self.bracket.tests]
        if self.note is not None:
            stats["threshold"] = self.note
        stats["interrupted"] = self.verdict is Verdict.INTERRUPTED
        return stats

    @staticmethod
    def _cells_stats(cells: Proof) -> dict[str, Any]:
        reason = (cells.reason.value if cells.reason is not None
                  else "interrupted" if cells.interrupted else None)
        return {"reason": reason, **cells.details.to_json(cells),
                "path_clearance": cells.path_clearance}


__all__ = ["PHASES", "VerifyReport"]
