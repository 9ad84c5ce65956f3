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
from scipy.spatial.transform import Rotation

from cageopt._validate import FloatArray
from cageopt.certificate import Certificate, certify
from cageopt.collision import MeshSurface
from cageopt.enclosure import winding_numbers
from cageopt.errors import ProblemError
from cageopt.hand import Hand
from cageopt.mesh.primitives import (
    FittedPrimitive,
    containment_slack,
    handle_ring,
    inscribed_disk,
    inscribed_sphere,
    signed_distance,
)
from cageopt.mesh_objects.load import MeshObject
from cageopt.objects import Disk, Pose, Sphere, Torus
from cageopt.problem import Problem
from cageopt.synthesis import Status, SynthesisResult, synthesize

#: Smallest mesh–hand distance accepted as collision-free [m] (fcl's GJK works to ~1e-6 m).
MESH_TOL = 1e-5
#: Added to the estimated penetration when the required clearance grows [m].
GROW_MARGIN = 2e-3
#: The clearance search stops when a mesh-free and a touching clearance are
#: this close [m] (about as much margin as could still be gained).
REFINE_TOL = 1e-3
#: An object is "flat" (auto primitive: disk) when its thinnest extent is below
#: this fraction of the middle one.
FLAT_RATIO = 0.4


# --- The primitive and the poses --------------------------------------------------------------


def choose_primitive(obj: MeshObject, hand: Hand) -> str:
    """The primitive to cage ``obj`` through: its own choice, or for "auto"
    a ring with two fingers, a disk for a flat object, else a sphere."""
    if obj.primitive != "auto":
        kind = obj.primitive
        if kind == "ring" and hand.fingers != 2:
            raise ProblemError("object.primitive", "a ring primitive needs N = 2 fingers")
        if kind in ("sphere", "disk") and hand.fingers < 3:
            raise ProblemError("object.primitive", f"a {kind} primitive needs N >= 3 fingers")
        return kind
    if hand.fingers == 2:
        return "ring"
    extents = np.sort(obj.mesh.bounding_box_oriented.primitive.extents)
    return "disk" if extents[0] < FLAT_RATIO * extents[1] else "sphere"


def fit_primitive(problem: Problem) -> FittedPrimitive:
    """Fit the problem's primitive to its mesh (object frame). A disk is fitted
    parallel to the palm when the problem fixes the orientation, else in the
    object's flat plane (and the object is then turned to lie flat)."""
    obj = _mesh_object(problem)
    kind = choose_primitive(obj, problem.hand)
    if kind == "sphere":
        return inscribed_sphere(obj.mesh)
    if kind == "disk":
        normal = None
        if problem.quaternion is not None:
            normal = Pose(np.zeros(3), problem.quaternion).rotation.T @ np.array([0.0, 0.0, 1.0])
        return inscribed_disk(obj.mesh, normal)
    return handle_ring(obj.mesh)


def object_orientation(problem: Problem, fitted: FittedPrimitive) -> FloatArray:
    """(4,) the mesh's orientation [w, x, y, z] in the palm frame: the
    problem's, or when it gives none, one that suits the optimiser — a disk
    parallel to the palm; a ring with its axis along x and its handle side
    towards the palm (as the paper's Figs. 13–14); identity for a sphere."""
    if problem.quaternion is not None:
        return np.asarray(problem.quaternion)
    prim = fitted.pose.rotation  # object ← primitive
    if isinstance(fitted.primitive, Disk):
        matrix = prim.T
    elif isinstance(fitted.primitive, Torus):
        obj = _mesh_object(problem)
        n = prim[:, 2]
        away = fitted.pose.position - np.asarray(obj.mesh.center_mass)
        away -= (away @ n) * n
        h = away / np.linalg.norm(away) if np.linalg.norm(away) > 1e-9 else prim[:, 0]
        target = np.stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]], axis=1)
        matrix = target @ np.stack([n, h, np.cross(n, h)], axis=1).T
    else:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.asarray(Rotation.from_matrix(matrix).as_quat(scalar_first=True))


