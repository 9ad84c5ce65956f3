"""The smallest distances the certificate uses: the hand against the object
(:func:`clearance`, :func:`clearance_function` for many positions at once) and
the hand against itself (:func:`self_clearance`).

Each measures all swept-sphere pairs in one array operation
(:func:`~cageopt.collision.bodies.segment_distances`) and asks fcl only for
the pairs whose lower bound (the palm's plane, the disk's plane) does not
already put them beyond the nearest pair: the same minimum as measuring every
pair (:func:`pair_distances`), several times faster.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cageopt._validate import FloatArray
from cageopt.collision.bodies import (
    CONTACT_TOL,
    THIN,
    Bodies,
    Body,
    SweptSphere,
    distance,
    hand_bodies,
    object_bodies,
    object_segments,
    segment_distances,
)
from cageopt.hand import AnyHand
from cageopt.objects import CageObject, Disk, Pose


def _as_bodies(bodies: list[Body]) -> Bodies:
    return bodies if isinstance(bodies, Bodies) else Bodies(bodies)


def pair_distances(pairs: list[tuple[Body, Body]]) -> FloatArray:
    """(n,) signed distances [m] of body pairs: exact (vectorised) for two swept
    spheres, fcl otherwise."""
    out = np.empty(len(pairs))
    swept = [k for k, (a, b) in enumerate(pairs) if a.swept is not None and b.swept is not None]
    if swept:
        ends = [(pairs[k][0].swept, pairs[k][1].swept) for k in swept]
        stack = [np.array([getattr(x, part) for x, _ in ends]) for part in ("start", "end")]
        other = [np.array([getattr(y, part) for _, y in ends]) for part in ("start", "end")]
        radii = np.array([x.radius + y.radius for x, y in ends])  # type: ignore[union-attr]
        out[swept] = segment_distances(stack[0], stack[1], other[0], other[1]) - radii
    for k, (a, b) in enumerate(pairs):
        if a.swept is None or b.swept is None:
            out[k] = distance(a.obj, b.obj)
    return out


def _lowest(swept: SweptSphere) -> float:
    """The lowest z of a swept sphere [m]."""
    return min(float(swept.start[2]), float(swept.end[2])) - swept.radius


def _bound(a: Body, b: Body, plane: tuple[FloatArray, FloatArray] | None = None) -> float:
    """A lower bound on the distance [m] of two bodies, at least one of which is
    not a swept sphere (so fcl would measure it); -inf when none is known.
    The polygon palm lies in z ≤ 0, so a swept sphere is at least its lowest z
    from it; ``plane`` (point, unit normal) is a thin disk's, which a swept
    sphere wholly on one side is at least its distance from."""
    palm, other = (a, b) if a.finger < 0 and a.swept is None else (b, a)
    if palm.finger < 0 and palm.swept is None and other.swept is not None and plane is None:
        return _lowest(other.swept)
    if plane is not None:
        swept = a.swept if a.swept is not None else b.swept
        if swept is None:
            return -np.inf
        centre, normal = plane
        s1 = float(normal @ (swept.start - centre))
        s2 = float(normal @ (swept.end - centre))
        if s1 * s2 > 0.0:
            return min(abs(s1), abs(s2)) - swept.radius - THIN
    return -np.inf


def _fill_by_bound(gaps: FloatArray, todo: list[int], pair: Callable[[int], tuple[Body, Body]],
                   plane: tuple[FloatArray, FloatArray] | None = None) -> None:
    """Measure with fcl the pairs ``todo`` (positions in ``gaps``) that can be
    the smallest of ``gaps``: in order of :func:`_bound`, stopping when the next
    bound is above the smallest gap so far (and above :data:`CONTACT_TOL`, so
    that no skipped pair would have been reported as contact); the skipped ones
    are +inf. The smallest gap, and its first position, are those of measuring
    every pair."""
    bounds = [_bound(*pair(k), plane) for k in todo]
    gaps[todo] = np.inf
    smallest = float(np.min(gaps)) if len(gaps) else np.inf
    for bound, k in sorted(zip(bounds, todo, strict=True), key=lambda item: item[0]):
        if bound > smallest and bound >= CONTACT_TOL:
            break
        a, b = pair(k)
        gaps[k] = distance(a.obj, b.obj)
        smallest = min(smallest, gaps[k])


def clearance(hand: AnyHand, joints: FloatArray, obj: CageObject, pose: Pose,
              bodies: list[Body] | None = None) -> tuple[float, str]:
    """Smallest signed distance between the object and any hand body [m], and
    the name of that body. ``bodies``: the hand's bodies at ``joints``, when the
    caller already has them (:func:`hand_bodies`).

    The same numbers as :func:`pair_distances` over every (hand body, object
    piece) pair, with the swept-sphere pairs computed as one array operation."""
    bodies = hand_bodies(hand, joints) if bodies is None else _as_bodies(bodies)
    segments = object_segments(obj, pose)
    pieces: list[Body] = []
    if segments is None:  # e.g. the disk: every pair by fcl (those that can be nearest)
        pieces = object_bodies(obj, pose)
        gaps = np.empty((len(bodies), len(pieces)))
        plane = ((np.asarray(pose.position, float), pose.rotation[:, 2])
                 if isinstance(obj, Disk) else None)
        _fill_by_bound(gaps.reshape(-1), list(range(gaps.size)),
                       lambda k: (bodies[k // len(pieces)], pieces[k % len(pieces)]), plane)
    else:
        a, b, r = segments
        starts, ends, radii, index = bodies.arrays
        count = len(a)
        gaps = np.empty((len(bodies), count))
        if len(index):
            gaps[index] = (segment_distances(
                np.repeat(starts, count, axis=0), np.repeat(ends, count, axis=0),
                np.tile(a, (len(index), 1)), np.tile(b, (len(index), 1))).reshape(-1, count)
                - (radii[:, None] + r[None, :]))
        fcl_rows = [k for k, body in enumerate(bodies) if body.swept is None]  # the polygon palm
        if fcl_rows:
            pieces = object_bodies(obj, pose)
            todo = [k * count + j for k in fcl_rows for j in range(count)]
            _fill_by_bound(gaps.reshape(-1), todo,
                           lambda k: (bodies[k // count], pieces[k % count]))
    best = int(np.argmin(gaps))  # row-major: the first body at the smallest gap
    return float(gaps.flat[best]), bodies[best // gaps.shape[1]].name


def clearance_function(hand: AnyHand, joints: FloatArray, obj: CageObject, quaternion: FloatArray,
                       bodies: list[Body] | None = None) -> Callable[[FloatArray], FloatArray]:
    """``gaps(positions)``: (H,) the :func:`clearance` [m] of the object with
    orientation ``quaternion`` (4,) centred at each of (H, 3) ``positions``
    [m], against the hand at ``joints`` — the same numbers, with every swept
    pair of every position in one array operation (for placement scans)."""
    bodies = hand_bodies(hand, joints) if bodies is None else _as_bodies(bodies)
    origin = object_segments(obj, Pose(np.zeros(3), quaternion))
    starts, ends, radii, index = bodies.arrays
    fcl_bodies = [k for k, body in enumerate(bodies) if body.swept is None]
    if origin is None or not len(index):
        return lambda positions: np.array(
            [clearance(hand, joints, obj, Pose(p, quaternion), bodies)[0] for p in positions])
    a0, b0, r = origin
    count, links = len(a0), len(index)
    # Every (hand body, object piece) row, hand-major as in clearance().
    hand_a, hand_b = np.repeat(starts, count, axis=0), np.repeat(ends, count, axis=0)
    grown = (radii[:, None] + r[None, :]).reshape(-1)

    def gaps(positions: FloatArray) -> FloatArray:
        positions = np.atleast_2d(np.asarray(positions, dtype=float))
        a = a0[None] + positions[:, None]  # as Pose.apply: (R · 0 + 0) + p = p exactly
        b = b0[None] + positions[:, None]
        a = np.broadcast_to(a[:, None], (len(positions), links, count, 3)).reshape(-1, 3)
        b = np.broadcast_to(b[:, None], (len(positions), links, count, 3)).reshape(-1, 3)
        rows = len(positions)
        swept = (segment_distances(np.tile(hand_a, (rows, 1)), np.tile(hand_b, (rows, 1)), a, b)
                 - np.tile(grown, rows)).reshape(rows, -1).min(axis=1)
        for k in fcl_bodies:  # e.g. the polygon palm: fcl, one position at a time
            for h, p in enumerate(positions):
                pieces = object_bodies(obj, Pose(p, quaternion))
                swept[h] = min(swept[h], min(distance(bodies[k].obj, q.obj) for q in pieces))
        return swept

    return gaps


@dataclass(frozen=True)
class SelfClearance:
    """Hand self-collision at one configuration.

    Attributes:
        distance: smallest signed distance over the body pairs that must not
            touch [m] (+inf when there are none).
        pair: names of the two bodies at that distance.
        tip_contact: whether fingertip bodies of different fingers touch; their
            last links may then overlap (docs/reference.md, item 3) and are not
            counted in ``distance``.
    """

    distance: float
    pair: tuple[str, str]
    tip_contact: bool


@lru_cache(maxsize=256)
def _checked_indices(layout: tuple[tuple[int, int], ...], last: int,
                     tips_touch: frozenset[tuple[int, int]]) -> tuple[FloatArray, FloatArray]:
    """Positions (i, j), i < j, of the body pairs self-collision checks, for bodies
    with these (finger, link) numbers; ``last``: the fingertip link's number."""
    pairs = []
    for i, (finger_a, link_a) in enumerate(layout):
        for j in range(i + 1, len(layout)):
            finger_b, link_b = layout[j]
            if finger_a < 0:  # palm against links beyond the first (link 1 is mounted on it)
                keep = link_b >= 1
            elif finger_a == finger_b:
                keep = abs(link_a - link_b) >= 2
            else:
                keep = not (link_a == link_b == last and (finger_a, finger_b) in tips_touch)
            if keep:
                pairs.append((i, j))
    first, second = (np.array(side, dtype=int) for side in zip(*pairs, strict=True)) if pairs else (
        np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    first.flags.writeable = second.flags.writeable = False  # shared by every caller
    return first, second


def self_clearance(hand: AnyHand, joints: FloatArray, bodies: list[Body] | None = None
                   ) -> SelfClearance:
    """Self-collision of the hand at (N, L+1, 3) joint positions [m]: fingers
    against fingers (non-adjacent links of one finger, any links of two
    fingers) and fingers against the palm. ``bodies`` as for :func:`clearance`.

    The same numbers as :func:`pair_distances` over those pairs, with the
    swept-sphere pairs computed as one array operation."""
    tips = joints[:, -1]
    touching = 2.0 * hand.finger_radius + 1e-12
    tips_touch = frozenset(
        (a, b)
        for a in range(hand.fingers)
        for b in range(a + 1, hand.fingers)
        if np.linalg.norm(tips[a] - tips[b]) <= touching
    )
    bodies = hand_bodies(hand, joints) if bodies is None else _as_bodies(bodies)
    first, second = _checked_indices(tuple((b.finger, b.link) for b in bodies),
                                     hand.links - 1, tips_touch)
    if not len(first):
        return SelfClearance(float("inf"), ("", ""), bool(tips_touch))
    starts, ends, radii, index = bodies.arrays
    position = np.full(len(bodies), -1)
    position[index] = np.arange(len(index))
    pa, pb = position[first], position[second]
    swept = (pa >= 0) & (pb >= 0)
    gaps = np.empty(len(first))
    sa, sb = pa[swept], pb[swept]
    gaps[swept] = (segment_distances(starts[sa], ends[sa], starts[sb], ends[sb])
                   - (radii[sa] + radii[sb]))
    # Pairs with a body that is not a swept sphere (the polygon palm): fcl, for
    # those that can be the nearest.
    _fill_by_bound(gaps, [int(k) for k in np.flatnonzero(~swept)],
                   lambda k: (bodies[first[k]], bodies[second[k]]))
    best = int(np.argmin(gaps))
    return SelfClearance(float(gaps[best]), (bodies[first[best]].name, bodies[second[best]].name),
                         bool(tips_touch))
