"""The provers' internals that the tests call, imported in one place (the rest
of the tests go through ``cageopt.verify``, ``cageopt.certify`` and the public
names of ``cageopt.proofs``).

When the prover code moves, update the imports here; the few helpers below
call the provers the way the tests need (defaults, a disk built from its hand
and radius) and compute nothing the tests check.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cageopt import Pose, Problem
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import octahedron_faces as upper_hemisphere
from cageopt.geometry.orientations import split_triangles as split_axes
from cageopt.geometry.rotations import frames, rotation_between, slerp
from cageopt.hand import Hand
from cageopt.objects import Disk
from cageopt.proofs import Budget, Proof, centre_flood, se3_escape
from cageopt.proofs import budget as budgets
from cageopt.proofs import cells as cell_engine
from cageopt.proofs import flood as flood_engine
from cageopt.proofs.bounds import ObjectBounds, bounds_for
from cageopt.proofs.cells import default_resolution, levels, prove_cells
from cageopt.proofs.centre_flood import flood_capture, prove_disk_cage
from cageopt.proofs.disk_cubes import CellBudget, palm_wall, probe_axes, search_cubes, symmetry
from cageopt.proofs.disk_depth import DiskBodies, palm_depth, pierce_depth
from cageopt.proofs.linking import hand_loop_2d, prove_linking, ring_linking_number, winding_2d
from cageopt.proofs.paths import recheck_poses
from cageopt.proofs.threshold import resized_object
from cageopt.proofs.voxels import _Grid as VoxelGrid
from cageopt.proofs.voxels import _reaches_boundary as voxels_reach_boundary
from cageopt.proofs.voxels import _seeds as voxel_seeds
from cageopt.proofs.voxels import _segment as voxel_segment
from cageopt.proofs.voxels import _shortcut as voxel_shortcut
from cageopt.proofs.voxels import clearances, prove_voxels

__all__ = ["CellBudget", "DiskBodies", "HandShape", "VoxelGrid", "blocked_cubes", "bounds_of",
           "cell_engine", "centre_flood", "clearances", "disk_flood", "flood_capture",
           "flood_engine", "hand_loop_2d", "interrupt", "levels", "palm_depth", "palm_wall",
           "pierce_depth", "probe_axes", "prove", "prove_disk_cage",
           "prove_linking", "prove_voxels", "recheck_poses", "resized_object",
           "ring_linking_number", "rotations_of", "se3_escape", "search_cubes", "slerp",
           "split_axes", "symmetry",
           "upper_hemisphere", "voxel_seeds", "voxel_segment", "voxel_shortcut",
           "voxels_reach_boundary", "winding_2d"]


def prove(problem: Problem, theta: Any, pose: Pose, *, budget: int | None = None,
          resolution: float | None = None) -> Proof:
    """The cell decomposition alone, with its defaults."""
    return prove_cells(problem, theta, pose, budget=budget or budgets.CELLS,
                       resolution=resolution or default_resolution(problem))



def bounds_of(problem: Problem, theta: Any) -> ObjectBounds:
    """The cell engine's bounds of the problem's object against its hand at θ̄."""
    return bounds_for(HandShape.of(problem.hand, np.asarray(theta, float)), problem.object)


def rotations_of(axes: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations whose third columns are the (M, 3) unit ``axes``."""
    return frames(np.asarray(axes, dtype=float))


def disk_flood(hand: Hand, theta: Any, radius: float, centre: np.ndarray, axis: np.ndarray,
               max_cells: int | None = None, deadline: float | None = None) -> Proof:
    """The centre flood of a disk of ``radius`` [m] centred at ``centre`` (3,)
    with unit ``axis`` (3,), caged by ``hand`` at θ̄."""
    problem = Problem(hand, Disk(radius), np.asarray(theta, dtype=float))
    turn = rotation_between(np.array([0.0, 0.0, 1.0]), np.asarray(axis, dtype=float))
    pose = Pose(np.asarray(centre, dtype=float), turn)
    return prove_disk_cage(problem, theta, pose, budget=Budget(cells=max_cells, deadline=deadline))


def interrupt(*_: object, **__: object) -> None:
    """Ctrl-C, where a proof calls this (a stand-in monkeypatched over one of its steps)."""
    raise KeyboardInterrupt


def blocked_cubes(*args: Any, **kwargs: Any) -> np.ndarray:
    """(C,) whether each cube is blocked (:func:`search_cubes`' ``blocked``)."""
    return np.asarray(search_cubes(*args, **kwargs).blocked)
