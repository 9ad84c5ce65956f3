"""A joint-space path as a trajectory a robot controller can run: every joint
by name, over time, at a velocity limit (``cageopt plan --trajectory``).

The path's states are joined by straight lines in joint space (the segments
the planners prove collision-free); each segment takes the time its largest
joint change needs at the limit, so no joint moves faster than it. The names
are the joints of the hand's MJCF scene (:mod:`cageopt.sim.scene`):
``finger{i}_joint{j}``, fingers and joints counted from 1; a hand read from
an MJCF file keeps the file's own joint names (its held joints are not among
them).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, positive_float
from cageopt.errors import ProblemError
from cageopt.hand import AnyHand, Hand

#: The default velocity limit of every joint [rad/s].
VELOCITY_LIMIT = 1.0
#: The formats of a trajectory file.
FORMATS = ("csv", "json")


@dataclass(frozen=True)
class Trajectory:
    """Named joint positions over time.

    Attributes:
        names: (J,) the joints' names.
        times: (K,) seconds from the start [s], increasing.
        positions: (K, J) every joint's angle at each time [rad].
        velocity_limit: the limit every joint keeps to [rad/s].
    """

    names: tuple[str, ...]
    times: FloatArray
    positions: FloatArray
    velocity_limit: float

    def to_json(self) -> dict[str, Any]:
        return {"joint_names": list(self.names), "velocity_limit": self.velocity_limit,
                "times": self.times.tolist(), "positions": self.positions.tolist()}

    def to_csv(self) -> str:
        """A header ``time,NAME,…`` and one row per state."""
        out = io.StringIO()
        out.write(",".join(["time", *self.names]) + "\n")
        for t, row in zip(self.times, self.positions, strict=True):
            out.write(",".join(repr(float(v)) for v in (t, *row)) + "\n")
        return out.getvalue()


def trajectory(hand: AnyHand, path: Any, velocity_limit: float = VELOCITY_LIMIT) -> Trajectory:
    """The trajectory of a joint-space ``path`` (K, C) [rad] of ``hand``'s
    coordinates, at ``velocity_limit`` [rad/s] (module docstring)."""
    limit = positive_float("--velocity-limit", velocity_limit)
    model = hand.model if isinstance(hand, Hand) else hand
    path = np.atleast_2d(np.asarray(path, dtype=float))
    if path.shape[0] == 0 or path.shape[1] != model.coordinates:
        raise ProblemError("path", f"expected states of {model.coordinates} coordinates")
    joints = np.array([np.concatenate(model.joint_angles(state)) for state in path])
    steps = np.abs(np.diff(joints, axis=0)).max(axis=1, initial=0.0) / limit
    times = np.concatenate([[0.0], np.cumsum(steps)])
    return Trajectory(model.joint_names, times, joints, limit)


__all__ = ["FORMATS", "VELOCITY_LIMIT", "Trajectory", "trajectory"]