def primitive_problem(problem: Problem, fitted: FittedPrimitive, orientation: FloatArray,
                      clearance_min: float | None = None) -> Problem:
    """The problem of caging the primitive alone, with its orientation (and,
    when the mesh's position is fixed, its position) in the palm frame."""
    rotation = Pose(np.zeros(3), orientation).rotation
    quaternion = Rotation.from_matrix(rotation @ fitted.pose.rotation).as_quat(scalar_first=True)
    position = None
    if problem.position is not None:
        position = rotation @ fitted.pose.position + problem.position
    return Problem(hand=problem.hand, object=fitted.primitive, start_theta=problem.start_theta,
                   position=position, quaternion=quaternion,
                   clearance_min=problem.clearance_min if clearance_min is None else clearance_min,
                   name=f"{problem.name}:{fitted.primitive.shape}")


def mesh_pose(primitive_pose: Pose, fitted: FittedPrimitive, orientation: FloatArray) -> Pose:
    """The mesh's pose in the palm frame that puts the primitive at ``primitive_pose``."""
    rotation = Pose(np.zeros(3), orientation).rotation
    return Pose(primitive_pose.position - rotation @ fitted.pose.position, orientation)


def primitive_pose_of(object_pose: Pose, fitted: FittedPrimitive) -> Pose:
    """The primitive's pose in the palm frame when the mesh is at ``object_pose``."""
    rotation = object_pose.rotation @ fitted.pose.rotation
    return Pose(object_pose.apply(fitted.pose.position[None])[0],
                Rotation.from_matrix(rotation).as_quat(scalar_first=True))


def primitive_json(fitted: FittedPrimitive, pose: Pose) -> dict[str, Any]:
    """``primitive`` of the JSON output: shape, sizes, pose in the palm frame."""
    obj = fitted.primitive
    sizes: dict[str, float] = {}
    if isinstance(obj, Sphere | Disk):
        sizes["radius"] = obj.radius
    elif isinstance(obj, Torus):
        sizes = {"outer_diameter": obj.outer_diameter, "inner_diameter": obj.inner_diameter,
                 "core_radius": obj.core_radius, "tube_diameter": obj.tube_diameter}
    return {"shape": obj.shape, **sizes, "pose": pose.to_json(), "method": fitted.method,
            "containment_slack": fitted.slack}


# --- The certificate --------------------------------------------------------------------------


@dataclass(frozen=True)
class CompositeCertificate:
    """The verdict on a mesh problem at one configuration.

    Attributes:
        caged: all three steps of the argument hold (module docstring).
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
    """

    caged: bool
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
            f"3. object collision-free: "
            f"{'yes' if self.mesh_clearance > MESH_TOL and self.hand_outside else 'NO'} "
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
            "clearance": self.mesh_clearance,
            "clearance_body": self.mesh_clearance_body,
            "object_pose": self.object_pose.to_json(),
            "conditions": conditions,
            "failures": list(self.failures),
            "primitive": primitive_json(self.fitted, self.primitive_pose),
            "composite": {"argument": self.argument,
                          "primitive_caged": self.primitive_certificate.caged,
                          "primitive_clearance": self.primitive_certificate.clearance,
                          "containment": self.containment,
                          "mesh_clearance": self.mesh_clearance,
                          "hand_outside": self.hand_outside},
            "time_s": self.time_s,
        })
        return payload


def certify_composite(problem: Problem, theta: Any, object_pose: Pose | None = None,
                      fitted: FittedPrimitive | None = None) -> CompositeCertificate:
    """Check the three steps at θ̄ (L,) [rad] for the mesh at ``object_pose``
    (default: the problem's fixed pose, or the primitive placed on the palm
    axis by :func:`cageopt.certify`)."""
    started = time.perf_counter()
    obj = _mesh_object(problem)
    fitted = fitted or fit_primitive(problem)
    hand = problem.hand
    theta = hand.check_theta(theta)
    if object_pose is None and problem.position is not None:
        object_pose = Pose(problem.position, object_orientation(problem, fitted))
    orientation = (object_orientation(problem, fitted) if object_pose is None
                   else np.asarray(object_pose.quaternion))
    prim_problem = primitive_problem(problem, fitted, orientation)
    prim_pose = None if object_pose is None else primitive_pose_of(object_pose, fitted)
    prim_cert = certify(prim_problem, theta, prim_pose)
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
    return CompositeCertificate(
        caged=not failures, theta=theta, object_pose=pose, fitted=fitted,
        primitive_pose=prim_pose, primitive_certificate=prim_cert, containment=containment,
        mesh_clearance=gap, mesh_clearance_body=body, hand_outside=outside,
        failures=tuple(failures), time_s=time.perf_counter() - started)


