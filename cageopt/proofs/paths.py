"""Escape paths: the one dense re-check, straight slides, the screen, and the
gradient retreat from near contact.

**The re-check** (:func:`recheck`) is what makes a path a proof. Poses are
(position, unit quaternion); between two poses, positions are interpolated
linearly and orientations by slerp, so no object point moves farther than
``δ = |Δp| + ρ φ`` (ρ the object's reach, φ the rotation angle). If the
clearance lower bounds c_a, c_b at the two ends satisfy ``c_a + c_b > δ``,
every intermediate pose is collision-free: a point moves by s·δ from one end
and (1 − s)·δ from the other. Pieces where this fails are bisected until it
holds (or a depth limit refuses the path). The clearance bounds are
:func:`clearance_bound`'s, computed with :mod:`cageopt.geometry` alone: not
the cell engine's bounds that screened the path (:func:`screen`), so a path
is proven by other code than the one that found it.

**The exit region** E (:class:`Exits`): poses where the object lies wholly
beyond the hand's bounding box on some side; from there a straight
translation away from that side never touches the hand, and every path to
infinity enters E.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.distances import circle_samples, samples_for
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.rotations import (
    frames,
    matrix_quaternions,
    multiply,
    quaternion_matrix,
    rotation_angle,
    rotation_between,
    slerp,
)
from cageopt.geometry.tolerances import CONTACT_ACCURACY, FINEST, PATH_ACCURACY, SAFETY
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus
from cageopt.proofs.bounds import ObjectBounds

#: Bisection depth of the dense re-check (2^24 pieces per segment at most).
RECHECK_DEPTH = 24
#: A lower bound [m] on the object–hand clearance at a pose, at most about the
#: given tolerance [m] below the true one.
ClearanceBound = Callable[[Pose, float], float]


def clearance_bound(shape: HandShape, obj: CageObject, pose: Pose, tolerance: float) -> float:
    """A lower bound [m] on the object–hand clearance at ``pose``, at most about
    ``tolerance`` [m] below the true one, from :mod:`cageopt.geometry` only."""
    rotation = pose.rotation
    if isinstance(obj, Sphere):
        return float(shape.sphere_clearance(pose.position[None], obj.radius)[0])
    if isinstance(obj, Disk):
        return shape.disk_clearance(pose.position, rotation[:, 2], obj.radius, tolerance)
    if isinstance(obj, Torus):
        samples, cover = circle_samples(pose.position, rotation[:, 0], rotation[:, 1],
                                        obj.core_radius, samples_for(obj.core_radius, tolerance))
        return shape.curve_clearance(samples, cover, 0.5 * obj.tube_diameter)
    if isinstance(obj, SweptCircleRing):
        core, deviation = obj.core_polyline(samples_for(obj.reach, tolerance))
        half_edge = 0.5 * float(np.linalg.norm(np.roll(core, -1, axis=0) - core, axis=1).max())
        return shape.curve_clearance(pose.apply(core), deviation + half_edge,
                                     0.5 * obj.tube_diameter)
    raise TypeError(f"no clearance bound for {type(obj).__name__}")


def path_tolerance(start_clearance: float) -> float:
    """The accuracy [m] a path's bounds are computed to: a quarter of the start's
    clearance, between :data:`~cageopt.geometry.tolerances.FINEST` and
    :data:`~cageopt.geometry.tolerances.PATH_ACCURACY`."""
    return max(min(0.25 * start_clearance, PATH_ACCURACY), FINEST)


# --- poses and the re-check ----------------------------------------------------------------

@dataclass(frozen=True)
class State:
    """A pose as arrays: position p (3,) [m], unit quaternion q (4,)."""

    p: FloatArray
    q: FloatArray

    def pose(self) -> Pose:
        return Pose(self.p, self.q)


def interpolate(a: State, b: State, s: float) -> State:
    """The pose at s ∈ [0, 1] from a to b (position linear, orientation slerp)."""
    return State(a.p + s * (b.p - a.p), slerp(a.q, b.q, s))


def motion(a: State, b: State, rho: float) -> float:
    """δ [m]: a bound on how far any object point (at most ``rho`` from the
    origin) moves from a to b."""
    return float(np.linalg.norm(b.p - a.p)) + rho * float(rotation_angle(a.q, b.q[None])[0])


def recheck(shape: HandShape, obj: CageObject, path: Sequence[State], rho: float,
            tolerance: float, clearance: ClearanceBound | None = None) -> tuple[float, int]:
    """The dense re-check of a path (module docstring): the smallest clearance
    bound at the checked poses [m], or −inf when some piece could not be proven
    free; and the number of clearance bounds computed. The bounds are at most
    about ``tolerance`` [m] below the true clearances. ``clearance`` replaces
    :func:`clearance_bound` (objects it does not know, e.g. meshes); ``rho``
    must bound every object point's distance from its origin."""
    count = 0

    def bound(state: State) -> float:
        nonlocal count
        count += 1
        pose = Pose(state.p, state.q)
        if clearance is not None:
            return clearance(pose, tolerance)
        value = clearance_bound(shape, obj, pose, tolerance)
        if value <= 2.0 * tolerance:  # close to contact: a tighter bound
            value = clearance_bound(shape, obj, pose, max(tolerance / 100.0, CONTACT_ACCURACY))
        return value

    def certify_segment(a: State, b: State, ca: float, cb: float, depth: int) -> float:
        if ca + cb > motion(a, b, rho):
            return min(ca, cb)
        if depth >= RECHECK_DEPTH:
            return -math.inf
        m = interpolate(a, b, 0.5)
        cm = bound(m)
        if cm <= 0.0:
            return -math.inf
        left = certify_segment(a, m, ca, cm, depth + 1)
        return min(left, certify_segment(m, b, cm, cb, depth + 1)) if left > 0 else left

    values = [bound(s) for s in path]
    if min(values) <= 0.0:
        return -math.inf, count
    worst = math.inf
    for k in range(len(path) - 1):
        worst = min(worst, certify_segment(path[k], path[k + 1], values[k], values[k + 1], 0))
        if worst <= 0.0:
            return -math.inf, count
    return worst, count


