"""Joint-space motion of the hand against a fixed object: the collision model,
how finely an edge is checked, and why that is enough.

**The motion bound.** Joint j of a finger turns every point beyond it about
an axis through joint j, at a distance of at most ``W_j = l_j + … + l_L``.
So along the straight joint-space segment from θ̄ to θ̄ + Δ every point on a
finger's axis moves at most::

    D(Δ) = Σ_j W_j |Δ_j|            [m]            (motion_bound)

(the path integral of |∂p/∂θ_j| |dθ_j| with |∂p/∂θ_j| ≤ W_j everywhere). The
palm does not move.

**Discrete edge checks (the RRTs).** An edge is cut into pieces with
``D(piece) ≤ δ`` (the *resolution*, default half the finger radius) and the
hand is checked at every cut with its finger bodies *inflated* by δ/2. Any
intermediate configuration lies within D ≤ δ/2 of one of the two nearest cuts,
so each finger capsule there lies inside the inflated capsule at that cut:
if no cut collides, the whole edge is collision-free for the true fingers.
Without inflation (the paper's geometry, :data:`PAPER`) δ < 2 r_f still
rules out a finger tunnelling through the object between two cuts (its axis
would have to move more than 2 r_f), and an undetected graze is at most δ/2
deep.

**Certified segments (approach paths).** A configuration with clearance
``d > 0`` keeps every configuration within ``D < d`` collision-free (each
capsule moves inside its own d-neighbourhood). :func:`certified_segment`
walks a segment in such steps, so it proves continuous freedom with the exact
bodies, also when the end clearance is tiny (an optimum at
``clearance_min``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision import HandObjectCollider, exact_object_pieces
from cageopt.errors import UnsupportedProblemError
from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, Torus
from cageopt.problem import Problem

#: Geometry models: certify's exact bodies, or the paper's polyhedra (Sec. VI).
EXACT, PAPER = "exact", "paper"
GEOMETRIES = (EXACT, PAPER)

#: Disk default height as a fraction of the first link (see :func:`default_pose`).
DISK_HEIGHT_PER_LINK = 0.8


def default_pose(problem: Problem) -> Pose:
    """The object's pose for the RRT baseline: the problem's fixed pose, else
    a documented default, with the problem's orientation.

    The paper keeps the object fixed relative to the palm (Sec. V) but never
    says where. Defaults, centred on the palm axis:

    * sphere: lowest point one finger radius above the palm (centre at
      ``r + r_f``);
    * ring (upright, Figs. 13–14): the same rule, centre at
      ``R_core + d_ring/2 + r_f``, so the ring stands on the palm side, its
      lower tube crossing the fingers' plane between palm and fingertips (not
      hung around the segment palm from below — as in
      :func:`cageopt.placement.place_object`);
    * disk (parallel to the palm): height ``0.8 l_1`` — below the first
      links' reach, so the fingers can pass the rim and close over it.

    For the paper's own configurations ``place_object`` puts the sphere at
    0.107 m, the disk at 0.066 m and the ring at 0.217 m; the optimiser
    chooses its own placement (pass that one when comparing paths).
    """
    fixed = problem.fixed_pose
    if fixed is not None:
        return fixed
    obj, hand = problem.object, problem.paper_hand("plan")
    if isinstance(obj, Sphere):
        height = obj.radius + hand.finger_radius
    elif isinstance(obj, Disk):
        height = DISK_HEIGHT_PER_LINK * float(hand.link_lengths[0])
    elif isinstance(obj, Torus):
        height = obj.core_radius + 0.5 * obj.tube_diameter + hand.finger_radius
    else:
        raise UnsupportedProblemError(
            f"object.shape: no default placement for {type(obj).__name__}; give object.position")
    return Pose(np.array([0.0, 0.0, height]), problem.orientation)


def motion_weights(hand: Hand) -> FloatArray:
    """(L,) lever arms W_j = l_j + … + l_L [m/rad] of the motion bound."""
    return np.cumsum(hand.link_lengths[::-1])[::-1].copy()


def motion_bound(weights: FloatArray, delta: FloatArray) -> float:
    """D(Δ) = Σ_j W_j |Δ_j| [m]: the most any finger-axis point moves along the
    joint-space segment Δ (L,) [rad]."""
    return float(np.abs(delta) @ weights)


def joints_batch(hand: Hand, thetas: FloatArray) -> FloatArray:
    """(M, N, L+1, 3) joint positions [m] of (M, L) configurations [rad]
    (:meth:`Hand.joint_positions`, vectorised)."""
    thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
    psi = np.cumsum(thetas, axis=1)
    rho = hand.palm_radius + np.concatenate(
        [np.zeros((len(thetas), 1)), np.cumsum(hand.link_lengths * np.cos(psi), axis=1)], axis=1)
    z = np.concatenate(
        [np.zeros((len(thetas), 1)), np.cumsum(hand.link_lengths * np.sin(psi), axis=1)], axis=1)
    u = hand.finger_directions
    joints = rho[:, None, :, None] * u[None, :, None, :]
    joints[..., 2] = z[:, None, :]
    return joints


def edge_states(start: FloatArray, end: FloatArray, weights: FloatArray, resolution: float
                ) -> FloatArray:
    """(S, L) configurations cutting the segment start→end into pieces of
    motion bound ≤ ``resolution`` [m]; the last is ``end``, ``start`` is left out."""
    pieces = max(1, math.ceil(motion_bound(weights, end - start) / resolution))
    fractions = np.arange(1, pieces + 1)[:, None] / pieces
    return start + fractions * (end - start)


def path_length(path: FloatArray) -> float:
    """Joint-space length Σ ‖θ̄_{k+1} − θ̄_k‖ of a (K, L) path [rad]."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def collider_for(problem: Problem, pose: Pose, geometry: str = EXACT, inflate: float = 0.0
                 ) -> HandObjectCollider:
    """The hand-vs-object collider for a geometry model (:data:`GEOMETRIES`)."""
    if geometry == EXACT:
        return HandObjectCollider(problem.paper_hand("plan"),
                                  exact_object_pieces(problem.object, pose),
                                  "capsule", inflate)
    if geometry == PAPER:
        from cageopt.planners.collision_models import paper_object_pieces

        return HandObjectCollider(problem.paper_hand("plan"),
                                  paper_object_pieces(problem.object, pose),
                                  "cylinder", inflate)
    raise ValueError(f"geometry must be one of {', '.join(GEOMETRIES)}; got {geometry!r}")


