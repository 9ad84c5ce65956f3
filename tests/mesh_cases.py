"""Mesh problems whose answers are known, for the provers of mesh objects.

Each builder writes its mesh (made by trimesh here) into a folder and returns a
:class:`MeshCase`: the problem (as a problem file would give it, the mesh at
its start pose), θ̄, the answer and what the answer rests on. All use the
paper's symmetric hand (docs/reference.md) bent into a "box": N = 6 fingers
on a hexagon (four on a square for the plus), θ̄ = [π/2, π/2], so that each
first link is a vertical post at a palm vertex and each second link runs
horizontally from the post's top towards the palm axis. The mesh frame's
origin is each object's ``reference`` point.

* :func:`cube_in_a_box` — **caged**. Posts 0.14 m tall on a hexagon of side
  0.08 m (circumradius 0.08 m), top links 0.08 m long, so the six fingertips
  meet on the axis and close the roof. A cube of side 0.11 m, centred at
  (0, 0, 0.07) with its faces towards the posts at 0° and 180°, is 4.3 mm from
  the hand (turned by 10° about z it would meet the posts). It contains the ball of radius
  0.055 m at its centre, and for that ball the paper's sphere conditions hold
  (eqs. 11–14, margin 0.015 m: every opening — a side window is 0.08 − 0.02 =
  0.06 m wide, a roof sector narrower still — is too small), its centre is
  enclosed by the cage surface (winding number 1) and it is collision-free:
  ``cageopt.certify`` proves the ball caged. A solid that contains a caged
  solid and starts collision-free is caged (a motion taking it away would take
  the ball away).
* :func:`l_block_that_must_turn` — **escapes, but only by turning**. Posts
  0.16 m on a hexagon of side 0.1 m, top links 0.1 m (the tips meet). An L of
  two 0.09 × 0.035 × 0.035 m bars sharing a corner cube lies flat at
  height 0.05 m, one bar pointing at the side window between fingers 1 and 2
  (outward normal at 30°). Rolled by 90° about that normal (the other bar goes
  from horizontal to vertical) its outline in the window's plane is
  0.035 × 0.09 m, which passes the 0.08 × 0.15 m window: the escape path is
  the roll, then the slide out along the normal (:attr:`MeshCase.escape`).
  Lying flat, its narrowest horizontal width is (0.09 + 0.035)/√2 = 0.088 m
  > 0.08 m, and the roof's sectors (triangles of side 0.065 m between the top
  links' surfaces) hold no square of side 0.035 m: no straight translation gets
  it out (proven in the tests for every direction, by the inner balls of
  :mod:`cageopt.mesh.inner_spheres`).
* :func:`dumbbell_through_the_roof` — **caged, though its largest inscribed
  primitive is not**. The hand of the cube with top links of 0.05 m: the tips
  stop 0.03 m from the axis, leaving a hole of radius 0.02 m between them. A
  dumbbell: a ball of radius 0.055 m centred at (0, 0, 0.07) inside the box, a
  bar of radius 0.012 m up the axis through the hole, and a ball of radius
  0.075 m centred 0.17 m higher, above the hand. The lower ball is caged as in
  the cube's case (margin 0.015 m), so the dumbbell is. The largest ball inside
  it — what :mod:`cageopt.mesh.composite` fits, the upper one — sits above the
  hand and leaves it straight upwards: the composite certificate says "not
  caged".
* :func:`plus_through_the_windows` — **caged, though no ball inside it is**.
  A four-fingered box: posts 0.10 m tall on a square of side 0.12 m (the
  side windows are 0.12 − 0.02 = 0.10 m wide between the posts' surfaces),
  top links of 0.12/√2 m meeting on the axis (an X roof at z = 0.1 m; the
  side windows are open above the posts). A flat plus: two bars of width
  0.096 m and height 0.086 m crossing at its centre, arms reaching 0.085 m
  from it, centred at z = 0.045 m and turned by 45° so that each arm passes
  through a side window (window planes 0.06 m from the axis) with 2 mm of
  play to the posts, the palm and the roof. *No ball inside it is caged*:
  the plus lies in a slab of height 0.086 m, so every ball inside has
  radius at most 0.043 m < 0.05 m, half the window; a ball inside the plus
  rolls inside it to the plus's centre (the plus shrunk by the radius is
  connected and holds the centre) and then straight out along an arm
  through its window (the tests check that line's clearances). *The plus
  is caged*: straight out of a window, the arms crossing it (0.17 m across)
  meet the window's posts; straight up, its crossing meets the X roof;
  and a turn about the axis, or a tilt, swings an arm into a post, the
  palm or the roof after a few degrees (the arms are 2 mm from each). The
  tests prove that no straight translation gets it out, check that every
  12° turn collides and find no escape with their own sampled search; with
  the top links straight up it lifts out. The problem names the sphere
  primitive: the disk at the crossing (radius 0.096/√2 = 0.068 m, wider than
  a window) is not claimed either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from cageopt.objects import Pose
from cageopt.problem import Problem, problem_from_dict

#: θ̄ of the box hands [rad]: vertical posts, horizontal top links.
BOX_THETA = np.array([math.pi / 2.0, math.pi / 2.0])
FINGER_RADIUS = 0.01


class Answer(Enum):
    CAGED = "caged"
    ESCAPES = "escapes"


@dataclass(frozen=True)
class Ball:
    """A ball inside the mesh that the argument uses: centre (3,) in the mesh
    frame [m] and the radius it was built with [m] (the mesh's facets lie a
    little inside; the tests measure the exact inscribed radius)."""

    centre: np.ndarray
    radius: float


@dataclass(frozen=True)
class EscapePath:
    """Poses of the mesh frame along an escape: positions (K, 3) [m] and
    quaternions (K, 4) [w, x, y, z], linear and slerped between rows."""

    positions: np.ndarray
    quaternions: np.ndarray


@dataclass(frozen=True)
class MeshCase:
    """A mesh problem with a known answer (module docstring).

    Attributes:
        name: the builder's name.
        problem: the problem (the mesh file written by the builder, at ``pose``).
        theta: (L,) θ̄ [rad].
        pose: the mesh frame's start pose in the palm frame.
        mesh: the mesh (mesh frame).
        answer: caged or escapes.
        caged_ball: the ball whose cage proves the mesh caged (caged cases).
        escape: a collision-free escape (escaping cases).
    """

    name: str
    problem: Problem
    theta: np.ndarray
    pose: Pose
    mesh: trimesh.Trimesh
    answer: Answer
    caged_ball: Ball | None = None
    escape: EscapePath | None = None


def box_hand(side: float, post: float, top: float, fingers: int = 6) -> dict[str, object]:
    """The ``[hand]`` table of a box hand (module docstring), six-fingered by default."""
    return {"fingers": fingers, "link_lengths": [post, top], "palm_side": side,
            "finger_radius": FINGER_RADIUS, "joint_limits": [[0.0, 1.5708], [0.0, 1.5708]]}


def _problem(name: str, folder: Path, mesh: trimesh.Trimesh, hand: dict[str, object],
             pose: Pose, primitive: str = "auto") -> Problem:
    """Write the mesh and build the problem with the mesh at ``pose``."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.stl"
    mesh.export(path)
    data = {"hand": hand,
            "object": {"shape": "mesh", "path": str(path), "primitive": primitive,
                       "position": [float(v) for v in pose.position],
                       "quaternion": [float(v) for v in pose.quaternion]},
            "start": {"theta": [0.0, 0.0]}}
    return problem_from_dict(data, name=name)