def recheck_poses(shape: HandShape, obj: CageObject, positions: FloatArray,
                  quaternions: FloatArray, tolerance: float,
                  clearance: ClearanceBound | None = None,
                  rho: float | None = None) -> tuple[float, int]:
    """:func:`recheck` of a path given as (K, 3) positions [m] and (K, 4)
    quaternions [w, x, y, z] (a prover's escape path, a trajectory recorded by
    a simulator): the smallest clearance bound [m], or −inf when some piece of
    the path could not be proven collision-free, and the number of clearance
    evaluations."""
    path = [State(np.asarray(p, float), np.asarray(q, float) / np.linalg.norm(q))
            for p, q in zip(positions, quaternions, strict=True)]
    return recheck(shape, obj, path, obj.reach if rho is None else rho, tolerance, clearance)


# --- the exit region --------------------------------------------------------------------

class Exits:
    """Which poses may lie in the exit region E (module docstring)."""

    def __init__(self, bounds: ObjectBounds) -> None:
        self.lo, self.hi, self.bounds = bounds.box_lo, bounds.box_hi, bounds
        #: A translation this long [m] takes the object from anywhere in the box into E.
        self.far = float(np.linalg.norm(self.hi - self.lo)) + 2.0 * bounds.reach

    def gap(self, positions: FloatArray, rotations: FloatArray) -> FloatArray:
        """(M,) how far [m] the object at each pose is from E: the least, over the
        box's six sides, of how much it still overlaps the slab beyond (≤ 0: in
        E). Every object point moves at most Δ within a cell, so a cell whose
        centre has ``gap − Δ ≥ 0`` holds no pose in E."""
        extent = self.bounds.half_extent(rotations)
        beyond_hi = self.hi - (positions - extent)
        beyond_lo = (positions + extent) - self.lo
        return np.minimum(beyond_hi, beyond_lo).min(axis=1)

    def exit_direction(self, pose: Pose) -> FloatArray | None:
        """(3,) a unit axis along which the object at ``pose`` moves off to
        infinity without touching the hand's box, or None when not in E."""
        position = np.asarray(pose.position)
        extent = self.bounds.half_extent(pose.rotation[None])[0]
        gap_hi = position - extent - self.hi
        gap_lo = self.lo - (position + extent)
        k_hi, k_lo = int(np.argmax(gap_hi)), int(np.argmax(gap_lo))
        if max(gap_hi[k_hi], gap_lo[k_lo]) <= SAFETY:
            return None
        direction = np.zeros(3)
        if gap_hi[k_hi] >= gap_lo[k_lo]:
            direction[k_hi] = 1.0
        else:
            direction[k_lo] = -1.0
        return direction

    def tail(self, pose: Pose) -> list[Pose]:
        """From a pose in E, one straight move well clear of the hand; else, from
        a pose outside E, one along the box side it is nearest."""
        direction = self.exit_direction(pose)
        position = np.asarray(pose.position)
        if direction is None:
            gaps = np.concatenate([self.hi - position, position - self.lo])
            k = int(np.argmin(gaps))
            direction = np.zeros(3)
            direction[k % 3] = 1.0 if k < 3 else -1.0
        return [Pose(position + self.far * direction, pose.quaternion)]


