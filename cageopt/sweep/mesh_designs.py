"""A design of a sweep over a mesh problem: its max-margin cage through the primitive
it contains (:func:`cageopt.mesh.composite.synthesize_composite`), proven by the
mesh's verify cascade under a time budget (:func:`cageopt.mesh.design.optimise_cage`).

Its row has the columns of every design (``status``, ``caged``, ``margin`` — the
primitive's —, ``clearance`` — the whole mesh's —, the pose, ``time_s``) and
``verdict``, the cascade's verdict at the cage, with ``verify_time_s`` [s]. A
design is ``caged`` only when the cascade proves it; a cage the cascade leaves
undecided is ``not_certified``, with the verdict in ``reason``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from cageopt.problem import Problem
from cageopt.synthesis import Status

#: The verify cascade's time per design [s], unless the sweep says
#: (``settings["verify_time_limit"]``).
VERIFY_TIME_LIMIT = 60.0


def mesh_row(problem: Problem, settings: Mapping[str, Any], attempts: int, elapsed: float
             ) -> dict[str, Any]:
    """The row of one mesh design (module docstring); ``elapsed`` [s] is added to
    its own time (the design's time before the synthesis)."""
    from cageopt.mesh.design import optimise_cage

    started = time.perf_counter()
    found = optimise_cage(problem, starts=settings["starts"], seed=settings["seed"],
                          polish=settings["polish"], solver=settings["solver"],
                          time_limit=settings.get("verify_time_limit", VERIFY_TIME_LIMIT))
    result, goal = found.result, found.goal
    verdict = None if goal is None or goal.verdict is None else goal.verdict.value
    status = result.status
    reason = None
    if goal is not None and not goal.caged:
        status, reason = Status.NOT_CERTIFIED, f"the verify cascade left the cage {verdict}"
    elif not result.caged:
        reason = result.blocking or (", ".join(result.certificate.failures)
                                     if result.certificate is not None else None)
    pose = result.object_pose
    return {
        "status": status.value, "caged": found.caged,
        "margin": float(result.margin), "clearance": float(result.clearance),
        "theta": None if result.theta is None else [float(v) for v in result.theta],
        "object_position": None if pose is None else [float(v) for v in pose.position],
        "object_quaternion": None if pose is None else [float(v) for v in pose.quaternion],
        "binding": ",".join(result.synthesis.binding), "reason": reason, "error": None,
        "warm": False, "solves": len(result.attempts), "attempts": attempts,
        "time_s": elapsed + time.perf_counter() - started, "verdict": verdict,
        "verify_time_s": found.proof_time_s,
    }


__all__ = ["VERIFY_TIME_LIMIT", "mesh_row"]
