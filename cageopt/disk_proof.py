"""The centre-flood certificate: a proof that a zero-thickness disk is caged.

The paper's disk conditions (15)–(17) with the centre's winding number are not
sufficient (docs/reference.md, "What the paper leaves out", item 4): the strip
between two adjacent fingers bends at every joint, and a disk can pass it
edge-on. This module proves a disk cage by another argument; it is what
:func:`cageopt.certify` uses for disks.

**The argument (face crossing, with a computed surface).** Cover space with
closed cubes of side h, one of them holding the start centre c. Call a cube
*blocked* when every disk D(q, n, r) with q in the cube and any axis n collides
with a hand body. Let U be the set of cubes reached from c's cube through
cubes that are not blocked, each sharing at least a corner with the previous
one (26-neighbours). Take any continuous collision-free motion (c(t), n(t))
from the start. The cubes its centre visits are not blocked (each contains
the free pose of that moment), and a continuous path passes from one closed
cube to one that touches it; so the centre never leaves U. If U is finite and
stays inside the ball B that contains every hand body grown by r, the centre
can never leave B: the disk is caged (and every collision-free pose reachable
from the start has its centre in U). The boundary of U is a closed surface
every point of which lies in a blocked cube: the face-crossing argument for a
surface found by the flood rather than chosen (the cage surface of
:mod:`cageopt.enclosure` does not work: for the paper's own disk θ̄ a disk
wedged in the slot between the first links, centred on that surface, is
collision-free, yet cannot be reached).

**Blocked cubes, by cells.** A cell is a cube (centre q₀, radius ρ = half its
diagonal) times a geodesic triangle of axes on the upper unit hemisphere (the
four upper faces of the octahedron, split 4-way; axes are lines, so the upper
hemisphere covers every disk). Every disk of a cell is within Hausdorff
distance Δ = ρ + 2 r sin(α/2) of the disk D₀ at its centre (q₀, n₀), α the
axis triangle's angular radius (a cap of radius < π/2 is geodesically convex):
move the centre, then rotate by at most α. The cell is blocked when D₀
penetrates a body by more than Δ:

* capsule (segment s, radius r_f): an *upper* bound of dist(D₀, s) below
  r_f − Δ leaves every disk of the cell nearer than r_f to s;
* or, when s pierces D₀ at a point x*: the penetration depth
  min_u (h_D₀(u) + h_capsule(−u)) (support functions h) is at least
  r_f + min(ρ_D, ρ_s) |ŝ · n₀|, with ρ_D = r − |x* − q₀| and ρ_s the distance
  from x* to the nearer end of s (D₀ contains the in-plane disk of radius ρ_D
  about x*, s the sub-segment of half-length ρ_s; for unit u,
  sin∠(u, n₀) + |cos∠(u, ŝ)| ≥ |ŝ · n₀|). Support functions move by at most Δ
  over the cell, so a depth above Δ leaves every disk of the cell with positive
  depth: it meets the capsule's interior;
* palm (zero thickness): at a point x* of the chord where D₀'s plane cuts the
  palm's plane, with in-disk radius ρ_D and in-palm radius ρ_P, the depth is at
  least min(ρ_D, ρ_P) |n₀ × e_z| (for unit u: |u × n₀| + |u × e_z| ≥
  |n₀ × e_z|, the triangle inequality of angles between lines).

A cube is blocked when all its cells are, splitting cells that are not (the
cube into 8 when ρ dominates Δ, else the axis triangle into 4) down to a
smallest Δ. A cube is *not* blocked as soon as a cell's centre disk is
provably collision-free, a cell stays unblocked at the smallest Δ, or the
cube needs more than 2,000 cells (calling a cube passable is always sound: it
only enlarges U). Every comparison carries 10⁻⁹ m. The hand's symmetries that
fix the start centre and the grid map blocked cubes to blocked cubes, so one
cube per orbit is classified. The bounds themselves are in
:mod:`cageopt.disk_depth`.

**The palm wall.** A disk contains its centre, so its centre never lies on
the palm polygon (that is a collision). The grid is shifted along z (by less
than h/2, so the start's cube still holds c) to make the palm's plane z = 0 a
plane of cube faces: every cube lies on one side of it. The flood does not
step from a cube above to one below (or back) when the two touch only at
points strictly inside the polygon (their common face, edge or corner, all in
z = 0). Sound: where the centre's path first leaves U, it passes from a cube
of U to a touching cube R outside U at a point common to both; if every such
step into R is barred, that point lies inside the palm polygon — a collision.
Without the wall, flat disks just above and just below the palm are both free
and the flood leaks through the palm.

**Verdicts.** Before the flood, straight slides with the start's axis are
tried (:func:`_slide_out`); a certified slide out of B is ESCAPES, a proof of
escape. PROVEN: the flood stopped inside B. REACHES_OUTSIDE: the flood
reached a cube that meets the outside of B — not a proof that the disk
escapes (a cube is passable as soon as one of its poses is free, connected to
the start or not), but no proof of a cage. UNRESOLVED: the cell budget ran
out.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cageopt._validate import FloatArray, frozen_array
from cageopt.disk_depth import BoolArray, DiskBodies, penetration, provably_free
from cageopt.geometry.grids import NEIGHBOURS, OCTANTS, PalmWall
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import octahedron_faces, split_triangles, triangle_caps
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.rotations import perpendicular_basis
from cageopt.geometry.tolerances import DEGENERATE, SAFETY
from cageopt.hand import Hand

IntArray = NDArray[np.int64]

#: Default cell budget of :func:`prove_disk_cage`.
DEFAULT_CELLS = 600_000
#: Default smallest Δ [m] of a cell, as a fraction of the flood's cube side.
FINEST_FRACTION = 0.05
#: Smallest clearance [m] and most steps of a straight slide tried before the flood.
_SLIDE_FLOOR, _SLIDE_STEPS = 1e-5, 400
#: Cells classified per numpy batch.
_BATCH = 8192
_SQRT3 = math.sqrt(3.0)


class ProofStatus(Enum):
    """Outcome of the centre-flood proof."""

    PROVEN = "proven"  #: the flood of passable cubes stays inside the hand's reach: caged
    #: the flood reached the outside: no proof (the disk may or may not escape)
    REACHES_OUTSIDE = "reaches_outside"
    UNRESOLVED = "unresolved"  #: the cell budget ran out
    #: a proof of escape: the disk slides out along a straight line (``point``:
    #: the direction), every step certified by clearances
    ESCAPES = "escapes"


_REASONS = {
    ProofStatus.PROVEN: "the disk's centre is confined to {cubes} cubes of {side:.3g} m",
    ProofStatus.REACHES_OUTSIDE: "the disk's centre may reach the outside of the hand's reach "
                                 "through cubes where a disk may be collision-free",
    ProofStatus.UNRESOLVED: "the budget of {budget} cells ran out",
    ProofStatus.ESCAPES: "the disk slides out along a straight line",
}


@dataclass(frozen=True)
class DiskProof:
    """The verdict of :func:`prove_disk_cage`, with its evidence.

    Attributes:
        status: see :class:`ProofStatus`.
        cube: side h of the flood's cubes [m].
        cubes: cubes reached (passable, the start's included).
        walls: cubes proven blocked.
        cells: cells classified.
        point: (3,) centre of the witness cube [m] (the one reaching the
            outside, or the last classified when the budget ran out), the
            unit direction of the slide for ESCAPES, or None.
        budget: the cell budget.
        time_s: wall time [s].
        component: (C, 3) int grid offsets, from the start's cube, of the cubes of
            U (PROVEN only; else None): cube o is centred at the start centre +
            (0, 0, ``lift``) + ``cube`` · o. Used for the capture region of
            ``cageopt verify``.
        lift: the grid's shift along z [m] (|lift| ≤ cube/2) that puts the
            palm's plane on cube faces (the palm wall).
    """

    status: ProofStatus
    cube: float
    cubes: int
    walls: int
    cells: int
    point: FloatArray | None
    budget: int
    time_s: float
    component: IntArray | None = field(default=None, compare=False, repr=False)
    lift: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.status, ProofStatus):
            raise TypeError(f"status must be a ProofStatus, got {self.status!r}")
        if self.point is not None:
            object.__setattr__(self, "point", frozen_array("disk_proof.point", self.point, (3,)))

    @property
    def proven(self) -> bool:
        return self.status is ProofStatus.PROVEN

    @property
    def ran_out(self) -> bool:
        """Whether the cell budget ran out before a verdict."""
        return self.status is ProofStatus.UNRESOLVED

    @property
    def reason(self) -> str:
        """One line: the outcome and, on failure, where."""
        text = _REASONS[self.status].format(cubes=self.cubes, side=self.cube,
                                            budget=self.budget)
        if self.point is not None and self.status is ProofStatus.ESCAPES:
            text += " (direction (" + ", ".join(f"{v:.4f}" for v in self.point) + "))"
        elif self.point is not None and not self.proven:
            text += " (at (" + ", ".join(f"{v:.4f}" for v in self.point) + ") m)"
        return text

    def to_json(self) -> dict[str, Any]:
        return {
            "status": self.status.value,
            "proven": self.proven,
            "reason": self.reason,
            "cube": self.cube,
            "cubes": self.cubes,
            "walls": self.walls,
            "cells": self.cells,
            "point": None if self.point is None else [float(v) for v in self.point],
            "time_s": self.time_s,
        }


# --- cells and the flood --------------------------------------------------------------------

#: (9, 3) probe points of a cube, in units of a quarter side: centre and octant centres.
_PROBE_POINTS = np.vstack([np.zeros((1, 3)), OCTANTS])
#: The centre flood's root axis cells: the octahedron's upper faces, with each
#: triangle's vertices listed from the equator (the order decides which
#: sub-cells are tried first, hence the cells a proof spends).
_ROOTS = np.roll(octahedron_faces(), -1, axis=1)


def _probe_axes(start_axis: FloatArray) -> FloatArray:
    """(13, 3) axes tried first in every cube: the start's, and tilted from it
    by 15° and 30° at six azimuths each."""
    u, v = perpendicular_basis(start_axis)
    axes = [start_axis]
    for tilt in (math.radians(15.0), math.radians(30.0)):
        for azimuth in np.arange(6) * math.pi / 3.0:
            axes.append(math.cos(tilt) * start_axis
                        + math.sin(tilt) * (math.cos(azimuth) * u + math.sin(azimuth) * v))
    return np.array(axes)


def _axis_geometry(axes: FloatArray, radius: float) -> tuple[FloatArray, FloatArray]:
    """Centre axes (M, 3) of (M, 3, 3) axis triangles and the largest motion of
    a disk point when its axis turns within them, 2 r sin(α/2) (M,) [m]."""
    normals, cosines = triangle_caps(axes)
    cosines = np.clip(cosines, -1.0, 1.0)
    return normals, radius * np.sqrt(np.maximum(2.0 - 2.0 * cosines, 0.0))


def _classify(bodies: DiskBodies, centres: FloatArray, side: float, radius: float,
              start_axis: FloatArray, finest: float, budget: list[int],
              per_cube: int = 2000) -> BoolArray:
    """(C,) whether each cube (centres (C, 3), ``side`` [m]) is blocked: every
    disk centred in it collides, whatever its axis (module docstring).
    ``budget`` ([cells left]) is decremented by the cells classified."""
    count = len(centres)
    passable = np.zeros(count, dtype=bool)
    # A cheap search for a free pose first: most cubes the flood reaches hold one.
    points = (centres[:, None] + (0.25 * side) * _PROBE_POINTS[None]).reshape(-1, 3)
    axes = _probe_axes(start_axis)
    where = np.repeat(points, len(axes), axis=0)
    normals = np.tile(axes, (len(points), 1))
    budget[0] -= len(where)
    _, gap = penetration(bodies, where, normals, radius)
    free = provably_free(where, normals, radius, gap).reshape(count, -1)
    passable |= free.any(axis=1)
    hemisphere = _ROOTS
    spent = np.zeros(count, dtype=np.int64)
    ids = np.repeat(np.arange(count), len(hemisphere))
    pending = [(ids, centres[ids], np.full(len(ids), 0.5 * side * _SQRT3),
                np.tile(hemisphere, (count, 1, 1)))]
    while pending:
        ids, where, rho, axes = pending.pop()
        keep = ~passable[ids]
        ids, where, rho, axes = ids[keep], where[keep], rho[keep], axes[keep]
        if len(ids) > _BATCH:
            pending.append((ids[_BATCH:], where[_BATCH:], rho[_BATCH:], axes[_BATCH:]))
            ids, where, rho, axes = ids[:_BATCH], where[:_BATCH], rho[:_BATCH], axes[:_BATCH]
        if not len(ids):
            continue
        budget[0] -= len(ids)
        if budget[0] < 0:
            raise _OutOfCells
        # A cube that needs too many cells is called passable (always sound:
        # the flood only grows): its cells are better spent further out.
        spent += np.bincount(ids, minlength=count)
        passable |= spent > per_cube
        keep = ~passable[ids]
        ids, where, rho, axes = ids[keep], where[keep], rho[keep], axes[keep]
        normals, turn = _axis_geometry(axes, radius)
        delta = rho + turn
        depth, gap = penetration(bodies, where, normals, radius)
        free = provably_free(where, normals, radius, gap)
        open_ = (depth <= delta + SAFETY) & ~free
        passable[ids[free]] = True
        stuck = open_ & (delta <= finest)
        passable[ids[stuck]] = True
        split = np.flatnonzero(open_ & ~stuck & ~passable[ids])
        if not split.size:
            continue
        by_cube = rho[split] >= turn[split]
        cube, axis = split[by_cube], split[~by_cube]
        if cube.size:
            offsets = (rho[cube] / (2.0 * _SQRT3))[:, None, None] * OCTANTS[None]
            children = (where[cube][:, None] + offsets).reshape(-1, 3)
            pending.append((np.repeat(ids[cube], 8), children, np.repeat(0.5 * rho[cube], 8),
                            np.repeat(axes[cube], 8, axis=0)))
        if axis.size:
            pending.append((np.repeat(ids[axis], 4), np.repeat(where[axis], 4, axis=0),
                            np.repeat(rho[axis], 4), split_triangles(axes[axis])))
    return ~passable


def _symmetry(fingers: int, centre: FloatArray) -> Any:
    """``canonical(offsets)``: (C, 3) integer grid offsets from the start's cube
    mapped to one representative of their orbit under the hand's symmetries
    that fix the start centre and map the grid to itself — the reflection
    y → −y (every hand), x → −x (N even), x ↔ y (N divisible by 4). The hand's
    bodies are invariant under them, so a cube is blocked exactly when its
    images are."""
    tol = DEGENERATE
    flip_y = abs(centre[1]) <= tol
    flip_x = fingers % 2 == 0 and abs(centre[0]) <= tol
    swap = fingers % 4 == 0 and flip_x and flip_y

    def canonical(offsets: IntArray) -> IntArray:
        out = offsets.copy()
        if flip_x:
            out[:, 0] = np.abs(out[:, 0])
        if flip_y:
            out[:, 1] = np.abs(out[:, 1])
        if swap:
            out[:, :2] = np.sort(out[:, :2], axis=1)
        return out

    return canonical


def _palm_wall(hand: Hand, origin: FloatArray, side: float, span: int) -> Any:
    """``steps(frontier)``: (F, 26) whether the flood may step from each cube of
    ``frontier`` (F, 3) to each of its 26 neighbours
    (:data:`~cageopt.geometry.grids.NEIGHBOURS`): False across the palm wall
    (:class:`~cageopt.geometry.grids.PalmWall`) of the grid whose cube (i, j, k)
    is centred at ``origin + side ((i, j, k) − span)``. A palm segment (N = 2)
    has no inside: every step is allowed."""
    if hand.fingers < 3:
        return lambda frontier: np.ones((len(frontier), len(NEIGHBOURS)), dtype=bool)
    corners = np.arange(2 * span + 2) - 0.5  # corner c lies between cubes c − 1 and c
    xs, ys = (origin[k] + side * (corners - span) for k in (0, 1))
    level = (0.0 - float(origin[2])) / side + span  # the plane's index, a half-integer
    wall = PalmWall(PalmPolygon(np.asarray(hand.palm_vertices, dtype=float)), xs, ys,
                    round(level + 0.5))

    def steps(frontier: IntArray) -> BoolArray:
        return ~wall.barred(frontier[:, None, :], frontier[:, None, :] + NEIGHBOURS[None])

    return steps


def _slide_out(shape: HandShape, centre: FloatArray, axis: FloatArray, radius: float,
               ball: tuple[FloatArray, float]) -> FloatArray | None:
    """A direction (3,) along which the disk provably slides out of ``ball``
    (the hand's, grown by ``radius``) keeping its axis, or None.

    Along each of the 26 grid directions (:data:`~cageopt.geometry.grids.NEIGHBOURS`),
    step by the current clearance bound c_k (:meth:`HandShape.disk_clearance`): consecutive poses
    are then closer than c_k + c_{k+1} whenever c_{k+1} > 0, so the straight
    motion between them is collision-free (every disk point moves by the step).
    A direction is given up when the clearance falls below
    :data:`_SLIDE_FLOOR` or after :data:`_SLIDE_STEPS` steps."""
    ball_centre, ball_radius = ball
    for step in NEIGHBOURS:
        direction = step / np.linalg.norm(step)
        position = centre.copy()
        clear = shape.disk_clearance(position, axis, radius, 0.05 * _SLIDE_FLOOR)
        for _ in range(_SLIDE_STEPS):
            if clear < _SLIDE_FLOOR:
                break
            if float(np.linalg.norm(position - ball_centre)) > ball_radius:
                return direction
            position = position + clear * direction
            clear = shape.disk_clearance(position, axis, radius, 0.05 * _SLIDE_FLOOR)
    return None


class _OutOfCells(Exception):
    """The cell budget ran out (internal)."""


def default_cube(hand: Hand, radius: float) -> float:
    """The flood's default cube side [m]: half the finger radius, but no less
    than 1/40 of the disk's radius (a cube's half diagonal must stay below the
    depth by which a blocked disk can penetrate a finger)."""
    return max(0.5 * float(hand.finger_radius), radius / 40.0)


def prove_disk_cage(hand: Hand, theta: Any, radius: float, centre: Any, axis: Any, *,
                    cube: float | None = None, max_cells: int = DEFAULT_CELLS) -> DiskProof:
    """The centre-flood proof (module docstring) that a zero-thickness disk of
    ``radius`` [m] starting at ``centre`` (3,) [m] with axis ``axis`` (3,) is
    caged by ``hand`` at θ̄ (L,) [rad]. The start pose must be collision-free
    (the caller checks it: :func:`cageopt.certify` does). Deterministic: the
    same input gives the same cubes, cells and verdict.

    Args:
        cube: side of the flood's cubes [m] (default :func:`default_cube`).
        max_cells: cell budget; exceeding it fails the proof (UNRESOLVED).
    """
    started = time.perf_counter()
    theta = hand.check_theta(theta)
    joints = hand.joint_positions(theta)
    centre = np.asarray(centre, dtype=float)
    start_axis = np.asarray(axis, dtype=float) / float(np.linalg.norm(axis))
    side = float(cube) if cube is not None else default_cube(hand, radius)
    finest = FINEST_FRACTION * side
    bodies = DiskBodies.of(hand, joints)
    shape = HandShape.of(hand, theta)
    ball_centre, ball_radius = shape.bounding_sphere()
    ball_radius += radius
    slide = _slide_out(shape, centre, start_axis, radius, (ball_centre, ball_radius))
    if slide is not None:
        return DiskProof(ProofStatus.ESCAPES, side, 0, 0, 0, slide, max_cells,
                         time.perf_counter() - started)
    # The grid: cube (i, j, k) is centred at centre + side (i, j, k) − offset; it
    # covers the ball with one layer to spare, so a cube on its border meets the outside.
    span = math.ceil((float(np.linalg.norm(centre - ball_centre)) + ball_radius) / side) + 2
    size = 2 * span + 1
    state = np.zeros((size, size, size), dtype=np.int8)  # 0 new, 1 passable, 2 blocked
    reach = 0.5 * side * _SQRT3

    # The palm's plane z = 0 as a plane of cube faces (the palm wall).
    lift = (-float(centre[2]) - 0.5 * side) % side
    lift = lift - side if lift > 0.5 * side else lift
    origin = centre + np.array([0.0, 0.0, lift])
    steps = _palm_wall(hand, origin, side, span)

    def centres_of(index: IntArray) -> FloatArray:
        return origin + side * (index - span)

    def outside(index: IntArray) -> BoolArray:
        return np.linalg.norm(centres_of(index) - ball_centre, axis=1) + reach >= ball_radius

    canonical = _symmetry(hand.fingers, centre)
    budget = [max_cells]
    frontier = np.array([[span, span, span]], dtype=np.int64)
    state[span, span, span] = 1  # the start's cube holds the (collision-free) start pose
    cubes, walls = 1, 0

    def verdict(status: ProofStatus, point: FloatArray | None,
                component: IntArray | None = None) -> DiskProof:
        return DiskProof(status, side, cubes, walls, max_cells - max(budget[0], 0), point,
                         max_cells, time.perf_counter() - started, component, lift)

    while len(frontier):
        out = outside(frontier)
        if out.any():
            return verdict(ProofStatus.REACHES_OUTSIDE, centres_of(frontier[np.argmax(out)]))
        around = (frontier[:, None, :] + NEIGHBOURS[None]).reshape(-1, 3)
        around = np.unique(around[steps(frontier).ravel()], axis=0)
        around = around[state[around[:, 0], around[:, 1], around[:, 2]] == 0]
        if not len(around):
            break
        # Classify one cube per orbit of the hand's symmetries that fix the start.
        keys, inverse = np.unique(canonical(around - span), axis=0, return_inverse=True)
        try:
            blocked = _classify(bodies, centres_of(keys + span), side, radius, start_axis,
                                finest, budget)[inverse.ravel()]
        except _OutOfCells:
            return verdict(ProofStatus.UNRESOLVED, centres_of(around[0]))
        state[around[:, 0], around[:, 1], around[:, 2]] = np.where(blocked, 2, 1)
        walls += int(blocked.sum())
        frontier = around[~blocked]
        cubes += len(frontier)
    return verdict(ProofStatus.PROVEN, None, np.argwhere(state == 1).astype(np.int64) - span)