# --- screening and proving a path ------------------------------------------------------------

def _rotations(poses: Sequence[Pose]) -> FloatArray:
    return np.array([p.rotation for p in poses], dtype=float)


def screen(bounds: ObjectBounds, poses: Sequence[Pose], tolerance: float,
           max_points: int = 200_000) -> bool:
    """Vectorised pre-check of a path of an object symmetric about its axis,
    with the cell engine's bounds (the proof is :func:`recheck` after it):
    consecutive poses whose clearance lower bounds sum to more than the largest
    point motion between them; failing pieces are bisected. An object whose
    orientation is a whole rotation goes to :func:`screen_rotations`."""
    if bounds.full_rotation:
        return screen_rotations(bounds, poses, tolerance, max_points)
    positions = np.array([p.position for p in poses], dtype=float)
    rotations = _rotations(poses)
    axes = np.ascontiguousarray(rotations[:, :, 2])
    lower = bounds.lower(positions, rotations, tolerance)
    # Each round bounds only the new midpoints. A piece still failing once it is
    # shorter than the safety margin grazes the hand: no proof (a path touching
    # the hand would otherwise be bisected towards the contact point for ever).
    while len(positions) <= max_points:
        if np.any(lower <= 0.0):
            return False
        cosine = np.abs(np.einsum("ij,ij->i", axes[:-1], axes[1:]))
        moved = (np.linalg.norm(np.diff(positions, axis=0), axis=1)
                 + bounds.reach * np.arccos(np.clip(cosine, 0.0, 1.0)))
        bad = np.nonzero(lower[:-1] + lower[1:] <= moved)[0]
        if bad.size == 0:
            return True
        if float(moved[bad].min()) < SAFETY:
            return False
        sign = np.where(np.einsum("ij,ij->i", axes[bad], axes[bad + 1]) >= 0.0, 1.0, -1.0)
        mid_axes = axes[bad] + sign[:, None] * axes[bad + 1]
        mid_axes /= np.linalg.norm(mid_axes, axis=1, keepdims=True)
        mid = 0.5 * (positions[bad] + positions[bad + 1])
        positions = np.insert(positions, bad + 1, mid, axis=0)
        axes = np.insert(axes, bad + 1, mid_axes, axis=0)
        lower = np.insert(lower, bad + 1, bounds.lower(mid, frames(mid_axes), tolerance))
    return False


