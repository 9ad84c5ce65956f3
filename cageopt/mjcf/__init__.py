"""Hands read from MJCF files (MuJoCo's XML), as fingers on a palm
(:class:`cageopt.hand_model.HandModel`).

``[hand] mjcf = "hand.xml"`` with ``palm = "BODY"``: every chain of bodies
below the palm body is a finger, read with MuJoCo itself (its compiler
resolves defaults, ``<compiler angle>``, ``fromto`` and frames). A finger
here is what the model describes: a chain of hinge joints with parallel axes
(the flexion), each body holding one collision capsule from its joint to the
next one, every capsule of a finger of one radius (the bodies are then
exactly the model's; other geoms are refused, naming the body).
Its base, direction and curl normal are read at the file's reference
configuration (``qpos0``: each hinge's ``ref``), its limits from ``range``
(unlimited: ±π). Joints tied by a linear joint equality (``<equality>
<joint polycoef="0 c 0 0 0"/>``, both references 0) become one coordinate;
every other hinge is a coordinate of θ̄, in the file's order. The fingers'
bases make the palm polygon (in the palm body's z = 0 plane, counter-clockwise
seen from +z, as a problem file's).

This package imports ``mujoco``, on its own for reading (``cageopt.sim`` owns
simulating); nothing of cageopt above the model is imported here.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from cageopt.errors import MissingFileError, ProblemError, install_hint
from cageopt.finger_tables import palm_polygon
from cageopt.hand_model import Finger, HandModel

#: How far a link's capsule may be from its joints, and a joint axis from
#: parallel (unit-vector components) [m].
TOLERANCE = 1e-6


def _load(path: Path, field: str) -> Any:
    try:
        import mujoco
    except ImportError:
        raise ProblemError(field, f"reading MJCF needs mujoco: {install_hint('sim')}") from None
    if not path.is_file():
        raise MissingFileError(field, f"file not found: {path}")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise ProblemError(field, f"MuJoCo cannot read it ({str(error).splitlines()[0]})"
                           ) from None
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # at qpos0: the file's reference configuration
    return mujoco, model, data


def mjcf_hand(path: str | Path, palm: str, field: str = "hand.mjcf") -> HandModel:
    """The hand of the MJCF file ``path`` below the body ``palm`` (module docstring)."""
    mujoco, model, data = _load(Path(path), field)
    root, chains = _chains(model, path, palm, field)
    frame_r, frame_p = data.xmat[root].reshape(3, 3), data.xpos[root]

    def local(point: np.ndarray) -> np.ndarray:
        return frame_r.T @ (point - frame_p)

    fingers: list[Finger] = []
    joints: list[str] = []
    for chain in chains:
        finger, names = _finger(mujoco, model, data, chain, local, frame_r, len(fingers))
        fingers.append(finger)
        joints += names
    if len(fingers) < 2:
        raise ProblemError(field, f"{len(fingers)} finger(s) below {palm!r}: a hand needs two")
    coupling, limits = _couplings(mujoco, model, joints)
    palm_vertices = palm_polygon([f.base.tolist() for f in fingers], "hand.mjcf")
    return HandModel(tuple(fingers), palm_vertices, coupling, limits, tuple(joints))


def _chains(model: Any, path: str | Path, palm: str, field: str) -> tuple[int, list[list[int]]]:
    """The palm body's id and the chains of bodies below it (a finger each), base
    to tip; a body with two children is refused, naming it."""
    try:
        root = model.body(palm).id
    except KeyError:
        raise ProblemError("hand.palm", f"no body {palm!r} in {path}") from None
    children = {b: [c for c in range(model.nbody) if model.body_parentid[c] == b and c != b]
                for b in range(model.nbody)}
    chains = []
    for first in children[root]:
        chain = [first]
        while children[chain[-1]]:
            if len(children[chain[-1]]) > 1:
                raise ProblemError(field, f"body {model.body(chain[-1]).name!r} branches: a "
                                   "finger is a chain of bodies")
            chain.append(children[chain[-1]][0])
        chains.append(chain)
    return root, chains


def _finger(mujoco: Any, model: Any, data: Any, chain: list[int], local: Any,
            frame_r: np.ndarray, index: int) -> tuple[Finger, list[str]]:
    """One chain of bodies as a finger, and its joints' names."""
    anchors, axes, refs, limits, names, radii = [], [], [], [], [], []
    for body in chain:
        hinges = [j for j in range(model.body_jntadr[body],
                                   model.body_jntadr[body] + model.body_jntnum[body])
                  if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        if len(hinges) != 1 or model.body_jntnum[body] != 1:
            raise ProblemError("hand.mjcf", f"body {model.body(body).name!r}: a finger's body "
                               "needs one hinge joint")
        j = hinges[0]
        anchors.append(local(data.xanchor[j]))
        axes.append(frame_r.T @ data.xaxis[j])
        refs.append(float(model.qpos0[model.jnt_qposadr[j]]))
        limits.append(model.jnt_range[j] if model.jnt_limited[j] else [-math.pi, math.pi])
        names.append(model.joint(j).name)
        radii.append(_capsule_radius(mujoco, model, body))
    tip = _tip(mujoco, model, data, chain[-1], local)
    points = np.array([*anchors, tip])
    axis = axes[0] / np.linalg.norm(axes[0])
    for a in axes[1:]:
        if np.abs(np.cross(axis, a / np.linalg.norm(a))).max() > TOLERANCE:
            raise ProblemError("hand.mjcf", f"finger {index + 1}: its hinge axes are not "
                               "parallel (a finger here flexes in one plane)")
    first = points[1] - points[0]
    # At the reference angle ψ_0 the first link points along cos ψ_0 d + sin ψ_0 n with
    # n = axis × d (a positive turn about the axis curls d towards n): undo ψ_0.
    direction = _rotated(first / np.linalg.norm(first), axis, -refs[0])
    normal = np.cross(axis, direction)
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if max(radii) - min(radii) > TOLERANCE:
        raise ProblemError("hand.mjcf", f"finger {index + 1}: capsules of unequal radii")
    finger = Finger(points[0], 0.0, direction, normal, lengths, radii[0],
                    np.array(limits), name=f"hand.mjcf.finger{index + 1}")
    expected = finger.joint_positions(np.array(refs))
    if np.abs(expected - points).max() > 1e3 * TOLERANCE:
        raise ProblemError("hand.mjcf", f"finger {index + 1}: its joints do not lie in one "
                           "plane through its links")
    return finger, names


def _rotated(vector: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation of ``vector`` about the unit ``axis`` by ``angle`` [rad]."""
    return (vector * math.cos(angle) + np.cross(axis, vector) * math.sin(angle)
            + axis * float(axis @ vector) * (1.0 - math.cos(angle)))


def _collision_geoms(model: Any, body: int) -> list[int]:
    return [g for g in range(model.body_geomadr[body],
                             model.body_geomadr[body] + model.body_geomnum[body])
            if model.geom_contype[g] or model.geom_conaffinity[g]]


def _capsule_radius(mujoco: Any, model: Any, body: int) -> float:
    """The radius of the capsule a body's collision geom is (or contains)."""
    geoms = _collision_geoms(model, body)
    if len(geoms) != 1:
        raise ProblemError("hand.mjcf", f"body {model.body(body).name!r}: a finger's body "
                           "needs one collision geom")
    kind, size = model.geom_type[geoms[0]], model.geom_size[geoms[0]]
    if kind != mujoco.mjtGeom.mjGEOM_CAPSULE:
        raise ProblemError("hand.mjcf", f"body {model.body(body).name!r}: its collision geom "
                           "is not a capsule (a finger's links are capsules)")
    return float(size[0])


def _tip(mujoco: Any, model: Any, data: Any, body: int, local: Any) -> np.ndarray:
    """The far end of the last link's capsule (palm frame) [m]."""
    g = _collision_geoms(model, body)[0]
    centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
    half = float(model.geom_size[g][1])
    anchor = data.xanchor[model.body_jntadr[body]]
    ends = [centre - half * axis, centre + half * axis]
    return local(max(ends, key=lambda p: float(np.linalg.norm(p - anchor))))


def _couplings(mujoco: Any, model: Any, joints: list[str]
               ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The coupling (J, C) of the file's linear joint equalities, and the
    coordinates' limits (None: every joint a coordinate)."""
    index = {name: k for k, name in enumerate(joints)}
    follows: dict[int, tuple[int, float]] = {}
    for e in range(model.neq):
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not model.eq_active0[e]:
            continue
        a, b = model.joint(model.eq_obj1id[e]).name, model.joint(model.eq_obj2id[e]).name
        coef = model.eq_data[e][:5]
        refs = model.qpos0[model.jnt_qposadr[[model.eq_obj1id[e], model.eq_obj2id[e]]]]
        if (a not in index or b not in index or coef[0] != 0.0 or np.any(coef[2:] != 0.0)
                or np.any(refs != 0.0)):
            raise ProblemError("hand.mjcf", f"equality {a} = f({b}): only linear couplings "
                               "of two finger joints (polycoef 0 c 0 0 0, references 0) "
                               "are read")
        follows[index[a]] = (index[b], float(coef[1]))
    follows.update(_tendon_couplings(mujoco, model, index))
    if not follows:
        return None, None
    free = [k for k in range(len(joints)) if k not in follows]
    coupling = np.zeros((len(joints), len(free)))
    for column, k in enumerate(free):
        coupling[k, column] = 1.0
    ranges = np.array([model.jnt_range[model.joint(name).id] for name in joints])
    limits = ranges[free].copy()
    for k, (leader, factor) in follows.items():
        if leader in follows:
            raise ProblemError("hand.mjcf", f"{joints[k]} follows a joint that follows another")
        column = free.index(leader)
        coupling[k, column] = factor
        limits[column] = _within(limits[column], ranges[k] / factor if factor else None,
                                 joints[k])
    return coupling, limits


def _within(leader: np.ndarray, follower: np.ndarray | None, name: str) -> np.ndarray:
    """The leader's range (2,) [rad] cut to where its follower stays in its own
    range (``follower``: that range over the factor, None for a factor of 0)."""
    if follower is None:
        return leader
    low, high = max(leader[0], follower.min()), min(leader[1], follower.max())
    if low > high:
        raise ProblemError("hand.mjcf", f"{name}: its coupling leaves its range at every "
                           "angle of the joint it follows")
    return np.array([low, high])


def _tendon_couplings(mujoco: Any, model: Any, index: dict[str, int]
                      ) -> dict[int, tuple[int, float]]:
    """Joints tied by the file's fixed tendons. A tendon's length is linear in its
    joints, Σ c_k q_k, limited to a range: a tendon that cannot leave its range
    within the joints' limits constrains nothing; one of two joints whose range is
    about 0 and that the limits could leave is a tie, held at 0 (the middle of its
    slack): q_1 = −(c_2 / c_1) q_2. Any other tendon that a joint's limits could
    take out of its range is refused. Tendons of joints outside ``index`` (the
    wrist, fixed joints) move nothing of the hand."""
    follows: dict[int, tuple[int, float]] = {}
    for t in range(model.ntendon):
        wraps = range(model.tendon_adr[t], model.tendon_adr[t] + model.tendon_num[t])
        if any(model.wrap_type[w] != mujoco.mjtWrap.mjWRAP_JOINT for w in wraps):
            continue  # a spatial tendon: no kinematic tie of the joints
        joints = [int(model.wrap_objid[w]) for w in wraps]
        names = [model.joint(j).name for j in joints]
        inside = [name in index for name in names]
        if not any(inside) or not model.tendon_limited[t]:
            continue
        coefs = np.array([float(model.wrap_prm[w]) for w in wraps])
        lo, hi = model.tendon_range[t]
        box = np.array([model.jnt_range[j] if model.jnt_limited[j] else [-math.pi, math.pi]
                        for j in joints])
        reach = (np.minimum(coefs * box[:, 0], coefs * box[:, 1]).sum(),
                 np.maximum(coefs * box[:, 0], coefs * box[:, 1]).sum())
        if all(inside) and lo <= reach[0] and reach[1] <= hi:
            continue
        if (all(inside) and len(joints) == 2 and math.isclose(lo, -hi)
                and coefs[0] != 0.0):
            follows[index[names[0]]] = (index[names[1]], float(-coefs[1] / coefs[0]))
            continue
        raise ProblemError("hand.mjcf", f"tendon {model.tendon(t).name!r}: only tendons "
                           "that the joints' limits keep in range, or ties of two of the "
                           "hand's joints about 0, are read")
    return follows


__all__ = ["mjcf_hand"]
