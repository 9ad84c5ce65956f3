"""One configuration of a hand written finger by finger or read from an MJCF
file, checked field by field (``cageopt check``): the coordinates within their
limits (and, through a coupling, every joint within its own), the object clear
of the hand's real bodies (a chain-of-bodies hand's capsules grown to contain
the file's geoms, :func:`cageopt.collision.real_growth`), and the prover's
verdict (:func:`cageopt.verify.verify`). A configuration is a cage when every
field holds: the prover's inner bodies cage the object and the real bodies
start clear of it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import bodies_at, clearance, real_growth
from cageopt.errors import UnsupportedProblemError
from cageopt.hand_model import HandModel
from cageopt.objects import Pose, as_pose
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand
from cageopt.verify import VerifyReport, verify


@dataclass(frozen=True)
class FieldCheck:
    """One checked field: its ``name``, whether it ``holds`` and a ``detail`` line."""

    name: str
    holds: bool
    detail: str


@dataclass(frozen=True)
class HandCheck:
    """A configuration of such a hand, checked.

    Attributes:
        theta: (C,) the coordinates [rad].
        object_pose: the object's pose (the problem's, or where verify put it).
        fields: the checks, in order: ``theta``, ``clearance``, ``proof``.
        clearance: the object's clearance from the real bodies [m].
        report: the prover's report.
    """

    theta: FloatArray
    object_pose: Pose
    fields: tuple[FieldCheck, ...]
    clearance: float
    report: VerifyReport

    @property
    def caged(self) -> bool:
        return all(f.holds for f in self.fields)

    @property
    def failures(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields if not f.holds)

    @property
    def hints(self) -> tuple[str, ...]:
        return ()

    def to_json(self) -> dict[str, Any]:
        return {"caged": self.caged, "theta": [float(v) for v in self.theta],
                "object_pose": self.object_pose.to_json(), "clearance": self.clearance,
                "failures": list(self.failures),
                "fields": {f.name: {"holds": f.holds, "detail": f.detail} for f in self.fields},
                "proof": self.report.to_json()}


def check_hand(problem: Problem, theta: Any, object_pose: Any = None, *,
               time_limit: float | None = None) -> HandCheck:
    """Check θ̄ (C,) [rad] of ``problem``'s hand field by field (module docstring);
    ``time_limit`` [s] is the proof's deadline."""
    hand = problem.hand
    if not isinstance(hand, HandModel | SerialHand):
        raise UnsupportedProblemError("hand: the paper's hand is checked by certify")
    theta = hand.check_theta(theta, "theta")
    report = verify(problem, theta, as_pose(object_pose), time_limit=time_limit)
    pose = report.object_pose
    gap, body = clearance(hand, np.zeros((0, 1, 3)), problem.object, pose,
                          bodies_at(hand, theta, real_growth(hand)))
    method, outside = report.method, hand.limit_violation(theta)
    fields = (
        FieldCheck("theta", outside is None,
                   outside or f"{len(theta)} coordinates within their limits"),
        FieldCheck("clearance", gap > 0.0, f"{gap:.6f} m from {body}"
                   + (" (capsules grown to contain the file's geoms)"
                      if isinstance(hand, SerialHand) else "")),
        FieldCheck("proof", report.caged, report.verdict.value
                   + ("" if method is None else f" ({method.value})")
                   + f", {report.time_s:.2f} s"))
    return HandCheck(theta, pose, fields, float(gap), report)


__all__ = ["FieldCheck", "HandCheck", "check_hand"]
