"""A hand as chains of rigid bodies on a palm, each body turning about its own
joint axis and holding its own capsules: the kinematics of a real hand's
file (an MJCF model's tree), where a finger's links need not lie in one
plane, its joint axes need not be parallel and a body's capsules need not
run from its joint to the next one.

Each :class:`Link` sits on its parent (the palm, or the previous link of its
finger) at a fixed ``position`` and ``rotation`` when its joint is at its
reference angle, and turns about the line through ``anchor`` along ``axis``
(both in the link's own frame) by q − ``ref``. With the parent's frame
(R_p, p_p), the link's frame at joint angle q is

    R = R_p · rotation · A(q − ref),
    p = p_p + R_p · rotation · (anchor − A(q − ref) · anchor) + R_p · position,

A(φ) the rotation by φ about ``axis`` (Rodrigues' formula), as MuJoCo turns a
body about its hinge. A capsule is two points fixed in its link's frame and
a radius. A hand's coordinates θ̄ drive its joints linearly, as a
:class:`cageopt.hand_model.HandModel`'s (``coupling``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError
from cageopt.hand_model import coupled_joints

#: How far from unit length a joint axis may be.
_AXIS_TOLERANCE = 1e-6


def axis_rotation(axis: FloatArray, angle: float) -> FloatArray:
    """(3, 3) the rotation by ``angle`` [rad] about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class Link:
    """One rigid body of a finger (or the palm).

    Attributes:
        position: (3,) the link's origin in its parent's frame at the reference [m].
        rotation: (3, 3) the link's axes in its parent's frame at the reference.
        axis: (3,) its joint's unit axis in the link's frame, or None: a rigid link.
        anchor: (3,) a point of the joint's axis in the link's frame [m].
        ref: the joint angle at which the link sits at ``position``, ``rotation`` [rad].
        starts: (K, 3) its capsules' first points in the link's frame [m].
        ends: (K, 3) their second points [m].
        radii: (K,) their radii [m].
        name: the link's label (a body's name), for messages.
    """

    position: FloatArray
    rotation: FloatArray
    axis: FloatArray | None
    anchor: FloatArray
    ref: float
    starts: FloatArray
    ends: FloatArray
    radii: FloatArray
    name: str = "link"

    def __post_init__(self) -> None:
        for key, shape in (("position", (3,)), ("rotation", (3, 3)), ("anchor", (3,)),
                           ("starts", (None, 3)), ("ends", (None, 3)), ("radii", (None,))):
            object.__setattr__(self, key, frozen_array(f"{self.name}.{key}",
                                                       getattr(self, key), shape))
        if not len(self.starts) == len(self.ends) == len(self.radii):
            raise ProblemError(f"{self.name}.radii", "one radius per capsule")
        if self.axis is not None:
            axis = frozen_array(f"{self.name}.axis", self.axis, (3,))
            if abs(float(np.linalg.norm(axis)) - 1.0) > _AXIS_TOLERANCE:
                raise ProblemError(f"{self.name}.axis", "must be a unit vector")
            object.__setattr__(self, "axis", axis)

    def frame(self, parent: tuple[FloatArray, FloatArray], q: float
              ) -> tuple[FloatArray, FloatArray]:
        """The link's frame (R (3, 3), p (3,) [m]) on its parent's frame at joint angle q [rad]
        (module docstring; q is unused for a rigid link)."""
        rotation, origin = parent
        turned = rotation @ self.rotation
        origin = origin + rotation @ self.position
        if self.axis is None:
            return turned, origin
        spin = axis_rotation(self.axis, q - self.ref)
        return turned @ spin, origin + turned @ (self.anchor - spin @ self.anchor)


@dataclass(frozen=True)
class SerialFinger:
    """A finger: links from the palm outwards, J of them with a joint.

    Attributes:
        links: the links, base to tip.
        limits: (J, 2) the joints' lower and upper limits [rad].
        name: the finger's label.
    """

    links: tuple[Link, ...]
    limits: FloatArray
    name: str = "finger"

    def __post_init__(self) -> None:
        object.__setattr__(self, "links", tuple(self.links))
        limits = frozen_array(f"{self.name}.joint_limits", self.limits, (self.joints, 2))
        if np.any(limits[:, 0] > limits[:, 1]):
            raise ProblemError(f"{self.name}.joint_limits", "a lower limit exceeds its upper")
        object.__setattr__(self, "limits", limits)

    @property
    def joints(self) -> int:
        """J, the number of links with a joint."""
        return sum(link.axis is not None for link in self.links)

    def frames(self, palm: tuple[FloatArray, FloatArray], q: FloatArray
               ) -> list[tuple[FloatArray, FloatArray]]:
        """Each link's frame (R, p [m]) at joint angles ``q`` (J,) [rad] on the palm's frame."""
        angles = iter(np.asarray(q, dtype=float))
        frames, frame = [], palm
        for link in self.links:
            frame = link.frame(frame, next(angles) if link.axis is not None else 0.0)
            frames.append(frame)
        return frames


@dataclass(frozen=True)
class SerialHand:
    """Fingers of linked bodies on a palm, driven by coordinates θ̄.

    Attributes:
        palm: the palm's own body (rigid; its frame is the hand's).
        digits: the fingers.
        coupling: (J_total, C) joints = coupling @ θ̄, finger by finger, or None.
        limits: (C, 2) the coordinates' limits [rad] (with a coupling), or None.
        names: (J_total,) the joints' names.
    """

    palm: Link
    digits: tuple[SerialFinger, ...]
    coupling: FloatArray | None
    limits: FloatArray | None
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "digits", tuple(self.digits))
        joints = sum(f.joints for f in self.digits)
        if len(self.names) != joints:
            raise ProblemError("hand.names", f"expected {joints} joint names")
        if self.coupling is not None:
            object.__setattr__(self, "coupling",
                               frozen_array("hand.coupling", self.coupling, (joints, None)))

    @property
    def coordinates(self) -> int:
        """C, the number of coordinates θ̄."""
        if self.coupling is None:
            return len(self.names)
        return int(self.coupling.shape[1])

    @property
    def coordinate_limits(self) -> FloatArray:
        """(C, 2) lower and upper limits of θ̄ [rad]."""
        if self.limits is not None:
            return self.limits
        return np.concatenate([f.limits for f in self.digits])

    def joint_angles(self, theta: FloatArray) -> list[FloatArray]:
        """Each finger's joint angles (J_i,) [rad] at coordinates θ̄ (C,)."""
        return coupled_joints(self.coupling, theta, [f.joints for f in self.digits])

    def segments(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Every capsule at θ̄ in the palm's frame: starts (K, 3), ends (K, 3) [m] and
        radii (K,) [m]; the palm's first, then finger by finger, link by link."""
        identity = (np.eye(3), np.zeros(3))
        bodies = [(self.palm, identity)]
        for finger, q in zip(self.digits, self.joint_angles(theta), strict=True):
            bodies += zip(finger.links, finger.frames(identity, q), strict=True)
        starts = [link.starts @ r.T + p for link, (r, p) in bodies]
        ends = [link.ends @ r.T + p for link, (r, p) in bodies]
        return (np.concatenate(starts), np.concatenate(ends),
                np.concatenate([link.radii for link, _ in bodies]))


__all__ = ["Link", "SerialFinger", "SerialHand", "axis_rotation"]
