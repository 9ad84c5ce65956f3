"""A hand as fingers on a palm: each finger a serial chain of capsule links
with its own base, orientation, lengths, radius and joint limits.

A finger's frame is given by its ``direction`` d (where the straight finger
points at zero angles) and its ``normal`` n (towards which positive flexion
curls it), perpendicular unit vectors in the palm frame. An optional first
joint, the abduction, turns the finger's plane about n by an angle a:
d' = cos a · d + sin a · (n × d). The flexion joints then turn about
d' × n, as in the paper's eq. (9) within the finger's own plane: with
ψ_j = θ_1 + … + θ_j,

    p_{j+1} = p_j + l_j (cos ψ_j · d' + sin ψ_j · n),

from the base p_1 = origin + offset · d. The paper's finger i is
``origin = 0``, ``offset = R_p``, ``d = u_i``, ``n = e_z``.

A hand's coordinates θ̄ are mapped to its joints linearly: the joints
q = C θ̄ of every finger, finger by finger, with C the hand's ``coupling``
(the identity when every joint is a coordinate; the paper's hand shares one
θ̄ among all its fingers, C = [I; I; …]; a synergy is any other C).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from types import ModuleType
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, frozen_array, positive_float
from cageopt.errors import ProblemError

#: How far from perpendicular and unit length a finger's direction and normal may be.
_FRAME_TOLERANCE = 1e-6


@dataclass(frozen=True)
class Finger:
    """One finger: a chain of capsule links.

    Attributes:
        origin: (3,) the point the base is offset from, in the palm frame [m].
        offset: distance of the base from ``origin`` along ``direction`` [m].
        direction: (3,) unit vector of the straight finger at zero angles.
        normal: (3,) unit vector ⟂ ``direction``: positive flexion curls towards it.
        link_lengths: (L,) link lengths [m].
        radius: radius of the capsules around the links [m].
        limits: (J, 2) lower and upper limits of the joints [rad]; J = L, or
            L + 1 with ``abduction`` (its joint first).
        abduction: whether the finger has a first joint turning its plane about ``normal``.
        name: the finger's label (in messages and joint names).
    """

    origin: FloatArray
    offset: float
    direction: FloatArray
    normal: FloatArray
    link_lengths: FloatArray
    radius: float
    limits: FloatArray
    abduction: bool = False
    name: str = "finger"

    def __post_init__(self) -> None:
        field = self.name
        object.__setattr__(self, "origin", frozen_array(f"{field}.base", self.origin, (3,)))
        direction = frozen_array(f"{field}.direction", self.direction, (3,))
        normal = frozen_array(f"{field}.normal", self.normal, (3,))
        for key, vector in (("direction", direction), ("normal", normal)):
            if abs(float(np.linalg.norm(vector)) - 1.0) > _FRAME_TOLERANCE:
                raise ProblemError(f"{field}.{key}", "must be a unit vector")
        if abs(float(direction @ normal)) > _FRAME_TOLERANCE:
            raise ProblemError(f"{field}.normal", "must be perpendicular to the direction")
        object.__setattr__(self, "direction", direction)
        object.__setattr__(self, "normal", normal)
        lengths = frozen_array(f"{field}.link_lengths", self.link_lengths, (None,))
        if lengths.size == 0 or np.any(lengths <= 0.0):
            raise ProblemError(f"{field}.link_lengths", "needs at least one link, all positive")
        object.__setattr__(self, "link_lengths", lengths)
        object.__setattr__(self, "radius", positive_float(f"{field}.finger_radius", self.radius))
        limits = frozen_array(f"{field}.joint_limits", self.limits,
                              (lengths.size + int(self.abduction), 2))
        bad = np.flatnonzero(limits[:, 0] > limits[:, 1])
        if bad.size:
            raise ProblemError(f"{field}.joint_limits",
                               f"joint {bad[0] + 1}: lower limit exceeds upper limit")
        object.__setattr__(self, "limits", limits)

    @property
    def joints(self) -> int:
        """J, the number of joints (abduction included)."""
        return int(self.limits.shape[0])

    @property
    def base(self) -> FloatArray:
        """(3,) the base joint p_1 in the palm frame [m]."""
        return self.origin + self.offset * self.direction

    @cached_property
    def lateral(self) -> FloatArray:
        """(3,) n × d: where positive abduction turns the finger."""
        return np.cross(self.normal, self.direction)

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """(L+1, 3) the joints p_1 … p_{L+1} at joint angles ``q`` (J,) [rad] (module docstring)."""
        return np.array(self.chain(q), dtype=float)

    def chain(self, q: Any, xp: ModuleType | Any = np) -> list[list[Any]]:
        """The joints p_1 … p_{L+1} as [x, y, z] lists of numbers or expressions at
        joint angles ``q`` (J,) [rad]; ``xp`` is ``numpy`` or ``casadi`` (only
        ``xp.cos`` and ``xp.sin`` are used), as :func:`cageopt.hand.finger_profile`.

        Without abduction the radial coordinate is summed from the offset, one
        link at a time, as the paper's ρ_j is summed from R_p (its eq. 9), so
        that the paper's fingers come out exactly as its own formula gives them.
        """
        d, n = self.direction, self.normal
        if self.abduction:
            cos_a, sin_a, lateral = xp.cos(q[0]), xp.sin(q[0]), self.lateral
            along: list[Any] = [cos_a * d[k] + sin_a * lateral[k] for k in range(3)]
            origin, rho, flexion = self.base, [0.0], [q[j] for j in range(1, self.joints)]
        else:
            along, origin, rho = list(d), self.origin, [self.offset]
            flexion = [q[j] for j in range(self.joints)]
        z: list[Any] = [0.0]
        psi: Any = 0.0
        for angle, length in zip(flexion, self.link_lengths, strict=True):
            psi = psi + angle
            rho.append(rho[-1] + float(length) * xp.cos(psi))
            z.append(z[-1] + float(length) * xp.sin(psi))
        return [[origin[k] + r * along[k] + h * n[k] for k in range(3)]
                for r, h in zip(rho, z, strict=True)]


def coupled_joints(coupling: FloatArray | None, theta: Any, counts: list[int]
                   ) -> list[FloatArray]:
    """Each finger's joint angles (counts[i],) [rad]: q = coupling @ θ̄ (θ̄ itself
    without a coupling), split finger by finger."""
    theta = np.asarray(theta, dtype=float)
    q = theta if coupling is None else coupling @ theta
    return np.split(q, np.cumsum(counts)[:-1])


class CoupledCoordinates:
    """What a hand of fingers driven through a coupling does with θ̄: its
    ``digits`` (each with ``joints`` and ``limits``), ``coupling``,
    ``coordinates`` and ``coordinate_limits`` are the hand's own."""

    digits: tuple[Any, ...]
    coupling: FloatArray | None

    @property
    def coordinates(self) -> int:
        """C, the number of coordinates θ̄."""
        raise NotImplementedError

    @property
    def coordinate_limits(self) -> FloatArray:
        """(C, 2) lower and upper limits of θ̄ [rad]."""
        raise NotImplementedError

    def check_theta(self, theta: Any, field: str = "theta") -> FloatArray:
        """θ̄ as a read-only (C,) array, or a ProblemError naming ``field``."""
        return frozen_array(field, theta, (self.coordinates,))

    def joint_angles(self, theta: Any) -> list[FloatArray]:
        """Each finger's joint angles (J_i,) [rad] at coordinates θ̄ (C,)."""
        return coupled_joints(self.coupling, theta, [f.joints for f in self.digits])

    def within_limits(self, theta: FloatArray, tol: float = 1e-9) -> bool:
        """Whether θ̄ respects every coordinate's limits (with a tolerance [rad])
        and, through a coupling, every joint's."""
        lo, hi = self.coordinate_limits[:, 0], self.coordinate_limits[:, 1]
        if not (np.all(theta >= lo - tol) and np.all(theta <= hi + tol)):
            return False
        return all(bool(np.all(q >= f.limits[:, 0] - tol) and np.all(q <= f.limits[:, 1] + tol))
                   for f, q in zip(self.digits, self.joint_angles(theta), strict=True))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint's name, finger by finger."""
        raise NotImplementedError

    def limit_violation(self, theta: FloatArray, tol: float = 1e-9) -> str | None:
        """Where θ̄ first leaves the limits of :meth:`within_limits` (a
        coordinate's, or through the coupling a joint's, by name), or None."""
        if self.within_limits(theta, tol):
            return None
        limits = self.coordinate_limits
        for k, value in enumerate(theta):
            if not limits[k, 0] - tol <= value <= limits[k, 1] + tol:
                return (f"coordinate {k + 1} = {value:.4f} outside "
                        f"[{limits[k, 0]:.4f}, {limits[k, 1]:.4f}]")
        names = iter(self.joint_names)
        for finger, q in zip(self.digits, self.joint_angles(theta), strict=True):
            for angle, (lo, hi) in zip(q, finger.limits, strict=True):
                name = next(names)
                if not lo - tol <= angle <= hi + tol:
                    return f"joint {name} = {angle:.4f} outside [{lo:.4f}, {hi:.4f}]"
        return None


