"""What to simulate: the hand at θ̄ and the object at its pose, certified by us first.

A mesh object is simulated as itself: its pose and verdict are those of its
composite certificate (:func:`cageopt.mesh.composite.certify_composite`), and
the engine collides its convex pieces (:mod:`cageopt.sim.pieces`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.certificate import certify
from cageopt.hand_model import HandModel
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand


@dataclass(frozen=True)
class SimulatedCase:
    """A configuration ready for the engine.

    Attributes:
        problem: the problem simulated.
        theta: (L,) joint angles [rad].
        pose: the object's pose in the palm frame.
        certified: whether our certificate (a mesh's: the composite one; for a
            hand written finger by finger, the prover's verdict) calls the
            configuration caged.
        through: "mesh: K convex pieces" for a mesh, else None.
    """

    problem: Problem
    theta: FloatArray
    pose: Pose
    certified: bool
    through: str | None = None

    def __post_init__(self) -> None:
        theta = np.array(self.problem.hand.check_theta(self.theta))
        theta.setflags(write=False)
        object.__setattr__(self, "theta", theta)


def simulated_case(problem: Problem, theta: Any, pose: Pose | None = None) -> SimulatedCase:
    """The case for θ̄ (L,) [rad] and ``pose`` (default: the problem's fixed
    pose, else the one :func:`cageopt.certify` places on the palm axis)."""
    theta = problem.hand.check_theta(theta)
    if problem.object.shape == "mesh":
        from cageopt.mesh.composite import certify_composite
        from cageopt.sim.pieces import convex_pieces

        composite = certify_composite(problem, theta, pose)
        pieces = convex_pieces(problem.object.mesh)  # type: ignore[attr-defined]
        return SimulatedCase(problem, theta, composite.object_pose, composite.caged,
                             f"mesh: {len(pieces)} convex piece{'s' * (len(pieces) > 1)}")
    if isinstance(problem.hand, HandModel | SerialHand):  # no paper conditions: verify decides
        from cageopt.proofs import Verdict
        from cageopt.verify import verify

        report = verify(problem, theta, pose)
        return SimulatedCase(problem, theta, report.object_pose, report.verdict is Verdict.CAGED)
    certificate = certify(problem, theta, pose)
    return SimulatedCase(problem, theta, certificate.object_pose, certificate.caged)
