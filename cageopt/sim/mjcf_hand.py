"""A chain-of-bodies hand's own MJCF geoms in a shake scene: the file the hand
was read from (:class:`cageopt.serial_hand.MjcfSource`) posed at θ̄ by MuJoCo
itself, and every collision geom of the palm body and the bodies below it
baked at that posture into a rigid palm, in the hand's palm frame. The shake
test sees the file's real bodies (boxes as boxes, not the inner capsules the
prover uses), with the file's sizes and frames.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable

import mujoco
import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import UnsupportedProblemError
from cageopt.serial_hand import SerialHand

_KINDS = {int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
          int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_BOX): "box",
          int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder"}


def posed_geoms(hand: SerialHand, theta: FloatArray
                ) -> list[tuple[str, FloatArray, FloatArray, FloatArray, str]]:
    """The hand's collision geoms at θ̄ in the palm frame: (type, size (3,) [m],
    position (3,) [m], quaternion (4,) [w, x, y, z], name) each, from its file."""
    if hand.source is None:
        raise UnsupportedProblemError("hand: a serial hand built in code has no MJCF file "
                                      "to simulate")
    model = mujoco.MjModel.from_xml_path(hand.source.path)
    data = mujoco.MjData(model)
    angles = np.concatenate(hand.joint_angles(theta))
    for name, value in (*zip(hand.names, angles, strict=True), *hand.source.fixed):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    palm = model.body(hand.source.palm).id
    body_r, body_p = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    to_frame = body_r @ hand.palm_rotation  # the palm frame's axes in the world
    origin = body_p + body_r @ hand.palm_origin
    geoms = []
    for g in range(model.ngeom):
        if not _below(model, int(model.geom_bodyid[g]), palm):
            continue
        if not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        kind = _KINDS.get(int(model.geom_type[g]))
        if kind is None:
            raise UnsupportedProblemError(f"hand.mjcf: geom {model.geom(g).name or g!r} is not "
                                          "a capsule, sphere, box or cylinder")
        rotation = to_frame.T @ data.geom_xmat[g].reshape(3, 3)
        quaternion = np.zeros(4)
        mujoco.mju_mat2Quat(quaternion, rotation.ravel())
        geoms.append((kind, model.geom_size[g].copy(), to_frame.T @ (data.geom_xpos[g] - origin),
                      quaternion, model.geom(g).name or f"geom{g}"))
    return geoms


def _below(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body not in (root, 0):
        body = int(model.body_parentid[body])
    return body == root


def add_serial_hand(parent: ET.Element, hand: SerialHand, theta: FloatArray,
                    text: Callable[[FloatArray], str], bits: dict[str, str]) -> None:
    """The hand's baked geoms (:func:`posed_geoms`) as geoms of ``parent``."""
    for kind, size, position, quaternion, name in posed_geoms(hand, theta):
        ET.SubElement(parent, "geom", attrib={
            "name": name, "type": kind, "size": text(size), "pos": text(position),
            "quat": text(quaternion), "rgba": "0.62 0.64 0.7 1", **bits})


__all__ = ["add_serial_hand", "posed_geoms"]