@dataclass(frozen=True)
class HandModel(CoupledCoordinates):
    """Fingers on a palm, driven by coordinates θ̄ through a linear coupling.

    Attributes:
        digits: the fingers (a thumb among them), in order: neighbours are
            consecutive, cyclically.
        palm: (P, 3) the palm: a convex planar polygon's vertices in order, or
            a segment (P = 2) [m].
        coupling: (J_total, C) joints = coupling @ θ̄ (J_total the fingers'
            joints, finger by finger), or None: every joint is a coordinate.
        limits: (C, 2) the coordinates' limits [rad], or None: the joints' own.
        names: (J_total,) the joints' names (an MJCF file's), or None:
            ``finger{i}_joint{j}``.
    """

    digits: tuple[Finger, ...]
    palm: FloatArray
    coupling: FloatArray | None = None
    limits: FloatArray | None = None
    names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "digits", tuple(self.digits))
        if len(self.digits) < 2:
            raise ProblemError("hand.finger", "a hand needs at least two fingers")
        palm = frozen_array("hand.palm", self.palm, (None, 3))
        if len(palm) < 2:
            raise ProblemError("hand.palm", "needs at least two vertices")
        object.__setattr__(self, "palm", palm)
        joints = sum(f.joints for f in self.digits)
        if self.coupling is not None:
            coupling = frozen_array("hand.coupling", self.coupling, (joints, None))
            object.__setattr__(self, "coupling", coupling)
        if self.names is not None and len(self.names) != joints:
            raise ProblemError("hand.names", f"expected {joints} joint names")
        if self.limits is not None or self.coupling is not None:
            limits = frozen_array("hand.joint_limits", self.limits, (self.coordinates, 2))
            object.__setattr__(self, "limits", limits)

    @property
    def fingers(self) -> int:
        """N, the number of fingers."""
        return len(self.digits)

    @property
    def finger_radius(self) -> float:
        """The thinnest finger's radius [m]: the scale of resolutions and tolerances."""
        return min(f.radius for f in self.digits)

    @property
    def palm_vertices(self) -> FloatArray:
        """(P, 3) the palm polygon (or segment) [m]."""
        return self.palm

    @property
    def joint_limits(self) -> FloatArray:
        """(C, 2) the coordinates' limits [rad]."""
        return self.coordinate_limits

    @property
    def reach(self) -> float:
        """The farthest any point of a finger's axis gets from the palm frame's
        origin [m] (the finger radii not counted)."""
        return max(float(np.linalg.norm(f.base)) + float(f.link_lengths.sum())
                   for f in self.digits)

    @property
    def base_angles(self) -> FloatArray:
        """(N,) azimuths of the fingers' directions in the palm plane [rad]."""
        return np.array([math.atan2(f.direction[1], f.direction[0]) for f in self.digits])


    @property
    def coordinates(self) -> int:
        """C, the number of coordinates θ̄."""
        if self.coupling is None:
            return sum(f.joints for f in self.digits)
        return int(self.coupling.shape[1])

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint's name, finger by finger: the hand's own (from its MJCF
        file), else ``finger{i}_joint{j}`` (from 1), as its MJCF scene names them."""
        if self.names is not None:
            return self.names
        return tuple(f"finger{i + 1}_joint{j + 1}" for i, f in enumerate(self.digits)
                     for j in range(f.joints))

    @cached_property
    def coordinate_limits(self) -> FloatArray:
        """(C, 2) lower and upper limits of θ̄ [rad]."""
        if self.limits is not None:
            return self.limits
        limits = np.concatenate([f.limits for f in self.digits])
        limits.setflags(write=False)
        return limits


    def chains(self, theta: Any) -> list[FloatArray]:
        """Each finger's joints (L_i + 1, 3) in the palm frame [m] at θ̄."""
        return [f.joint_positions(q)
                for f, q in zip(self.digits, self.joint_angles(theta), strict=True)]

    @property
    def links(self) -> int:
        """L, the number of links of every finger (a hand of fingers with unequal
        link counts has none: ValueError)."""
        counts = {f.link_lengths.size for f in self.digits}
        if len(counts) != 1:
            raise ValueError("the fingers have unequal numbers of links")
        return counts.pop()

    @property
    def link_radii(self) -> FloatArray:
        """(K,) each link's capsule radius [m], finger by finger."""
        return np.concatenate([np.full(f.link_lengths.size, f.radius) for f in self.digits])

    def joint_positions(self, theta: Any) -> FloatArray:
        """(N, L+1, 3) every finger's joints in the palm frame [m] at θ̄ (fingers
        of equal link counts; numpy's ValueError otherwise)."""
        return np.stack(self.chains(theta))

    def segments(self, theta: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The link capsules at θ̄: starts (K, 3), ends (K, 3) [m], radii (K,) [m],
        finger by finger, link by link."""
        chains = self.chains(theta)
        radii = np.concatenate([np.full(len(c) - 1, f.radius)
                                for f, c in zip(self.digits, chains, strict=True)])
        return (np.concatenate([c[:-1] for c in chains]),
                np.concatenate([c[1:] for c in chains]), radii)


__all__ = ["CoupledCoordinates", "Finger", "HandModel", "coupled_joints"]
