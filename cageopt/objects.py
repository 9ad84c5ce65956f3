"""Objects to cage and their poses in the palm frame (docs/reference.md).

* :class:`Sphere` — its origin is its centre.
* :class:`Disk` — zero thickness; origin at the centre, normal along local z.
* :class:`SweptCircleRing` — a circle of diameter ``tube_diameter`` swept along
  a closed core curve (the paper's "ring-like object", Sec. IV.D);
  :class:`Torus` is the one with a circular core in the local x–y plane.
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from cageopt._validate import FloatArray, frozen_array, positive_float
from cageopt.errors import ProblemError
from cageopt.geometry.rotations import quaternion_matrix

IDENTITY_QUATERNION = (1.0, 0.0, 0.0, 0.0)

#: Object sizes accepted [m] (beyond them the geometry degenerates).
MIN_OBJECT_SIZE, MAX_OBJECT_SIZE = 1e-5, 1e2


def _object_size(field: str, value: object) -> float:
    size = positive_float(field, value)
    if not MIN_OBJECT_SIZE <= size <= MAX_OBJECT_SIZE:
        raise ProblemError(field, f"{size:g} m is outside [{MIN_OBJECT_SIZE:g}, "
                           f"{MAX_OBJECT_SIZE:g}] m")
    return size


@functools.lru_cache(maxsize=4096)
def _rotation_matrix(w: float, x: float, y: float, z: float) -> FloatArray:
    # Cached: a sweep's thousands of designs (or a planner's poses) mostly
    # share a few orientations, and the matrix is handed out read-only.
    matrix = quaternion_matrix(w, x, y, z)
    matrix.setflags(write=False)
    return matrix


@dataclass(frozen=True)
class Pose:
    """Pose of an object in the palm frame P.

    Attributes:
        position: (3,) origin of the object frame [m].
        quaternion: (4,) unit quaternion [w, x, y, z], P ← object.
    """

    position: FloatArray
    quaternion: FloatArray = field(default_factory=lambda: np.array(IDENTITY_QUATERNION))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", frozen_array("object.position", self.position, (3,)))
        q = np.array(frozen_array("object.quaternion", self.quaternion, (4,)))
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > 1e-3:
            raise ProblemError("object.quaternion", f"must be a unit quaternion, norm is {norm:g}")
        q /= norm
        q.setflags(write=False)
        object.__setattr__(self, "quaternion", q)

    @property
    def rotation(self) -> FloatArray:
        """(3, 3) rotation matrix P ← object (read-only)."""
        return _rotation_matrix(*self.quaternion)

    def apply(self, points: FloatArray) -> FloatArray:
        """(n, 3) points of the object frame expressed in the palm frame [m]."""
        return np.asarray(points) @ self.rotation.T + self.position

    def to_json(self) -> dict[str, list[float]]:
        return {"position": [float(v) for v in self.position],
                "quaternion": [float(v) for v in self.quaternion]}


def as_pose(value: object, field: str = "object_pose") -> Pose | None:
    """``value`` as a :class:`Pose`: a Pose, a ``(position, quaternion)`` pair
    ((3,) [m], (4,) [w, x, y, z]) or None (no pose); anything else is a
    one-line ProblemError naming ``field``."""
    if value is None or isinstance(value, Pose):
        return value
    if not isinstance(value, tuple | list) or len(value) != 2:
        got = f"{len(value)} items" if isinstance(value, tuple | list) else type(value).__name__
        raise ProblemError(field, f"expected a Pose or a (position, quaternion) pair, got {got}")
    try:
        return Pose(*value)
    except ProblemError as error:
        part = "quaternion" if error.field.endswith("quaternion") else "position"
        raise ProblemError(f"{field}.{part}", error.reason) from None


class CageObject(ABC):
    """Common interface of the objects the paper's conditions apply to."""

    shape: ClassVar[str]

    @property
    @abstractmethod
    def size(self) -> float:
        """The defining size the margin is measured on [m] (radius, or tube radius)."""

    @property
    @abstractmethod
    def reach(self) -> float:
        """ρ [m]: the largest distance of an object point from its origin."""

    @abstractmethod
    def to_json(self) -> dict[str, object]:
        """The object's defining fields, as in a problem file."""


