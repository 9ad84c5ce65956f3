"""The centre-flood certificate: a proof that a zero-thickness disk is caged.

The paper's disk conditions (15)–(17) with the centre's winding number are not
sufficient (docs/reference.md, "What the paper leaves out", item 4): the strip
between two adjacent fingers bends at every joint, and a disk can pass it
edge-on. This module proves a disk cage by another argument; it is what
:func:`cageopt.certify` uses for disks, and a second proof of ``verify``.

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

**Sub-disks.** A point of D₀ at distance d from q₀ moves at most ρ + d w over
the cell (w = 2 sin(α/2)), less than the rim's r w. So a sub-disk of radius t
about x* (|x* − q₀| = r − ρ_D) that penetrates a body by more than
ρ + (r − ρ_D + t) w blocks the cell too: the pierce bound is
r_f + ρ_D w + min(ρ_D, ρ_s) max(|ŝ · n₀| − w, 0) against Δ (t = min(ρ_D, ρ_s),
or t = 0, x* itself r_f deep in the capsule), the palm's
min(ρ_D, ρ_P) |n₀ × e_z| + (ρ_D − min(ρ_D, ρ_P)) w (:func:`.disk_depth.pierce_depth`).

A cube is blocked when all its cells are, splitting cells that are not (the
cube into 8 when ρ is at least 1.5 times the axis turn, else the axis
triangle into 4, :data:`~.disk_cubes.CUBE_SPLIT`) down to a
smallest Δ. A cube is *not* blocked as soon as a cell's centre disk is
provably collision-free, a cell stays unblocked at the smallest Δ, or the
cube needs more cells than its rung allows (calling a cube passable is always
sound: it only enlarges U). Every comparison carries 10⁻⁹ m. The hand's
symmetries that fix the start centre and the grid map blocked cubes to
blocked cubes, so one cube per orbit is classified (:mod:`.disk_cubes`). The bounds themselves are
in :mod:`.disk_depth`.

**The palm wall** (:class:`~cageopt.geometry.grids.PalmWall`). A disk contains
its centre, so its centre never lies on the palm polygon (that is a
collision). The grid is shifted along z (by less than h/2, so the start's
cube still holds c) to make the palm's plane z = 0 a plane of cube faces:
every cube lies on one side of it. The flood does not
step from a cube above to one below (or back) when the two touch only at
points strictly inside the polygon (their common face, edge or corner, all in
z = 0). Sound: where the centre's path first leaves U, it passes from a cube
of U to a touching cube R outside U at a point common to both; if every such
step into R is barred, that point lies inside the palm polygon — a collision.
Without the wall, flat disks just above and just below the palm are both free
and the flood leaks through the palm.

**Rungs.** A cube called passable for want of cells may still be blocked,
and a wall of such cubes can be what holds the disk: a flood through them
leaks into space it then spends its cells on. So the flood runs on rungs of
2,000, 8,000 and 32,000 cells a cube (:data:`PER_CUBE_RUNGS`; the first rung
may classify up to :data:`FIRST_RUNG_CELLS`, each later one half of what is
left, the last all of it). Each rung floods afresh; the searches of the rungs
before are kept (one per orbit), and only those that ran out of their cells
are made again with the rung's. A search that ends within fewer cells ends
the same way within more (its generations are the same; the limit only cuts
them off), so a rung's flood is exactly the one-rung flood with its cells: as
sound, whichever rung ends the proof. The next rung runs only when it could
decide otherwise: a rung that reaches the outside ends the proof when a flood
with its undecided cubes as walls reaches the outside too (that path needs no
more cells), and one that runs out of its cells ends it when no cube of its
component ran out of its own.

**Verdicts.** Before the flood, straight slides with the start's axis are
tried (:func:`.paths.straight_slide`, the 26 grid directions); a slide proven
out of the hand's reach is ``escapes``, a proof of escape. ``caged``
("proven"): the flood stopped inside B. ``unknown``, reason
``reaches-outside``: the flood reached a cube that meets the outside of B —
not a proof that the disk escapes (a cube is passable as soon as one of its
poses is free, connected to the start or not), but no proof of a cage;
reason ``budget`` ("unresolved"): the cell budget ran out; reason ``time``
("out_of_time"): the budget's deadline passed.

**Capture.** Every collision-free pose whose centre is in U is caged, at any
axis: ``translation`` is the distance from the start centre to the nearest
cube not in U (every cube outside U's bounding box is farther than one in
the box's outer layer), ``rotation`` = π/2 (every axis line),
``position_volume`` = |U| h³ and ``orientation_solid_angle`` = 2π.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cageopt import kernels
from cageopt._validate import FloatArray, frozen_array
from cageopt.geometry.grids import NEIGHBOURS
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.tolerances import START_ACCURACY
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.proofs import budget as budgets
from cageopt.proofs.bounds import DiskBounds
from cageopt.proofs.cells import cube_gap, missing_cubes
from cageopt.proofs.disk_cubes import (
    PER_CUBE,
    CellBudget,
    CubeClasses,
    CubeSearches,
    IntArray,
    palm_wall,
    search_cubes,
    symmetry,
)
from cageopt.proofs.disk_depth import BLOCKED as BLOCKED_CELL
from cageopt.proofs.disk_depth import BoolArray, DiskBodies, classify_cells
from cageopt.proofs.flood import BLOCKED, MIXED, DenseRegion, End, Flood, flood
from cageopt.proofs.paths import SLIDE_SAMPLES, Escape, Exits, straight_slide
from cageopt.proofs.result import Capture, Method, Proof, Reason, Verdict

#: The cells a proof may classify when no budget is given.
DEFAULT_CELLS = budgets.CENTRE_FLOOD_CELLS
#: The cells a cube's search may take, rung by rung (module docstring,
#: "Rungs"): the first is :data:`~.disk_cubes.PER_CUBE`.
PER_CUBE_RUNGS = (PER_CUBE, 4 * PER_CUBE, 16 * PER_CUBE)
#: The most cells the first rung may classify (the later rungs share the rest):
#: on the 10 random disks of benchmarks/disk_proof_attempts.py whose first
#: candidate's flood needs more than 0.6 M cells, 0.5, 1 and 2 M decide every
#: one, 3 M leaves one undecided.
FIRST_RUNG_CELLS = 1_000_000
#: Default smallest Δ [m] of a cell, as a fraction of the flood's cube side.
FINEST_FRACTION = 0.05
#: The most cubes the flood's grid spans along an axis: its dense region is
#: this³ bytes (64 MB).
MAX_GRID_CUBES = 400
_SQRT3 = math.sqrt(3.0)
#: The proof's status in a certificate, by verdict (and reason when unknown).
_STATUS = {Verdict.CAGED: "proven", Verdict.ESCAPES: "escapes",
           Verdict.INTERRUPTED: "interrupted", Reason.REACHES_OUTSIDE: "reaches_outside",
           Reason.BUDGET: "unresolved", Reason.TIME: "out_of_time"}
_SUMMARY = {
    "proven": "the disk's centre is confined to {cubes} cubes of {side:.3g} m",
    "reaches_outside": "the disk's centre may reach the outside of the hand's reach "
                       "through cubes where a disk may be collision-free",
    "unresolved": "the budget of {budget} cells ran out",
    "out_of_time": "the deadline passed after {cells} cells",
    "escapes": "the disk slides out along a straight line",
    "interrupted": "interrupted (Ctrl-C)",
}


@dataclass(frozen=True)
class FloodDetails:
    """The centre flood's numbers.

    Attributes:
        cube: side h of the flood's cubes [m].
        cubes: cubes reached (passable, the start's included).
        walls: cubes proven blocked.
        cells: cells classified.
        point: (3,) centre of the witness cube [m] (the one reaching the
            outside, or the first unclassified when the budget ran out), the
            unit direction of the slide for an escape, or None.
        budget: the cell budget.
        component: (C, 3) int grid offsets, from the start's cube, of the cubes
            of U (caged only): cube o is centred at the start centre + (0, 0,
            ``lift``) + ``cube`` · o.
        lift: the grid's shift along z [m] (|lift| ≤ cube/2) that puts the
            palm's plane on cube faces (the palm wall).
        per_cube: the cells a cube's search could take in the flood that
            ended the proof (its rung, module docstring "Rungs").
    """

    cube: float
    cubes: int
    walls: int
    cells: int
    point: FloatArray | None
    budget: int
    component: IntArray | None = field(default=None, compare=False, repr=False)
    lift: float = 0.0
    per_cube: int = PER_CUBE

    def __post_init__(self) -> None:
        if self.point is not None:
            object.__setattr__(self, "point", frozen_array("centre_flood.point", self.point,
                                                           (3,)))

    def status(self, proof: Proof) -> str:
        """"proven", "escapes", "reaches_outside", "unresolved", "out_of_time" or
        "interrupted"."""
        return _STATUS[proof.reason if proof.reason is not None else proof.verdict]

    def summary(self, proof: Proof) -> str:
        """One line: the outcome and, on failure, where."""
        status = self.status(proof)
        text = _SUMMARY[status].format(cubes=self.cubes, side=self.cube, budget=self.budget,
                                       cells=self.cells)
        if self.point is not None and status == "escapes":
            text += " (direction (" + ", ".join(f"{v:.4f}" for v in self.point) + "))"
        elif self.point is not None and status != "proven":
            text += " (at (" + ", ".join(f"{v:.4f}" for v in self.point) + ") m)"
        return text

    def to_json(self, proof: Proof) -> dict[str, Any]:
        return {
            "status": self.status(proof),
            "proven": proof.proven,
            "reason": self.summary(proof),
            "cube": self.cube,
            "cubes": self.cubes,
            "walls": self.walls,
            "cells": self.cells,
            "per_cube": self.per_cube,
            "point": None if self.point is None else [float(v) for v in self.point],
            "time_s": proof.time_s,
        }


def default_cube(finger_radius: float, reach: float) -> float:
    """The flood's default cube side [m]: half the finger radius, so that a
    cube's half diagonal, 0.87 of it, is below the depth by which a blocked disk
    can penetrate a finger (every side is sound; this one lets thin fingers
    block), but no less than what keeps the grid within :data:`MAX_GRID_CUBES`
    a side, ``reach`` [m] being the distance from the start centre to the
    farthest point of the ball the flood covers (:func:`_grid`: 2 ceil(reach /
    side) + 5 cubes, fewer than 2 reach / side + 7)."""
    return max(0.5 * float(finger_radius), 2.0 * reach / (MAX_GRID_CUBES - 7))


def flood_capture(component: np.ndarray, side: float, lift: float = 0.0) -> Capture:
    """The capture region of a proven centre flood (module docstring): U as
    (C, 3) int offsets of cubes of side ``side`` [m] from the start's cube,
    which is centred ``lift`` [m] above the start centre."""
    component = np.asarray(component, dtype=np.int64)
    # Cube o's lower corner, relative to the start centre (the origin).
    corners = side * (missing_cubes(component) - 0.5) + np.array([0.0, 0.0, lift])
    translation = cube_gap(np.zeros(3), corners, side)
    return Capture(translation, 0.5 * math.pi, float(len(component)) * side ** 3, 2.0 * math.pi)


class _CubeSpace:
    """The flood's cubes as a :class:`~.flood.Space`: cube (i, j, k) of a dense
    grid of ``size``³ is keyed ``(i · size + j) · size + k``; ``blocked``
    (C, 3) indices → (C,) bool."""

    def __init__(self, size: int, steps: Any, blocked: Any) -> None:
        self.size, self.steps, self.blocked = size, steps, blocked

    def index(self, keys: np.ndarray) -> IntArray:
        n = self.size
        return np.stack([keys // (n * n), (keys // n) % n, keys % n], axis=1)

    def key(self, index: IntArray) -> np.ndarray:
        return (index[:, 0] * self.size + index[:, 1]) * self.size + index[:, 2]

    def neighbours(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        frontier = self.index(keys)
        allowed = self.steps(frontier).ravel()
        around = (frontier[:, None, :] + NEIGHBOURS[None]).reshape(-1, 3)[allowed]
        source = np.repeat(np.arange(len(frontier)), len(NEIGHBOURS))[allowed]
        return self.key(around), source

    def classify(self, keys: np.ndarray) -> np.ndarray:
        return np.where(self.blocked(self.index(keys)), BLOCKED, MIXED).astype(np.int8)


def _rung_cells(rung: int, left: int) -> int:
    """The cells rung ``rung`` may classify when ``left`` are left: the last
    all, the first (when it is not the last) at most :data:`FIRST_RUNG_CELLS`,
    the others half."""
    if rung == len(PER_CUBE_RUNGS) - 1:
        return left
    return min(left, FIRST_RUNG_CELLS) if rung == 0 else max(1, left // 2)


def _rungs(space: _CubeSpace, cubes: CubeSearches, start: np.ndarray, exit_gap: Any,
           budget: CellBudget) -> Flood:
    """The flood, rung by rung (module docstring, "Rungs"): each floods the
    start's component afresh, with its cells (:func:`_rung_cells`), until one
    completes, or the cells or the time run out, or it reaches the outside
    through cubes none of which ran out of cells, or it runs out of its cells
    with no such cube in its component."""
    last = len(PER_CUBE_RUNGS) - 1
    for rung in range(last + 1):
        cubes.per_cube = PER_CUBE_RUNGS[rung]
        cubes.budget = CellBudget(_rung_cells(rung, budget.left), budget.deadline)
        done = _one_flood(space, start, exit_gap, budget.deadline)
        final = done.end in (End.COMPLETE, End.TIME, End.INTERRUPTED) or rung == last
        if done.end is End.EXIT and not final:
            cubes.walls = True  # the exit again, through cubes that did not run out of cells
            walled = _one_flood(space, start, exit_gap, budget.deadline)
            cubes.walls = False
            if walled.end in (End.EXIT, End.TIME, End.INTERRUPTED):
                final, done = True, walled
        elif done.end is End.BUDGET and not final:
            final = not cubes.ran_out(space.index(done.region.open_keys()))
        budget.spend(cubes.budget.spent, check=False)
        if final or budget.left <= 0:
            return done
    raise AssertionError("the last rung is final")


def _one_flood(space: _CubeSpace, start: np.ndarray, exit_gap: Any, deadline: float) -> Flood:
    return flood(space, start, exit_gap=exit_gap, region=DenseRegion(start, space.size ** 3),
                 deadline=deadline)


def _grown_ball(shape: HandShape, radius: float) -> tuple[FloatArray, float]:
    """B: centre (3,) and radius [m] of the ball holding every hand body grown
    by the disk's ``radius`` [m]."""
    ball_centre, ball_radius = shape.bounding_sphere()
    return ball_centre, ball_radius + radius


def _reach(centre: FloatArray, ball: tuple[FloatArray, float]) -> float:
    """The distance [m] from ``centre`` (3,) to the farthest point of ``ball``."""
    return float(np.linalg.norm(centre - ball[0])) + ball[1]


def _grid(centre: FloatArray, side: float, ball: tuple[FloatArray, float]
          ) -> tuple[int, float, FloatArray]:
    """The flood's grid: ``span`` (cube (i, j, k) is centred at ``origin + side
    ((i, j, k) − span)``; the grid covers the ball, within :func:`_reach` of
    ``centre`` (3,), with one layer to spare, so a cube on its border meets
    the outside), the ``lift`` along z that makes the palm's plane z = 0 a
    plane of cube faces, and the ``origin`` (3,) [m]."""
    span = math.ceil(_reach(centre, ball) / side) + 2
    lift = (-float(centre[2]) - 0.5 * side) % side
    lift = lift - side if lift > 0.5 * side else lift
    return span, lift, centre + np.array([0.0, 0.0, lift])


def _slide(problem: Problem, shape: HandShape, pose: Pose, bodies: DiskBodies
           ) -> tuple[FloatArray, Escape] | None:
    """A direction (3,) of the 26 grid directions along which the disk slides out
    of the hand keeping its axis, and the escape (:func:`.paths.straight_slide`),
    or None."""
    bounds = DiskBounds(shape, problem.object.reach)
    directions = NEIGHBOURS / np.linalg.norm(NEIGHBOURS, axis=1, keepdims=True)
    if kernels.compiled(0):
        directions = directions[~_slides_collide(bodies, Exits(bounds).far, pose, directions,
                                                 problem.object.reach)]
        if not len(directions):
            return None
    start = float(bounds.lower(np.asarray(pose.position)[None], pose.rotation[None],
                               START_ACCURACY)[0])
    if not start > 0.0:
        return None
    return straight_slide(problem.object, bounds, Exits(bounds), pose, start, directions)


def _slides_collide(bodies: DiskBodies, far: float, pose: Pose, directions: FloatArray,
                    radius: float) -> BoolArray:
    """(D,) whether a sample of each slide of :func:`.paths.straight_slide`
    (``far`` [m] along each of ``directions`` (D, 3)) surely collides (a cell of
    Δ = 0 blocked): no clearance bound there is positive, so the slide is one
    the straight slide rejects; the compiled kernels tell it in a few
    microseconds a sample, where the slide's own bound takes milliseconds a call."""
    along = SLIDE_SAMPLES[None, :, None] * far * directions[:, None, :]
    samples = (np.asarray(pose.position, dtype=float) + along).reshape(-1, 3)
    normals = np.broadcast_to(pose.rotation[:, 2], samples.shape)
    classes = classify_cells(bodies, samples, normals, radius, np.zeros(len(samples)))
    return np.asarray((classes == BLOCKED_CELL).reshape(len(directions), -1).any(axis=1))


def prove_disk_cage(problem: Problem, theta: Any, pose: Pose, *,
                    budget: budgets.Budget | None = None, cube: float | None = None) -> Proof:
    """The centre-flood proof (module docstring) that the zero-thickness disk of
    ``problem`` starting at ``pose`` is caged by its hand at θ̄ (L,) [rad]. The
    start pose must be collision-free (the caller checks it: :func:`cageopt.certify`
    does). Deterministic: the same input gives the same cubes, cells and verdict.

    Args:
        budget: the cells it may classify (default :data:`DEFAULT_CELLS`);
            exceeding them fails the proof (``unknown``, reason ``budget``),
            as does passing its deadline (reason ``time``).
        cube: side of the flood's cubes [m] (default :func:`default_cube`).
    """
    started = time.perf_counter()
    hand, radius = problem.paper_hand("the disk's centre flood"), problem.object.reach
    theta = hand.check_theta(theta)
    budget = budget or budgets.Budget()
    cells = budget.cells_or(DEFAULT_CELLS)
    shape = HandShape.of(hand, theta)
    side = float(cube) if cube is not None else default_cube(
        hand.finger_radius, _reach(pose.position, _grown_ball(shape, radius)))
    spent = CellBudget(cells, budget.deadline)
    details: dict[str, Any] = {"cube": side, "cubes": 0, "walls": 0, "cells": 0, "point": None,
                               "budget": cells}

    def proof(verdict: Verdict, reason: Reason | None = None, capture: Capture | None = None,
              escape: tuple[tuple[Pose, ...], float | None] = ((), None)) -> Proof:
        return Proof(verdict, Method.CENTRE_FLOOD, side, FloodDetails(**details), escape[0],
                     escape[1], capture, reason, time.perf_counter() - started)

    bodies = DiskBodies.of(hand, hand.joint_positions(theta))
    try:
        slide = _slide(problem, shape, pose, bodies)
        if slide is not None:
            details["point"] = slide[0]
            return proof(Verdict.ESCAPES, escape=slide[1])
        return _flood(problem, (shape, bodies), pose, side, spent, details, proof)
    except KeyboardInterrupt:
        details["cells"] = spent.spent
        return proof(Verdict.INTERRUPTED)


def _flood(problem: Problem, hand_at: tuple[HandShape, DiskBodies], pose: Pose, side: float,
           spent: CellBudget, details: dict[str, Any], proof: Any) -> Proof:
    """The flood of :func:`prove_disk_cage` after its slides failed, for the
    hand at θ̄ as its shape and as the proof's bodies."""
    hand, radius = problem.paper_hand("the disk's centre flood"), problem.object.reach
    shape, bodies = hand_at
    centre = np.asarray(pose.position, dtype=float)
    start_axis = pose.rotation[:, 2] / float(np.linalg.norm(pose.rotation[:, 2]))
    ball_centre, ball_radius = ball = _grown_ball(shape, radius)
    span, lift, origin = _grid(centre, side, ball)
    canonical, half_diagonal = symmetry(hand.fingers, centre), 0.5 * side * _SQRT3

    def centres_of(index: IntArray) -> FloatArray:
        return origin + side * (index - span)

    def search(orbits: np.ndarray, per_cube: int, budget: CellBudget) -> CubeClasses:
        return search_cubes(bodies, centres_of(space.index(orbits)), side, radius, start_axis,
                            FINEST_FRACTION * side, budget, per_cube)

    space = _CubeSpace(2 * span + 1, palm_wall(hand, origin, side, span), None)
    # One search per orbit of the hand's symmetries that fix the start.
    cubes = CubeSearches(search, lambda index: space.key(canonical(index - span) + span), spent)
    space.blocked = cubes

    def exit_gap(keys: np.ndarray) -> FloatArray:
        away = np.linalg.norm(centres_of(space.index(keys)) - ball_centre, axis=1) + half_diagonal
        return np.where(away >= ball_radius, -np.inf, np.inf)

    # The start's cube holds the (collision-free) start pose: it is passable.
    start = space.key(np.array([[span, span, span]]))
    done = _rungs(space, cubes, start, exit_gap, spent)
    region = done.region
    open_cubes = space.index(region.open_keys())
    details.update(cubes=len(open_cubes), walls=int(np.sum(region.classes == BLOCKED)),
                   per_cube=cubes.per_cube,
                   cells=spent.spent, lift=lift)
    if done.end is End.EXIT:
        assert done.exit_key is not None
        details["point"] = centres_of(space.index(np.array([done.exit_key])))[0]
        return proof(Verdict.UNKNOWN, Reason.REACHES_OUTSIDE)
    if done.end in (End.BUDGET, End.TIME):
        if done.unclassified.size:
            details["point"] = centres_of(space.index(done.unclassified[:1]))[0]
        return proof(Verdict.UNKNOWN, Reason.BUDGET if done.end is End.BUDGET else Reason.TIME)
    if done.end is End.INTERRUPTED:
        return proof(Verdict.INTERRUPTED)
    details["component"] = open_cubes - span
    return proof(Verdict.CAGED, capture=flood_capture(details["component"], side, lift))


__all__ = ["DEFAULT_CELLS", "MAX_GRID_CUBES", "FloodDetails", "default_cube", "flood_capture",
           "prove_disk_cage"]
