"""An MJCF scene of a hand at θ̄ and its object (MuJoCo's XML format).

Bodies follow docs/reference.md, with the thicknesses a physics engine needs:

* each link is a capsule of ``finger_radius`` around its segment (exact);
* the palm is a plate of the palm polygon, :func:`palm_thickness` thick, *below*
  z = 0 (the model's palm has none; its upper face is the model's palm), and
  for N = 2 a bar of that square cross-section under the palm segment;
* the object is one free body: a sphere (exact); a disk as a cylinder of
  :data:`DISK_THICKNESS` (the model's disk has none); a torus as a chain of
  capsules of the tube radius along chords of its core, as many as keep the
  chain within :data:`RING_TOLERANCE` of the true torus (:func:`ring_chords`:
  the chain lies inside the torus and its surface dips at most the chord's
  sagitta below the true one); a mesh as one ``mesh`` geom per convex piece
  (:mod:`cageopt.sim.pieces`: they cover the mesh and stick out of it by a few
  mm where a hull bridges a concave part), its mass and inertia the exact
  mesh's.

Finger joint j of finger i is a hinge about the half-plane's normal; the body
frames are written at θ̄ with ``ref = θ_j``, so qpos = θ̄ is the written
geometry, and the keyframe ``cage`` holds θ̄ and the object's pose. Position
actuators (:func:`actuator_gains`) hold the joints there (within about a
milliradian under the shake's push) for users who simulate the exported scene;
the shake test (:mod:`cageopt.sim.shake`) instead builds the hand without
joints (``joints=False``: every finger welded at θ̄, exactly the geometry we
certify).

Contacts are frictionless (``condim = 1``: caging is geometric, friction could
only hide an escape) and only between the object and the hand (no hand–hand
contacts). See :class:`ContactModel` for the timestep and ``solref``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError, UnsupportedProblemError
from cageopt.geometry.rotations import about, matrix_quaternion, multiply
from cageopt.hand import AnyHand, Hand
from cageopt.hand_model import Finger, HandModel
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.serial_hand import SerialHand

#: Thickness of the simulated disk [m] (the model's disk has zero thickness).
DISK_THICKNESS = 1e-3
#: Largest distance between the simulated ring's surface and the true torus [m].
RING_TOLERANCE = 1e-4
#: Longest timestep used even for slow objects [s].
MAX_TIMESTEP = 1e-3
#: A body point moves at most this fraction of the thinnest pair's combined
#: thickness (two finger radii) per step (see :class:`ContactModel`).
TUNNEL_FRACTION = 0.25
#: Contact softness: ``solref = (TIMECONST_STEPS · timestep, 1)`` (critically damped);
#: MuJoCo needs a time constant of at least two steps to stay stable.
TIMECONST_STEPS = 4
#: ``solimp`` of every contact: impedance 0.95 → 0.99 within 1 mm of penetration.
SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: The exported position actuators are stiff enough to hold θ̄ within this [rad]
#: against a steady push on the heaviest object that fits the object's ball
#: (:func:`actuator_gains`); impacts add to it (at most 1.3 mrad measured on the
#: paper's cages under a 10 m/s² push).
HOLD_TOLERANCE = 1e-4
#: Density of every simulated body [kg/m³] (water).
DENSITY = 1000.0

# Collision bits: hand geoms collide with the object only, never with each other.
_HAND_BITS = {"contype": "2", "conaffinity": "1"}
_OBJECT_BITS = {"contype": "1", "conaffinity": "2"}


def _geom(parent: ET.Element, bits: dict[str, str], **attributes: str) -> ET.Element:
    return ET.SubElement(parent, "geom", attrib={**attributes, **bits})


def palm_thickness(hand: AnyHand) -> float:
    """Thickness of the simulated palm plate (or bar for N = 2) [m]: two finger radii."""
    return 2.0 * hand.finger_radius


@dataclass(frozen=True)
class ContactModel:
    """Timestep and contact softness chosen so that no finger is tunnelled through.

    MuJoCo detects contacts at the end of each step only. If no body point
    moves more than ``TUNNEL_FRACTION · 2 r_f`` per step, a capsule of radius
    r_f is never more than a quarter of its diameter deep when first seen, so
    the contact normal still points back out of the side it came from: the
    object cannot pass through. Hence ``timestep = min(MAX_TIMESTEP,
    TUNNEL_FRACTION · 2 r_f / speed)``, ``speed`` a bound on any object point's
    speed [m/s] while it is near the hand; ``solref = (TIMECONST_STEPS ·
    timestep, 1)``.

    Attributes:
        timestep: [s].
        timeconst: contact time constant [s] (solref[0]).
        dampratio: solref[1] (1: critically damped).
    """

    timestep: float
    timeconst: float
    dampratio: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.timestep) and self.timestep > 0.0):
            raise ProblemError("timestep", f"must be a positive number, got {self.timestep!r}")
        if not self.timeconst >= 2.0 * self.timestep:
            raise ProblemError("timeconst", "must be at least two timesteps (MuJoCo's stability "
                               "limit)")

    @classmethod
    def for_speed(cls, hand: AnyHand, speed: float) -> ContactModel:
        """The contact model for object points moving at most ``speed`` [m/s]."""
        if not (math.isfinite(speed) and speed > 0.0):
            raise ProblemError("speed", f"must be a positive number, got {speed!r}")
        step = min(MAX_TIMESTEP, TUNNEL_FRACTION * 2.0 * hand.finger_radius / speed)
        return cls(step, TIMECONST_STEPS * step)


@dataclass(frozen=True)
class ActuatorGains:
    """Gains of the exported position actuators (one per finger joint).

    Attributes:
        kp: stiffness [N·m/rad]; kv: damping [N·m·s/rad];
        armature: added joint inertia [kg·m²].
    """

    kp: float
    kv: float
    armature: float


def actuator_gains(hand: AnyHand, obj: CageObject, contact: ContactModel,
                   acceleration: float = 10.0) -> ActuatorGains:
    """Gains that hold every joint within :data:`HOLD_TOLERANCE` of θ̄ while the
    object is pushed at ``acceleration`` [m/s²].

    The torque on a joint is at most the push on the heaviest object that fits
    its ball (``DENSITY · 4/3 π ρ³``) times the reach (R_p + Σ l + r_f):
    ``kp = torque / HOLD_TOLERANCE``. The armature keeps the stiff joint stable
    with the explicit spring (ω · timestep ≤ 1/4, ω² = kp / armature), and
    ``kv = 2 √(kp · armature)`` damps it critically.
    """
    mass = DENSITY * 4.0 / 3.0 * math.pi * obj.reach ** 3
    kp = mass * acceleration * reach_radius(hand) / HOLD_TOLERANCE
    armature = kp * (4.0 * contact.timestep) ** 2
    return ActuatorGains(kp, 2.0 * math.sqrt(kp * armature), armature)


def ring_chords(core_radius: float, tolerance: float = RING_TOLERANCE) -> int:
    """How many equal chords of a circle of ``core_radius`` [m] keep the chain of
    capsules along them within ``tolerance`` [m] of the torus: a chord's
    sagitta ``R (1 − cos(π / K))`` is the most the chain dips inside."""
    if tolerance >= core_radius:
        return 8
    return max(8, math.ceil(math.pi / math.acos(1.0 - tolerance / core_radius)))


def reach_radius(hand: AnyHand) -> float:
    """Radius [m] of a ball about the palm centre containing the hand at every θ̄:
    ``R_p + Σ l_j + r_f`` (every joint is within R_p + Σ l of the centre)."""
    return hand.reach + hand.finger_radius


def escape_radius(hand: AnyHand, obj: CageObject) -> float:
    """An object whose origin is farther than this from the palm centre cannot
    touch the hand [m]: the hand's reach plus the object's radius ρ."""
    return reach_radius(hand) + obj.reach


def _text(values: FloatArray | list[float] | tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


#: Hinge axis in a link's frame (link along local x, the finger's half-plane the
#: local x–z plane): rotating about −y turns x towards z, i.e. increases ψ (eq. 9).
HINGE_AXIS = (0.0, -1.0, 0.0)


def _finger(parent: ET.Element, hand: Hand, theta: FloatArray, finger: int,
            gains: ActuatorGains | None) -> None:
    """The chain of link bodies of finger ``finger`` (0-based) at θ̄."""
    phi = float(hand.base_angles[finger])
    position = hand.palm_vertices[finger]
    # Link 1's frame: x along u_i, z along e_z, then turned by θ_1 about −y.
    quat = multiply(about([0.0, 0.0, 1.0], phi), about(HINGE_AXIS, float(theta[0])))
    body = parent
    for j, length in enumerate(hand.link_lengths):
        if j > 0:
            quat = about(HINGE_AXIS, float(theta[j]))
            position = np.array([hand.link_lengths[j - 1], 0.0, 0.0])
        name = f"finger{finger + 1}_link{j + 1}"
        body = ET.SubElement(body, "body", name=name, pos=_text(position), quat=_text(quat))
        if gains is not None:
            lo, hi = hand.joint_limits[j]
            ET.SubElement(body, "joint", name=hand.model.joint_names[finger * hand.links + j],
                          type="hinge",
                          axis=_text(HINGE_AXIS), ref=repr(float(theta[j])),
                          range=_text([lo, hi]), limited="true",
                          armature=repr(gains.armature))
        _geom(body, name=name, type="capsule",
                      fromto=_text([0.0, 0.0, 0.0, float(length), 0.0, 0.0]),
                      size=repr(float(hand.finger_radius)), rgba="0.55 0.62 0.72 1",
                      bits=_HAND_BITS)


def _model_finger(parent: ET.Element, finger: Finger, q: FloatArray, index: int,
                  names: tuple[str, ...], gains: ActuatorGains | None) -> None:
    """The chain of link bodies of a finger written finger by finger, at its joint
    angles ``q`` (J,) [rad]: link 1's frame x along the direction, z along the
    normal (then turned by the abduction about z, and by θ_1 about −y)."""
    frame = np.column_stack([finger.direction, finger.lateral, finger.normal])
    quat, position = matrix_quaternion(frame), finger.base
    body, prefix = parent, f"finger{index + 1}"
    if finger.abduction:
        body = ET.SubElement(body, "body", name=f"{prefix}_base", pos=_text(position),
                             quat=_text(multiply(quat, about([0.0, 0.0, 1.0], float(q[0])))))
        _joint(body, names[0], (0.0, 0.0, 1.0), float(q[0]), finger.limits[0], gains)
        _geom(body, name=f"{prefix}_base", type="sphere", size=repr(finger.radius),
              rgba="0.55 0.62 0.72 1", bits=_HAND_BITS)  # a moving body needs a mass
        quat, position = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(3)
    flexion = q[1:] if finger.abduction else q
    for j, length in enumerate(finger.link_lengths):
        if j > 0:
            quat, position = np.array([1.0, 0.0, 0.0, 0.0]), np.array(
                [finger.link_lengths[j - 1], 0.0, 0.0])
        quat = multiply(quat, about(HINGE_AXIS, float(flexion[j])))
        name = f"{prefix}_link{j + 1}"
        body = ET.SubElement(body, "body", name=name, pos=_text(position), quat=_text(quat))
        k = j + int(finger.abduction)
        _joint(body, names[k], HINGE_AXIS, float(flexion[j]), finger.limits[k], gains)
        _geom(body, name=name, type="capsule",
              fromto=_text([0.0, 0.0, 0.0, float(length), 0.0, 0.0]),
              size=repr(float(finger.radius)), rgba="0.55 0.62 0.72 1", bits=_HAND_BITS)


def _joint(body: ET.Element, name: str, axis: tuple[float, ...], angle: float,
           limits: FloatArray, gains: ActuatorGains | None) -> None:
    if gains is not None:
        ET.SubElement(body, "joint", name=name, type="hinge", axis=_text(axis),
                      ref=repr(angle), range=_text(limits), limited="true",
                      armature=repr(gains.armature))


def _palm(asset: ET.Element, parent: ET.Element, hand: AnyHand) -> None:
    thick = palm_thickness(hand)
    colour = "0.33 0.36 0.42 1"
    if isinstance(hand, HandModel) and len(hand.palm) == 2:
        a, b = hand.palm - [0.0, 0.0, 0.5 * thick]
        _geom(parent, name="palm", type="capsule", fromto=_text([*a, *b]),
              size=repr(0.5 * thick), rgba=colour, bits=_HAND_BITS)
        return
    if isinstance(hand, Hand) and hand.fingers == 2:
        _geom(parent, name="palm", type="box",
                      pos=_text([0.0, 0.0, -0.5 * thick]),
                      size=_text([hand.palm_radius, 0.5 * thick, 0.5 * thick]), rgba=colour,
                      bits=_HAND_BITS)
        return
    top = hand.palm_vertices
    vertices = np.concatenate([top, top - [0.0, 0.0, thick]])
    ET.SubElement(asset, "mesh", name="palm", vertex=_text(vertices.ravel()))
    _geom(parent, name="palm", type="mesh", mesh="palm", rgba=colour, bits=_HAND_BITS)


def object_geoms(parent: ET.Element, obj: CageObject, asset: ET.Element | None = None) -> int:
    """Add the object's geoms to its body; returns how many (capsules for a ring,
    convex pieces for a mesh, whose ``<mesh>`` assets go into ``asset``)."""
    colour = "0.93 0.58 0.20 1"
    if obj.shape == "mesh":
        if asset is None:
            raise ProblemError("object.shape", "a mesh object needs the scene's <asset>")
        return _mesh_geoms(parent, asset, obj, colour)
    if isinstance(obj, Sphere):
        _geom(parent, name="object", type="sphere", size=repr(obj.radius),
                      rgba=colour, bits=_OBJECT_BITS)
        return 1
    if isinstance(obj, Disk):
        _geom(parent, name="object", type="cylinder",
                      size=_text([obj.radius, 0.5 * DISK_THICKNESS]), rgba=colour,
                      bits=_OBJECT_BITS)
        return 1
    if isinstance(obj, SweptCircleRing):
        core = _ring_core(obj)
        tube = 0.5 * obj.tube_diameter
        for k, (a, b) in enumerate(zip(core, np.roll(core, -1, axis=0), strict=True)):
            _geom(parent, name=f"object_{k}", type="capsule",
                          fromto=_text(np.concatenate([a, b])), size=repr(tube), rgba=colour,
                          bits=_OBJECT_BITS)
        return len(core)
    raise ProblemError("object.shape", f"no MuJoCo body for a {obj.shape!r} object")


def _mesh_geoms(parent: ET.Element, asset: ET.Element, obj: Any, colour: str) -> int:
    """One ``mesh`` geom per convex piece (:func:`cageopt.sim.pieces.convex_pieces`),
    and the body's inertia from the exact mesh at :data:`DENSITY` (MuJoCo's own
    would count the pieces' overlaps twice)."""
    from cageopt.sim.pieces import convex_pieces

    pieces = convex_pieces(obj.mesh)
    mesh = obj.mesh
    inertia = DENSITY * np.asarray(mesh.moment_inertia)  # about the centre of mass [kg·m²]
    ET.SubElement(parent, "inertial", pos=_text(mesh.center_mass),
                  mass=repr(DENSITY * float(mesh.volume)),
                  fullinertia=_text([inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                     inertia[0, 1], inertia[0, 2], inertia[1, 2]]))
    for k, piece in enumerate(pieces):
        ET.SubElement(asset, "mesh", name=f"object_{k}", vertex=_text(piece.vertices.ravel()),
                      face=" ".join(str(int(i)) for i in piece.faces.ravel()))
        _geom(parent, name=f"object_{k}", type="mesh", mesh=f"object_{k}", rgba=colour,
              bits=_OBJECT_BITS)
    return len(pieces)