@dataclass(frozen=True)
class _RoundObject(CageObject):
    """An object whose defining size is one ``radius`` [m]."""

    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _object_size("object.radius", self.radius))

    @property
    def size(self) -> float:
        return self.radius

    @property
    def reach(self) -> float:
        return float(self.radius)

    def to_json(self) -> dict[str, object]:
        return {"shape": self.shape, "radius": self.radius}


@dataclass(frozen=True)
class Sphere(_RoundObject):
    """A sphere of ``radius`` [m]."""

    shape: ClassVar[str] = "sphere"


@dataclass(frozen=True)
class Disk(_RoundObject):
    """A disk of zero thickness and ``radius`` [m], normal along local z."""

    shape: ClassVar[str] = "disk"


class SweptCircleRing(CageObject):
    """A ring-like object: a circle of diameter ``tube_diameter`` [m] swept
    along a closed core curve, perpendicular to it (paper, Sec. IV.D).

    Subclasses give the core curve; everything else (the caging condition
    (18), the linking number, the collision bodies) works from it.
    """

    shape: ClassVar[str] = "ring"

    @property
    @abstractmethod
    def tube_diameter(self) -> float:
        """d_ring [m]."""

    @abstractmethod
    def core_polyline(self, segments: int) -> tuple[FloatArray, float]:
        """``(points, deviation)``: (segments, 3) vertices of a closed polyline
        (last joins first) along the core, in the object frame [m], and a bound
        on the distance from any core point to the polyline [m]."""

    def core_deviation(self, segments: int) -> float:
        """The bound [m] on the distance from any core point to the polyline of
        ``segments`` vertices (:meth:`core_polyline`'s second value)."""
        return self.core_polyline(segments)[1]

    @property
    def size(self) -> float:
        return 0.5 * self.tube_diameter

    @property
    def reach(self) -> float:
        core, deviation = self.core_polyline(256)
        return float(np.linalg.norm(core, axis=1).max()) + deviation + 0.5 * self.tube_diameter


@dataclass(frozen=True)
class Torus(SweptCircleRing):
    """A torus given by its outer and inner diameters [m]; its core circle of
    radius (outer + inner)/4 lies in the local x–y plane (axis = local z)."""

    outer_diameter: float
    inner_diameter: float

    def __post_init__(self) -> None:
        outer = _object_size("object.outer_diameter", self.outer_diameter)
        inner = _object_size("object.inner_diameter", self.inner_diameter)
        if inner >= outer:
            raise ProblemError("object.inner_diameter", "must be smaller than outer_diameter")
        object.__setattr__(self, "outer_diameter", outer)
        object.__setattr__(self, "inner_diameter", inner)

    @property
    def core_radius(self) -> float:
        """Radius of the core circle [m]."""
        return 0.25 * (self.outer_diameter + self.inner_diameter)

    @property
    def tube_diameter(self) -> float:
        return 0.5 * (self.outer_diameter - self.inner_diameter)

    @property
    def reach(self) -> float:
        return self.core_radius + 0.5 * self.tube_diameter

    def core_polyline(self, segments: int) -> tuple[FloatArray, float]:
        angles = 2.0 * np.pi * np.arange(segments) / segments
        points = self.core_radius * np.stack(
            [np.cos(angles), np.sin(angles), np.zeros(segments)], axis=1
        )
        return points, self.core_deviation(segments)

    def core_deviation(self, segments: int) -> float:
        # Sagitta of one chord: the farthest the arc gets from its chord.
        return self.core_radius * (1.0 - math.cos(math.pi / segments))

    def to_json(self) -> dict[str, object]:
        return {"shape": self.shape, "outer_diameter": self.outer_diameter,
                "inner_diameter": self.inner_diameter}
