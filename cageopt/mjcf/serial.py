"""Any chain-of-bodies hand of an MJCF file as a :class:`cageopt.serial_hand.SerialHand`:
fingers whose links are out of one plane, whose joint axes point anywhere and
whose capsules are offset from the joints (a Shadow hand's, an Adroit hand's).

Every chain of bodies below the ``palm`` body is a finger; each body holds at
most one hinge joint (none: a rigid link). Joints named in ``fixed`` are held
at the given angle [rad] and baked into their bodies; joints above the palm
(a wrist, a forearm's mount) move the palm's frame only, so they are not part
of the hand. Frames, axes, anchors and references are MuJoCo's own at the
file's reference configuration (``qpos0``); limits from ``range`` (unlimited:
±π). Couplings are the file's linear joint equalities and two-joint fixed
tendons (:func:`cageopt.mjcf._couplings`).

Collision geoms (those with a ``contype`` or a ``conaffinity``) become
capsules in their body's frame: a capsule as it is, a sphere as a capsule of
length 0, and a box or a cylinder as the largest capsule along its longest
axis inside it. The inner capsule is a smaller body than the file's: a hand
of inner bodies that cages an object, and whose real bodies start clear of
it, cages it too (the real bodies only add obstacles), so a proof for the
inner hand holds for the file's. Other geoms (meshes, ellipsoids, planes)
are refused, naming their body.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cageopt.errors import ProblemError
from cageopt.mjcf import _chains, _collision_geoms, _couplings, _load
from cageopt.serial_hand import Link, MjcfSource, SerialFinger, SerialHand, axis_rotation


def serial_hand(path: str | Path, palm: str, fixed: Mapping[str, float] | None = None,
                field: str = "hand.mjcf", face: PalmFace | None = None) -> SerialHand:
    """The hand of the MJCF file ``path`` below the body ``palm``, with the joints
    of ``fixed`` (name → angle [rad]) held, and its palm frame on ``face``
    (module docstring; without it the palm body's own frame, no polygon)."""
    mujoco, model, data = _load(Path(path), field)
    root, chains = _chains(model, path, palm, field)
    held = dict(fixed or {})
    for name, value in held.items():
        _check_fixed(model, name, value)
    fingers, names = [], []
    for chain in chains:
        links, ranges = [], []
        for body in chain:
            link, joint = _link(mujoco, model, data, body, held)
            links.append(link)
            if joint is not None:
                names.append(model.joint(joint).name)
                ranges.append(model.jnt_range[joint] if model.jnt_limited[joint]
                              else [-math.pi, math.pi])
        fingers.append(SerialFinger(tuple(links), np.reshape(ranges, (-1, 2)),
                                    name=model.body(chain[0]).name))
    unused = set(held) - {model.joint(j).name for j in range(model.njnt)
                          if _below(model, model.jnt_bodyid[j], root)}
    if unused:
        raise ProblemError("hand.fixed", f"{sorted(unused)[0]!r} is not a joint below {palm!r}")
    coupling, limits = _couplings(mujoco, model, names)
    palm_link = Link(np.zeros(3), np.eye(3), None, np.zeros(3), 0.0,
                     *_capsules(mujoco, model, root), name=palm)
    frame = {} if face is None else _palm_frame(mujoco, model, root, face)
    source = MjcfSource(str(path), palm, tuple((k, float(v)) for k, v in held.items()))
    return SerialHand(palm_link, tuple(fingers), coupling, limits, tuple(names), **frame,
                      source=source)


@dataclass(frozen=True)
class PalmFace:
    """Where a serial hand's palm is: the face of the box geom ``geom`` (of the
    palm body) whose outward normal is nearest ``normal`` (3,), in the palm
    body's frame."""

    geom: str
    normal: tuple[float, float, float]


def _palm_frame(mujoco: Any, model: Any, root: int, face: PalmFace) -> dict[str, Any]:
    """The palm frame and polygon of :class:`SerialHand` on the box face
    ``face``: the origin at the face's centre, +z its outward normal, +x the
    face's first box axis; the polygon the face's rectangle, counter-clockwise
    seen from +z. The face is part of the box, so it is an inner body too."""
    where = f"hand.palm_face.{face.geom}"
    try:
        geom = model.geom(face.geom).id
    except KeyError:
        raise ProblemError("hand.palm_face", f"no geom {face.geom!r}") from None
    if model.geom_bodyid[geom] != root or model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_BOX:
        raise ProblemError(where, "must be a box geom of the palm body")
    normal = np.asarray(face.normal, dtype=float)
    if normal.shape != (3,) or not np.isfinite(normal).all() or not np.linalg.norm(normal) > 0:
        raise ProblemError("hand.palm_normal", "expected a nonzero [x, y, z]")
    frame = np.zeros(9)
    mujoco.mju_quat2Mat(frame, model.geom_quat[geom])
    axes, half = frame.reshape(3, 3), model.geom_size[geom][:3]
    scores = axes.T @ normal
    k = int(np.argmax(np.abs(scores)))
    z_axis = np.sign(scores[k]) * axes[:, k]
    i, j = (m for m in range(3) if m != k)
    x_axis = axes[:, i]
    rotation = np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])
    a, b = float(half[i]), float(half[j])
    polygon = np.array([[-a, -b, 0.0], [a, -b, 0.0], [a, b, 0.0], [-a, b, 0.0]])
    return {"face": polygon, "palm_rotation": rotation,
            "palm_origin": model.geom_pos[geom] + half[k] * z_axis}


