"""Independent cage verification: a second opinion that does not rely on the
paper's sufficient conditions.

* Sphere, disk, torus ring — the sound configuration-space prover of
  :mod:`.cspace` (position × axis line): ``caged`` and ``escapes`` are both
  proofs, and a cage comes with its capture region. A sphere the prover leaves
  unknown goes on to the voxel test of :mod:`.sphere_voxels` (finer cells), a
  disk to the centre flood of :mod:`cageopt.disk_proof`; a torus held by a
  two-fingered hand is tried first with the linking argument
  (:mod:`.second_proofs`, milliseconds). A disk or torus that every proof
  leaves unknown gets RRT-Connect in SE(3) (:mod:`.se3_escape`) as a last try
  for an escape (its path re-checked densely: a proof). ``method`` in the
  report names the proof: ``cspace-cells``, ``sphere-voxels``,
  ``centre_flood``, ``linking`` or ``se3-rrt-connect``.
* A ring that is not a torus — RRT-Connect in SE(3) (:mod:`.se3_escape`): an
  escape found is re-checked densely and is a proof; finding none is
  ``unknown``.
* ``--threshold`` brackets the true escape size (:mod:`.threshold`) beside
  the certified one; for a ring the linking number of its core with the hand
  loop is computed as well (:mod:`.linking`).

Distances come from :mod:`.geometry` and :mod:`.cspace_bounds` (numpy, ours),
except for the planner's collision checks (python-fcl through
:mod:`cageopt.collision`), whose paths are then re-checked with ours.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cageopt.conditions import Profile, paper_conditions
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.placement import place_object
from cageopt.problem import Problem
from cageopt.verify.cspace import (
    DEFAULT_CELL_BUDGET,
    Capture,
    CSpaceProof,
    UnknownReason,
    prove,
)
from cageopt.verify.cspace import default_resolution as cells_resolution
from cageopt.verify.geometry import HandShape
from cageopt.verify.linking import ring_linking_number
from cageopt.verify.report import EXIT_CODES, EscapeReport, Method, Verdict
from cageopt.verify.se3_escape import Se3Result, clearance_bound, plan_escape
from cageopt.verify.second_proofs import centre_flood
from cageopt.verify.second_proofs import linking as linking_proof
from cageopt.verify.sphere_voxels import voxel_verdict
from cageopt.verify.threshold import bracket

__all__ = [
    "DEFAULT_CELL_BUDGET",
    "DEFAULT_SE3_BUDGET",
    "DEFAULT_VOXEL_BUDGET",
    "EXIT_CODES",
    "FIRST_DISK_CELLS",
    "EscapeReport",
    "Method",
    "Verdict",
    "default_resolution",
    "prove",
    "verify",
]

#: Default budget of the voxel test: the most voxels in one grid.
DEFAULT_VOXEL_BUDGET = 1 << 24
#: Default budget of the SE(3) planner: RRT-Connect iterations.
DEFAULT_SE3_BUDGET = 2000
#: The cells' first budget for a disk, before the centre flood (:func:`decide`).
FIRST_DISK_CELLS = 20_000


def default_resolution(problem: Problem) -> float:
    """Default resolution [m]: the finest voxel edge for a sphere (r / 40), the
    finest cube edge of the prover for disk and torus (an eighth of the finger
    radius), the largest point motion between collision checks of the SE(3)
    planner for other rings (half the finger radius)."""
    if isinstance(problem.object, Sphere | Disk | Torus):
        return cells_resolution(problem)
    return se3_resolution(problem)


def se3_resolution(problem: Problem) -> float:
    """The SE(3) planner's ε [m]: half the finger radius (a finger of radius
    r_f ≥ 2ε cannot be jumped over, :mod:`.se3_escape`)."""
    return 0.5 * problem.hand.finger_radius


def resized(obj: CageObject, size: float) -> CageObject:
    """The object with its defining size [m] set to ``size`` about the same centre
    (sphere, disk: radius; torus: tube radius d_ring/2, core radius kept)."""
    if isinstance(obj, Sphere):
        return Sphere(size)
    if isinstance(obj, Disk):
        return Disk(size)
    if isinstance(obj, Torus):
        core = obj.core_radius
        return Torus(2.0 * (core + size), 2.0 * (core - size))
    raise UnsupportedProblemError(f"no size to bracket for {obj.shape!r}")


def verify(problem: Problem, theta: Any, object_pose: Pose | None = None, *,
           resolution: float | None = None, budget: int | None = None, seed: int = 0,
           threshold: bool = False, progress: Callable[[str], None] | None = None
           ) -> EscapeReport:
    """Verify independently whether the object is caged at θ̄ (L,) [rad].

    Args:
        problem: the hand and the object.
        theta: (L,) joint angles [rad].
        object_pose: the object's pose; default the problem's fixed pose, else
            :func:`cageopt.placement.place_object`.
        resolution: [m], see :func:`default_resolution`.
        budget: cells visited by the prover (sphere, disk, torus; default
            :data:`DEFAULT_CELL_BUDGET`), also voxels per grid of the sphere's
            voxel test, or RRT-Connect iterations (other rings). A disk's or
            torus' escape try by the planner always has
            :data:`DEFAULT_SE3_BUDGET` iterations.
        seed: of the SE(3) planner's sampler (other rings, and the escape try
            for disk and torus).
        threshold: bracket the escape size (sphere, disk, torus).
        progress: called with lines of progress text, or None.
    """
    began = time.perf_counter()
    hand = problem.hand
    theta = hand.check_theta(theta)
    if resolution is not None and not (np.isfinite(resolution) and resolution > 0.0):
        raise ProblemError("resolution", f"must be positive, got {resolution!r}")
    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, int)
                               or budget < 1):
        raise ProblemError("budget", f"must be a positive integer, got {budget!r}")
    obj = problem.object
    if not isinstance(obj, Sphere | Disk | SweptCircleRing):
        raise UnsupportedProblemError(
            f"verify handles spheres, disks and swept-circle rings, not {obj.shape!r}")
    pose = object_pose or problem.fixed_pose
    if pose is None:
        pose = place_object(problem, hand.joint_positions(theta))
    resolution = default_resolution(problem) if resolution is None else float(resolution)
    # r* of the paper's conditions: size − margin (docs/reference.md, "Margin").
    conditions = paper_conditions(obj.shape, Profile.of(hand, theta), hand, obj.size)
    certified = obj.size - min(c.residual() for c in conditions if c.in_margin)
    linking = (ring_linking_number(hand, theta, obj, pose)
               if isinstance(obj, SweptCircleRing) else None)
    if isinstance(obj, Sphere | Disk | Torus):
        return _verify_cells(problem, theta, pose, resolution, budget, threshold, progress,
                             certified, linking, began, seed)

    planned = plan_escape(hand, theta, obj, pose, resolution=resolution,
                          budget=budget or DEFAULT_SE3_BUDGET, seed=seed, progress=progress)
    stats = _se3_stats(planned, seed)
    if threshold:
        stats["threshold"] = "the escape size is bracketed for spheres, disks and tori only"
    verdict = Verdict.ESCAPES if planned.found else Verdict.UNKNOWN
    return EscapeReport(verdict, Method.SE3_RRT_CONNECT, planned.resolution, pose, planned.path,
                        None, certified, linking, time.perf_counter() - began, stats)


def _se3_stats(planned: Se3Result, seed: int) -> dict[str, Any]:
    return {"start_clearance": planned.start_clearance,
            "path_clearance": planned.path_clearance,
            "iterations": planned.iterations,
            "nodes": list(planned.nodes),
            "collision_checks": planned.collision_checks,
            "recheck_evaluations": planned.recheck_evaluations,
            "recheck_failed": planned.recheck_failed,
            "interrupted": planned.interrupted,
            "seed": seed}


def _interrupted(stats: dict[str, Any], proof: CSpaceProof | None) -> bool:
    """Whether Ctrl-C stopped a decision (its cells, centre flood or planner)."""
    return ((proof is not None and proof.reason is UnknownReason.INTERRUPTED)
            or stats.get("centre_flood", {}).get("status") == "interrupted"
            or bool(stats.get("se3", {}).get("interrupted")))


def _cells(proof: CSpaceProof) -> dict[str, Any]:
    return {"visited": proof.cells_visited, "blocked": proof.cells_blocked,
            "free": proof.cells_free, "mixed": proof.cells_mixed,
            "cell_size": proof.cell_size, "cell_angle": proof.cell_angle,
            "memory_bytes": proof.memory_bytes,
            "reason": None if proof.reason is None else proof.reason.value}


def _verify_cells(problem: Problem, theta: Any, pose: Pose, resolution: float,
                  budget: int | None, threshold: bool,
                  progress: Callable[[str], None] | None, certified: float,
                  linking: int | None, began: float, seed: int) -> EscapeReport:
    """The prover's verdict, with the second proofs when it leaves the object
    unknown (the sphere's voxel test, the disk's centre flood) or before it when
    they cost nothing (the torus' linking argument): see :func:`decide`."""
    obj = problem.object
    cell_budget = budget or DEFAULT_CELL_BUDGET

    def run(trial: Problem, want: bool) -> Decision:
        return decide(trial, theta, pose, cell_budget, resolution, budget,
                      progress if want else None, want, seed)

    verdict, method, used, path, stats, proof, capture = run(problem, True)
    found: tuple[float | None, float | None] | None = None
    if threshold and _interrupted(stats, proof):
        stats["interrupted"] = True  # Ctrl-C: no bracket
    elif threshold:
        start_c = clearance_bound(HandShape.of(problem.hand, theta), obj, pose, 1e-7)
        top = obj.size + max(start_c, 0.0)
        if isinstance(obj, Torus):
            top = min(top, obj.core_radius * (1.0 - 1e-9))
        limit = top

        def test(size: float) -> Verdict:
            trial = dataclasses.replace(problem, object=resized(obj, size))
            decision = run(trial, False)
            if _interrupted(decision[4], decision[5]):
                raise KeyboardInterrupt  # the bracket keeps what it has, and says so
            return decision[0]

        result = bracket(test, obj.size, verdict, limit, tolerance=resolution,
                         progress=progress)
        found = (result.lo, result.hi)
        stats["threshold_tests"] = [[r, v.value] for r, v in result.tests]
        stats["interrupted"] = result.interrupted
    return EscapeReport(verdict, method, used, pose, path, found, certified, linking,
                        time.perf_counter() - began, stats,
                        None if proof is None else _cells(proof),
                        None if capture is None else capture.to_json())


#: What :func:`decide` returns: verdict, method, resolution [m], escape path, stats,
#: the cell proof (None when the cells did not run) and the capture region.
Decision = tuple[Verdict, Method, float, tuple[Pose, ...], dict[str, Any], CSpaceProof | None,
                 Capture | None]


def decide(trial: Problem, theta: Any, pose: Pose, cell_budget: int, resolution: float,
           budget: int | None, progress: Callable[[str], None] | None, want: bool,
           seed: int = 0) -> Decision:
    """One verdict for sphere, disk or torus ``trial`` at θ̄ (L,) [rad], in this order
    (measured on the paper's cages, docs/results.md "How conservative are the conditions?"):

    * torus: the linking argument first (milliseconds, :func:`.second_proofs.linking`);
      when it does not hold, the cells with the whole budget; when unknown,
      the escape planner;
    * disk: the cells with at most :data:`FIRST_DISK_CELLS` (they decide jammed
      cages and escapes in about a second); when unknown, the escape planner;
      when it finds none, the centre flood (:func:`.second_proofs.centre_flood`,
      up to ``cell_budget`` cells); when that fails too, the cells again with
      the whole budget;
    * sphere: the cells; when unknown, the voxel test.

    The escape planner is RRT-Connect in SE(3) from ``seed``
    (:data:`DEFAULT_SE3_BUDGET` iterations, 1–1.5 s on the paper's disk), its
    path re-checked densely (a proof): on hands opened from the paper's disk
    it proves escapes that the cells leave unknown within their budget
    (docs/results.md, the shake table), and before the flood it saves the flood's
    seconds where the disk gets out.

    ``want``: keep the escape path (the bisection's tests do not need it).
    """
    obj = trial.object
    stats: dict[str, Any] = {}

    def planned_escape(proof: CSpaceProof) -> Decision | None:
        try:
            planned = plan_escape(trial.hand, trial.hand.check_theta(theta), obj, pose,
                                  resolution=se3_resolution(trial),
                                  budget=DEFAULT_SE3_BUDGET, seed=seed, progress=progress)
        except KeyboardInterrupt:  # (in its set-up or its re-check, outside its own guard)
            planned = None
        if planned is not None:
            stats["se3"] = _se3_stats(planned, seed)
            if planned.found:
                stats.update(proof.stats())
                stats["path_clearance"] = planned.path_clearance
                return (Verdict.ESCAPES, Method.SE3_RRT_CONNECT, planned.resolution,
                        planned.path, stats, proof, None)
        if planned is None or planned.interrupted:  # Ctrl-C: no proof, nothing more tried
            stats.update(proof.stats())
            stats["se3"] = {**stats.get("se3", {}), "interrupted": True}
            return (Verdict.UNKNOWN, Method.CSPACE_CELLS, proof.cell_size or resolution, (),
                    stats, proof, None)
        return None

    if isinstance(obj, Torus):
        second = linking_proof(trial, theta, pose)
        stats["linking"] = second.stats
        if second.proven:
            return (Verdict.CAGED, Method.LINKING, resolution, (), stats, None, second.capture)
    first = min(cell_budget, FIRST_DISK_CELLS) if isinstance(obj, Disk) else cell_budget
    proof = prove(trial, theta, pose, budget=first, resolution=resolution, progress=progress)
    undecided = (UnknownReason.BUDGET, UnknownReason.RESOLUTION)  # not a colliding start, no Ctrl-C
    if isinstance(obj, Disk) and proof.verdict is Verdict.UNKNOWN and proof.reason in undecided:
        escape = planned_escape(proof)
        if escape is not None:
            return escape
        try:
            second = centre_flood(trial, theta, pose, budget=cell_budget)
        except KeyboardInterrupt:  # Ctrl-C: no proof, and no second round of cells
            stats.update(proof.stats())
            stats["centre_flood"] = {"status": "interrupted", "reason": "interrupted"}
            return (Verdict.UNKNOWN, Method.CSPACE_CELLS, proof.cell_size or resolution, (),
                    stats, proof, None)
        if progress is not None:
            progress(f"centre flood: {second.stats.get('reason')}")
        if second.proven:
            stats.update(proof.stats())
            stats["centre_flood"] = second.stats
            return (Verdict.CAGED, Method.CENTRE_FLOOD, resolution, (), stats, proof,
                    second.capture)
        stats["centre_flood"] = second.stats
        if proof.reason is UnknownReason.BUDGET and first < cell_budget:
            proof = prove(trial, theta, pose, budget=cell_budget, resolution=resolution,
                          progress=progress)
    stats.update(proof.stats())
    if proof.verdict is Verdict.UNKNOWN and isinstance(obj, Sphere):
        voxels = voxel_verdict(HandShape.of(trial.hand, theta), obj.radius,
                               pose.position, resolution=resolution,
                               budget=budget or DEFAULT_VOXEL_BUDGET,
                               want_path=want, progress=progress)
        if voxels.verdict is not Verdict.UNKNOWN:
            stats["voxels"] = voxels.stats()
            path = tuple(Pose(p, pose.quaternion) for p in voxels.path)
            return voxels.verdict, Method.SPHERE_VOXELS, voxels.voxel, path, stats, proof, None
    if isinstance(obj, Torus) and proof.verdict is Verdict.UNKNOWN and proof.reason in undecided:
        escape = planned_escape(proof)
        if escape is not None:
            return escape
    return (proof.verdict, Method.CSPACE_CELLS, proof.cell_size or resolution, proof.path,
            stats, proof, proof.capture)