def screen_rotations(bounds: ObjectBounds, poses: Sequence[Pose], tolerance: float,
                     max_points: int = 200_000) -> bool:
    """:func:`screen` for an object without symmetry: orientations are whole
    rotations, slerped between poses, and a turn by φ moves a point by ρ φ."""
    states = [State(np.asarray(p.position, dtype=float), np.asarray(p.quaternion, dtype=float))
              for p in poses]
    lower = list(bounds.lower(np.array([s.p for s in states]),
                              np.array([p.rotation for p in poses]), tolerance))
    pieces = [(states[k], states[k + 1], lower[k], lower[k + 1]) for k in range(len(states) - 1)]
    if min(lower) <= 0.0:
        return False
    evaluated = len(states)
    while pieces:
        if evaluated > max_points:
            return False
        moved = np.array([motion(a, b, bounds.reach) for a, b, _, _ in pieces])
        ends = np.array([ca + cb for _, _, ca, cb in pieces])
        bad = [piece for piece, m, e in zip(pieces, moved, ends, strict=True) if e <= m]
        if not bad:
            return True
        if min(motion(a, b, bounds.reach) for a, b, _, _ in bad) < SAFETY:
            return False
        mids = [interpolate(a, b, 0.5) for a, b, _, _ in bad]
        mid_lower = bounds.lower(np.array([m.p for m in mids]),
                                 np.array([quaternion_matrix(*m.q) for m in mids]), tolerance)
        evaluated += len(mids)
        if np.any(mid_lower <= 0.0):
            return False
        pieces = [piece for (a, b, ca, cb), m, cm in zip(bad, mids, mid_lower, strict=True)
                  for piece in ((a, m, ca, float(cm)), (m, b, float(cm), cb))]
    return True


#: A proven escape: the poses and the smallest clearance bound the re-check saw [m].
Escape = tuple[tuple[Pose, ...], float]


def prove_path(obj: CageObject, bounds: ObjectBounds, poses: Sequence[Pose],
               start_clearance: float) -> Escape | None:
    """Screen the path, then re-check it (module docstring): the proven escape, or None."""
    tolerance = path_tolerance(start_clearance)
    if not screen(bounds, poses, tolerance):
        return None
    clearance, _ = recheck_poses(bounds.shape, obj, np.array([p.position for p in poses]),
                                 np.array([p.quaternion for p in poses]), tolerance,
                                 bounds.path_clearance)
    if not clearance > 0.0:
        return None
    return tuple(poses), clearance


def shortcut(bounds: ObjectBounds, poses: list[Pose], start_clearance: float) -> list[Pose]:
    """Greedy: from each kept pose jump to the farthest later pose that screens."""
    tolerance = path_tolerance(start_clearance)
    kept = [0]
    while kept[-1] < len(poses) - 1:
        i = kept[-1]
        for j in range(len(poses) - 1, i, -1):
            if j == i + 1 or screen(bounds, [poses[i], poses[j]], tolerance, max_points=4096):
                kept.append(j)
                break
    return [poses[k] for k in kept]


def poses_along(start: Pose, positions: FloatArray, rotations: FloatArray,
                whole: bool = False) -> list[Pose]:
    """Poses through (P, 3) positions whose axes follow the third columns of (P,
    3, 3) rotations as lines, each turned from the previous by the smallest
    rotation (the sign of each line chosen nearest the previous axis): the path
    of an object symmetric about its axis through a chain of cells. ``whole``:
    the orientations are the rotations themselves (an object without symmetry),
    each quaternion's sign chosen nearest the previous one."""
    out = [start]
    if whole:
        previous = np.array(start.quaternion, dtype=float)
        for p, q in zip(positions, matrix_quaternions(rotations), strict=True):
            previous = q if float(q @ previous) >= 0.0 else -q
            out.append(Pose(p, previous))
        return out
    q = np.array(start.quaternion, dtype=float)
    current = start.rotation[:, 2].copy()
    for p, n in zip(positions, rotations[:, :, 2], strict=True):
        n = n if float(n @ current) >= 0.0 else -n
        q = multiply(rotation_between(current, n), q)
        q /= np.linalg.norm(q)
        current = n
        out.append(Pose(p, q))
    return out


# --- straight slides ---------------------------------------------------------------------

def slide_directions(pose: Pose, bounds: ObjectBounds, base_angles: FloatArray | None
                     ) -> FloatArray:
    """(D, 3) unit directions to slide along: away from the hand's centre, the 26
    grid directions, and (``base_angles`` [rad] of the fingers given) through
    the hand's mirror planes, over each finger and between adjacent fingers,
    level and 45° up or down."""
    position = np.asarray(pose.position, dtype=float)
    away = position - 0.5 * (bounds.box_lo + bounds.box_hi)
    directions = [away] if np.linalg.norm(away) > SAFETY else []
    directions += list(NEIGHBOURS.astype(float))
    if base_angles is not None:
        bases = np.asarray(base_angles, dtype=float)
        for angle in np.concatenate([bases, bases + np.pi / len(bases)]):
            for rise in (0.0, 1.0, -1.0):
                directions.append(np.array([math.cos(angle), math.sin(angle), rise]))
    return np.array([d / np.linalg.norm(d) for d in directions])


