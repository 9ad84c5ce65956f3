"""The escape height under gravity as a typed result, and gravity given by
the user (a vector in the palm frame or a preset).

The escape height h [m] is the least, over all collision-free escape paths,
of the largest rise of the object's centre against gravity along the path,
above its start. :class:`EscapeHeight` holds a proven bracket
``lower ≤ h ≤ upper`` (:mod:`.escape_height` proves both ends), the path of
the upper end, and with a mass the energy ``m |g| h`` [J] the object must
gain to leave the hand.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError
from cageopt.objects import Pose

#: Standard gravity [m/s²].
STANDARD_GRAVITY = 9.80665
#: Gravity in the palm frame [m/s²] by name: the palm faces up (gravity
#: towards the palm, −z) or down (gravity towards the fingertips, +z).
GRAVITY_PRESETS: dict[str, tuple[float, float, float]] = {
    "palm-up": (0.0, 0.0, -STANDARD_GRAVITY),
    "palm-down": (0.0, 0.0, STANDARD_GRAVITY),
}


def gravity_vector(value: str | Sequence[float] | FloatArray, field: str = "gravity"
                   ) -> FloatArray:
    """(3,) gravity [m/s²] in the palm frame from a preset name
    (:data:`GRAVITY_PRESETS`), ``"gx,gy,gz"`` or three numbers; a ProblemError
    naming ``field`` unless finite and not zero."""
    if isinstance(value, str):
        if value in GRAVITY_PRESETS:
            return frozen_array(field, GRAVITY_PRESETS[value], (3,))
        try:
            value = [float(part) for part in value.split(",")]
        except ValueError:
            names = ", ".join(GRAVITY_PRESETS)
            raise ProblemError(field, f"expected gx,gy,gz [m/s^2] or one of {names}, "
                               f"got {value!r}") from None
    vector = frozen_array(field, value, (3,))
    if not float(np.linalg.norm(vector)) > 0.0:
        raise ProblemError(field, "must not be zero")
    return vector


def check_mass(mass: float | None, field: str = "mass") -> float | None:
    """The object's mass [kg] (None: no energy), a ProblemError unless positive."""
    if mass is None:
        return None
    if isinstance(mass, bool) or not isinstance(mass, int | float) or not (
            math.isfinite(mass) and mass > 0.0):
        raise ProblemError(field, f"must be a positive number [kg], got {mass!r}")
    return float(mass)


class Hold(StrEnum):
    """What the bracket proves about the object under gravity."""

    CAGED = "caged"  #: h = ∞: the object cannot leave at all (the cage proof)
    HELD = "held"  #: 0 < lower: it must rise at least ``lower`` to leave
    FALLS_OUT = "falls-out"  #: upper = 0: a proven path out that never rises
    UNDECIDED = "undecided"  #: lower = 0 < upper: neither proof
    INTERRUPTED = "interrupted"  #: Ctrl-C (the bracket so far is kept)


@dataclass(frozen=True)
class HeightLevel:
    """One level of cells: its cube edge [m], the bracket after it [m], the cells
    classified and the floods run, and the time since the start [s]."""

    cell_size: float
    lower: float
    upper: float
    cells: int
    floods: int
    time_s: float

    def to_json(self) -> dict[str, Any]:
        return {"cell_size": self.cell_size, "lower": _finite(self.lower),
                "upper": _finite(self.upper), "cells": self.cells, "floods": self.floods,
                "time_s": self.time_s}


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class EscapeHeight:
    """The escape height bracket (module docstring).

    Attributes:
        hold: what the bracket proves (:class:`Hold`).
        lower: [m] proven: every escape path rises at least this much (∞: caged).
        upper: [m] the largest rise along ``path`` (∞ when no path was proven).
        path: poses from the start to where the object cannot touch the hand,
            re-checked collision-free (positions linear, orientations slerp
            between poses, so the highest point is a pose of the path).
        highest: the index in ``path`` of its highest pose, or None.
        path_clearance: the smallest clearance bound along the path [m], or None.
        gravity: (3,) [m/s²] in the palm frame.
        start_height: [m] the start centre's height along −gravity.
        mass: [kg], or None.
        cells: cells classified over every level.
        cell_size: the finest cube edge reached [m] (0 when no level ran).
        levels: per level.
        time_s: wall time [s].
        note: why the bracket is not tighter (start collides, budget), or None.
    """

    hold: Hold
    lower: float
    upper: float
    path: tuple[Pose, ...]
    highest: int | None
    path_clearance: float | None
    gravity: FloatArray
    start_height: float
    mass: float | None = None
    cells: int = 0
    cell_size: float = 0.0
    levels: tuple[HeightLevel, ...] = ()
    time_s: float = 0.0
    note: str | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.lower <= self.upper:
            raise ProblemError("escape_height", f"needs 0 <= lower <= upper, got "
                               f"[{self.lower!r}, {self.upper!r}]")
        if (self.highest is None) != (not self.path):
            raise ProblemError("escape_height.highest", "given exactly with a path")

    @property
    def energy_lower(self) -> float | None:
        """m |g| lower [J], or None without a mass."""
        return self._energy(self.lower)

    @property
    def energy_upper(self) -> float | None:
        """m |g| upper [J], or None without a mass."""
        return self._energy(self.upper)

    def _energy(self, height: float) -> float | None:
        if self.mass is None:
            return None
        return self.mass * float(np.linalg.norm(self.gravity)) * height

    def to_json(self) -> dict[str, Any]:
        """The ``escape_height`` object of ``verify --json`` (docs/reference.md)."""
        highest = None if self.highest is None else self.path[self.highest].to_json()
        return {"hold": self.hold.value, "lower": _finite(self.lower),
                "upper": _finite(self.upper), "caged": self.hold is Hold.CAGED,
                "gravity": [float(v) for v in self.gravity],
                "start_height": self.start_height, "mass": self.mass,
                "energy_lower": _json_energy(self.energy_lower),
                "energy_upper": _json_energy(self.energy_upper),
                "path": [pose.to_json() for pose in self.path], "highest": highest,
                "path_clearance": self.path_clearance, "cells": self.cells,
                "cell_size": self.cell_size, "levels": [lv.to_json() for lv in self.levels],
                "time_s": self.time_s, "note": self.note}


def caged_height(gravity: FloatArray, pose: Pose, mass: float | None) -> EscapeHeight:
    """The escape height of a proven cage: ∞ (no escape path exists at all)."""
    gravity = np.asarray(gravity, dtype=float)
    up = -gravity / float(np.linalg.norm(gravity))
    return EscapeHeight(Hold.CAGED, math.inf, math.inf, (), None, None, gravity,
                        float(np.asarray(pose.position) @ up), mass)


def _json_energy(value: float | None) -> float | None:
    return None if value is None else _finite(value)


__all__ = ["GRAVITY_PRESETS", "STANDARD_GRAVITY", "EscapeHeight", "HeightLevel", "Hold",
           "caged_height", "check_mass", "gravity_vector"]
