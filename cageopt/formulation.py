"""From a :class:`Problem` to the numbers of the max-margin program.

The optimiser parametrises the object's placement by a family (docs/reference.md
frames): sphere and disk centred on the palm axis at a height h; a ring whose
axis lies in the hand's x–z plane, centred in that plane at (c_x, c_z). A
problem that fixes a pose outside that family is refused here with a clear
message rather than solved wrongly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import RING_SEGMENTS
from cageopt.errors import UnsupportedProblemError
from cageopt.geometry.tolerances import SAFETY
from cageopt.nlp.outcome import STRICT, ProgramParameters
from cageopt.objects import Disk, Pose, Torus
from cageopt.problem import Problem


@dataclass(frozen=True)
class Formulation:
    """Everything one solve of a problem needs, besides the initial guess.

    Attributes:
        parameters: geometry for the CasADi program.
        theta_bounds: ((L,), (L,)) joint limits [rad].
        placement_bounds: bounds of the placement variables [m] (equal when fixed).
        placement_guess: a default initial placement [m].
        quaternion: (4,) the object's orientation [w, x, y, z].
    """

    shape: str
    parameters: ProgramParameters
    theta_bounds: tuple[FloatArray, FloatArray]
    placement_bounds: tuple[FloatArray, FloatArray]
    placement_guess: FloatArray
    quaternion: FloatArray

    @property
    def placement_fixed(self) -> bool:
        return bool(np.all(self.placement_bounds[0] == self.placement_bounds[1]))

    def pose(self, placement: FloatArray) -> Pose:
        """The object pose of a placement vector."""
        if self.shape == "ring":
            position = np.array([placement[0], 0.0, placement[1]])
        else:
            position = np.array([0.0, 0.0, placement[0]])
        return Pose(position, self.quaternion)

    def placement_of(self, pose: Pose) -> FloatArray:
        """The placement vector of a pose in the family (inverse of :meth:`pose`)."""
        if self.shape == "ring":
            return np.array([pose.position[0], pose.position[2]])
        return np.array([pose.position[2]])


def formulate(problem: Problem) -> Formulation:
    """The program's inputs for ``problem``, or UnsupportedProblemError."""
    hand, obj = problem.paper_hand("the optimiser"), problem.object
    if obj.shape not in ("sphere", "disk", "ring"):
        raise UnsupportedProblemError(
            f"object.shape: the optimiser cages spheres, disks and rings, not {obj.shape!r} "
            "(cageopt.synthesize and cageopt solve cage a mesh through a primitive it contains)")
    reach = hand.reach
    rotation = Pose(np.zeros(3), problem.orientation).rotation
    fixed = problem.position
    clearance = problem.clearance_min + STRICT
    # Initial height above the palm: the object clear of it by two finger radii
    # (scales with the hand; a fixed offset put small hands' guesses outside
    # the placement box).
    lift = obj.size + 2.0 * hand.finger_radius + clearance
    if obj.shape == "ring":
        if not isinstance(obj, Torus):
            raise UnsupportedProblemError(
                "object.shape: the optimiser handles tori (circular cores) among the rings")
        axis = rotation[:, 2]
        if abs(axis[1]) > SAFETY:
            raise UnsupportedProblemError(
                "object.quaternion: the optimiser needs the ring's axis in the hand's x-z plane")
        direction = np.array([axis[2], -axis[0]])  # e = e_y × axis, in (x, z)
        direction /= np.linalg.norm(direction)
        if direction[1] < 0 or (direction[1] == 0 and direction[0] < 0):
            direction = -direction
        # The fcl model of the ring contains it with up to twice the chords'
        # deviation to spare (cageopt.collision), so keep that much more clearance
        # for the certificate to agree.
        _, deviation = obj.core_polyline(RING_SEGMENTS)
        parameters = ProgramParameters(
            hand.link_lengths, hand.palm_radius, hand.finger_radius, obj.size,
            clearance + 2.0 * deviation, obj.core_radius, direction)
        box = reach + obj.core_radius + obj.size
        guess = obj.core_radius * direction + np.array([0.0, lift])
        if fixed is not None:
            if abs(fixed[1]) > SAFETY:
                raise UnsupportedProblemError(
                    "object.position: the optimiser needs the ring's centre in the hand plane "
                    "y = 0")
            place = np.array([fixed[0], fixed[2]])
            bounds = (place, place)
        else:
            bounds = (np.array([-box, -box]), np.array([box, box]))
    else:
        if isinstance(obj, Disk) and abs(abs(rotation[2, 2]) - 1.0) > SAFETY:
            raise UnsupportedProblemError(
                "object.quaternion: the optimiser needs the disk parallel to the palm")
        parameters = ProgramParameters(
            hand.link_lengths, hand.palm_radius, hand.finger_radius, obj.size, clearance)
        guess = np.array([lift])
        if fixed is not None:
            if math.hypot(fixed[0], fixed[1]) > SAFETY:
                raise UnsupportedProblemError(
                    "object.position: the optimiser places sphere and disk centres on the palm "
                    "axis (x = y = 0)")
            bounds = (np.array([fixed[2]]), np.array([fixed[2]]))
        else:
            bounds = (np.array([0.0]), np.array([reach + 2.0 * obj.size]))
    limits = hand.joint_limits
    return Formulation(
        shape=obj.shape, parameters=parameters,
        theta_bounds=(limits[:, 0].copy(), limits[:, 1].copy()),
        placement_bounds=bounds, placement_guess=np.clip(guess, *bounds),
        quaternion=problem.orientation,
    )