class Collider(Protocol):
    """The state-validity test of the hand against a fixed object
    (:class:`~cageopt.collision.HandObjectCollider`, or a mesh's
    :class:`~cageopt.collision.MeshHandCollider`).

    Attributes:
        states: configurations checked so far; pair_queries: distance queries.
    """

    states: int
    pair_queries: int

    def clearance(self, joints: FloatArray) -> float:
        """A lower bound on the distance [m] between the hand at (N, L+1, 3)
        joints and the object (exact bodies, uninflated); ≤ 0 when they may touch."""

    def collides(self, joints: FloatArray) -> bool:
        """Whether the hand at (N, L+1, 3) joints, fingers inflated, may touch."""

    def first_collision(self, joints: FloatArray) -> int:
        """The first of (M, N, L+1, 3) configurations that collides, or −1."""


#: Queries of :func:`certified_segment`'s walk after which it looks ahead for a collision.
SCAN_AFTER = 32


@dataclass(frozen=True)
class SegmentCheck:
    """Result of :func:`certified_segment`.

    Attributes:
        free: whether the whole segment is proven collision-free.
        min_clearance: smallest clearance at the configurations visited [m].
        queries: clearance queries made.
    """

    free: bool
    min_clearance: float
    queries: int


def certified_segment(collider: Collider, hand: Hand, weights: FloatArray,
                      start: FloatArray, end: FloatArray, *, max_queries: int = 5000,
                      end_clearance: float | None = None) -> SegmentCheck:
    """Prove the straight segment start→end collision-free, or fail
    (:func:`certified_walk` with the paper hand's motion bound;
    ``collider`` must be uninflated, with the exact bodies)."""
    return certified_walk(lambda theta: collider.clearance(joints_batch(hand, theta[None])[0]),
                          lambda delta: motion_bound(weights, delta), hand.finger_radius,
                          start, end, max_queries=max_queries, end_clearance=end_clearance)