def _ring_core(obj: SweptCircleRing) -> FloatArray:
    """(K, 3) vertices of the core polyline in the object frame [m], within
    :data:`RING_TOLERANCE` of the core (:func:`ring_chords` for a torus)."""
    if isinstance(obj, Torus):
        return obj.core_polyline(ring_chords(obj.core_radius))[0]
    segments = 16
    while True:
        core, deviation = obj.core_polyline(segments)
        if deviation <= RING_TOLERANCE or segments >= 1 << 14:
            return core
        segments *= 2


def scene_xml(hand: AnyHand, obj: CageObject, theta: FloatArray, pose: Pose,
              contact: ContactModel, *, joints: bool = True, name: str = "cage") -> str:
    """The MJCF text of the hand at θ̄ (L,) [rad] and the object at ``pose``.

    Args:
        hand, obj: the problem's hand and object (a mesh object as its convex
            pieces, :mod:`cageopt.sim.pieces`).
        theta: (L,) joint angles [rad].
        pose: the object's pose in the palm frame.
        contact: timestep and contact softness.
        joints: hinge joints with position actuators and the keyframe ``cage``
            (export); False welds every finger at θ̄ (the shake test).
        name: the model's name.
    """
    theta = hand.check_theta(theta)
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=repr(contact.timestep), gravity="0 0 0",
                  integrator="implicitfast")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", condim="1", solref=_text([contact.timeconst,
                                                             contact.dampratio]),
                  solimp=_text(SOLIMP), density=repr(DENSITY))
    asset = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", name="top", pos="0 0 1.5", dir="0 0 -1", directional="true")
    palm = ET.SubElement(world, "body", name="palm")
    if isinstance(hand, SerialHand):  # its own file's geoms, posed and baked
        if joints:
            raise UnsupportedProblemError("hand: a hand read from an MJCF file is exported "
                                          "as its own file; the shake scene bakes it")
        from cageopt.sim.mjcf_hand import add_serial_hand

        add_serial_hand(palm, hand, theta, _text, _HAND_BITS)
    else:
        _palm(asset, palm, hand)
    gains = actuator_gains(hand, obj, contact) if joints else None
    if isinstance(hand, HandModel):
        first = 0
        for index, (digit, q) in enumerate(zip(hand.digits, hand.joint_angles(theta),
                                               strict=True)):
            _model_finger(palm, digit, q, index,
                          hand.joint_names[first:first + digit.joints], gains)
            first += digit.joints
    elif isinstance(hand, Hand):
        for index in range(hand.fingers):
            _finger(palm, hand, theta, index, gains)
    body = ET.SubElement(world, "body", name="object", pos=_text(pose.position),
                         quat=_text(pose.quaternion))
    ET.SubElement(body, "freejoint", name="object")
    object_geoms(body, obj, asset)
    if not len(asset):
        root.remove(asset)
    if gains is not None:
        actuators = ET.SubElement(root, "actuator")
        model = hand.model if isinstance(hand, Hand) else hand
        limits = np.concatenate([f.limits for f in model.digits])
        for joint, (lo, hi) in zip(model.joint_names, limits, strict=True):
            ET.SubElement(actuators, "position", name=joint, joint=joint, kp=repr(gains.kp),
                          kv=repr(gains.kv), ctrlrange=_text([lo, hi]))
        angles = np.concatenate(hand.model.joint_angles(theta) if isinstance(hand, Hand)
                                else hand.joint_angles(theta))
        qpos = np.concatenate([angles, pose.position, pose.quaternion])
        keyframe = ET.SubElement(root, "keyframe")
        ET.SubElement(keyframe, "key", name="cage", qpos=_text(qpos), ctrl=_text(angles))
    sensors = ET.SubElement(root, "sensor")
    # Whether the object touches the hand, and its deepest contact (MuJoCo's
    # signed distance; < 0 is penetration).
    ET.SubElement(sensors, "contact", name="object_contact", body1="object", data="found dist",
                  reduce="mindist", num="1")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"
