"""Escape checks of our own for mesh objects, for the tests of the mesh cases
(tests/mesh_cases.py): a path re-checked densely, a proof that no straight
translation gets an object out, and a small sampled escape search (RRT).

Poses place the object's ``reference`` (its frame origin here) at a position
and turn it by a quaternion [w, x, y, z]; ``MeshClearance.lower`` bounds the
object–hand distance from below.

**Path re-check.** Between two poses joined by a straight move of the reference
and a constant-speed rotation, no object point moves more than |Δp| + ρ θ (θ
the rotation angle, ρ the reach). If the clearance bounds at the two ends add
up to more than that, no pose between them collides (each is within that
motion of one end or the other). Where they do not, the segment is halved.

**No straight translation.** Directions are cells of the cube's faces
projected onto the sphere (a cell lies in the cap of its largest
centre-to-corner angle α, as in :mod:`cageopt.geometry.so3_cells`). Along the
centre direction, at distance t, a ball inside the object that overlaps a hand
body by more than 2 t sin(α/2) still overlaps it at distance t along any
direction of the cell: every translation of the cell collides. Unproven cells
are split; a cell still unproven at the finest level may hold an escape.

**Sampled escape search.** RRT in SE(3): samples in a box around the hand (and
beyond it, one in five), extended from the nearest node by ``step`` of point
motion or, when larger, the node's clearance bound, each extension re-checked
as above; escaped when the reference is
farther than the hand's bounding radius plus ρ from its centre (then moving
straight away is free).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from cageopt.collision.mesh_bounds import MeshClearance
from cageopt.geometry.sphere_set_bounds import sphere_centres
from cageopt.mesh.inner_spheres import InnerSpheres


def motion(p0: np.ndarray, q0: np.ndarray, p1: np.ndarray, q1: np.ndarray,
           reach: float) -> np.ndarray:
    """(n,) the largest motion [m] of an object point between pose rows."""
    angle = (Rotation.from_quat(q0, scalar_first=True).inv()
             * Rotation.from_quat(q1, scalar_first=True)).magnitude()
    return np.linalg.norm(p1 - p0, axis=-1) + reach * angle


@dataclass(frozen=True)
class PathCheck:
    """free: every pose of the path is collision-free (proven); smallest: the
    smallest clearance bound met [m]; poses: how many were evaluated."""

    free: bool
    smallest: float
    poses: int


def check_path(clearance: MeshClearance, positions: np.ndarray, quaternions: np.ndarray,
               depth: int = 24) -> PathCheck:
    """Re-check the path through the pose rows (module docstring)."""
    segments = [(positions[k], quaternions[k], positions[k + 1], quaternions[k + 1], 0)
                for k in range(len(positions) - 1)]
    lower = clearance.lower(positions, quaternions)
    known = {k: float(v) for k, v in enumerate(lower)}
    smallest, poses = float(lower.min()), len(lower)
    if smallest <= 0.0:
        return PathCheck(False, smallest, poses)
    pending = [(s, known[k], known[k + 1]) for k, s in enumerate(segments)]
    while pending:
        (p0, q0, p1, q1, level), g0, g1 = pending.pop()
        if g0 + g1 > float(motion(p0[None], q0[None], p1[None], q1[None], clearance.reach)[0]):
            continue
        if level >= depth:
            return PathCheck(False, smallest, poses)
        pm = 0.5 * (p0 + p1)
        qm = Slerp([0.0, 1.0], Rotation.from_quat([q0, q1], scalar_first=True))([0.5])
        qm = qm.as_quat(scalar_first=True)[0]
        gm = float(clearance.lower(pm[None], qm[None])[0])
        poses += 1
        smallest = min(smallest, gm)
        if gm <= 0.0:
            return PathCheck(False, smallest, poses)
        pending += [((p0, q0, pm, qm, level + 1), g0, gm), ((pm, qm, p1, q1, level + 1), gm, g1)]
    return PathCheck(True, smallest, poses)


@dataclass(frozen=True)
class DirectionCell:
    """A cell of directions: the square [u ± half] × [v ± half] of the cube's face
    x_axis = sign, projected; ``centre`` (3,) its projected centre, ``angle`` [rad]
    its largest centre-to-corner angle (the cap holding it)."""

    axis: int
    sign: float
    u: float
    v: float
    half: float
    centre: np.ndarray
    angle: float


def direction_cell(axis: int, sign: float, u: float, v: float, half: float) -> DirectionCell:
    others = [a for a in range(3) if a != axis]

    def point(a: float, b: float) -> np.ndarray:
        p = np.empty(3)
        p[axis], p[others] = sign, (a, b)
        return p / np.linalg.norm(p)

    centre = point(u, v)
    corners = [point(u + a * half, v + b * half) for a in (-1, 1) for b in (-1, 1)]
    angle = max(math.acos(min(1.0, float(centre @ c))) for c in corners) + 1e-12
    return DirectionCell(axis, sign, u, v, half, centre, angle)


def direction_cells(level: int) -> list[DirectionCell]:
    """The cells of 2^level × 2^level per cube face (they cover the sphere)."""
    n = 1 << level
    mids = -1.0 + (2.0 * np.arange(n) + 1.0) / n
    return [direction_cell(axis, sign, float(u), float(v), 1.0 / n)
            for axis in range(3) for sign in (-1.0, 1.0) for u in mids for v in mids]


def split_cell(cell: DirectionCell) -> list[DirectionCell]:
    """The four quarters of ``cell``."""
    h = 0.5 * cell.half
    return [direction_cell(cell.axis, cell.sign, cell.u + du * h, cell.v + dv * h, h)
            for du in (-1, 1) for dv in (-1, 1)]


@dataclass(frozen=True)
class TranslationProof:
    """proven: every straight translation from the start collides; cells: how many
    direction cells were proven; unproven: (U, 3) directions of cells that were not."""

    proven: bool
    cells: int
    unproven: np.ndarray


def translations_blocked(spheres: InnerSpheres, point_clearance: Callable[[np.ndarray],
                         np.ndarray], position: np.ndarray, quaternion: np.ndarray,
                         length: float, *, level: int = 3, finest: int = 6,
                         step: float = 0.002) -> TranslationProof:
    """Prove that every straight translation of the object from its pose, up to
    ``length`` [m], puts one of its inner balls into a hand body (module docstring).
    ``point_clearance`` (P, 3) → (P,) is the exact point clearance to the hand."""
    todo = [(cell, level) for cell in direction_cells(level)]
    proven, unproven = 0, []
    steps = np.arange(step, length + step, step)
    while todo:
        directions = np.array([cell.centre for cell, _ in todo])
        chord = np.array([2.0 * math.sin(0.5 * cell.angle) for cell, _ in todo])
        blocked = np.zeros(len(todo), dtype=bool)
        for t in steps:
            active = np.flatnonzero(~blocked)
            if not len(active):
                break
            placed = sphere_centres(position + t * directions[active],
                                    np.repeat(quaternion[None], len(active), axis=0),
                                    spheres.centres, spheres.reference)
            gaps = (point_clearance(placed.reshape(-1, 3)).reshape(len(active), -1)
                    - spheres.radii[None])
            blocked[active] = np.any(gaps < -(t * chord[active])[:, None] - 1e-9, axis=1)
        proven += int(blocked.sum())
        later = []
        for k in np.flatnonzero(~blocked):
            cell, depth = todo[k]
            if depth >= finest:
                unproven.append(cell.centre)
            else:
                later += [(child, depth + 1) for child in split_cell(cell)]
        todo = later
    return TranslationProof(not unproven, proven, np.array(unproven).reshape(-1, 3))


@dataclass(frozen=True)
class EscapeSearch:
    """escaped: a node left the hand (its path re-checked free); nodes: tree size;
    path: (K, 7) poses from the start to the escape (position, quaternion)."""

    escaped: bool
    nodes: int
    path: np.ndarray


def rrt_escape(clearance: MeshClearance, position: np.ndarray, quaternion: np.ndarray,
               hand_centre: np.ndarray, hand_radius: float, *, iterations: int = 1500,
               step: float = 0.01, seed: int = 0) -> EscapeSearch:
    """The sampled escape search of the module docstring."""
    rng = np.random.default_rng(seed)
    reach = clearance.reach
    exit_radius = hand_radius + reach
    nodes_p, nodes_q, parent = [np.asarray(position, float)], [np.asarray(quaternion, float)], [-1]
    gaps = [float(clearance.lower(nodes_p[0][None], nodes_q[0][None])[0])]
    box = hand_radius + reach
    for _ in range(iterations):
        if rng.random() < 0.2:
            u = rng.normal(size=3)
            target = hand_centre + (exit_radius + 0.05) * u / np.linalg.norm(u)
        else:
            target = hand_centre + rng.uniform(-box, box, size=3)
        goal_q = Rotation.random(random_state=rng).as_quat(scalar_first=True)
        ps, qs = np.array(nodes_p), np.array(nodes_q)
        angles = (Rotation.from_quat(qs, scalar_first=True).inv()
                  * Rotation.from_quat(goal_q, scalar_first=True)).magnitude()
        near = int(np.argmin(np.linalg.norm(ps - target, axis=1) + reach * angles))
        distance = float(motion(ps[near][None], qs[near][None], target[None], goal_q[None],
                                reach)[0])
        # At least `step`, and as far as the node's own clearance allows.
        fraction = min(1.0, max(step, gaps[near]) / max(distance, 1e-12))
        new_p = ps[near] + fraction * (target - ps[near])
        new_q = Slerp([0.0, 1.0], Rotation.from_quat([qs[near], goal_q], scalar_first=True))(
            [fraction]).as_quat(scalar_first=True)[0]
        edge = check_path(clearance, np.array([ps[near], new_p]), np.array([qs[near], new_q]),
                          depth=3)
        if not edge.free:
            continue
        gaps.append(float(clearance.lower(new_p[None], new_q[None])[0]))
        nodes_p.append(new_p)
        nodes_q.append(new_q)
        parent.append(near)
        if np.linalg.norm(new_p - hand_centre) > exit_radius:
            chain, k = [], len(nodes_p) - 1
            while k >= 0:
                chain.append(np.concatenate([nodes_p[k], nodes_q[k]]))
                k = parent[k]
            return EscapeSearch(True, len(nodes_p), np.array(chain[::-1]))
    return EscapeSearch(False, len(nodes_p), np.zeros((0, 7)))
