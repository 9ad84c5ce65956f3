"""Caging a mesh through a primitive it contains (paper, Sec. IV.E).

The argument, every step re-checked by :func:`certify_composite`:

1. **the primitive is caged** — :func:`cageopt.certify` on the primitive
   problem (the paper's conditions, enclosure, collision, self-collision,
   joint limits);
2. **the object contains the primitive** — exact distances from the
   primitive to the mesh surface (:func:`cageopt.mesh.primitives.containment_slack` ≥ 0);
3. **the object is collision-free** — every hand body is farther than
   :data:`MESH_TOL` from the mesh surface (python-fcl, BVH) and has a point
   outside the solid (winding number), so no body meets the solid.

Then the object cannot escape: a rigid motion that takes the object from its
(free, by 3) pose to far away without meeting the hand takes the primitive it
contains (2) along the same way without meeting the hand, which (1) excludes.

:func:`synthesize_composite` maximises the primitive's margin with
:func:`cageopt.synthesis.synthesize`, then checks the whole mesh; when the
mesh touches the hand it re-solves with the required clearance grown by the
estimated penetration plus :data:`GROW_MARGIN`, then bisects the clearance
between touching and mesh-free for the most margin.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt import progress as report
from cageopt._validate import FloatArray, integer
from cageopt.certificate import Certificate, CertificateStatus, certify
from cageopt.collision import MeshSurface
from cageopt.enclosure import winding_numbers
from cageopt.hints import unit_hints
from cageopt.mesh.fitting import (
    fit_primitive,
    mesh_object_of,
    mesh_pose,
    object_orientation,
    primitive_json,
    primitive_pose_of,
    primitive_problem,
)
from cageopt.mesh.primitives import FittedPrimitive, containment_slack, signed_distance
from cageopt.objects import Pose, as_pose
from cageopt.problem import Problem
from cageopt.proofs import Budget
from cageopt.synthesis import Status, SynthesisResult, synthesize

#: Smallest mesh–hand distance accepted as collision-free [m] (fcl's GJK works to ~1e-6 m).
MESH_TOL = 1e-5
#: Added to the estimated penetration when the required clearance grows [m].
GROW_MARGIN = 2e-3
#: The clearance search stops when a mesh-free and a touching clearance are
#: this close [m] (about as much margin as could still be gained).
REFINE_TOL = 1e-3
# --- The certificate --------------------------------------------------------------------------


@dataclass(frozen=True)
class CompositeCertificate:
    """The verdict on a mesh problem at one configuration.

    Attributes:
        status: CAGED when all three steps of the argument hold (module
            docstring); UNPROVEN when the primitive's disk proof was skipped
            and nothing else fails; NOT_CAGED otherwise (the same vocabulary
            as :class:`cageopt.certificate.Certificate`).
        theta: (L,) the configuration [rad].
        object_pose: the mesh's pose in the palm frame.
        fitted: the primitive (pose in the object frame).
        primitive_pose: the primitive's pose in the palm frame.
        primitive_certificate: step 1, :func:`cageopt.certify` of the primitive.
        containment: step 2, verified slack [m] (≥ 0: contained).
        mesh_clearance: step 3, smallest hand–mesh surface distance [m], and
            mesh_clearance_body the hand body there.
        hand_outside: step 3, every hand body has a point outside the solid.
        failures: failed requirements (``primitive:<name>``, ``containment``,
            ``mesh_collision``, ``hand_inside_object``).
        time_s: wall time [s].
        hints: sentences on what looks like a slip of units behind a failure
            (:mod:`cageopt.hints`; empty when caged).
    """

    status: CertificateStatus
    theta: FloatArray
    object_pose: Pose
    fitted: FittedPrimitive
    primitive_pose: Pose
    primitive_certificate: Certificate
    containment: float
    mesh_clearance: float
    mesh_clearance_body: str
    hand_outside: bool
    failures: tuple[str, ...]
    time_s: float
    hints: tuple[str, ...] = ()

    @property
    def caged(self) -> bool:
        """True only when all three steps hold."""
        return self.status is CertificateStatus.CAGED

    @property
    def mesh_free(self) -> bool:
        """Step 3: no hand body meets the mesh's solid."""
        return self.mesh_clearance > MESH_TOL and self.hand_outside

    @property
    def margin(self) -> float:
        """The primitive's caging margin [m]."""
        return self.primitive_certificate.margin

    @property
    def argument(self) -> list[str]:
        """The three steps, each with its number and verdict."""
        prim = self.primitive_certificate
        shape = self.fitted.primitive.shape
        return [
            f"1. primitive {shape} caged: {'yes' if prim.caged else 'NO'} "
            f"(margin {prim.margin:.6f} m, clearance {prim.clearance:.6f} m, "
            f"enclosure {prim.enclosure:g})",
            f"2. object contains the primitive: {'yes' if self.containment >= 0 else 'NO'} "
            f"(exact distance slack {self.containment:.3e} m)",
            f"3. object collision-free: {'yes' if self.mesh_free else 'NO'} "
            f"(mesh clearance {self.mesh_clearance:.6f} m to {self.mesh_clearance_body}; "
            f"hand outside the solid: {'yes' if self.hand_outside else 'no'})",
        ]

    def to_json(self) -> dict[str, Any]:
        payload = self.primitive_certificate.to_json()
        conditions = dict(payload["conditions"])
        conditions["containment"] = self.containment
        conditions["mesh_clearance"] = self.mesh_clearance
        payload.update({
            "caged": self.caged,
            "status": self.status.value,
            "clearance": self.mesh_clearance,
            "clearance_body": self.mesh_clearance_body,
            "object_pose": self.object_pose.to_json(),
            "conditions": conditions,
            "failures": list(self.failures),
            "primitive": primitive_json(self.fitted, self.primitive_pose),
            "composite": {"argument": self.argument,
                          "primitive_caged": self.primitive_certificate.caged,
                          "primitive_status": self.primitive_certificate.status.value,
                          "primitive_clearance": self.primitive_certificate.clearance,
                          "containment": self.containment,
                          "mesh_clearance": self.mesh_clearance,
                          "hand_outside": self.hand_outside},
            "time_s": self.time_s,
            "hints": list(self.hints),
        })
        return payload


