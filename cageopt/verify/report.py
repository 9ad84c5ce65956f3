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

    * ``CAGED`` — a proof: the configuration-space prover (or the sphere's
      voxel test, the disk's centre flood, the torus' linking argument) found
      the object confined. Never used for a mere absence of an escape.
    * ``ESCAPES`` — a proof: an escape path was found and re-checked densely
      with distances of our own.
    * ``UNKNOWN`` — neither within the resolution and budget (for a ring
      that is not a torus, what the SE(3) planner's "no escape found" means).
    """

    CAGED = "caged"
    ESCAPES = "escapes"
    UNKNOWN = "unknown"


#: Exit code of ``cageopt verify`` for each verdict (docs/reference.md: 0 caged, 1 otherwise).
EXIT_CODES = {Verdict.CAGED: 0, Verdict.ESCAPES: 1, Verdict.UNKNOWN: 1}


class Method(Enum):
    """How the verdict was reached."""

    CSPACE_CELLS = "cspace-cells"  # sound cell decomposition of position × orientation
    SPHERE_VOXELS = "sphere-voxels"  # sound voxel flood fill in the 3-D C-space
    SE3_RRT_CONNECT = "se3-rrt-connect"  # sampling-based escape planner in SE(3)
    # Second proofs (:mod:`cageopt.verify.second_proofs`), named as ``certify``'s proofs:
    CENTRE_FLOOD = "centre_flood"  # disk: the flood of centre cubes blocked at every axis
    LINKING = "linking"  # torus: linking number ≠ 0 with the hand loop, and the tip gap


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
        escape_radius: ``(lo, hi)`` [m] with ``--threshold``: the largest size
            proven to escape and the smallest proven caged (sphere and disk
            radius, ring tube radius d_ring/2, as ``certified_radius``), at the
            final resolution (either None when never proven), or None.
        certified_radius: the smallest size the paper's sufficient conditions
            certify at this θ̄, ``size − margin`` [m]: r* for sphere and disk,
            the tube radius d_ring/2 − margin for a ring.
        linking_number: the ring's core linked with the hand loop (ring), or None
            when not a ring or degenerate (core through the loop).
        time_s: wall time of the verification [s].
        stats: method-specific numbers (levels, voxel counts, tree sizes, …).
        cells: the prover's cell counts (``visited``, ``blocked``, ``free``,
            ``mixed``, ``cell_size`` [m], ``cell_angle`` [rad], ``memory_bytes``,
            ``reason`` when unknown), or None for the other methods.
        capture: the proven capture region (:class:`cageopt.verify.cspace.Capture`
            as JSON: ``translation`` [m], ``rotation`` [rad], ``position_volume``
            [m³], ``orientation_solid_angle`` [sr]; the last two None for the
            linking argument) when caged by the cells, the centre flood or the
            linking argument.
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
    cells: dict[str, Any] | None = None
    capture: dict[str, float | None] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.verdict, Verdict):
            raise ProblemError("verdict", f"expected a Verdict, got {self.verdict!r}")
        if not (math.isfinite(self.resolution) and self.resolution > 0.0):
            raise ProblemError("resolution", f"must be positive, got {self.resolution!r}")
        object.__setattr__(self, "escape_path", tuple(self.escape_path))
        if self.verdict is Verdict.ESCAPES and not self.escape_path:
            raise ProblemError("escape_path", "an escape needs its path")
        object.__setattr__(self, "stats", dict(self.stats))
        if self.cells is not None:
            object.__setattr__(self, "cells", dict(self.cells))
        if self.capture is not None:
            if self.verdict is not Verdict.CAGED:
                raise ProblemError("capture", "a capture region needs a proven cage")
            object.__setattr__(self, "capture", dict(self.capture))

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
            "cells": None if self.cells is None else dict(self.cells),
            "capture": None if self.capture is None else dict(self.capture),
        }
