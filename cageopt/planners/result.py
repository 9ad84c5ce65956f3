"""What a planner returns: a status, the path, the final certificate, statistics."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, Protocol

import numpy as np

from cageopt._validate import FloatArray
from cageopt.exit_codes import ExitCode
from cageopt.objects import Pose


class PlanStatus(StrEnum):
    """Outcome of a planning run."""

    CAGED = "caged"  #: the path ends in a configuration certify accepts
    NO_CAGE_WITHIN_BUDGET = "no_cage_within_budget"  #: the RRT ran out of iterations or time
    START_IN_COLLISION = "start_in_collision"  #: start.theta touches the object
    NO_CAGE = "no_cage"  #: the optimiser found no certified cage (see ``synthesis``)
    NO_PATH_WITHIN_BUDGET = "no_path_within_budget"  #: a cage, but no approach path found
    #: the optimiser's cage holds by its certificate, but the verify cascade did not
    #: prove it (a mesh's goal is proven by the cascade, :mod:`cageopt.mesh.planning`)
    GOAL_NOT_PROVEN = "goal_not_proven"
    #: the final configuration is a certified cage, but the path to it is not
    #: proven collision-free with the exact bodies (and could not be repaired)
    PATH_NOT_CERTIFIED = "path_not_certified"
    INTERRUPTED = "interrupted"  #: stopped by Ctrl-C; the tree so far is in the stats

    @property
    def exit_code(self) -> ExitCode:
        """Exit code of ``cageopt plan``: 0 caged, 130 interrupted, 1 otherwise."""
        if self is PlanStatus.INTERRUPTED:
            return ExitCode.INTERRUPTED
        return ExitCode.answer(self is PlanStatus.CAGED)


class GoalCertificate(Protocol):
    """The certificate of a plan's final configuration (:class:`cageopt.certificate.
    Certificate`; for a mesh, :class:`cageopt.mesh.planning.MeshGoal`)."""

    @property
    def caged(self) -> bool: ...

    @property
    def hints(self) -> tuple[str, ...]: ...

    def to_json(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class PlanStats:
    """Counters of a planning run.

    Attributes:
        iterations: tree-growing iterations (samples drawn).
        nodes: configurations in the tree(s).
        collision_checks: configurations checked against the object.
        pair_queries: fcl calls (link–piece pairs that the bounding spheres
            could not rule out).
        goal_checks: new nodes tested against the sufficient conditions;
            certify_calls: of those, the ones that reached :func:`certify`;
            proofs: of those, the ones whose proof ran (a disk's centre
            flood); proofs_skipped: the ones not proven for their margin
            (:mod:`cageopt.planners.goal`).
        time_s: wall time to the final certificate [s] (for ``optimise``,
            synthesis plus approach path; for the RRT with the paper's
            geometry, including the exact-body proof and repair of the path,
            without which it could not report a cage).
        path_length: joint-space length of the path [rad].
        path_certified: whether :func:`~cageopt.planners.motion.certified_path`
            proves the (returned) path collision-free with the exact bodies
            (None: not run). ``False`` means "not proven", not necessarily
            "collides"; ``path_min_clearance`` < 0 means it does collide.
        path_min_clearance: smallest clearance seen along the path [m].
        verify_time_s: time of that proof [s] (not in ``time_s``).
        extra: method-specific numbers (e.g. the approach kind, synthesis time).
    """

    iterations: int = 0
    nodes: int = 0
    collision_checks: int = 0
    pair_queries: int = 0
    goal_checks: int = 0
    certify_calls: int = 0
    proofs: int = 0
    proofs_skipped: int = 0
    time_s: float = 0.0
    path_length: float = 0.0
    path_certified: bool | None = None
    path_min_clearance: float = float("nan")
    verify_time_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "iterations": self.iterations, "nodes": self.nodes,
            "collision_checks": self.collision_checks, "pair_queries": self.pair_queries,
            "goal_checks": self.goal_checks, "certify_calls": self.certify_calls,
            "proofs": self.proofs, "proofs_skipped": self.proofs_skipped,
            "time_s": self.time_s, "path_length": self.path_length,
            "path_certified": self.path_certified,
            "path_min_clearance": self.path_min_clearance,
            "verify_time_s": self.verify_time_s, **self.extra,
        }


@dataclass(frozen=True)
class PlanResult:
    """A planning run.

    Attributes:
        status: see :class:`PlanStatus`.
        method: ``"rrt"`` or ``"optimise"``.
        path: (K, L) configurations from ``start.theta`` to the final one
            [rad] (K = 1 when the start itself is the answer or nothing moved).
        certificate: the certificate of the final configuration (None when
            there is none, e.g. no cage within budget).
        object_pose: the object's pose (fixed relative to the palm throughout).
        stats: counters and times.
        geometry: collision model used while planning (``exact``/``paper``).
        synthesis: for ``optimise``, the :class:`~cageopt.synthesis.SynthesisResult`.
    """

    status: PlanStatus
    method: str
    path: FloatArray
    certificate: GoalCertificate | None
    object_pose: Pose
    stats: PlanStats
    geometry: str = "exact"
    synthesis: Any = None

    def __post_init__(self) -> None:
        path = np.array(self.path, dtype=float)
        if path.ndim != 2 or len(path) == 0:
            raise ValueError("path must be a non-empty (K, L) array")
        path.setflags(write=False)
        object.__setattr__(self, "path", path)

    @property
    def caged(self) -> bool:
        """A certified cage *and* a path to it proven collision-free."""
        return self.status is PlanStatus.CAGED

    @property
    def goal_certified(self) -> bool:
        """Whether the final configuration alone is a certified cage (also
        true for PATH_NOT_CERTIFIED and NO_PATH_WITHIN_BUDGET)."""
        return self.certificate is not None and self.certificate.caged

    @property
    def theta(self) -> FloatArray:
        """(L,) the final configuration [rad]."""
        return self.path[-1]

    def to_json(self) -> dict[str, Any]:
        """docs/reference.md's keys, plus ``path``, ``stats``, ``status``, ``method``
        and ``goal_certified``; ``caged`` is :attr:`caged` (path included)."""
        if self.certificate is not None:
            payload = self.certificate.to_json()
        else:
            payload = {"theta": [float(v) for v in self.theta], "margin": None,
                       "clearance": None, "object_pose": self.object_pose.to_json(),
                       "conditions": {}, "enclosure": None}
        payload.update({
            "caged": self.caged,
            "goal_certified": self.goal_certified,
            "status": self.status.value,
            "method": self.method,
            "geometry": self.geometry,
            "path": [[float(v) for v in state] for state in self.path],
            "stats": self.stats.to_json(),
            "time_s": self.stats.time_s,
        })
        return payload
