"""What a prover proves: one typed result for every method.

* :class:`Verdict` — ``caged`` and ``escapes`` are proofs; ``unknown`` says
  neither was reached (:class:`Reason` says why); ``interrupted`` says
  Ctrl-C stopped the work.
* :class:`Proof` — the verdict, the method, the resolution it was reached
  at, the escape path (re-checked collision-free), the capture region (a
  cage's), and the method's own numbers (its ``details``: one frozen
  dataclass per method, each with ``to_json``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Protocol

from cageopt.errors import ProblemError
from cageopt.exit_codes import ExitCode
from cageopt.objects import Pose


class Verdict(StrEnum):
    """What a proof established (compares equal to its string)."""

    CAGED = "caged"  #: a proof that the object cannot leave the hand
    ESCAPES = "escapes"  #: a proof of escape: a path re-checked collision-free
    UNKNOWN = "unknown"  #: neither proof within the resolution and the budget
    INTERRUPTED = "interrupted"  #: stopped by Ctrl-C before a proof

    @property
    def decided(self) -> bool:
        return self in (Verdict.CAGED, Verdict.ESCAPES)

    @property
    def exit_code(self) -> ExitCode:
        """``cageopt verify``'s exit code: 0 caged, 1 escapes or unknown, 130 interrupted."""
        return _EXIT_CODES[self]


_EXIT_CODES = {Verdict.CAGED: ExitCode.OK, Verdict.ESCAPES: ExitCode.NO,
               Verdict.UNKNOWN: ExitCode.NO, Verdict.INTERRUPTED: ExitCode.INTERRUPTED}


class Reason(StrEnum):
    """Why a proof was not reached (verdict ``unknown``)."""

    BUDGET = "budget"  #: the cells (or the planner's iterations) ran out
    TIME = "time"  #: the budget's deadline passed
    RESOLUTION = "resolution"  #: the finest cells still leak, and no escape was proven
    START_COLLIDES = "start-collides"  #: the start pose is not collision-free
    REACHES_OUTSIDE = "reaches-outside"  #: a flood reached the outside: no cage proven
    NOT_FOUND = "not-found"  #: a search found no escape (no proof of a cage either)
    HYPOTHESIS = "hypothesis"  #: a hypothesis of the argument does not hold


class Method(StrEnum):
    """How the verdict was reached."""

    CSPACE_CELLS = "cspace-cells"  #: the cell decomposition of position × orientation
    SPHERE_VOXELS = "sphere-voxels"  #: the sphere's voxel flood in the space of its centre
    SE3_RRT_CONNECT = "se3-rrt-connect"  #: the SE(3) escape planner (its path re-checked)
    CENTRE_FLOOD = "centre_flood"  #: the disk's flood of centre cubes blocked at every axis
    LINKING = "linking"  #: the torus' linking number with the hand loop, and the tip gap
    CONTAINED_PRIMITIVE = "contained-primitive"  #: a mesh holding a caged primitive


@dataclass(frozen=True)
class Capture:
    """The proven capture region: how much pose error the cage tolerates.

    Attributes:
        translation: [m] every displacement of the object up to this, at its
            orientation, stays in the proven component.
        rotation: [rad] likewise for tilts of its axis at its position (None
            for a sphere).
        position_volume: [m³] the component's cubes at the start's orientation
            cell (None when the proof gives no component: the linking argument).
        orientation_solid_angle: [sr] the component's orientation cells at the
            start's cube (None for a sphere, or without a component).
    """

    translation: float
    rotation: float | None
    position_volume: float | None
    orientation_solid_angle: float | None

    def to_json(self) -> dict[str, float | None]:
        return {"translation": self.translation, "rotation": self.rotation,
                "position_volume": self.position_volume,
                "orientation_solid_angle": self.orientation_solid_angle}


class Details(Protocol):
    """A method's own numbers (one frozen dataclass per method)."""

    def to_json(self, proof: Proof) -> dict[str, Any]:
        """The numbers as JSON, given the proof they belong to."""

    def summary(self, proof: Proof) -> str:
        """One line: what the proof found."""


@dataclass(frozen=True)
class Proof:
    """The result of one prover.

    Attributes:
        verdict: caged, escapes (both proofs), unknown or interrupted.
        method: the method.
        resolution: the finest cell edge, voxel edge or point motion between
            collision checks it reached [m].
        details: the method's numbers (:class:`Details`).
        path: object poses from the start into the region where the object
            cannot touch the hand (escapes only); every segment (linear in
            position, slerp in orientation) re-checked collision-free.
        path_clearance: the smallest clearance bound along the path [m].
        capture: the capture region (caged only; None when the method gives none).
        reason: why not decided (given exactly when the verdict is unknown).
        time_s: wall time [s].
    """

    verdict: Verdict
    method: Method
    resolution: float
    details: Details
    path: tuple[Pose, ...] = ()
    path_clearance: float | None = None
    capture: Capture | None = None
    reason: Reason | None = None
    time_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.verdict, Verdict):
            raise ProblemError("verdict", f"expected a Verdict, got {self.verdict!r}")
        if not (math.isfinite(self.resolution) and self.resolution >= 0.0):
            raise ProblemError("resolution", f"must be a number >= 0, got {self.resolution!r}")
        object.__setattr__(self, "path", tuple(self.path))
        if self.verdict is Verdict.ESCAPES and not self.path:
            raise ProblemError("path", "an escape needs its path")
        if self.capture is not None and self.verdict is not Verdict.CAGED:
            raise ProblemError("capture", "a capture region needs a proven cage")
        if (self.verdict is Verdict.UNKNOWN) != (self.reason is not None):
            raise ProblemError("reason", "a reason is given exactly when the verdict is unknown")

    @property
    def proven(self) -> bool:
        """True only for a proof of the cage."""
        return self.verdict is Verdict.CAGED

    @property
    def ran_out(self) -> bool:
        """Whether the budget (its cells or its deadline) ran out before a verdict."""
        return self.reason in (Reason.BUDGET, Reason.TIME)

    @property
    def interrupted(self) -> bool:
        return self.verdict is Verdict.INTERRUPTED

    def details_json(self) -> dict[str, Any]:
        """The method's numbers as JSON."""
        return self.details.to_json(self)

    @property
    def summary(self) -> str:
        """One line: what the proof found (the method's own words)."""
        return self.details.summary(self)


__all__ = ["Capture", "Details", "Method", "Proof", "Reason", "Verdict"]
