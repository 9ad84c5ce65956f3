"""The paper's symmetric multifingered hand and its forward kinematics.

Frames and kinematics follow ``docs/reference.md`` (the paper's eqs. 9–10): N
fingers at the vertices of a regular N-gon palm (N = 2: a palm segment), all
fingers sharing the joint vector θ̄ = (θ_1 … θ_L). Finger i moves in the
half-plane spanned by ``u_i = (cos φ_i, sin φ_i, 0)`` and ``e_z``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from types import ModuleType
from typing import Any, Protocol

import numpy as np

from cageopt._validate import FloatArray, frozen_array, integer, positive_float
from cageopt.errors import ProblemError
from cageopt.hand_model import Finger, HandModel
from cageopt.serial_hand import SerialHand


class HandGeometry(Protocol):
    """What the condition code needs of a hand: numbers for checking, or
    CasADi parameters for the optimiser (``cageopt.nlp`` builds those)."""

    @property
    def fingers(self) -> int: ...
    @property
    def link_lengths(self) -> Any: ...  # a sequence of L lengths [m]
    @property
    def palm_radius(self) -> Any: ...
    @property
    def finger_radius(self) -> Any: ...


def finger_profile(
    theta: Any, geometry: HandGeometry, xp: ModuleType | Any = np
) -> tuple[list[Any], list[Any]]:
    """One finger's profile (ρ_j, z_j), j = 1 … L+1, in its own half-plane.

    ``ρ_j`` [m] is the signed distance of joint j from the palm axis (along
    ``u_i``), ``z_j`` [m] its height; ``p_1`` is the finger base, ``p_{L+1}``
    the fingertip. With ψ_j = θ_1 + … + θ_j (docs/reference.md):
    ``ρ_{j+1} = ρ_j + l_j cos ψ_j`` and ``z_{j+1} = z_j + l_j sin ψ_j``.

    Written once for both backends: ``xp`` is ``numpy`` for numbers or
    ``casadi`` for expressions (only ``xp.cos`` and ``xp.sin`` are used).
    """
    rho: list[Any] = [geometry.palm_radius]
    z: list[Any] = [0.0]
    psi: Any = 0.0
    for theta_j, length in zip(theta, geometry.link_lengths, strict=True):
        psi = psi + theta_j
        rho.append(rho[-1] + length * xp.cos(psi))
        z.append(z[-1] + length * xp.sin(psi))
    return rho, z


#: Bounds on what a hand may be: sizes [m], finger and link counts.
MIN_SIZE, MAX_SIZE = 1e-4, 1e2
MAX_FINGERS, MAX_LINKS = 64, 16

#: A revolute joint's angle repeats after a full turn [rad]: a joint angle, or
#: a joint's range, larger than this is a unit slip (degrees?), not a design.
FULL_TURN = 2.0 * math.pi


def beyond_full_turn(angles: Any) -> int | None:
    """The index of the first of ``angles`` [rad] (a flat sequence) whose size
    exceeds :data:`FULL_TURN`, or None."""
    wide = np.flatnonzero(np.abs(np.asarray(angles, dtype=float)) > FULL_TURN)
    return int(wide[0]) if wide.size else None


def degrees_note(values: Any) -> str:
    """What ``values`` would be in radians, were they degrees: the end of a
    unit-slip message (``… (as degrees: 1.0472, 0.9948 rad)``)."""
    radians = ", ".join(f"{math.radians(float(v)):.4g}" for v in np.ravel(values))
    return f"angles are in radians (as degrees, these would be {radians} rad)"


@dataclass(frozen=True)
class Hand:
    """A symmetric hand (numbers).

    Attributes:
        fingers: N, number of fingers (>= 2).
        link_lengths: (L,) link lengths l_1 … l_L [m].
        palm_radius: R_p, distance of every finger base from the palm centre
            [m] (N-gon circumradius; half the palm length for N = 2).
        finger_radius: radius of the capsule finger bodies [m].
        joint_limits: (L, 2) lower/upper joint limits [rad].
    """

    fingers: int
    link_lengths: FloatArray
    palm_radius: float
    finger_radius: float
    joint_limits: FloatArray

    def __post_init__(self) -> None:
        fingers = integer("hand.fingers", self.fingers, minimum=2)
        if fingers > MAX_FINGERS:
            raise ProblemError("hand.fingers", f"at most {MAX_FINGERS} fingers, got {fingers}")
        lengths = frozen_array("hand.link_lengths", self.link_lengths, (None,))
        if lengths.size == 0:
            raise ProblemError("hand.link_lengths", "needs at least one link")
        if lengths.size > MAX_LINKS:
            raise ProblemError("hand.link_lengths",
                               f"at most {MAX_LINKS} links, got {lengths.size}")
        if np.any(lengths <= 0.0):
            raise ProblemError("hand.link_lengths", "every link length must be positive")
        object.__setattr__(self, "link_lengths", lengths)
        radius = positive_float("hand.palm_radius", self.palm_radius)
        object.__setattr__(self, "palm_radius", radius)
        finger_radius = positive_float("hand.finger_radius", self.finger_radius)
        object.__setattr__(self, "finger_radius", finger_radius)
        # Sizes far outside a hand's make the geometry degenerate (fcl hangs on
        # links much shorter than their radius, and crashes on 1e300).
        for field, value in (("hand.link_lengths", float(lengths.min())),
                             ("hand.link_lengths", float(lengths.max())),
                             ("hand.palm_radius", radius), ("hand.finger_radius", finger_radius)):
            if not MIN_SIZE <= value <= MAX_SIZE:
                raise ProblemError(field, f"{value:g} m is outside [{MIN_SIZE:g}, {MAX_SIZE:g}] m")
        spacing = 2.0 * radius * math.sin(math.pi / fingers)
        if spacing <= 2.0 * finger_radius:
            raise ProblemError("hand.finger_radius",
                               f"adjacent finger bases are {spacing:g} m apart, not more than two "
                               "finger radii: the first links would always collide")
        if float(lengths.min()) < 0.1 * finger_radius:
            raise ProblemError("hand.link_lengths",
                               "every link must be at least a tenth of the finger radius long")
        limits = frozen_array("hand.joint_limits", self.joint_limits, (lengths.size, 2))
        bad = np.flatnonzero(limits[:, 0] > limits[:, 1])
        if bad.size:
            raise ProblemError(
                "hand.joint_limits", f"joint {bad[0] + 1}: lower limit exceeds upper limit"
            )
        wide = beyond_full_turn(limits[:, 1] - limits[:, 0])
        if wide is not None:
            lo, hi = limits[wide]
            raise ProblemError("hand.joint_limits", f"joint {wide + 1}: [{lo:g}, {hi:g}] rad "
                               "is wider than a full turn (2π rad): degrees? "
                               + degrees_note(limits[wide]))
        object.__setattr__(self, "joint_limits", limits)

    @staticmethod
    def palm_radius_from_side(fingers: int, side: float) -> float:
        """Circumradius [m] of a regular N-gon with the given side [m] (N >= 3)."""
        return side / (2.0 * math.sin(math.pi / fingers))

    @property
    def reach(self) -> float:
        """The farthest any point of a finger's axis gets from the palm centre
        [m]: R_p + l_1 + … + l_L (the finger radius not counted)."""
        return float(self.palm_radius + self.link_lengths.sum())

    @property
    def links(self) -> int:
        """L, the number of links (= joints) per finger."""
        return int(self.link_lengths.size)

    @property
    def base_angles(self) -> FloatArray:
        """(N,) angles φ_i = 2π(i-1)/N of the finger half-planes [rad]."""
        return _base_angles(self.fingers)

    @property
    def finger_directions(self) -> FloatArray:
        """(N, 3) unit vectors u_i of the finger half-planes (read-only)."""
        return _finger_directions(self.fingers)

    @property
    def palm_vertices(self) -> FloatArray:
        """(N, 3) finger bases b_i = R_p u_i [m]: the palm polygon (segment for N = 2)."""
        return self.palm_radius * self.finger_directions

    def check_theta(self, theta: Any, field: str = "theta") -> FloatArray:
        """θ̄ as a read-only (L,) array, or a ProblemError naming ``field``."""
        return frozen_array(field, theta, (self.links,))

    def within_limits(self, theta: FloatArray, tol: float = 1e-9) -> bool:
        """Whether θ̄ respects every joint limit (with a tolerance [rad])."""
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        return bool(np.all(theta >= lo - tol) and np.all(theta <= hi + tol))

    def profile(self, theta: Any) -> tuple[FloatArray, FloatArray]:
        """(ρ, z), each (L+1,) [m]: one finger's joint profile at θ̄."""
        rho, z = finger_profile(np.asarray(theta, dtype=float), self, np)
        return np.array(rho, dtype=float), np.array(z, dtype=float)

    def joint_positions(self, theta: Any) -> FloatArray:
        """(N, L+1, 3) positions of every finger's joints in the palm frame [m].

        ``[i, 0]`` is the base b_i, ``[i, L]`` the fingertip of finger i+1.
        """
        return np.stack(self.model.chains(theta))

    def segments(self, theta: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The link capsules at θ̄: starts, ends (N·L, 3) [m] and radii (N·L,) [m]."""
        return self.model.segments(theta)

    @property
    def link_radii(self) -> FloatArray:
        """(N·L,) each link's capsule radius [m], finger by finger."""
        return np.full(self.fingers * self.links, self.finger_radius)

    @property
    def coordinates(self) -> int:
        """The length of θ̄: L, one angle per link, shared by every finger."""
        return self.links

    @cached_property
    def model(self) -> HandModel:
        """The same hand as fingers on a palm (:mod:`cageopt.hand_model`), every
        finger's joints the one θ̄: finger i at offset R_p along u_i, curling
        towards e_z. Its kinematics give this hand's joints exactly."""
        up = np.array([0.0, 0.0, 1.0])
        digits = tuple(Finger(np.zeros(3), self.palm_radius, u, up, self.link_lengths,
                               self.finger_radius, self.joint_limits, name=f"finger{i + 1}")
                        for i, u in enumerate(self.finger_directions))
        shared = np.tile(np.eye(self.links), (self.fingers, 1))
        return HandModel(digits, self.palm_vertices, shared, self.joint_limits)


#: Any hand the prover, the collision checks and the simulator take: the paper's,
#: one written finger by finger, or a chain-of-bodies hand (an MJCF file's).
AnyHand = Hand | HandModel | SerialHand


def _base_angles(fingers: int) -> FloatArray:
    return 2.0 * np.pi * np.arange(fingers) / fingers


@lru_cache(maxsize=64)
def _finger_directions(fingers: int) -> FloatArray:
    # Cached: every certificate's kinematics and bodies ask for them, and they
    # depend on N alone; the array is handed out read-only.
    phi = _base_angles(fingers)
    directions = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)
    directions.setflags(write=False)
    return directions
