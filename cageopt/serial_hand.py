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

**The palm frame.** A real hand's palm body need not have its palm face at
z = 0 (the Shadow hand's faces −y). The hand says where its palm is: a frame
(``palm_rotation`` R_f, ``palm_origin`` o_f: the frame's axes and origin in
the palm body's frame) whose z = 0 plane holds the palm face, its +z pointing
out of the palm (where the fingers curl to), and the face's convex polygon
(``face``, in that frame). Every point the hand gives the prover, the
placement, the collision tests and the search is in the palm frame,
x_f = R_fᵀ (x_body − o_f), so they see a palm at z = 0 as for every other
hand and need no special case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.hand_model import CoupledCoordinates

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
        excess: (K,) how much each capsule must grow to contain the body it
            stands for [m] (0 for a capsule or a sphere; a box's or a
            cylinder's inner capsule is smaller, see :mod:`cageopt.mjcf.serial`);
            None: zeros.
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
    excess: FloatArray | None = None
    name: str = "link"

    def __post_init__(self) -> None:
        for key, shape in (("position", (3,)), ("rotation", (3, 3)), ("anchor", (3,)),
                           ("starts", (None, 3)), ("ends", (None, 3)), ("radii", (None,))):
            object.__setattr__(self, key, frozen_array(f"{self.name}.{key}",
                                                       getattr(self, key), shape))
        if not len(self.starts) == len(self.ends) == len(self.radii):
            raise ProblemError(f"{self.name}.radii", "one radius per capsule")
        excess = np.zeros(len(self.radii)) if self.excess is None else self.excess
        excess = frozen_array(f"{self.name}.excess", excess, (len(self.radii),))
        if np.any(excess < 0.0):
            raise ProblemError(f"{self.name}.excess", "must be >= 0")
        object.__setattr__(self, "excess", excess)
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
class MjcfSource:
    """The MJCF file a serial hand was read from: its ``path``, the ``palm``
    body's name and the ``fixed`` joints' held angles (name, [rad])."""

    path: str
    palm: str
    fixed: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class SerialHand(CoupledCoordinates):
    """Fingers of linked bodies on a palm, driven by coordinates θ̄.

    Attributes:
        palm: the palm's own body (rigid; its frame is the palm body's).
        digits: the fingers.
        coupling: (J_total, C) joints = coupling @ θ̄, finger by finger, or None.
        limits: (C, 2) the coordinates' limits [rad] (with a coupling), or None.
        names: (J_total,) the joints' names.
        face: (P, 3) the palm face's convex polygon in the palm frame (z = 0,
            counter-clockwise seen from +z) [m], or None: no palm face given.
        palm_rotation: (3, 3) the palm frame's axes in the palm body's frame.
        palm_origin: (3,) the palm frame's origin in the palm body's frame [m].
        table: the problem file's ``[hand]`` table it was read from, or None.
        source: the MJCF file it was read from, or None.
    """

    palm: Link
    digits: tuple[SerialFinger, ...]
    coupling: FloatArray | None
    limits: FloatArray | None
    names: tuple[str, ...]
    face: FloatArray | None = None
    palm_rotation: FloatArray = field(default_factory=lambda: np.eye(3))
    palm_origin: FloatArray = field(default_factory=lambda: np.zeros(3))
    table: Mapping[str, Any] | None = field(default=None, compare=False)
    source: MjcfSource | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "digits", tuple(self.digits))
        joints = sum(f.joints for f in self.digits)
        if len(self.names) != joints:
            raise ProblemError("hand.names", f"expected {joints} joint names")
        if self.coupling is not None:
            object.__setattr__(self, "coupling",
                               frozen_array("hand.coupling", self.coupling, (joints, None)))
        if self.limits is not None:
            object.__setattr__(self, "limits", frozen_array("hand.joint_limits", self.limits,
                                                            (self.coordinates, 2)))
        rotation = frozen_array("hand.palm_rotation", self.palm_rotation, (3, 3))
        if not np.allclose(rotation.T @ rotation, np.eye(3), atol=_AXIS_TOLERANCE):
            raise ProblemError("hand.palm_rotation", "must be a rotation")
        object.__setattr__(self, "palm_rotation", rotation)
        object.__setattr__(self, "palm_origin",
                           frozen_array("hand.palm_origin", self.palm_origin, (3,)))
        if self.face is not None:
            face = frozen_array("hand.palm_face", self.face, (None, 3))
            if len(face) < 3 or np.any(np.abs(face[:, 2]) > _AXIS_TOLERANCE):
                raise ProblemError("hand.palm_face", "needs three or more vertices in z = 0")
            object.__setattr__(self, "face", face)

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

    @property
    def joint_limits(self) -> FloatArray:
        """(C, 2) the coordinates' limits [rad]."""
        return self.coordinate_limits

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint's name (the MJCF file's), finger by finger."""
        return self.names

    @property
    def fingers(self) -> int:
        """N, the number of fingers."""
        return len(self.digits)

    @cached_property
    def finger_radius(self) -> float:
        """The thinnest fingertip's radius [m] (each finger's last link with a
        capsule, its thickest): the scale of resolutions and tolerances."""
        tips = [next(link for link in reversed(f.links) if len(link.radii)) for f in self.digits]
        return float(min(link.radii.max() for link in tips))

    @property
    def palm_vertices(self) -> FloatArray:
        """(P, 3) the palm face's polygon in the palm frame [m] (``face``)."""
        if self.face is None:
            raise UnsupportedProblemError("hand.palm_face: this serial hand was read without "
                                          "its palm face")
        return self.face

    @cached_property
    def reach(self) -> float:
        """An upper bound [m] on how far any capsule point gets from the palm
        frame's origin at any posture: each link's origin moves at most
        |position| + 2 |anchor| from its parent's, its capsules reach their
        farthest end point beyond it."""
        farthest = 0.0
        for finger in self.digits:
            chain = float(np.linalg.norm(self.to_palm_frame(np.zeros((1, 3)))[0]))
            for link in finger.links:
                chain += float(np.linalg.norm(link.position) + 2.0 * np.linalg.norm(link.anchor))
                ends = np.concatenate([link.starts, link.ends])
                tip = float(np.linalg.norm(ends, axis=1).max()) if len(ends) else 0.0
                farthest = max(farthest, chain + tip + float(link.radii.max(initial=0.0)))
        return farthest

    @cached_property
    def base_angles(self) -> FloatArray:
        """(N,) azimuths [rad] in the palm frame of each finger's first link origin."""
        bases = [self.to_palm_frame(f.links[0].position[None])[0] for f in self.digits]
        return np.array([math.atan2(b[1], b[0]) for b in bases])



    def joint_positions(self, theta: Any) -> FloatArray:
        """Refused: a chain-of-bodies hand has no fingers joined joint to joint
        (what takes only those says so in one line)."""
        raise _no_chains()

    @property
    def links(self) -> int:
        """Refused, as :meth:`joint_positions`."""
        raise _no_chains()

    @property
    def link_radii(self) -> FloatArray:
        """Refused, as :meth:`joint_positions` (:meth:`segments` gives each capsule's)."""
        raise _no_chains()

    def to_palm_frame(self, points: FloatArray) -> FloatArray:
        """(M, 3) points of the palm body's frame in the palm frame [m]."""
        return (np.asarray(points, dtype=float) - self.palm_origin) @ self.palm_rotation

    def to_body_frame(self, points: FloatArray) -> FloatArray:
        """(M, 3) points of the palm frame in the palm body's frame [m]."""
        return np.asarray(points, dtype=float) @ self.palm_rotation.T + self.palm_origin

    @cached_property
    def layout(self) -> tuple[tuple[int, int], ...]:
        """(finger, link) of every capsule in the order of :meth:`segments`, 0-based;
        the palm's capsules are (−1, −1)."""
        rows = [(-1, -1)] * len(self.palm.radii)
        for i, finger in enumerate(self.digits):
            rows += [(i, k) for k, link in enumerate(finger.links) for _ in link.radii]
        return tuple(rows)

    def body_segments(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Every capsule at θ̄ in the palm body's frame: starts (K, 3), ends (K, 3) [m]
        and radii (K,) [m]; the palm's first, then finger by finger, link by link."""
        identity = (np.eye(3), np.zeros(3))
        bodies = [(self.palm, identity)]
        for finger, q in zip(self.digits, self.joint_angles(theta), strict=True):
            bodies += zip(finger.links, finger.frames(identity, q), strict=True)
        starts = [link.starts @ r.T + p for link, (r, p) in bodies]
        ends = [link.ends @ r.T + p for link, (r, p) in bodies]
        return (np.concatenate(starts), np.concatenate(ends),
                np.concatenate([link.radii for link, _ in bodies]))

    @cached_property
    def excess(self) -> FloatArray:
        """(K,) each capsule's :attr:`Link.excess` [m], in the order of :meth:`segments`."""
        links = [self.palm, *(link for f in self.digits for link in f.links)]
        return np.concatenate([link.excess for link in links if link.excess is not None])

    def segments(self, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The capsules of :meth:`body_segments` in the palm frame (module docstring)."""
        starts, ends, radii = self.body_segments(theta)
        return self.to_palm_frame(starts), self.to_palm_frame(ends), radii


def _no_chains() -> UnsupportedProblemError:
    return UnsupportedProblemError(
        "hand.palm_face: a hand read from MJCF as chains of bodies has no fingers joined joint "
        "to joint: it is solved by the posture search, proven by verify and shaken by "
        "simulate, with the object where object.position puts it")


__all__ = ["Link", "MjcfSource", "SerialFinger", "SerialHand", "axis_rotation"]