def penetration(problem: Problem, cert: CompositeCertificate, samples: int = 24) -> float:
    """Estimated depth [m] by which the hand's links enter the mesh (sampled
    along every link axis: finger radius + signed distance of the axis point;
    an estimate for growing the clearance, not a bound)."""
    obj = _mesh_object(problem)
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
    """One solve of the primitive problem: the required clearance [m], the
    synthesis status, the mesh clearance [m] and the primitive's margin [m] at
    its answer (NaN without one), and whether the composite certificate holds."""

    clearance_min: float
    status: Status
    mesh_clearance: float
    caged: bool
    margin: float = math.nan

    def to_json(self) -> dict[str, Any]:
        return {"clearance_min": self.clearance_min, "status": self.status.value,
                "mesh_clearance": None if math.isnan(self.mesh_clearance)
                else self.mesh_clearance, "caged": self.caged,
                "margin": None if math.isnan(self.margin) else self.margin}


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

    @property
    def caged(self) -> bool:
        return self.status is Status.CAGED

    def to_json(self) -> dict[str, Any]:
        payload = self.synthesis.to_json()
        if self.certificate is not None:
            payload.update(self.certificate.to_json())
        else:
            payload["primitive"] = primitive_json(self.fitted, self.fitted.pose)
        payload.update({"caged": self.caged, "status": self.status.value,
                        "attempts": [a.to_json() for a in self.attempts],
                        "time_s": self.time_s, "interrupted": self.interrupted})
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
    for _ in range(max(solves, 1)):
        prim_problem = primitive_problem(problem, fitted, orientation, required)
        result = synthesize(prim_problem, starts=starts, seed=seed, polish=polish,
                            warm_start=warm, progress=progress, solver=solver)
        if (result.status is not Status.CAGED or result.theta is None
                or result.object_pose is None):
            attempts.append(Attempt(required, result.status, math.nan, False))
            if lower is None or result.interrupted:
                break  # no primitive cage even at the problem's own clearance
            upper = required
        else:
            cert = certify_composite(problem, result.theta,
                                     mesh_pose(result.object_pose, fitted, orientation), fitted)
            attempts.append(Attempt(required, result.status, cert.mesh_clearance, cert.caged,
                                    cert.margin))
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
        interrupted=result.interrupted)


def render_composite(problem: Problem, result: CompositeResult) -> str:
    """A readable report of a composite synthesis."""
    fitted = result.fitted
    lines = [f"{problem.name}: {result.status.value}  (mesh through its {fitted.primitive.shape}"
             f" primitive, {len(result.attempts)} solve(s), {result.time_s:.2f} s)",
             f"  primitive          {fitted.primitive.to_json()}  ({fitted.method})"]
    for attempt in result.attempts:
        lines.append(f"  clearance_min {attempt.clearance_min:.4f} m -> {attempt.status.value}, "
                     f"mesh clearance {attempt.mesh_clearance:.6f} m")
    if result.certificate is not None:
        lines += render_composite_certificate(result.certificate).splitlines()[1:]
    return "\n".join(lines)


def render_composite_certificate(cert: CompositeCertificate, name: str = "") -> str:
    """A readable report of a composite certificate (first line: the verdict)."""
    verdict = "CAGED" if cert.caged else "NOT CAGED (fails: " + ", ".join(cert.failures) + ")"
    position = ", ".join(f"{v:.4f}" for v in cert.object_pose.position)
    lines = [f"{name}: {verdict}" if name else verdict,
             f"  theta [rad]        {', '.join(f'{v:.4f}' for v in cert.theta)}",
             f"  object pose        ({position}), q = "
             f"{', '.join(f'{v:.4f}' for v in cert.object_pose.quaternion)}",
             *(f"  {step}" for step in cert.argument)]
    if cert.failures:
        lines.append(f"  fails: {', '.join(cert.failures)}")
    return "\n".join(lines)


def _mesh_object(problem: Problem) -> MeshObject:
    if not isinstance(problem.object, MeshObject):
        raise ProblemError("object.shape", "composite synthesis needs shape = \"mesh\"")
    return problem.object
