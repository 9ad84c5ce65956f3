"""The shake test: an independent physics-engine check of a cage (MuJoCo).

From the cage pose, with no gravity and the fingers welded at θ̄, the object
is pushed by a constant acceleration of ``acceleration`` (10 m/s²) along each
of the 26 directions of a cube's faces, edges and corners (and seeded random
ones beyond 26 tests); disks and rings also get a torque about a seeded body
axis that flips sign every ``torque_half_period``; every test gets
``kicks`` random velocity kicks (one-step impulses, seeded). Each test starts
at the cage. All tests run in parallel in C (``mujoco.rollout``).

**Escape**: the object's origin leaves the ball about the palm centre of
radius reach + ρ (:func:`cageopt.sim.scene.escape_radius`), beyond which it
cannot touch the hand. An escape is then re-checked with our own exact
geometry along its recorded trajectory (:func:`cageopt.proofs.recheck_poses`:
consecutive poses whose clearances add up to more than the motion between
them, bisected where they do not): ``escape_proven`` only when the clearance
stays positive all the way out (a mesh object: against the exact mesh,
:func:`exact_clearance`; the engine collides its convex pieces, which cover
it). Only escapes during which MuJoCo saw no contact are re-checked; one that
slid along a finger (clearance 0 at the contact) is reported, but not as proven.

Staying in every test is evidence, not a proof: the engine, its soft
contacts and the finite set of pushes are not an argument over every motion.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import mujoco
import mujoco.rollout
import numpy as np

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError
from cageopt.exit_codes import ExitCode
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.geometry.hand_shape import HandShape
from cageopt.objects import CageObject, Pose, Sphere
from cageopt.problem import Problem
from cageopt.proofs import ClearanceBound, clearance_bound, recheck_poses
from cageopt.sim.scene import ContactModel, escape_radius, scene_xml

#: At most this many escaped tests are re-checked for a proof (earliest first,
#: among those that never touched the hand in the engine).
MAX_RECHECKS = 4
#: Every ``RECHECK_STRIDE``-th recorded pose goes to the re-check (it bisects
#: wherever consecutive poses are not far enough from the hand).
RECHECK_STRIDE = 4
#: Fewest shake tests: the 26 directions of a cube's faces, edges and corners.
MIN_TESTS = 26


class ShakeVerdict(StrEnum):
    """What the shake test saw (``escaped`` with ``escape_proven`` is a proof)."""

    STAYED = "stayed"
    ESCAPED = "escaped"

    @property
    def exit_code(self) -> ExitCode:
        """``cageopt simulate``'s exit code: 0 stayed, 1 escaped."""
        return ExitCode.answer(self is ShakeVerdict.STAYED)