#: The fractions of its length at which a straight slide is sampled.
SLIDE_SAMPLES = np.linspace(0.0, 1.0, 65)[1:]


def straight_slide(obj: CageObject, bounds: ObjectBounds, exits: Exits, pose: Pose,
                   start_clearance: float, directions: FloatArray
                   ) -> tuple[FloatArray, Escape] | None:
    """The cheap first try: a straight translation out of the hand along one of
    ``directions`` (D, 3), ending in the exit region, proven by :func:`prove_path`:
    the first direction proven and its escape, or None."""
    position = np.asarray(pose.position, dtype=float)
    # Cheap rejection, all slides at once: a slide with a sample whose clearance bound
    # is not positive cannot be proven free. Samples go from the start outwards, a
    # block at a time, so a slide into a finger costs its first block only.
    alive = np.ones(len(directions), dtype=bool)
    tolerance = path_tolerance(start_clearance)
    for block in np.split(SLIDE_SAMPLES, 8):
        todo = np.flatnonzero(alive)
        if todo.size == 0:
            return None
        samples = (position + exits.far * block[None, :, None]
                   * directions[todo, None, :]).reshape(-1, 3)
        lower = bounds.lower(samples, np.broadcast_to(pose.rotation, (len(samples), 3, 3)),
                             tolerance).reshape(len(todo), -1)
        alive[todo] = np.all(lower > 0.0, axis=1)
    for d in directions[alive]:
        end = Pose(position + exits.far * d, pose.quaternion)
        if exits.exit_direction(end) is None:
            continue
        proven = prove_path(obj, bounds, [pose, end], start_clearance)
        if proven is not None:
            return d, proven
    return None


# --- the gradient retreat ---------------------------------------------------------------

def retreat(clearance: Callable[[FloatArray, float], FloatArray],
            proven: Callable[[FloatArray, FloatArray, float], bool], start: FloatArray,
            start_clearance: float, target: float, tolerance: Callable[[float], float],
            final_tolerance: float) -> tuple[FloatArray, float]:
    """Proven-free translations up the clearance's gradient until the clearance
    reaches ``target`` [m] (at most 8; fewer when no move helps). ``clearance``
    maps (K, 3) positions and a tolerance [m] to (K,) lower bounds;
    ``proven(p, q, tolerance)`` proves the straight move p → q free;
    ``tolerance(c)`` is the accuracy of the gradient and the proof at clearance
    c, ``final_tolerance`` that of each new point's clearance. Returns the
    (P, 3) positions from the start and the clearance bound of the last."""
    points, c = [np.asarray(start, dtype=float)], start_clearance
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    step = 0.25 * target
    for _ in range(8):
        if c >= target:
            break
        here = points[-1]
        accuracy = tolerance(c)
        around = clearance(here + step * axes, accuracy)
        gradient = (around[:3] - around[3:]) / (2.0 * step)
        if np.linalg.norm(gradient) < 1e-3:
            break
        direction = gradient / np.linalg.norm(gradient)
        for length in (target, 0.5 * target, 0.25 * target):
            there = here + length * direction
            there_c = float(clearance(there[None], final_tolerance)[0])
            if there_c > c and proven(here, there, accuracy):
                points.append(there)
                c = there_c
                break
        else:
            break
    return np.array(points), c


__all__ = ["RECHECK_DEPTH", "SLIDE_SAMPLES", "ClearanceBound", "Escape", "Exits", "State",
           "clearance_bound", "interpolate", "motion", "path_tolerance", "poses_along",
           "prove_path", "recheck", "recheck_poses", "retreat", "screen", "screen_rotations",
           "shortcut", "slide_directions", "straight_slide"]