def certify_composite(problem: Problem, theta: Any, object_pose: Any = None,
                      fitted: FittedPrimitive | None = None, *, prove: bool = True,
                      budget: Budget | int | None = None,
                      time_limit: float | None = None) -> CompositeCertificate:
    """Check the three steps at θ̄ (L,) [rad] for the mesh at ``object_pose``
    (a Pose or a ``(position, quaternion)`` pair; default: the problem's fixed
    pose, or the primitive placed on the palm axis by the primitive's
    certificate). ``prove``, ``budget`` and ``time_limit`` [s]: the primitive's
    disk proof (:func:`cageopt.certificate.certify`)."""
    started = time.perf_counter()
    obj = mesh_object_of(problem)
    object_pose = as_pose(object_pose)
    with report.step("fitting the primitive"):
        fitted = fitted or fit_primitive(problem)
    hand = problem.paper_hand("caging a mesh")
    theta = hand.check_theta(theta)
    if object_pose is None and problem.position is not None:
        object_pose = Pose(problem.position, object_orientation(problem, fitted))
    orientation = (object_orientation(problem, fitted) if object_pose is None
                   else np.asarray(object_pose.quaternion))
    prim_problem = primitive_problem(problem, fitted, orientation)
    prim_pose = None if object_pose is None else primitive_pose_of(object_pose, fitted)
    prim_cert = certify(prim_problem, theta, prim_pose, prove=prove, budget=budget,
                        time_limit=time_limit)
    prim_pose = prim_cert.object_pose
    pose = mesh_pose(prim_pose, fitted, orientation)

    containment = containment_slack(obj.mesh, fitted)
    joints = hand.joint_positions(theta)
    surface = MeshSurface(np.asarray(obj.mesh.vertices), np.asarray(obj.mesh.faces))
    gap, body = surface.hand_clearance(hand, joints, pose)
    # One point of every body: the palm centre and each link's first joint.
    probes = np.vstack([np.zeros((1, 3)), joints[:, :-1].reshape(-1, 3)])
    local = (probes - pose.position) @ pose.rotation
    outside = bool(np.all(winding_numbers(local, np.asarray(obj.mesh.triangles)) < 0.5))

    failures = [f"primitive:{name}" for name in prim_cert.failures]
    if not containment >= 0.0:
        failures.append("containment")
    if gap <= MESH_TOL:
        failures.append("mesh_collision")
    if not outside:
        failures.append("hand_inside_object")
    status = (CertificateStatus.NOT_CAGED if failures
              else CertificateStatus.CAGED if prim_cert.caged else CertificateStatus.UNPROVEN)
    return CompositeCertificate(
        status=status, theta=theta, object_pose=pose, fitted=fitted,
        primitive_pose=prim_pose, primitive_certificate=prim_cert, containment=containment,
        mesh_clearance=gap, mesh_clearance_body=body, hand_outside=outside,
        failures=tuple(failures), time_s=time.perf_counter() - started,
        # Placed by the primitive: the mesh's own origin may lie anywhere in it.
        hints=(unit_hints(problem, theta, prim_pose) if status is not CertificateStatus.CAGED
               else ()))


