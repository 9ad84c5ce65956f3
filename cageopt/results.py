"""Result files: the configuration a ``solve --out`` or ``plan --out`` JSON holds.

Commands that take a configuration read it from here, so that a result can
be passed on without retyping θ̄ and the pose. Nothing in a result is trusted
but its numbers: whoever reads one certifies the configuration again.
"""

from __future__ import annotations

from typing import Any

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError
from cageopt.objects import Pose


def payload_configuration(payload: dict[str, Any], problem: Any
                          ) -> tuple[FloatArray | None, Pose | None, FloatArray | None]:
    """θ̄ (L,) [rad], the object's pose and the joint-space path (K, L) [rad]
    of a result JSON, each None when absent, validated against ``problem``.

    A result with ``theta`` must give ``object_pose`` (``position`` (3,) [m],
    ``quaternion`` (4,) [w, x, y, z]); ProblemError names the offending field.
    """
    hand = problem.hand
    theta = payload.get("theta")
    if theta is None:
        result_theta, pose = None, None
    else:
        result_theta = hand.check_theta(theta, "theta")
        pose = _payload_pose(payload.get("object_pose"), "object_pose")
    path = payload.get("path")
    if path is None or (isinstance(path, list) and not path):
        return result_theta, pose, None
    return result_theta, pose, frozen_array("path", path, (None, hand.coordinates))


def _payload_pose(table: Any, name: str) -> Pose:
    if not isinstance(table, dict):
        missing = "missing" if table is None else f"expected a table, got {type(table).__name__}"
        raise ProblemError(name, f"{missing} (position and quaternion of the object)")
    for key in ("position", "quaternion"):
        if key not in table:
            raise ProblemError(f"{name}.{key}", "missing")
    try:
        return Pose(frozen_array(f"{name}.position", table["position"], (3,)),
                    frozen_array(f"{name}.quaternion", table["quaternion"], (4,)))
    except ProblemError as error:
        if error.field.startswith(name):
            raise
        raise ProblemError(f"{name}.{error.field.rsplit('.', 1)[-1]}", error.reason) from None
