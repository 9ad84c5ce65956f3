"""The gap score of a chain-of-bodies hand (:class:`cageopt.serial_hand.SerialHand`,
an MJCF file's) about a sphere, for the derivative-free search of
:mod:`cageopt.posture_search`: a coarse estimate of the prover's escape
threshold.

Such a hand has no neighbouring fingers joined joint to joint, so the paper's
gaps d_j have no counterpart; instead the score asks, on a grid of centres
around the problem's position (spacing h, a cube of :data:`WINDOW` radii
each side), what the prover's escape-size bracket asks:

* d(x): the distance [m] from a centre x to the hand's bodies (their cores
  less their radii, the palm face included; exact at the grid's points,
  :meth:`HandShape.sphere_clearance` of radius 0);
* B(x): the widest way out, max over grid paths from x to the window's
  boundary of the smallest d along the path (6-neighbour steps), by the
  fixed point B = max(B, min(d, max over neighbours of B)) from the boundary.

A sphere of radius r centred at x is then (on the grid) free where d(x) > r
and trapped where B(x) < r. The score of θ̄ is the best centre's

    min(r − B(x), d(x) − r − clearance_min)   [m]

among the centres with room, d(x) − r − clearance_min > :data:`ROOM` · h
(near contact every centre would score about 0, pocket or not); positive
only where the grid sees a pocket holding the sphere. Where no centre has
room, the score is the most room less 1 m, below every score with room.
The proof starts from the centre of most clearance near the best one
(:meth:`SerialScorer.centred`). It is a
heuristic (the grid misses gaps narrower than h; the window's boundary is not
the outside of the hand): only the prover's proof makes a cage.
"""

from __future__ import annotations

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry import HandShape
from cageopt.geometry.distances import point_polygon_distance, point_segment_distance
from cageopt.objects import Pose, Sphere
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand

#: The grid's half width about the problem's position, in radii of the sphere.
WINDOW = 1.5
#: Grid spacing, in radii of the sphere.
SPACING = 0.125
#: The room a centre needs beyond the clearance asked, in grid spacings.
ROOM = 0.25


def widest_way_out(distance: FloatArray) -> FloatArray:
    """B (same shape as the 3-D grid ``distance`` [m]): for each cell, the largest
    over 6-neighbour paths to the grid's boundary of the smallest ``distance``
    on the path (the boundary cells' own distance).

    The fixed point of B = max(B, min(d, B of a neighbour)), reached by sweeps
    along each axis forwards and backwards (a sweep carries a way out along a
    whole line at once, so a few rounds reach what one-step updates need a grid
    width of rounds for); B only grows, from −∞ inside, so the first round
    that changes nothing has reached it."""
    best = np.full(distance.shape, -np.inf)
    edge = np.zeros(distance.shape, dtype=bool)
    edge[[0, -1]] = edge[:, [0, -1]] = edge[:, :, [0, -1]] = True
    best[edge] = distance[edge]
    while True:
        before = best.copy()
        for axis in range(3):
            lines, walls = np.moveaxis(best, axis, 0), np.moveaxis(distance, axis, 0)
            n = len(lines)
            for i, previous in [(i, i - 1) for i in range(1, n)] + [
                    (i, i + 1) for i in range(n - 2, -1, -1)]:
                np.maximum(lines[i], np.minimum(walls[i], lines[previous]), out=lines[i])
        if np.array_equal(before, best):
            return best


class SerialScorer:
    """The gap score of one problem's serial hand and sphere (module docstring)."""

    def __init__(self, problem: Problem) -> None:
        hand, sphere = problem.hand, problem.object
        assert isinstance(hand, SerialHand) and isinstance(sphere, Sphere)
        assert problem.position is not None
        self.hand, self.radius = hand, float(sphere.radius)
        self.clearance_min = float(problem.clearance_min)
        steps = np.arange(-WINDOW, WINDOW + 1e-9, SPACING) * self.radius
        axes = [float(c) + steps for c in problem.position]
        self.shape = (len(steps),) * 3
        self.spacing = SPACING * self.radius
        self.points = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        self.evaluations = 0
        self._palm = point_polygon_distance(self.points, np.asarray(hand.palm_vertices))
        self._starts = self._ends = np.empty((0, 3))
        self._rows = np.empty((0, len(self.points)))

    def distance(self, theta: FloatArray) -> FloatArray:
        """d at the grid's points (P,) [m] at θ̄: :meth:`HandShape.sphere_clearance`
        of radius 0, term by term. A compass step moves one finger, so each capsule's
        term is kept from the last call and recomputed only where the capsule moved."""
        starts, ends, radii = self.hand.segments(theta)
        if len(starts) != len(self._starts):
            self._rows = np.empty((len(starts), len(self.points)))
            moved = np.ones(len(starts), dtype=bool)
        else:
            moved = np.any((starts != self._starts) | (ends != self._ends), axis=1)
        for k in np.flatnonzero(moved):
            self._rows[k] = point_segment_distance(self.points, starts[k], ends[k]) - radii[k]
        self._starts, self._ends = starts, ends
        return np.minimum(self._palm, self._rows.min(axis=0))

    def score(self, theta: FloatArray) -> tuple[Pose, float, float]:
        """The best centre's pose, the gap score [m] and the sphere's clearance
        there [m] at θ̄ (module docstring)."""
        self.evaluations += 1
        distance = self.distance(theta)
        way_out = widest_way_out(distance.reshape(self.shape)).reshape(-1)
        room = distance - self.radius - self.clearance_min
        roomy = room > ROOM * self.spacing
        if roomy.any():
            scores = np.where(roomy, np.minimum(self.radius - way_out, room), -np.inf)
        else:  # nowhere the sphere fits: how near it comes to fitting
            scores = room - 1.0
        best = int(np.argmax(scores))
        return (Pose(self.points[best].copy()), float(scores[best]),
                float(distance[best] - self.radius))

    def centred(self, theta: FloatArray, centre: FloatArray) -> tuple[Pose, float]:
        """The centre of most clearance within a grid step of ``centre`` (3,) [m]
        at θ̄ (a compass search over the 26 neighbour steps, halved down to
        1e-5 m) and the sphere's clearance there [m]."""
        shape = HandShape.of(self.hand, theta)
        moves = np.stack(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 3, indexing="ij"), -1).reshape(-1, 3)
        best, step = np.asarray(centre, dtype=float), 0.5 * self.spacing
        while step >= 1e-5:
            trials = best + step * moves
            near = np.linalg.norm(trials - centre, axis=1) <= self.spacing
            clearances = np.where(near, shape.sphere_clearance(trials, self.radius), -np.inf)
            k = int(np.argmax(clearances))
            if np.array_equal(trials[k], best):
                step *= 0.5
            best = trials[k]
        return Pose(best), float(shape.sphere_clearance(best[None], self.radius)[0])


__all__ = ["ROOM", "SPACING", "WINDOW", "SerialScorer", "widest_way_out"]