#: A configuration θ̄ [rad] ↦ a lower bound on its clearance [m] (≤ 0: may touch).
Clearance = Callable[[FloatArray], float]
#: A joint-space step Δ [rad] ↦ the most any body point moves along it [m].
MotionBound = Callable[[FloatArray], float]


def certified_walk(clearance: Clearance, bound: MotionBound, scan_step: float,
                   start: FloatArray, end: FloatArray, *, max_queries: int = 5000,
                   end_clearance: float | None = None) -> SegmentCheck:
    """Prove the straight segment start→end collision-free, or fail, for any
    hand whose bodies move at most ``bound(Δ)`` [m] along a step Δ.

    From a configuration of clearance d the next one is taken at motion bound
    0.99·d (see the module docstring); the walk ends when the rest of the
    segment lies within the end's own certified neighbourhood. Fails on a
    configuration with d ≤ 0 or after ``max_queries`` clearance queries (a
    segment that grazes the object that closely is treated as blocked).

    A walk towards a collision creeps up to it in ever shorter steps (each is
    the clearance left) and would spend its whole budget there: after
    :data:`SCAN_AFTER` queries the rest of the segment is looked at once, at
    cuts ``scan_step`` [m] of motion apart, and a cut of clearance ≤ 0 ends it.
    """
    start, end = np.asarray(start, float), np.asarray(end, float)
    total = bound(end - start)
    if end_clearance is None:
        end_clearance = clearance(end)
    queries = 1
    if end_clearance <= 0.0:
        return SegmentCheck(False, end_clearance, queries)
    lowest, fraction = end_clearance, 0.0
    while queries < max_queries:
        here = start + fraction * (end - start)
        gap = clearance(here)
        queries += 1
        lowest = min(lowest, gap)
        if queries == SCAN_AFTER and gap > 0.0:
            pieces = max(1, math.ceil(bound(end - here) / scan_step))
            for cut in here + (np.arange(1, pieces)[:, None] / pieces) * (end - here):
                queries += 1
                ahead = clearance(cut)
                if ahead <= 0.0:
                    return SegmentCheck(False, min(lowest, ahead), queries)
        if gap <= 0.0:
            return SegmentCheck(False, lowest, queries)
        if (1.0 - fraction) * total < 0.99 * (gap + end_clearance):
            return SegmentCheck(True, lowest, queries)
        fraction += 0.99 * gap / total
    return SegmentCheck(False, lowest, queries)


def certified_path(collider: Collider, hand: Hand, path: FloatArray,
                   max_queries: int = 5000) -> SegmentCheck:
    """:func:`certified_segment` over every edge of a (K, L) path."""
    weights = motion_weights(hand)
    return certified_walk_path(
        lambda theta: collider.clearance(joints_batch(hand, theta[None])[0]),
        lambda delta: motion_bound(weights, delta), hand.finger_radius, path, max_queries)


def certified_walk_path(clearance: Clearance, bound: MotionBound, scan_step: float,
                        path: FloatArray, max_queries: int = 5000) -> SegmentCheck:
    """:func:`certified_walk` over every edge of a (K, C) path [rad]."""
    path = np.asarray(path, dtype=float)
    lowest = clearance(path[0])
    queries = 1
    if lowest <= 0.0:
        return SegmentCheck(False, lowest, queries)
    for a, b in itertools.pairwise(path):
        check = certified_walk(clearance, bound, scan_step, a, b, max_queries=max_queries)
        queries += check.queries
        lowest = min(lowest, check.min_clearance)
        if not check.free:
            return SegmentCheck(False, lowest, queries)
    return SegmentCheck(True, lowest, queries)