def cube_in_a_box(folder: Path) -> MeshCase:
    """The cube in the closed box of fingers (module docstring): caged."""
    mesh = trimesh.creation.box(extents=[0.11, 0.11, 0.11])
    pose = Pose(np.array([0.0, 0.0, 0.07]))
    problem = _problem("cube_in_a_box", folder, mesh, box_hand(0.08, 0.14, 0.08), pose,
                       primitive="sphere")
    return MeshCase("cube_in_a_box", problem, BOX_THETA, pose, mesh, Answer.CAGED,
                    caged_ball=Ball(np.zeros(3), 0.055))


#: The L's bars: length and square thickness [m].
L_LENGTH, L_THICKNESS = 0.09, 0.035
#: The window the L leaves by: its outward normal's angle [rad] (between fingers 1 and 2).
L_WINDOW = math.radians(30.0)


def l_block() -> trimesh.Trimesh:
    """Two bars along local x and y sharing the corner cube centred at the origin."""
    a = trimesh.creation.box(extents=[L_LENGTH, L_THICKNESS, L_THICKNESS])
    a.apply_translation([0.5 * (L_LENGTH - L_THICKNESS), 0.0, 0.0])
    b = trimesh.creation.box(extents=[L_THICKNESS, L_LENGTH, L_THICKNESS])
    b.apply_translation([0.0, 0.5 * (L_LENGTH - L_THICKNESS), 0.0])
    united = trimesh.boolean.union([a, b], engine="manifold")
    assert isinstance(united, trimesh.Trimesh)
    return united