def penetration(problem: Problem, cert: CompositeCertificate, samples: int = 24) -> float:
    """Estimated depth [m] by which the hand's links enter the mesh (sampled
    along every link axis: finger radius + signed distance of the axis point;
    an estimate for growing the clearance, not a bound)."""
    obj = mesh_object_of(problem)
    joints = problem.hand.joint_positions(cert.theta)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    starts, ends = joints[:, :-1].reshape(-1, 3), joints[:, 1:].reshape(-1, 3)
    points = (starts[:, None, :] * (1.0 - t) + ends[:, None, :] * t).reshape(-1, 3)
    pose = cert.object_pose
    local = (points - pose.position) @ pose.rotation
    depth = float((problem.hand.finger_radius + signed_distance(obj.mesh, local)).max())
    return max(depth, MESH_TOL)


# --- Synthesis --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Attempt:
    """One solve of the primitive problem at a required clearance.

    Attributes:
        clearance_min: the primitive's required clearance [m].
        primitive_status: the primitive synthesis' status.
        status: what the solve found for the mesh: CAGED (the composite
            certificate holds), NOT_CERTIFIED (a primitive cage, but the mesh
            fails: ``failures``), else the primitive's own status.
        mesh_clearance: the mesh–hand clearance at its answer [m] (NaN without one).
        margin: the primitive's margin there [m] (NaN without one).
        failures: the composite certificate's failures there (empty when
            caged or without an answer).
        blocking: without a primitive cage, why (the synthesis' ``blocking``).
    """

    clearance_min: float
    primitive_status: Status
    status: Status
    mesh_clearance: float = math.nan
    margin: float = math.nan
    failures: tuple[str, ...] = ()
    blocking: str | None = None

    @property
    def caged(self) -> bool:
        return self.status is Status.CAGED

    def to_json(self) -> dict[str, Any]:
        return {"clearance_min": self.clearance_min, "status": self.status.value,
                "primitive_status": self.primitive_status.value, "caged": self.caged,
                "mesh_clearance": None if math.isnan(self.mesh_clearance)
                else self.mesh_clearance,
                "margin": None if math.isnan(self.margin) else self.margin,
                "failures": list(self.failures), "blocking": self.blocking}


def attempt_of(required: float, result: SynthesisResult,
               cert: CompositeCertificate | None) -> Attempt:
    """The :class:`Attempt` of one primitive synthesis and, when it found a
    primitive cage, that cage's composite certificate."""
    if cert is None:
        return Attempt(required, result.status, result.status, blocking=result.blocking)
    return Attempt(required, result.status, Status.CAGED if cert.caged else Status.NOT_CERTIFIED,
                   cert.mesh_clearance, cert.margin, cert.failures)


@dataclass(frozen=True)
class CompositeResult:
    """What :func:`synthesize_composite` found.

    Attributes:
        status: CAGED when the composite certificate holds; the primitive's
            own status when it has no cage; NOT_CERTIFIED when the mesh still
            touches the hand after every growth.
        theta, object_pose (the mesh's), margin (the primitive's), clearance
        (the mesh's): of the last candidate (None/NaN without one).
        certificate: its composite certificate; fitted: the primitive.
        synthesis: the primitive synthesis behind ``certificate`` (else the
            last one); attempts: every solve, in order.
        time_s: total wall time [s], fitting included.
        interrupted: Ctrl-C stopped a synthesis (the result is what was found).
        hints: without a cage, sentences on what looks like a slip of units
            in the problem (:mod:`cageopt.hints`).
    """

    status: Status
    theta: FloatArray | None
    object_pose: Pose | None
    margin: float
    clearance: float
    certificate: CompositeCertificate | None
    fitted: FittedPrimitive
    synthesis: SynthesisResult
    attempts: tuple[Attempt, ...]
    time_s: float
    interrupted: bool = False
    hints: tuple[str, ...] = ()

    @property
    def caged(self) -> bool:
        return self.status is Status.CAGED

    @property
    def blocking(self) -> str | None:
        """Why no primitive cage was found at the last clearance without one
        (None when every solve found one)."""
        reasons = [a.blocking for a in self.attempts if a.blocking]
        return reasons[-1] if reasons else None

    def to_json(self) -> dict[str, Any]:
        payload = self.synthesis.to_json()
        if self.certificate is not None:
            payload.update(self.certificate.to_json())
        else:
            payload["primitive"] = primitive_json(self.fitted, self.fitted.pose)
        payload.update({"caged": self.caged, "status": self.status.value,
                        "blocking": None if self.caged else self.blocking,
                        "attempts": [a.to_json() for a in self.attempts],
                        "time_s": self.time_s, "interrupted": self.interrupted,
                        "hints": list(self.hints)})
        return payload


