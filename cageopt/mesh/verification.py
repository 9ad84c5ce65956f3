"""``verify`` of a mesh object (:func:`verify_mesh`, registered with
:func:`cageopt.verify.register_mesh_verifier`): the contained primitive's proof, else SO(3)
cells over the mesh itself, and escapes re-checked with exact mesh distances.

The cascade of a mesh (registered with :func:`cageopt.proofs.cascade.register`):

1. **The contained primitive** (:class:`PrimitiveProver`, caged only). The
   primitive that ``solve`` cages the mesh through (:mod:`cageopt.mesh.fitting`),
   with its containment re-verified, is decided by its own cascade at the pose
   the mesh puts it in. *A solid that contains a caged solid and starts
   collision-free is caged*: a collision-free motion of the mesh to far away
   would carry the primitive along the same way without touching the hand,
   which the primitive's proof excludes. Its capture region is the
   primitive's: any collision-free mesh pose that puts the primitive inside
   the primitive's proven component is caged. A turn of the mesh by φ about
   the primitive's centre tilts the primitive's axis by at most φ, so the
   primitive's ``rotation`` holds for the mesh (π for a ball: it is the same
   at every rotation about its centre). The argument holds for any solid the
   mesh contains, so when the primitive is not proven caged the mesh's other
   inner balls (:mod:`cageopt.mesh.inner_spheres`, proven inside) are tried
   too: largest first, skipping a ball centred within the primitive's size of
   its centre or in a ball already tried, at most :data:`INNER_BALLS` of them,
   each with at most :data:`INNER_BALL_CELLS` cells and under the task's
   deadline (a dumbbell whose small ball sits in a closed box is caged by that
   ball in seconds); a hand of two fingers cages no sphere, so none is tried.
2. **SO(3) cells over the mesh** (:class:`cageopt.proofs.cascade.CellProver`
   on :class:`cageopt.mesh.cell_bounds.MeshBounds`): caged, or escapes by the
   straight slides and the flood's chain, each re-checked with exact mesh
   distances.
   They run first with at most :data:`FIRST_MESH_CELLS` (the slides and a
   small component decide in seconds).
3. **The SE(3) escape planner** when the cells leave it undecided: its
   collision test is the exact mesh clearance above the planner's growth, and
   its path is re-checked with the same exact bounds (an L-shaped block that
   must turn to leave: proven in under a second, where 200 k cells did not).
4. **The cells again**, with the whole budget, when the first ran out of theirs.

Poses: the prover works in the frame of :func:`cageopt.mesh.cell_bounds.prover_mesh`
(origin inside the solid); the report gives poses and paths in the mesh's
own frame.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt import progress as reporting
from cageopt._validate import FloatArray
from cageopt.collision import MeshClearance, fcl_collision
from cageopt.errors import CageoptError, UnsupportedProblemError
from cageopt.geometry.hand_shape import HandShape
from cageopt.hand import AnyHand, Hand
from cageopt.mesh.cell_bounds import CellMesh, MeshBounds, prover_mesh
from cageopt.mesh.fitting import fit_primitive, primitive_pose_of
from cageopt.mesh.primitives import containment_slack
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import CageObject, Pose, Sphere
from cageopt.problem import Problem
from cageopt.proofs import Budget
from cageopt.proofs import budget as budgets
from cageopt.proofs.cascade import (
    CellProver,
    Outcome,
    Step,
    Task,
    cells_undecided,
    decide,
    planner_resolution,
    register,
    resized,
)
from cageopt.proofs.cells import default_resolution
from cageopt.proofs.result import Method, Proof, Reason, Verdict
from cageopt.proofs.se3_escape import plan_escape
from cageopt.proofs.threshold import Bracket, bracket
from cageopt.verify import interrupted_phase, register_mesh_verifier
from cageopt.verify.report import VerifyReport


@dataclass(frozen=True)
class PrimitiveDetails:
    """The contained primitive's proof.

    Attributes:
        primitive: its shape (``sphere``, ``disk``, ``ring``), or None when none fits.
        size: its defining size [m] (radius; a ring's tube radius).
        containment_slack: re-verified distance from the primitive to the mesh
            surface [m] (≥ 0: contained).
        start_clearance: exact clearance bound of the mesh at the start [m].
        primitive_verdict: the primitive's own verdict, and ``primitive_method``
            the method of its proof.
        why: why the argument does not apply, or None.
    """

    primitive: str | None
    size: float | None
    containment_slack: float | None
    start_clearance: float
    primitive_verdict: Verdict | None = None
    primitive_method: Method | None = None
    why: str | None = None
    balls: tuple[BallAttempt, ...] = ()

    def summary(self, proof: Proof) -> str:
        if self.why is not None:
            return f"no proof through a primitive ({self.why})"
        method = "—" if self.primitive_method is None else self.primitive_method.value
        verdict = "—" if self.primitive_verdict is None else self.primitive_verdict.value
        text = (f"the contained {self.primitive} (size {self.size:.4f} m, slack "
                f"{self.containment_slack:.2e} m) is {verdict} ({method})")
        caged = next((b for b in self.balls if b.verdict is Verdict.CAGED), None)
        if caged is not None:
            text += f"; its inner ball of radius {caged.radius:.4f} m is caged ({caged.method})"
        elif self.balls:
            text += f"; no inner ball of {len(self.balls)} tried is caged"
        return text

    def to_json(self, proof: Proof) -> dict[str, Any]:
        return {"primitive": self.primitive, "size": self.size,
                "containment_slack": self.containment_slack,
                "start_clearance": self.start_clearance,
                "primitive_verdict": None if self.primitive_verdict is None
                else self.primitive_verdict.value,
                "primitive_method": None if self.primitive_method is None
                else self.primitive_method.value, "why": self.why,
                "balls": [ball.to_json() for ball in self.balls]}


@dataclass(frozen=True)
class BallAttempt:
    """One inner ball tried as the contained solid (module docstring, step 1).

    Attributes:
        centre: (3,) its centre in the mesh's own frame [m].
        radius: its radius [m] (proven inside the mesh).
        verdict: the ball's own verdict, and ``method`` the method of its proof
            (None when no prover ran).
    """

    centre: tuple[float, float, float]
    radius: float
    verdict: Verdict
    method: str | None

    def to_json(self) -> dict[str, Any]:
        return {"centre": list(self.centre), "radius": self.radius,
                "verdict": self.verdict.value, "method": self.method}


def _bounds(task: Task) -> MeshBounds:
    obj = task.problem.object
    assert isinstance(obj, CellMesh)
    return MeshBounds(HandShape.of(task.problem.hand, task.theta), obj)


class PrimitiveProver:
    """The contained primitive's proof (module docstring, step 1)."""

    method = Method.CONTAINED_PRIMITIVE
    needs_collision = False

    def handles(self, problem: Problem) -> bool:
        return isinstance(problem.object, CellMesh)

    def decide(self, task: Task) -> Proof:
        began = time.perf_counter()
        obj = task.problem.object
        assert isinstance(obj, CellMesh)
        start_c = _bounds(task).path_clearance(task.pose, 0.0)

        def proof(verdict: Verdict, reason: Reason | None, details: PrimitiveDetails,
                  outcome: Outcome | None = None) -> Proof:
            inner = None if outcome is None else outcome.proof
            capture = inner.capture if inner is not None and verdict is Verdict.CAGED else None
            if capture is not None and capture.rotation is None:
                # A ball is the same at every rotation about its centre.
                capture = dataclasses.replace(capture, rotation=math.pi)
            resolution = task.resolution if inner is None else inner.resolution
            return Proof(verdict, self.method, resolution, details, capture=capture,
                         reason=reason, time_s=time.perf_counter() - began)

        if not start_c > 0.0:
            return proof(Verdict.UNKNOWN, Reason.START_COLLIDES,
                         PrimitiveDetails(None, None, None, start_c, why="the start collides"))
        try:
            fitted = fit_primitive(task.problem)
        except CageoptError as error:
            return proof(Verdict.UNKNOWN, Reason.HYPOTHESIS,
                         PrimitiveDetails(None, None, None, start_c, why=str(error)))
        primitive = fitted.primitive
        slack = containment_slack(obj.mesh, fitted)
        details = PrimitiveDetails(primitive.shape, primitive.size, slack, start_c)
        if not slack >= 0.0:
            return proof(Verdict.UNKNOWN, Reason.HYPOTHESIS,
                         dataclasses.replace(details, why="containment is not proven"))
        sub = Problem(hand=task.problem.hand, object=primitive,
                      start_theta=task.problem.start_theta,
                      clearance_min=task.problem.clearance_min,
                      name=f"{task.problem.name}:{primitive.shape}")
        outcome = decide(dataclasses.replace(
            task, problem=sub, pose=primitive_pose_of(task.pose, fitted),
            resolution=default_resolution(sub), want_path=False, collision=fcl_collision))
        details = dataclasses.replace(details, primitive_verdict=outcome.verdict,
                                      primitive_method=None if outcome.proof is None
                                      else outcome.proof.method)
        if outcome.verdict is Verdict.UNKNOWN or outcome.verdict is Verdict.ESCAPES:
            tried, outcome = inner_balls(task, obj, fitted.pose.position, primitive.size,
                                         outcome)
            details = dataclasses.replace(details, balls=tried)
        if outcome.interrupted:
            return proof(Verdict.INTERRUPTED, None, details, outcome)
        if outcome.verdict is Verdict.CAGED:
            return proof(Verdict.CAGED, None, details, outcome)
        return proof(Verdict.UNKNOWN, Reason.NOT_FOUND, details, outcome)


#: Inner balls tried after the primitive, and the cells each may visit.
INNER_BALLS = 3
INNER_BALL_CELLS = 20_000


def ball_candidates(obj: CellMesh, centre: FloatArray, radius: float) -> list[int]:
    """Indices of the mesh's inner balls to try (module docstring, step 1): largest
    first, none centred within ``radius`` [m] (the primitive's size) of the
    primitive's ``centre`` (3,) [m] (prover frame) or in a ball picked before, at
    most :data:`INNER_BALLS`."""
    assert obj.spheres is not None
    centres, radii = obj.spheres.centres, obj.spheres.radii
    picked: list[int] = []
    taken = [(np.asarray(centre, dtype=float), float(radius))]
    for k in np.argsort(-radii, kind="stable"):
        if len(picked) == INNER_BALLS:
            break
        if all(np.linalg.norm(centres[k] - c) >= r for c, r in taken):
            picked.append(int(k))
            taken.append((centres[k], float(radii[k])))
    return picked


def inner_balls(task: Task, obj: CellMesh, centre: FloatArray, radius: float,
                outcome: Outcome) -> tuple[tuple[BallAttempt, ...], Outcome]:
    """Try the mesh's inner balls (:func:`ball_candidates`) by the sphere's
    cascade at the pose the mesh puts them in, until one is caged, Ctrl-C or the
    deadline (none with a hand that cannot cage a sphere); the attempts, and the
    deciding outcome (``outcome`` when none)."""
    assert obj.spheres is not None
    cells = min(task.budget.cells_or(budgets.CELLS), INNER_BALL_CELLS)
    budget = dataclasses.replace(task.budget, cells=cells)
    tried: list[BallAttempt] = []
    for k in ball_candidates(obj, centre, radius):
        if task.budget.deadline is not None and budgets.clock() >= task.budget.deadline:
            break
        ball = Sphere(float(obj.spheres.radii[k]))
        try:
            sub = Problem(hand=task.problem.hand, object=ball,
                          start_theta=task.problem.start_theta,
                          clearance_min=task.problem.clearance_min,
                          name=f"{task.problem.name}:ball{k}")
        except CageoptError:  # the hand cannot cage a sphere (two fingers)
            break
        position = task.pose.apply(obj.spheres.centres[k][None])[0]
        found = decide(dataclasses.replace(
            task, problem=sub, pose=Pose(position), resolution=default_resolution(sub),
            budget=budget, want_path=False, collision=fcl_collision))
        mesh_centre = obj.spheres.centres[k] + obj.offset
        tried.append(BallAttempt((float(mesh_centre[0]), float(mesh_centre[1]),
                                  float(mesh_centre[2])), ball.radius, found.verdict,
                                 None if found.proof is None else found.proof.method.value))
        if found.interrupted or found.verdict is Verdict.CAGED:
            return tuple(tried), found
    return tuple(tried), outcome


@dataclass(frozen=True)
class MeshPlannerProver:
    """The SE(3) escape planner for a mesh (module docstring, step 3)."""

    method = Method.SE3_RRT_CONNECT
    needs_collision = True

    def handles(self, problem: Problem) -> bool:
        return isinstance(problem.object, CellMesh)

    def decide(self, task: Task) -> Proof:
        assert task.collision is not None
        problem = task.problem
        return plan_escape(problem.hand, problem.hand.check_theta(task.theta), problem.object,
                           task.pose, resolution=planner_resolution(problem),
                           budget=task.budget.planner_or(), collision=task.collision,
                           seed=task.seed, progress=task.progress,
                           clearance=_bounds(task).path_clearance)


def mesh_collision(hand: AnyHand, theta: FloatArray, obj: CageObject,
                   grow: float) -> Callable[[Pose], bool]:
    """The escape planner's collision test for a mesh: its exact clearance bound
    (:class:`cageopt.collision.MeshClearance`) at most ``grow`` [m]."""
    assert isinstance(obj, MeshObject)
    if not isinstance(hand, Hand):
        raise UnsupportedProblemError("a mesh object is verified with the paper's hand only")
    clearance = MeshClearance(hand, theta, np.asarray(obj.mesh.vertices),
                              np.asarray(obj.mesh.faces), np.zeros(3))
    return lambda pose: bool(clearance.lower(np.asarray(pose.position)[None],
                                             np.asarray(pose.quaternion)[None])[0] <= grow)


#: The cells' budget for a mesh before the escape planner (the whole budget after it).
FIRST_MESH_CELLS = 20_000


def _first_cells_ran_out(task: Task, attempts: Sequence[Proof]) -> bool:
    """The mesh's first cells ran out of their budget, and the whole one is larger."""
    cells = next((p for p in reversed(attempts) if p.method is Method.CSPACE_CELLS), None)
    return (cells is not None and cells.reason is Reason.BUDGET
            and FIRST_MESH_CELLS < task.budget.cells_or(budgets.CELLS))


register("mesh", (Step(PrimitiveProver()),
                  Step(CellProver(FIRST_MESH_CELLS), principal=True),
                  Step(MeshPlannerProver(), cells_undecided),
                  Step(CellProver(), _first_cells_ran_out, principal=True)))


@dataclass(frozen=True)
class MeshTask:
    """A mesh verification's task in the prover's frame, and the object in it."""

    task: Task
    obj: CellMesh


def mesh_task(problem: Problem, theta: FloatArray, pose: Pose, resolution: float | None,
              budget: budgets.Budget, seed: int,
              progress: Callable[[str], None] | None) -> MeshTask:
    """The task of verifying the mesh of ``problem`` at ``pose`` (its own frame)."""
    assert isinstance(problem.object, MeshObject)
    shape = HandShape.of(problem.hand, theta)

    def engaged(centres: FloatArray, radii: FloatArray) -> FloatArray:
        return shape.sphere_clearance(pose.apply(centres), 0.0) - radii

    obj = prover_mesh(problem.object, engaged)
    inner = dataclasses.replace(problem, object=obj)
    task = Task(inner, theta, obj.from_user(pose),
                default_resolution(inner) if resolution is None else float(resolution),
                budget, seed, True, progress, mesh_collision)
    return MeshTask(task, obj)


def scaled(obj: CellMesh, scale: float) -> CellMesh:
    """The mesh scaled by ``scale`` about the prover's origin, with its balls."""
    assert obj.spheres is not None
    mesh = obj.mesh.copy()
    mesh.apply_scale(scale)
    s = obj.spheres
    spheres = dataclasses.replace(s, centres=s.centres * scale, radii=s.radii * scale,
                                  reach=s.reach * scale, spacing=s.spacing * scale)
    return CellMesh(mesh, obj.path, obj.primitive, spheres=spheres, offset=obj.offset * scale)


def scale_bracket(prepared: MeshTask, verdict: Verdict,
                  progress: Callable[[str], None] | None = None) -> Bracket:
    """``--threshold`` for a mesh: the scale factor about the prover's origin (an
    inner ball's centre) at which the mesh stops being caged, bracketed by the
    same cascade (:func:`cageopt.proofs.threshold.bracket`; ``lo`` the largest
    scale proven to escape, ``hi`` the smallest proven caged). Scales above
    1 + c/ρ (c the start's clearance, ρ the reach) may collide at the start,
    so the search stays below. Each end is a proof; that the scales between
    them are undecided, rather than alternating, needs a mesh star-shaped
    about the origin (then a larger scale contains a smaller one). Each test
    has at most :data:`FIRST_MESH_CELLS` cells."""
    task, obj = prepared.task, prepared.obj
    rho = float(np.linalg.norm(np.asarray(obj.mesh.vertices), axis=1).max())
    start_c = _bounds(task).path_clearance(task.pose, 0.0)
    top = 1.0 + max(start_c, 0.0) / rho

    # Each test: the first cells and the planner, not the whole budget again.
    cells = min(task.budget.cells_or(budgets.CELLS), FIRST_MESH_CELLS)
    quick = dataclasses.replace(task, budget=dataclasses.replace(task.budget, cells=cells))

    def test(scale: float) -> Verdict:
        trial = dataclasses.replace(task.problem, object=scaled(obj, scale))
        return decide(resized(quick, trial)).verdict

    with reporting.step("threshold"):
        return bracket(test, 1.0, verdict, top, tolerance=task.resolution / rho,
                       progress=progress)


def in_user_frame(outcome: Outcome, obj: CellMesh) -> Outcome:
    """The outcome with every path in the mesh's own frame."""
    attempts = tuple(dataclasses.replace(p, path=tuple(obj.to_user(x) for x in p.path))
                     if p.path else p for p in outcome.attempts)
    return dataclasses.replace(outcome, attempts=attempts)


def verify_mesh(problem: Problem, theta: FloatArray, object_pose: Pose | None,
                 resolution: float | None, budget: Budget, seed: int, threshold: bool,
                 progress: Callable[[str], None] | None, began: float) -> VerifyReport:
    """:func:`cageopt.verify.verify` of a mesh object (module docstring)."""
    pose = object_pose or problem.fixed_pose or _composite_pose(problem, theta)
    prepared = mesh_task(problem, theta, pose, resolution, budget, seed, progress)
    task = prepared.task
    outcome = in_user_frame(decide(task), prepared.obj)
    found, note, phase = None, None, None
    if outcome.interrupted:
        phase = interrupted_phase(outcome)
    elif threshold:
        found = scale_bracket(prepared, outcome.verdict, progress)
        phase = "threshold" if found.interrupted else None
    proof = outcome.proof
    return VerifyReport(
        Verdict.INTERRUPTED if phase else outcome.verdict, pose, outcome,
        proof.resolution if proof is not None and proof.resolution > 0.0 else task.resolution,
        None, None, found, time.perf_counter() - began, phase, note)


def _composite_pose(problem: Problem, theta: FloatArray) -> Pose:
    """Where ``solve`` puts a mesh whose problem leaves its position free: the
    pose the primitive's certificate places it at."""
    from cageopt.mesh.composite import certify_composite

    return certify_composite(problem, theta, prove=False).object_pose


register_mesh_verifier(verify_mesh)


__all__ = ["FIRST_MESH_CELLS", "INNER_BALLS", "INNER_BALL_CELLS", "BallAttempt",
           "MeshPlannerProver", "MeshTask", "PrimitiveDetails", "PrimitiveProver",
           "ball_candidates", "in_user_frame", "inner_balls", "mesh_collision", "mesh_task",
           "scale_bracket", "scaled", "verify_mesh"]
