"""The prover's internals that tests exercise directly, imported in one place
(the rest of the tests go through ``cageopt.verify``, ``cageopt.certify`` and
the public names of ``cageopt.proofs``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from cageopt import Pose, Problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.rotations import frames
from cageopt.proofs import Proof, budget
from cageopt.proofs.bounds import ObjectBounds, bounds_for
from cageopt.proofs.cells import default_resolution, levels, prove_cells
from cageopt.proofs.centre_flood import flood_capture, prove_disk_cage
from cageopt.proofs.disk_cubes import palm_wall
from cageopt.proofs.disk_depth import DiskBodies, palm_depth, pierce_depth
from cageopt.proofs.linking import prove_linking, ring_linking_number
from cageopt.proofs.threshold import resized_object

__all__ = ["DiskBodies", "bounds_of", "flood_capture", "levels", "palm_depth", "palm_wall",
           "pierce_depth", "prove", "prove_disk_cage", "prove_linking", "resized_object",
           "ring_linking_number", "rotations_of"]


def prove(problem: Problem, theta: Any, pose: Pose, *, budget_cells: int | None = None,
          resolution: float | None = None) -> Proof:
    """The cell decomposition alone, with its defaults."""
    return prove_cells(problem, theta, pose, budget=budget_cells or budget.CELLS,
                       resolution=resolution or default_resolution(problem))


def bounds_of(problem: Problem, theta: Any) -> ObjectBounds:
    """The cell engine's bounds of the problem's object against its hand at θ̄."""
    return bounds_for(HandShape.of(problem.hand, np.asarray(theta, float)), problem.object)


def rotations_of(axes: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations whose third columns are the (M, 3) unit ``axes``."""
    return frames(np.asarray(axes, dtype=float))
