"""The verifier's verdicts and its report."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from cageopt.errors import ProblemError
from cageopt.objects import Pose


class Verdict(Enum):
    """What the independent verification established.

    * ``CAGED`` — a proof: the sound voxel test (sphere) found the object's
      free component bounded. Never used for a mere absence of an escape.
    * ``ESCAPES`` — a proof: an escape path was found and re-checked densely
      with distances of our own.
    * ``UNKNOWN`` — neither within the resolution and budget; for disk and
      ring (SE(3)) this is what "no escape found" means.
    """

    CAGED = "caged"
    ESCAPES = "escapes"
    UNKNOWN = "unknown"


#: Exit code of ``cageopt verify`` for each verdict (conventions: 0 caged, 1 otherwise).
EXIT_CODES = {Verdict.CAGED: 0, Verdict.ESCAPES: 1, Verdict.UNKNOWN: 1}


class Method(Enum):
    """How the verdict was reached."""

    SPHERE_VOXELS = "sphere-voxels"  # sound voxel flood fill in the 3-D C-space
    SE3_RRT_CONNECT = "se3-rrt-connect"  # sampling-based escape planner in SE(3)


@dataclass(frozen=True)
class EscapeReport:
    """The result of :func:`cageopt.verify.verify`.

    Attributes:
        verdict: caged (proof), escapes (proof) or unknown.
        method: the method used.
        resolution: finest voxel edge (sphere), or the largest motion of any
            object point between two collision checks (SE(3)) [m].
        object_pose: the object's start pose.
        escape_path: object poses from the start to far outside the hand (empty
            unless the verdict is ``ESCAPES``); every segment (linear in
            position, slerp in orientation) has been re-checked collision-free.
        escape_radius: ``(lo, hi)`` [m] with ``--threshold`` (sphere): the
            largest radius proven to escape and the smallest proven caged, at
            the final resolution (either None when never proven), or None.
        certified_radius: the smallest size the paper's sufficient conditions
            certify at this θ̄, ``size − margin`` [m]: r* for sphere and disk,
            the tube radius d_ring/2 − margin for a ring.
        linking_number: the ring's core linked with the hand loop (ring), or None
            when not a ring or degenerate (core through the loop).
        time_s: wall time of the verification [s].
        stats: method-specific numbers (levels, voxel counts, tree sizes, …).
    """

    verdict: Verdict
    method: Method
    resolution: float
    object_pose: Pose
    escape_path: tuple[Pose, ...] = ()
    escape_radius: tuple[float | None, float | None] | None = None
    certified_radius: float | None = None
    linking_number: int | None = None
    time_s: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.verdict, Verdict):
            raise ProblemError("verdict", f"expected a Verdict, got {self.verdict!r}")
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise ProblemError("resolution", f"must be positive, got {self.resolution!r}")
        object.__setattr__(self, "escape_path", tuple(self.escape_path))
        if self.verdict is Verdict.ESCAPES and not self.escape_path:
            raise ProblemError("escape_path", "an escape needs its path")
        object.__setattr__(self, "stats", dict(self.stats))

    @property
    def caged(self) -> bool:
        """True only for a proof of the cage."""
        return self.verdict is Verdict.CAGED

    def to_json(self) -> dict[str, Any]:
        """The JSON object of ``cageopt verify --json``."""
        return {
            "verdict": self.verdict.value,
            "method": self.method.value,
            "resolution": self.resolution,
            "object_pose": self.object_pose.to_json(),
            "escape_path": [pose.to_json() for pose in self.escape_path],
            "escape_radius": list(self.escape_radius) if self.escape_radius else None,
            "certified_radius": self.certified_radius,
            "linking_number": self.linking_number,
            "time_s": self.time_s,
            "stats": dict(self.stats),
        }