def _check_fixed(model: Any, name: str, value: float) -> None:
    try:
        joint = model.joint(name).id
    except KeyError:
        raise ProblemError(f"hand.fixed.{name}", "no such joint") from None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ProblemError(f"hand.fixed.{name}", "expected an angle [rad]")
    low, high = model.jnt_range[joint]
    if model.jnt_limited[joint] and not low <= value <= high:
        raise ProblemError(f"hand.fixed.{name}", f"outside the joint's range [{low}, {high}]")


def _below(model: Any, body: int, root: int) -> bool:
    while body != root and body != 0:
        body = model.body_parentid[body]
    return body == root


def _link(mujoco: Any, model: Any, data: Any, body: int, held: Mapping[str, float]
          ) -> tuple[Link, int | None]:
    """The body as a link on its parent (frames at qpos0), and its free joint's id."""
    name = model.body(body).name
    joints = range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])
    if len(joints) > 1 or any(model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE for j in joints):
        raise ProblemError("hand.mjcf", f"body {name!r}: a finger's body needs at most one "
                           "hinge joint")
    parent = model.body_parentid[body]
    parent_r = data.xmat[parent].reshape(3, 3)
    position = parent_r.T @ (data.xpos[body] - data.xpos[parent])
    rotation = parent_r.T @ data.xmat[body].reshape(3, 3)
    capsules = _capsules(mujoco, model, body)
    if not joints:
        return Link(position, rotation, None, np.zeros(3), 0.0, *capsules, name=name), None
    j = joints[0]
    axis, anchor = model.jnt_axis[j] / np.linalg.norm(model.jnt_axis[j]), model.jnt_pos[j]
    ref = float(model.qpos0[model.jnt_qposadr[j]])
    if model.joint(j).name in held:  # baked in: the link as it sits at the held angle
        spin = axis_rotation(axis, held[model.joint(j).name] - ref)
        position = position + rotation @ (anchor - spin @ anchor)
        return Link(position, rotation @ spin, None, np.zeros(3), 0.0, *capsules,
                    name=name), None
    return Link(position, rotation, axis, anchor, ref, *capsules, name=name), j


def _capsules(mujoco: Any, model: Any, body: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The body's collision geoms as capsules in its frame: starts, ends (K, 3) [m],
    radii (K,) [m] and each capsule's excess (K,) [m]: how far the geom reaches
    beyond its inner capsule (a box's corner, a cylinder's rim, farthest from
    the segment's end; 0 for a capsule or a sphere)."""
    starts, ends, radii, excess = [], [], [], []
    for g in _collision_geoms(model, body):
        kind, size = model.geom_type[g], model.geom_size[g]
        frame = np.zeros(9)
        mujoco.mju_quat2Mat(frame, model.geom_quat[g])
        axes = frame.reshape(3, 3)
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            radius, half, along = float(size[0]), float(size[1]), 2
            corner = radius
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            radius, half, along = float(size[0]), 0.0, 2
            corner = radius
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            radius = float(min(size[0], size[1]))
            half, along = float(size[1]) - radius, 2
            corner = math.hypot(float(size[1]) - half, float(size[0]))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            along = int(np.argmax(size[:3]))
            radius = float(min(size[k] for k in range(3) if k != along))
            half = float(size[along]) - radius
            corner = math.hypot(float(size[along]) - half,
                                *(float(size[k]) for k in range(3) if k != along))
        else:
            raise ProblemError("hand.mjcf", f"body {model.body(body).name!r}: geom "
                               f"{model.geom(g).name or g!r} is not a capsule, sphere, box "
                               "or cylinder")
        centre = model.geom_pos[g]
        starts.append(centre - half * axes[:, along])
        ends.append(centre + half * axes[:, along])
        radii.append(radius)
        excess.append(corner - radius)
    return (np.reshape(starts, (-1, 3)), np.reshape(ends, (-1, 3)), np.asarray(radii, float),
            np.asarray(excess, float))


__all__ = ["PalmFace", "serial_hand"]