@dataclass(frozen=True)
class ShakeSettings:
    """How hard and how long to shake.

    Attributes:
        acceleration: of the constant push [m/s²].
        tests: number of tests (>= 26; the first 26 along the cube directions).
        kicks: random velocity kicks per test.
        kick_speed: speed each kick adds [m/s] (angular: kick_speed / ρ [rad/s]).
        torque_half_period: the torque (disk, ring) flips sign this often [s];
            its size gives an angular acceleration of acceleration / ρ [rad/s²].
        seed: of the kicks, torque axes and extra directions.
        threads: MuJoCo rollout threads (None: one per core).
    """

    acceleration: float = 10.0
    tests: int = MIN_TESTS
    kicks: int = 3
    kick_speed: float = 0.3
    torque_half_period: float = 0.2
    seed: int = 0
    threads: int | None = None

    def __post_init__(self) -> None:
        for name in ("acceleration", "kick_speed", "torque_half_period"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not (
                    math.isfinite(value) and value > 0.0):
                raise ProblemError(name, f"must be a positive number, got {value!r}")
        for name, low in (("tests", MIN_TESTS), ("kicks", 0), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ProblemError(name, f"must be an integer >= {low}, got {value!r}")
        if self.threads is not None and (isinstance(self.threads, bool)
                                         or not isinstance(self.threads, int)
                                         or self.threads < 1):
            raise ProblemError("threads", f"must be a positive integer, got {self.threads!r}")


@dataclass(frozen=True)
class ShakeReport:
    """The outcome of :func:`shake`.

    Attributes:
        verdict: stayed or escaped.
        tests: number of tests run.
        escaped_tests: indices of the tests in which the object escaped.
        escape_proven: an escape's trajectory was re-checked collision-free.
        contact_free_escapes: escaped tests in which MuJoCo saw no contact (the
            ones re-checked, at most MAX_RECHECKS of them).
        escape_directions: (E, 3) push directions of the escaped tests.
        max_penetration: deepest object–hand penetration MuJoCo reported [m]
            (before the object left the ball).
        start_clearance: our clearance bound at the cage pose [m].
        proof_clearance: smallest clearance along the proven escape [m] (None
            without one); proof_test: its test index.
        contact: timestep and solref used.
        duration: simulated time per test [s]; steps: steps per test.
        escape_radius: radius of the escape ball [m].
        time_s: wall time [s] (simulation and re-checks).
        sim_time_s: simulated seconds, all tests together [s].
        worst_test: the earliest escape, else the test that moved the object farthest.
        worst_path: (K, 7) its recorded poses (position [m], quaternion [w, x, y, z]).
        settings: what was asked.
    """

    verdict: ShakeVerdict
    tests: int
    escaped_tests: tuple[int, ...]
    escape_proven: bool
    contact_free_escapes: int
    escape_directions: FloatArray
    max_penetration: float
    start_clearance: float
    proof_clearance: float | None
    proof_test: int | None
    contact: ContactModel
    duration: float
    steps: int
    escape_radius: float
    time_s: float
    sim_time_s: float
    worst_test: int
    worst_path: FloatArray = field(repr=False)
    settings: ShakeSettings = field(default_factory=ShakeSettings)

    def __post_init__(self) -> None:
        object.__setattr__(self, "escape_directions",
                           frozen_array("escape_directions", self.escape_directions, (None, 3)))
        object.__setattr__(self, "worst_path",
                           frozen_array("worst_path", self.worst_path, (None, 7)))
        if self.verdict is ShakeVerdict.STAYED and (self.escaped_tests or self.escape_proven):
            raise ProblemError("verdict", "stayed, yet escapes are listed")

    @property
    def sim_seconds_per_wall_second(self) -> float:
        return self.sim_time_s / self.time_s if self.time_s > 0 else math.inf

    def to_json(self) -> dict[str, Any]:
        s = self.settings
        return {
            "verdict": self.verdict.value,
            "tests": self.tests,
            "escaped_tests": len(self.escaped_tests),
            "escaped_test_indices": list(self.escaped_tests),
            "escape_proven": self.escape_proven,
            "contact_free_escapes": self.contact_free_escapes,
            "escape_directions": self.escape_directions.tolist(),
            "max_penetration": self.max_penetration,
            "time_s": self.time_s,
            "sim_time_s": self.sim_time_s,
            "sim_seconds_per_wall_second": self.sim_seconds_per_wall_second,
            "start_clearance": self.start_clearance,
            "proof": (None if self.proof_test is None else
                      {"test": self.proof_test, "clearance": self.proof_clearance}),
            "timestep": self.contact.timestep,
            "solref": [self.contact.timeconst, self.contact.dampratio],
            "duration_s": self.duration,
            "steps": self.steps,
            "escape_radius": self.escape_radius,
            "worst_test": self.worst_test,
            "settings": {"acceleration": s.acceleration, "kicks": s.kicks,
                         "kick_speed": s.kick_speed,
                         "torque_half_period": s.torque_half_period, "seed": s.seed},
        }


def directions(count: int, rng: np.random.Generator) -> FloatArray:
    """(count, 3) unit push directions: the 26 of a cube, then random ones."""
    cube = NEIGHBOURS / np.linalg.norm(NEIGHBOURS, axis=1, keepdims=True)
    extra = rng.normal(size=(max(count - len(cube), 0), 3))
    extra /= np.linalg.norm(extra, axis=1, keepdims=True)
    return np.concatenate([cube, extra])[:count]


def speed_bound(obj: CageObject, radius: float, settings: ShakeSettings) -> float:
    """A bound [m/s] on any object point's speed while its origin is inside the
    escape ball of ``radius`` [m]: the push does at most a · 2·radius of work
    per unit mass, the kicks add their speeds, and (disk, ring) the torque
    turns the rim at most a · half-period fast before it flips. Contacts
    dissipate energy but can trade spin for speed, which a sum of the two
    parts does not bound exactly; the timestep's margin (a quarter of a finger
    diameter per step, where half would still be caught) covers that."""
    a = settings.acceleration
    kicks = settings.kicks * settings.kick_speed
    speed = kicks + math.sqrt(2.0 * a * 2.0 * radius)
    if not isinstance(obj, Sphere):  # a frictionless sphere's spin moves no surface
        speed += a * settings.torque_half_period + kicks
    return speed


def contact_model(problem: Problem, settings: ShakeSettings) -> ContactModel:
    """The timestep and solref of a shake of ``problem`` with ``settings``: no
    finger is tunnelled through at :func:`speed_bound`'s speed."""
    hand, obj = problem.hand, problem.object
    return ContactModel.for_speed(hand, speed_bound(obj, escape_radius(hand, obj), settings))


def duration_of(radius: float, settings: ShakeSettings) -> float:
    """Simulated time per test [s]: twice the time the push needs to carry the
    object across the escape ball from rest (sliding along a slanted finger is slower)."""
    return 2.0 * math.sqrt(2.0 * 2.0 * radius / settings.acceleration)


def _body_inertia(model: mujoco.MjModel, body: int) -> FloatArray:
    """(3, 3) inertia of ``body`` about its centre of mass, in the body frame [kg·m²]."""
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.body_iquat[body])
    r = rotation.reshape(3, 3)
    return np.asarray(r @ np.diag(model.body_inertia[body]) @ r.T)


def _controls(model: mujoco.MjModel, obj: CageObject, pushes: FloatArray, steps: int,
              settings: ShakeSettings, rng: np.random.Generator) -> FloatArray:
    """(tests, steps, 6) generalised forces on the object's free joint: world-frame
    force, body-frame torque (MuJoCo's free-joint convention)."""
    body = model.body("object").id
    mass = float(model.body_mass[body])
    dt = float(model.opt.timestep)
    tests = len(pushes)
    control = np.zeros((tests, steps, 6))
    control[:, :, :3] = (mass * settings.acceleration * pushes)[:, None, :]
    rho = obj.reach
    spinning = not isinstance(obj, Sphere)
    if spinning:
        inertia = _body_inertia(model, body)
        axes = rng.normal(size=(tests, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        alpha = settings.acceleration / rho
        # τ = α · I n (the angular acceleration about n is about α when at rest).
        torques = alpha * axes @ inertia
        t = dt * np.arange(steps)
        sign = np.where(np.floor(t / settings.torque_half_period) % 2 == 0, 1.0, -1.0)
        control[:, :, 3:] = sign[None, :, None] * torques[:, None, :]
    for _ in range(settings.kicks):
        at = rng.integers(0, max(int(0.6 * steps), 1), size=tests)
        kick = rng.normal(size=(tests, 3))
        kick /= np.linalg.norm(kick, axis=1, keepdims=True)
        control[np.arange(tests), at, :3] += mass * settings.kick_speed / dt * kick
        if spinning:
            spin = rng.normal(size=(tests, 3))
            spin /= np.linalg.norm(spin, axis=1, keepdims=True)
            impulse = (settings.kick_speed / rho / dt) * spin @ inertia
            control[np.arange(tests), at, 3:] += impulse
    return control


def exact_clearance(problem: Problem, theta: FloatArray) -> ClearanceBound | None:
    """For a mesh object: a lower bound [m] on the distance between the hand at
    θ̄ and the exact mesh surface at a pose (python-fcl, accurate to about
    1e-6 m, less :data:`cageopt.mesh.composite.MESH_TOL`); None for the other
    shapes (:func:`cageopt.proofs.clearance_bound` knows them).

    A surface distance says nothing of a hand body *inside* the solid, but an
    escape's re-check needs no inside test: along a motion whose surface
    clearance stays positive no body crosses the surface, and at its end the
    object is out of the hand's reach, so no body was ever inside.
    """
    if problem.object.shape != "mesh":
        return None
    from cageopt.collision import MeshSurface
    from cageopt.mesh.composite import MESH_TOL

    mesh = problem.object.mesh  # type: ignore[attr-defined]
    surface = MeshSurface(np.asarray(mesh.vertices), np.asarray(mesh.faces))
    hand = problem.paper_hand("simulating a mesh")
    joints = hand.joint_positions(theta)

    def bound(pose: Pose, tolerance: float) -> float:
        return surface.hand_clearance(hand, joints, pose)[0] - MESH_TOL

    return bound


def build_model(problem: Problem, theta: FloatArray, pose: Pose, contact: ContactModel,
                joints: bool = False) -> mujoco.MjModel:
    """The compiled MuJoCo model of :func:`cageopt.sim.scene.scene_xml`."""
    xml = scene_xml(problem.hand, problem.object, theta, pose, contact, joints=joints,
                    name=problem.name)
    return mujoco.MjModel.from_xml_string(xml)


def shake(problem: Problem, theta: FloatArray, pose: Pose,
          settings: ShakeSettings | None = None,
          progress: Callable[[int, int], None] | None = None) -> ShakeReport:
    """Shake the object of ``problem`` out of the hand at θ̄ (L,) [rad], from ``pose``.

    ``progress(done, total)`` is called after each batch of tests. Raises
    ProblemError when the object already collides with the hand at ``pose``.
    """
    began = time.perf_counter()
    settings = settings or ShakeSettings()
    hand, obj = problem.hand, problem.object
    theta = hand.check_theta(theta)
    shape = HandShape.of(hand, theta)
    tolerance = hand.finger_radius / 16.0
    exact = exact_clearance(problem, theta)
    start_clearance = (clearance_bound(shape, obj, pose, tolerance) if exact is None
                       else exact(pose, tolerance))
    if start_clearance <= 0.0:
        raise ProblemError("object_pose", f"the object collides with the hand at the start "
                           f"(clearance {start_clearance:.3g} m): nothing to shake")
    radius = escape_radius(hand, obj)
    contact = contact_model(problem, settings)
    model = build_model(problem, theta, pose, contact)
    duration = duration_of(radius, settings)
    steps = math.ceil(duration / contact.timestep)
    rng = np.random.default_rng(settings.seed)
    pushes = directions(settings.tests, rng)
    control = _controls(model, obj, pushes, steps, settings, rng)

    data = mujoco.MjData(model)
    data.qpos[:3], data.qpos[3:7] = pose.position, pose.quaternion
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    threads = settings.threads or os.cpu_count() or 1
    states = np.zeros((settings.tests, steps, len(initial)))
    sensors = np.zeros((settings.tests, steps, model.nsensordata))
    batch = max(threads, math.ceil(settings.tests / 8))
    datas = [mujoco.MjData(model) for _ in range(threads)]
    with mujoco.rollout.Rollout(nthread=threads) as runner:
        for first in range(0, settings.tests, batch):
            last = min(first + batch, settings.tests)
            runner.rollout(model, datas, np.tile(initial, (last - first, 1)),
                           control[first:last],
                           control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED.value,
                           state=states[first:last], sensordata=sensors[first:last])
            if progress is not None:
                progress(last, settings.tests)

    # Full-physics state: [time, qpos (7), qvel (6), ...]; prepend the start.
    poses = np.concatenate([np.tile(initial[1:8], (settings.tests, 1, 1)), states[:, :, 1:8]],
                           axis=1)
    outside = np.linalg.norm(poses[:, :, :3], axis=2) > radius
    escaped = np.flatnonzero(outside.any(axis=1))
    exit_step = np.where(outside.any(axis=1), outside.argmax(axis=1), poses.shape[1])
    # Contacts and penetration while inside the ball (sensor k belongs to pose k + 1).
    inside = np.arange(steps)[None, :] < exit_step[:, None]
    touched = np.any(inside & (sensors[:, :, 0] > 0), axis=1)
    deepest = float(np.min(np.where(inside, sensors[:, :, 1], 0.0), initial=0.0))
    # Only an escape that never touched the hand in the engine can have a positive
    # clearance all the way out (touching ones slid along a finger or the palm).
    free = [int(k) for k in sorted(escaped, key=lambda k: exit_step[k]) if not touched[k]]
    proof_test, proof_clearance = None, None
    for test in free[:MAX_RECHECKS]:
        path = poses[test, :exit_step[test] + 1]
        kept = np.unique(np.append(np.arange(0, len(path), RECHECK_STRIDE), len(path) - 1))
        value, _ = recheck_poses(shape, obj, path[kept, :3], path[kept, 3:], tolerance,
                                 exact, obj.reach)
        if value > 0.0:
            proof_test, proof_clearance = test, float(value)
            break
    if len(escaped):
        worst = int(min(escaped, key=lambda k: exit_step[k]))
        worst_path = poses[worst, :exit_step[worst] + 1]
    else:
        moved = np.linalg.norm(poses[:, :, :3] - pose.position, axis=2).max(axis=1)
        worst = int(np.argmax(moved))
        worst_path = poses[worst]
    return ShakeReport(
        verdict=ShakeVerdict.ESCAPED if len(escaped) else ShakeVerdict.STAYED,
        tests=settings.tests, escaped_tests=tuple(int(k) for k in escaped),
        escape_proven=proof_test is not None, contact_free_escapes=len(free),
        escape_directions=pushes[escaped],
        max_penetration=max(0.0, -deepest), start_clearance=float(start_clearance),
        proof_clearance=proof_clearance, proof_test=proof_test, contact=contact,
        duration=steps * contact.timestep, steps=steps, escape_radius=radius,
        time_s=time.perf_counter() - began, sim_time_s=settings.tests * steps * contact.timestep,
        worst_test=worst, worst_path=worst_path, settings=settings)
