"""An escape planner for a rigid object in SE(3): RRT-Connect (Kuffner & LaValle
2000) with python-fcl, and a dense re-check with distances of our own.

Poses are (position, unit quaternion); the distance between two poses is
``δ = |Δp| + ρ φ``, ρ the object's radius about its origin and φ the rotation
angle between them: a bound on how far any object point moves along the
interpolation (positions linear, orientations by slerp).

**Why the resolution is enough.** Collision checks use the object grown by
``ε/2`` (:func:`cageopt.collision.grown_object_body`), with ε the resolution —
by default half the finger radius, and never more than the start's clearance
(nor less than a quarter of the resolution). An edge is checked every ε of
point motion. A check that passes means a clearance above ε/2 at that pose;
between two such poses no object point is farther than ε/2 from where it was
at one of them, so the clearance stays positive along the whole edge: nothing
— not a finger of radius r_f ≥ 2ε, nor a gap narrower than ε — is jumped over.
That argument rests on fcl and on the ring mesh containing the ring, so it is
not trusted: the path is re-checked.

**The re-check** (:func:`recheck`) uses :mod:`.geometry` only (no fcl):
between two poses whose clearance lower bounds c_a, c_b satisfy
``c_a + c_b > δ``, every intermediate pose is collision-free, since each point
moves by s·δ from one end and (1 − s)·δ from the other. Segments where this
fails are bisected until it holds (or the depth limit refuses the path).

The goal is the region outside the hand's bounding ball grown by ρ, where the
object cannot touch the hand; the goal tree grows from poses on its boundary.
A start in near-contact (clearance below ε/2) first backs off along the
clearance's gradient by proven-free translations. Finding nothing within the
budget proves nothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import collides, grown_object_body, hand_bodies
from cageopt.geometry.distances import circle_samples, samples_for
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.rotations import random_quaternions, rotation_angle, slerp
from cageopt.hand import Hand
from cageopt.objects import CageObject, Disk, Pose, Sphere, SweptCircleRing, Torus

_TRAPPED, _ADVANCED, _REACHED, _PARTIAL = 0, 1, 2, 3
#: Bisection depth of the dense re-check (2^24 pieces per segment at most).
RECHECK_DEPTH = 24


def clearance_bound(shape: HandShape, obj: CageObject, pose: Pose, tolerance: float) -> float:
    """A lower bound [m] on the object–hand clearance at ``pose``, at most about
    ``tolerance`` [m] below the true one, from :mod:`.geometry` only."""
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


@dataclass(frozen=True)
class _State:
    p: FloatArray
    q: FloatArray

    def pose(self) -> Pose:
        return Pose(self.p, self.q)


def _interpolate(a: _State, b: _State, s: float) -> _State:
    return _State(a.p + s * (b.p - a.p), slerp(a.q, b.q, s))


def _motion(a: _State, b: _State, rho: float) -> float:
    """δ [m]: a bound on how far any object point moves from a to b."""
    return float(np.linalg.norm(b.p - a.p)) + rho * float(rotation_angle(a.q, b.q[None])[0])


class _Tree:
    """An RRT: states in growing arrays, and parent indices."""

    def __init__(self, roots: list[_State]) -> None:
        self.p = np.array([s.p for s in roots], dtype=float)
        self.q = np.array([s.q for s in roots], dtype=float)
        self.parent = [-1] * len(roots)
        self.size = len(roots)

    def add(self, state: _State, parent: int) -> int:
        if self.size == len(self.p):
            self.p = np.concatenate([self.p, np.empty_like(self.p)])
            self.q = np.concatenate([self.q, np.empty_like(self.q)])
        self.p[self.size], self.q[self.size] = state.p, state.q
        self.parent.append(parent)
        self.size += 1
        return self.size - 1

    def nearest(self, state: _State, rho: float) -> int:
        p, q = self.p[:self.size], self.q[:self.size]
        cost = np.linalg.norm(p - state.p, axis=1) + rho * rotation_angle(state.q, q)
        return int(np.argmin(cost))

    def state(self, k: int) -> _State:
        return _State(self.p[k].copy(), self.q[k].copy())

    def branch(self, k: int) -> list[_State]:
        """States from the root to node k."""
        chain = []
        while k >= 0:
            chain.append(self.state(k))
            k = self.parent[k]
        return chain[::-1]


@dataclass(frozen=True)
class Se3Result:
    """Outcome of :func:`plan_escape`.

    Attributes:
        found: an escape path was found and passed the dense re-check.
        path: object poses from the start to outside the hand (empty unless found).
        path_clearance: smallest clearance lower bound at the re-check's poses [m].
        resolution: ε, the largest point motion between collision checks [m].
        start_clearance: clearance lower bound of the start pose [m].
        iterations: RRT-Connect iterations run.
        nodes: (start tree, goal tree) sizes.
        collision_checks: poses checked with fcl.
        recheck_evaluations: clearance bounds computed by the dense re-check.
        recheck_failed: a planner path the re-check refused (then not ``found``).
        interrupted: stopped by Ctrl-C (what was found so far is kept).
        time_s: wall time [s].
    """

    found: bool
    path: tuple[Pose, ...]
    path_clearance: float | None
    resolution: float
    start_clearance: float
    iterations: int
    nodes: tuple[int, int]
    collision_checks: int
    recheck_evaluations: int
    recheck_failed: bool
    interrupted: bool
    time_s: float


class _Planner:
    def __init__(self, hand: Hand, theta: FloatArray, obj: CageObject, grow: float,
                 resolution: float, rng: np.random.Generator) -> None:
        self.bodies = hand_bodies(hand, hand.joint_positions(theta))
        self.model = grown_object_body(obj, grow)
        self.shape = HandShape.of(hand, theta)
        self.rho = obj.reach
        self.eps = resolution
        self.step = max(4.0 * resolution, 0.25 * self.rho)
        self.rng = rng
        self.hub, reach = self.shape.bounding_sphere()
        self.escape_radius = reach + self.rho + resolution
        self.checks = 0

    def free(self, state: _State) -> bool:
        self.checks += 1
        return not collides(self.bodies, self.model, Pose(state.p, state.q))

    def edge_free(self, a: _State, b: _State) -> bool:
        return self.free_part(a, b) == 1.0

    def free_part(self, a: _State, b: _State) -> float:
        """The largest s (a multiple of the check spacing) such that the edge
        from a to its point at s is free: 1 for a free edge."""
        count = max(1, math.ceil(_motion(a, b, self.rho) / self.eps))
        for k in range(1, count + 1):
            if not self.free(_interpolate(a, b, k / count)):
                return (k - 1) / count
        return 1.0

    def escaped(self, state: _State) -> bool:
        return float(np.linalg.norm(state.p - self.hub)) > self.escape_radius

    def sample(self) -> _State:
        box = self.escape_radius + self.step
        return _State(self.hub + self.rng.uniform(-box, box, 3),
                      random_quaternions(self.rng, 1)[0])

    def extend(self, tree: _Tree, target: _State) -> tuple[int, int]:
        near = tree.nearest(target, self.rho)
        start = tree.state(near)
        gap = _motion(start, target, self.rho)
        status = _REACHED
        if gap > self.step:
            target, status = _interpolate(start, target, self.step / gap), _ADVANCED
        part = self.free_part(start, target)
        if part == 1.0:
            return status, tree.add(target, near)
        if part * gap < self.eps:
            return _TRAPPED, -1
        # Keep the free part of the edge: the tree creeps along obstacles
        # (it helps in narrow passages).
        return _PARTIAL, tree.add(_interpolate(start, target, part), near)

    def connect(self, tree: _Tree, target: _State) -> tuple[int, int]:
        while True:
            status, node = self.extend(tree, target)
            if status != _ADVANCED:
                return status, node


def plan_escape(hand: Hand, theta: FloatArray, obj: CageObject, start: Pose, *,
                resolution: float, budget: int, seed: int = 0,
                progress: Callable[[str], None] | None = None) -> Se3Result:
    """Look for an escape of ``obj`` from ``start`` with the hand at θ̄ (L,) [rad].

    Args:
        resolution: ε [m], the largest point motion between collision checks
            (shrunk to the start's clearance when that is smaller).
        budget: RRT-Connect iterations.
        seed: of the random sampler.
        progress: called with a line of text every few hundred iterations.
    """
    began = time.perf_counter()
    theta = np.asarray(theta, dtype=float)
    shape = HandShape.of(hand, theta)
    rho = obj.reach
    start_state = _State(np.array(start.position, float), np.array(start.quaternion, float))
    start_c = -math.inf
    for tolerance in (resolution / 8.0, resolution / 800.0, 1e-6):  # tighter near contact
        start_c = clearance_bound(shape, obj, start, tolerance)
        if start_c > 0.0:
            break
    if start_c <= 0.0:  # touching or penetrating: nothing to plan from
        return Se3Result(False, (), None, resolution, start_c, 0, (0, 0), 0, 0, False, False,
                         time.perf_counter() - began)
    # Near contact the planner's grown model would collide at once: back off first.
    prefix, root_c = _retreat(shape, obj, start_state, start_c, rho, resolution)
    root = prefix[-1]
    # Steps no finer than a quarter of the resolution (else a wedged start costs a
    # fortune); near the root the planner's checks are then no guarantee, but
    # the re-check below is.
    eps = max(min(resolution, root_c), 0.25 * resolution)
    planner = _Planner(hand, theta, obj, 0.5 * eps, eps, np.random.default_rng(seed))
    directions = np.concatenate([np.eye(3), -np.eye(3)])
    goal_roots = [_State(planner.hub + (planner.escape_radius + eps) * d, root.q.copy())
                  for d in directions]
    trees = (_Tree([root]), _Tree(goal_roots))
    path: list[_State] | None = None
    interrupted, iterations = False, 0
    try:
        if planner.escaped(root):
            path = [root]
        while path is None and iterations < budget:
            iterations += 1
            grow, other = (trees if iterations % 2 else trees[::-1])
            status, node = planner.extend(grow, planner.sample())
            if status == _TRAPPED:
                continue
            new = grow.state(node)
            if grow is trees[0] and planner.escaped(new):
                path = trees[0].branch(node)
                break
            status, joint = planner.connect(other, new)
            if status == _REACHED:
                start_side = trees[0].branch(node if grow is trees[0] else joint)
                goal_side = trees[1].branch(joint if grow is trees[0] else node)
                path = start_side + goal_side[::-1][1:]
            if progress is not None and iterations % 250 == 0:
                progress(f"RRT-Connect: {iterations}/{budget} iterations, trees "
                         f"{trees[0].size}+{trees[1].size} nodes")
    except KeyboardInterrupt:
        interrupted = True
    nodes = (trees[0].size, trees[1].size)
    if path is None:
        return Se3Result(False, (), None, eps, start_c, iterations, nodes, planner.checks, 0,
                         False, interrupted, time.perf_counter() - began)
    # Leave radially (orientation kept) to well outside the escape region.
    last = path[-1]
    away = last.p - planner.hub
    away = away / max(float(np.linalg.norm(away)), 1e-12)
    path.append(_State(planner.hub + away * 1.5 * (planner.escape_radius + eps), last.q))
    path = _shortcut(planner, path)
    # The retreat was proven with tighter bounds; the rest is re-checked here.
    clearance, evaluations = recheck(shape, obj, path, rho, eps / 8.0)
    ok = clearance > 0.0
    clearance = min(clearance, start_c)
    full = prefix[:-1] + path
    return Se3Result(ok, tuple(s.pose() for s in full) if ok else (), clearance if ok else None,
                     eps, start_c, iterations, nodes, planner.checks, evaluations, not ok,
                     interrupted, time.perf_counter() - began)


def _retreat(shape: HandShape, obj: CageObject, start: _State, start_c: float, rho: float,
             resolution: float) -> tuple[list[_State], float]:
    """Proven-free translations up the clearance's gradient until the clearance
    reaches half the resolution (at most 8; fewer when no move helps): the states
    from the start, and the clearance bound of the last."""
    states, c = [start], start_c
    axes = np.concatenate([np.eye(3), -np.eye(3)])
    target = 0.5 * resolution
    for _ in range(8):
        if c >= target:
            break
        here = states[-1]
        tolerance = max(min(resolution / 8.0, c / 4.0), 1e-6)
        step = 0.25 * target
        around = np.array([clearance_bound(shape, obj, Pose(here.p + step * a, here.q), tolerance)
                           for a in axes])
        gradient = (around[:3] - around[3:]) / (2.0 * step)
        if np.linalg.norm(gradient) < 1e-3:
            break
        direction = gradient / np.linalg.norm(gradient)
        for length in (target, 0.5 * target, 0.25 * target):
            there = _State(here.p + length * direction, here.q)
            value, _ = recheck(shape, obj, [here, there], rho, tolerance)
            there_c = clearance_bound(shape, obj, there.pose(), resolution / 8.0)
            if value > 0.0 and there_c > c:
                states.append(there)
                c = there_c
                break
        else:
            break
    return states, c


def _shortcut(planner: _Planner, path: list[_State], attempts: int = 60) -> list[_State]:
    """Random shortcuts (checked like planner edges) between path states."""
    for _ in range(attempts):
        if len(path) < 3:
            break
        i, j = sorted(planner.rng.choice(len(path), size=2, replace=False))
        if j - i < 2:
            continue
        if planner.edge_free(path[i], path[j]):
            path = path[:i + 1] + path[j:]
    return path


#: A lower bound [m] on the object–hand clearance at a pose, at most about the
#: given tolerance [m] below the true one.
ClearanceBound = Callable[[Pose, float], float]


def recheck(shape: HandShape, obj: CageObject, path: list[_State], rho: float,
            tolerance: float, clearance: ClearanceBound | None = None) -> tuple[float, int]:
    """Dense re-check of a path (see the module docstring): the smallest
    clearance bound at the checked poses [m], or −inf when some segment could
    not be proven free; and the number of clearance bounds computed. The
    bounds are at most about ``tolerance`` [m] below the true clearances.
    ``clearance`` replaces :func:`clearance_bound` (objects it does not know,
    e.g. meshes); ``rho`` must bound every object point's distance from its origin."""
    count = 0

    def bound(state: _State) -> float:
        nonlocal count
        count += 1
        pose = Pose(state.p, state.q)
        if clearance is not None:
            return clearance(pose, tolerance)
        value = clearance_bound(shape, obj, pose, tolerance)
        if value <= 2.0 * tolerance:  # close to contact: a tighter bound
            value = clearance_bound(shape, obj, pose, max(tolerance / 100.0, 1e-6))
        return value

    def certify_segment(a: _State, b: _State, ca: float, cb: float, depth: int) -> float:
        if ca + cb > _motion(a, b, rho):
            return min(ca, cb)
        if depth >= RECHECK_DEPTH:
            return -math.inf
        m = _interpolate(a, b, 0.5)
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
    the path (poses interpolated linearly and by slerp) could not be proven
    collision-free, and the number of clearance evaluations."""
    path = [_State(np.asarray(p, float), np.asarray(q, float) / np.linalg.norm(q))
            for p, q in zip(positions, quaternions, strict=True)]
    return recheck(shape, obj, path, obj.reach if rho is None else rho, tolerance,
                   clearance)