def l_block_that_must_turn(folder: Path) -> MeshCase:
    """The L that leaves only by turning (module docstring)."""
    out = np.array([math.cos(L_WINDOW), math.sin(L_WINDOW), 0.0])
    tangent = np.array([-math.sin(L_WINDOW), math.cos(L_WINDOW), 0.0])
    # Local x (bar A) along −tangent, local y (bar B) along the window's normal, flat.
    flat = Rotation.from_matrix(np.stack([-tangent, out, [0.0, 0.0, 1.0]], axis=1))
    start = np.array([0.0, 0.0, 0.05]) - 0.04 * out
    mesh = l_block()
    pose = Pose(start, flat.as_quat(scalar_first=True))
    problem = _problem("l_block_that_must_turn", folder, mesh, box_hand(0.1, 0.16, 0.1), pose)
    # Roll by −90° about the normal (bar A from −tangent to up), then slide out.
    roll = Rotation.from_rotvec(np.linspace(0.0, -0.5 * math.pi, 31)[:, None] * out) * flat
    positions = np.vstack([np.repeat(start[None], 31, axis=0), start + 0.4 * out])
    quaternions = np.vstack([roll.as_quat(scalar_first=True),
                             roll[-1].as_quat(scalar_first=True)[None]])
    return MeshCase("l_block_that_must_turn", problem, BOX_THETA, pose, mesh, Answer.ESCAPES,
                    escape=EscapePath(positions, quaternions))


#: The dumbbell: lower and upper ball radii, the bar's radius, centre distance [m].
LOWER_BALL, UPPER_BALL, BAR, SPAN = 0.055, 0.075, 0.012, 0.17


def dumbbell() -> trimesh.Trimesh:
    """The lower ball centred at the origin, the bar up local z, the upper ball."""
    lower = trimesh.creation.icosphere(subdivisions=3, radius=LOWER_BALL)
    upper = trimesh.creation.icosphere(subdivisions=3, radius=UPPER_BALL)
    upper.apply_translation([0.0, 0.0, SPAN])
    bar = trimesh.creation.cylinder(radius=BAR, height=SPAN, sections=24)
    bar.apply_translation([0.0, 0.0, 0.5 * SPAN])
    united = trimesh.boolean.union([lower, bar, upper], engine="manifold")
    assert isinstance(united, trimesh.Trimesh)
    return united


def dumbbell_through_the_roof(folder: Path) -> MeshCase:
    """The dumbbell whose small ball is caged and whose big ball is not."""
    mesh = dumbbell()
    pose = Pose(np.array([0.0, 0.0, 0.07]))
    problem = _problem("dumbbell_through_the_roof", folder, mesh, box_hand(0.08, 0.14, 0.05),
                       pose)
    return MeshCase("dumbbell_through_the_roof", problem, BOX_THETA, pose, mesh, Answer.CAGED,
                    caged_ball=Ball(np.zeros(3), LOWER_BALL))


#: The plus: its arms' half span, width and height [m].
PLUS_REACH, PLUS_WIDTH, PLUS_HEIGHT = 0.085, 0.096, 0.086
#: The plus's square hand: palm side, post height [m]; the top links meet on the axis.
PLUS_SIDE, PLUS_POST = 0.12, 0.10


def plus_block() -> trimesh.Trimesh:
    """Two bars along local x and y, crossing at the origin (a flat plus)."""
    span = 2.0 * PLUS_REACH
    a = trimesh.creation.box(extents=[span, PLUS_WIDTH, PLUS_HEIGHT])
    b = trimesh.creation.box(extents=[PLUS_WIDTH, span, PLUS_HEIGHT])
    united = trimesh.boolean.union([a, b], engine="manifold")
    assert isinstance(united, trimesh.Trimesh)
    return united


def plus_through_the_windows(folder: Path) -> MeshCase:
    """The plus with an arm through each side window (module docstring): caged."""
    hand = box_hand(PLUS_SIDE, PLUS_POST, PLUS_SIDE / math.sqrt(2.0), fingers=4)
    # Halfway between the palm and the top links' undersides; arms at 45°, 135°, …
    height = 0.5 * (PLUS_POST - FINGER_RADIUS)
    turn = Rotation.from_rotvec([0.0, 0.0, 0.25 * math.pi]).as_quat(scalar_first=True)
    pose = Pose(np.array([0.0, 0.0, height]), turn)
    mesh = plus_block()
    problem = _problem("plus_through_the_windows", folder, mesh, hand, pose,
                       primitive="sphere")
    return MeshCase("plus_through_the_windows", problem, BOX_THETA, pose, mesh, Answer.CAGED)


#: Every builder, by name.
CASES = {"cube_in_a_box": cube_in_a_box, "l_block_that_must_turn": l_block_that_must_turn,
         "dumbbell_through_the_roof": dumbbell_through_the_roof,
         "plus_through_the_windows": plus_through_the_windows}
