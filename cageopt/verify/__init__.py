"""``verify``: an independent second opinion on a cage, without the paper's
sufficient conditions — the cascade of provers of :mod:`cageopt.proofs` for
the object's kind, reported for the CLI and the API.

* Sphere, disk, torus ring: the cell decomposition of position × orientation
  (``caged`` and ``escapes`` are both proofs; a cage comes with its capture
  region), with the second proofs and escape tries of
  :mod:`cageopt.proofs.cascade` where it cannot decide.
* A ring that is not a torus: the SE(3) escape planner; an escape it finds is
  re-checked densely and is a proof; finding none is ``unknown``.
* ``threshold`` brackets the true escape size beside the certified one.
* ``gravity`` brackets the escape height: how far the object's centre must
  rise against gravity to leave (:mod:`cageopt.proofs.escape_height`); a
  proven cage is ∞.

The escape planner's collision checks use python-fcl
(:func:`cageopt.collision.fcl_collision`); its paths are re-checked with our own
distances.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, instance
from cageopt.collision import fcl_collision
from cageopt.conditions import Profile, paper_conditions
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Sphere, SweptCircleRing, as_pose
from cageopt.placement import place_object
from cageopt.problem import Problem
from cageopt.progress import step as progress_step
from cageopt.proofs import Budget, Method, Verdict
from cageopt.proofs.budget import CELLS
from cageopt.proofs.cascade import Outcome, Task, decide, kind, planner_resolution
from cageopt.proofs.cells import default_resolution as cells_resolution
from cageopt.proofs.escape_height import escape_height
from cageopt.proofs.height_result import (
    EscapeHeight,
    Hold,
    caged_height,
    check_mass,
    gravity_vector,
)
from cageopt.proofs.linking import ring_linking_number
from cageopt.proofs.threshold import bracketable, escape_size_bracket
from cageopt.verify.report import PHASES, VerifyReport

__all__ = ["Method", "Verdict", "VerifyReport", "default_resolution", "interrupted_phase",
           "register_mesh_verifier", "verify"]


def default_resolution(problem: Problem) -> float:
    """Default resolution [m]: the finest voxel edge for a sphere (r / 40), the
    finest cube edge of the cells for disk and torus (an eighth of the finger
    radius), the largest point motion between collision checks of the escape
    planner for other rings (half the finger radius)."""
    if kind(problem) == "ring":
        return planner_resolution(problem)
    return cells_resolution(problem)


def _budget(problem: Problem, budget: int | Budget | None) -> Budget:
    """An integer budget is cells, or planner iterations for a ring that is not a torus."""
    if budget is None or isinstance(budget, Budget):
        return budget or Budget()
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ProblemError("budget", f"must be a positive integer, got {budget!r}")
    return Budget(planner=budget) if kind(problem) == "ring" else Budget(cells=budget)


def interrupted_phase(outcome: Outcome) -> str:
    """The phase an interrupted cascade stopped in."""
    method = outcome.interrupted_method
    return "verification" if method is None else PHASES[method]


#: ``verify`` of a mesh object: registered by :mod:`cageopt.mesh.verification` (the
#: mesh package builds on ``certify``, which ``verify`` must not reach).
MeshVerifier = Callable[..., VerifyReport]
_MESH_VERIFIER: list[MeshVerifier] = []


def register_mesh_verifier(verifier: MeshVerifier) -> None:
    """The function that verifies mesh objects (:mod:`cageopt.mesh.verification`)."""
    _MESH_VERIFIER[:] = [verifier]


def verify(problem: Problem, theta: Any, object_pose: Any = None, *,
           resolution: float | None = None, budget: int | Budget | None = None, seed: int = 0,
           threshold: bool = False, gravity: str | FloatArray | None = None,
           mass: float | None = None, progress: Callable[[str], None] | None = None,
           time_limit: float | None = None) -> VerifyReport:
    """Verify independently whether the object is caged at θ̄ (L,) [rad].

    Args:
        problem: the hand and the object.
        theta: (L,) joint angles [rad].
        object_pose: the object's pose (a :class:`~cageopt.objects.Pose` or a
            ``(position, quaternion)`` pair); default the problem's fixed pose, else
            :func:`cageopt.placement.place_object`.
        resolution: [m], see :func:`default_resolution`.
        budget: a :class:`~cageopt.proofs.Budget`, or an integer: cells (sphere,
            disk, torus: the cells visited, the centre flood's cells and the
            voxels of one grid of a sphere's voxel test) or RRT-Connect iterations
            (other rings). A disk's or torus' escape try by the planner keeps its
            own default iterations.
        seed: of the escape planner's sampler.
        threshold: bracket the escape size (sphere, disk, torus).
        gravity: (3,) [m/s²] in the palm frame, or a preset (``"palm-up"``,
            ``"palm-down"``): bracket the escape height (sphere, disk, torus).
        mass: [kg] the object's, for the escape energy m |g| h (needs ``gravity``).
        progress: called with lines of progress text, or None.
        time_limit: [s] a deadline for the whole verification (the budget's
            ``deadline``): a prover still running then ends ``unknown``,
            reason ``time``, with what it did (cells, levels, the leak).
    """
    began = time.perf_counter()
    instance("problem", problem, Problem, "a Problem (cageopt.load_problem)")
    object_pose = as_pose(object_pose)
    hand = problem.hand
    theta = hand.check_theta(theta)
    if resolution is not None and not (np.isfinite(resolution) and resolution > 0.0):
        raise ProblemError("resolution", f"must be positive, got {resolution!r}")
    obj = problem.object
    if obj.shape == "mesh":
        if gravity is not None or mass is not None:
            raise UnsupportedProblemError("the escape height is bracketed for spheres, disks "
                                          "and tori only")
        if not _MESH_VERIFIER:
            raise UnsupportedProblemError(
                "a mesh is verified by cageopt.verify (cageopt.api.verify), which loads its prover")
        return _MESH_VERIFIER[0](problem, theta, object_pose, resolution,
                                 _budget(problem, budget).within(time_limit), seed, threshold,
                                 progress, began)
    down, mass = _gravity(problem, gravity, mass)
    if not isinstance(obj, Sphere | SweptCircleRing) and obj.shape != "disk":
        raise UnsupportedProblemError(
            f"verify handles spheres, disks, swept-circle rings and meshes, not {obj.shape!r}")
    task = Task(problem, theta, object_pose or problem.fixed_pose
                or place_object(problem, hand.joint_positions(theta)),
                default_resolution(problem) if resolution is None else float(resolution),
                _budget(problem, budget).within(time_limit), seed, True, progress,
                fcl_collision)
    certified = None
    if isinstance(hand, Hand):  # r* of the paper's conditions: size − margin (docs/reference.md)
        conditions = paper_conditions(obj.shape, Profile.of(hand, theta), hand, obj.size)
        certified = obj.size - min(c.residual() for c in conditions if c.in_margin)
    # The linking number is of the ring with the loop through the paper's hand.
    linking = (ring_linking_number(hand, theta, obj, task.pose)
               if isinstance(obj, SweptCircleRing) and isinstance(hand, Hand) else None)
    outcome = decide(task)
    found, note, phase = None, None, None
    if outcome.interrupted:
        phase = interrupted_phase(outcome)
    elif threshold and not bracketable(obj):
        note = "the escape size is bracketed for spheres, disks and tori only"
    elif threshold:
        found = escape_size_bracket(task, outcome.verdict, progress)
        phase = "threshold" if found.interrupted else None
    height = None
    if down is not None and not outcome.interrupted:
        height = _height(task, outcome, down, mass, resolution)
        phase = phase or ("escape height" if height.hold is Hold.INTERRUPTED else None)
    proof = outcome.proof
    own = proof is not None and proof.method in (Method.CSPACE_CELLS, Method.SPHERE_VOXELS,
                                                 Method.SE3_RRT_CONNECT)
    return VerifyReport(
        Verdict.INTERRUPTED if phase else outcome.verdict, task.pose, outcome,
        proof.resolution if own and proof is not None and proof.resolution > 0.0
        else task.resolution, certified, linking, found, time.perf_counter() - began,
        phase, note, height)


def _gravity(problem: Problem, gravity: str | FloatArray | None, mass: float | None
             ) -> tuple[FloatArray | None, float | None]:
    """The checked gravity (3,) [m/s²] and mass [kg] of an escape height, or Nones."""
    down = None if gravity is None else gravity_vector(gravity)
    mass = check_mass(mass)
    if mass is not None and down is None:
        raise ProblemError("mass", "needs gravity (the energy is m |g| h)")
    if down is not None and kind(problem) == "ring":
        raise UnsupportedProblemError("the escape height is bracketed for spheres, disks "
                                      "and tori only")
    return down, mass


def _height(task: Task, outcome: Outcome, gravity: FloatArray, mass: float | None,
            resolution: float | None) -> EscapeHeight:
    """The escape height: ∞ for a proven cage, else the bracket of the cells."""
    if outcome.verdict is Verdict.CAGED:
        return caged_height(gravity, task.pose, mass)
    with progress_step("escape height"):
        return escape_height(task.problem, task.theta, task.pose, gravity, mass=mass,
                             budget=task.budget.cells_or(CELLS), resolution=resolution,
                             progress=task.progress)
