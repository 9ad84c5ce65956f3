"""Hints for unit slips, given where a verdict is explained (text and JSON).

A verdict that fails for a reason that looks like a slip of units says so:

* joint angles beyond a full turn: degrees given for radians (the rule that
  refuses joint limits in degrees, :func:`cageopt.hand.beyond_full_turn`);
* an object larger than the hand can reach (:attr:`cageopt.hand.Hand.reach`):
  millimetres given for metres, in a problem file or a mesh file;
* an object placed at or below the palm (z ≤ 0 in the palm frame), where no
  finger can close around it: the fingers rise from the palm towards +z.

The hints only explain; they never change a verdict.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cageopt.hand import beyond_full_turn, degrees_note
from cageopt.objects import Pose
from cageopt.problem import Problem


def unit_hints(problem: Problem, theta: Any = None, pose: Pose | None = None
               ) -> tuple[str, ...]:
    """The hints that apply to ``problem`` at θ̄ (L,) [rad] (None: not
    given) with the object at ``pose`` (None: not placed), in this order:
    angles, size, placement."""
    found = [theta_hint(theta) if theta is not None else None, size_hint(problem),
             placement_hint(pose) if pose is not None else None]
    return tuple(hint for hint in found if hint is not None)


def theta_hint(theta: Any) -> str | None:
    """A hint when a joint angle of θ̄ [rad] is beyond a full turn."""
    values = np.ravel(np.asarray(theta, dtype=float))
    index = beyond_full_turn(values)
    if index is None:
        return None
    shown = ", ".join(f"{v:g}" for v in values)
    return (f"theta [{shown}] rad: joint {index + 1} is beyond a full turn (2π rad): "
            f"degrees? {degrees_note(values)}")


def size_hint(problem: Problem) -> str | None:
    """A hint when the object's defining size is larger than the hand's reach."""
    size, reach = problem.object.size, problem.hand.reach
    if size <= reach:
        return None
    where = f"the hand reaches {reach:.4g} m from the palm centre"
    shape = problem.object.shape
    if shape == "mesh":
        return (f"the mesh is {2.0 * size:.4g} m across at its thinnest, and {where}: is "
                "the mesh file in millimetres? Its coordinates are read in metres")
    what = "tube radius" if shape == "ring" else "radius"
    return (f"the {shape}'s {what} is {size:.4g} m, and {where}: are the problem's sizes in "
            "millimetres? They are read in metres")


def placement_hint(pose: Pose) -> str | None:
    """A hint when the object's origin is at or below the palm plane z = 0."""
    height = float(pose.position[2])
    if height > 0.0:
        return None
    return (f"the object is at z = {height:.4g} m, at or below the palm (z = 0): the fingers "
            "close above the palm, towards +z of the palm frame")