def synthesize_composite(problem: Problem, *, starts: int = 8, seed: int = 0,
                         polish: bool = True, solves: int = 8,
                         progress: Callable[[int, int], None] | None = None,
                         solver: str = "auto") -> CompositeResult:
    """The certified max-margin cage of a mesh problem, through its primitive
    (see the module docstring).

    While the mesh touches the hand the required clearance grows by the
    estimated penetration plus :data:`GROW_MARGIN` (never by less than the
    step before). Once a clearance gives a mesh-free cage, or no primitive
    cage at all, the search bisects between it and the last clearance at which
    the mesh touched, down to :data:`REFINE_TOL`: a smaller clearance that
    still frees the mesh keeps more margin. The result is the mesh-free cage
    of largest margin found. At most ``solves`` primitive syntheses (each with
    ``starts`` starts and ``solver``, as in :func:`cageopt.synthesize`).
    """
    started = time.perf_counter()
    solves = integer("solves", solves, minimum=1)
    with report.step("fitting the primitive"):
        fitted = fit_primitive(problem)
    orientation = object_orientation(problem, fitted)
    required = problem.clearance_min
    attempts: list[Attempt] = []
    warm: tuple[FloatArray, Pose] | None = None
    best: tuple[CompositeCertificate, SynthesisResult] | None = None  # mesh-free, most margin
    touching: tuple[CompositeCertificate, SynthesisResult] | None = None  # last mesh contact
    lower: float | None = None  # the mesh touched the hand at this clearance
    upper: float | None = None  # a mesh-free cage, or no primitive cage, at this clearance
    step = 0.0
    result: SynthesisResult | None = None
    for solve in range(1, solves + 1):
        prim_problem = primitive_problem(problem, fitted, orientation, required)
        with report.step(f"solve {solve} (primitive clearance {required:.4f} m)"):
            # max margin alone: the mesh, not the primitive, is what the cage must hold
            result = synthesize(prim_problem, starts=starts, seed=seed, polish=polish,
                                warm_start=warm, progress=progress, solver=solver,
                                margin_tolerance=None)
        if (result.status is not Status.CAGED or result.theta is None
                or result.object_pose is None):
            attempts.append(attempt_of(required, result, None))
            if lower is None or result.interrupted:
                break  # no primitive cage even at the problem's own clearance
            upper = required
        else:
            with report.step(f"checking the mesh at solve {solve}"):
                cert = certify_composite(problem, result.theta,
                                         mesh_pose(result.object_pose, fitted, orientation),
                                         fitted)
            attempts.append(attempt_of(required, result, cert))
            warm = (result.theta, result.object_pose)
            if cert.caged:
                if best is None or cert.margin > best[0].margin:
                    best = (cert, result)
                if lower is None:
                    break  # mesh-free at the problem's own clearance: nothing to refine
                upper = required
            else:
                touching = (cert, result)
                lower = required
                step = max(step, penetration(problem, cert) + GROW_MARGIN)
            if result.interrupted:
                break
        assert lower is not None
        if upper is not None and upper - lower <= REFINE_TOL:
            break
        required = lower + step if upper is None else 0.5 * (lower + upper)
    found = best if best is not None else touching
    assert result is not None
    final = None if found is None else found[0]
    if final is not None and final.caged:
        status = Status.CAGED
    elif final is not None:
        status = Status.NOT_CERTIFIED  # primitive cages found, the mesh always touched
    else:
        status = result.status
    return CompositeResult(
        status=status, theta=None if final is None else final.theta,
        object_pose=None if final is None else final.object_pose,
        margin=math.nan if final is None else final.margin,
        clearance=math.nan if final is None else final.mesh_clearance,
        certificate=final, fitted=fitted, synthesis=result if found is None else found[1],
        attempts=tuple(attempts), time_s=time.perf_counter() - started,
        interrupted=result.interrupted,
        hints=() if status is Status.CAGED else unit_hints(problem, pose=_fixed(problem, fitted)))


def _fixed(problem: Problem, fitted: FittedPrimitive) -> Pose | None:
    """The primitive's pose in the palm frame when the problem fixes the mesh's
    position (None when the optimiser places it)."""
    if problem.position is None:
        return None
    return primitive_pose_of(Pose(problem.position, object_orientation(problem, fitted)), fitted)
