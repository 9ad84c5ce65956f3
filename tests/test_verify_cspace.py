"""The configuration-space prover.

* Its distance bounds against brute force (tens of thousands of pairs), and
  its blocked / free cells against poses drawn inside them.
* Hand-built cases with known answers: a sphere in a closed box of fingers
  (the escape radius is half the gap between two posts, in closed form), a
  flat disk under the box's lid, open hands.
* The disk counterexample of docs/reference.md escapes; the optimiser's paper
  cages are caged with a capture region; the same hands opened until they escape.

The geometry used to check is this file's own: the hand from the paper's
kinematics (docs/reference.md, eqs. 9–10), plain point–segment, point–disk and
point–circle distances — no cageopt.geometry, no cspace_bounds.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import given, settings
from hypothesis import strategies as st
from internals import bounds_of, levels, prove, resized_object, rotations_of
from own_geometry import CEX_LINKS, CEX_PALM_RADIUS, CEX_POSITION, CEX_QUATERNION, hand_joints

from cageopt import Pose, Problem, certify, load_problem
from cageopt.geometry.distances import segment_circle_bounds, segment_disk_bounds
from cageopt.geometry.orientations import axis_cells
from cageopt.objects import Disk, Sphere
from cageopt.problem import problem_from_dict
from cageopt.proofs.bounds import ObjectBounds
from cageopt.verify import Method, Verdict, verify

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"

# The optimiser's cages, as `cageopt solve problems/paper_*.toml --json` printed them.
OPTIMISER = {
    "sphere": ([1.4689537284339576, 0.10184259836093813, 0.9305030217812651],
               [0.0, 0.0, 0.12026432579050171], [1.0, 0.0, 0.0, 0.0]),
    "disk": ([1.1472309979767017, 1.2507664012672766, 1.389364451399348],
             [0.0, 0.0, 0.06893014319738175], [1.0, 0.0, 0.0, 0.0]),
    "ring": ([1.2533237814256855, 0.6349440413218076, 1.253325631246345],
             [-4.055813474075245e-07, 0.0, 0.1900054403343014],
             [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]),
}


# --- this file's own geometry -------------------------------------------------------------

#: (N, L+1, 3) joint positions (docs/reference.md).
joints = hand_joints


def point_disk(points: np.ndarray, c: np.ndarray, n: np.ndarray, r: float) -> np.ndarray:
    """Distances of (P, 3) points to the disk (c, n, r), or to (D,) disks: (D, P)."""
    rel = points - c[..., None, :]
    h = np.einsum("...pk,...k->...p", rel, n)
    radial = np.linalg.norm(rel - h[..., None] * n[..., None, :], axis=-1)
    return np.hypot(h, np.maximum(radial - r, 0.0))


def point_circle(points: np.ndarray, c: np.ndarray, n: np.ndarray, r: float) -> np.ndarray:
    """Distances of (P, 3) points to the circle (c, n, r), or to (D,) circles: (D, P)."""
    rel = points - c[..., None, :]
    h = np.einsum("...pk,...k->...p", rel, n)
    radial = np.linalg.norm(rel - h[..., None] * n[..., None, :], axis=-1)
    return np.hypot(h, radial - r)


def point_segment(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    t = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * (b - a)), axis=1)


def axis_rotation(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is the unit ``axis``."""
    other = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.5 else np.array([0.0, 1.0, 0.0])
    x = np.cross(other, axis)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def random_units(rng: np.random.Generator, count: int) -> np.ndarray:
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def box_problem(shape: str, size: float, theta2: float = math.pi / 2,
                finger_radius: float = 0.01, post: float = 0.2) -> Problem:
    """Four vertical posts of length ``post`` at the corners of a square palm of
    circumradius 0.1, and (θ2 = π/2) a lid of four bars meeting on the axis."""
    return problem_from_dict({
        "hand": {"fingers": 4, "link_lengths": [post, 0.1], "palm_circumradius": 0.1,
                 "finger_radius": finger_radius,
                 "joint_limits": [[0.0, math.pi], [0.0, math.pi]]},
        "object": {"shape": shape, "radius": size},
        "start": {"theta": [math.pi / 2, theta2]},
    }, name=f"box_{shape}")


def paper(name: str) -> Problem:
    return load_problem(PROBLEMS / f"paper_{name}.toml")


def optimiser_pose(name: str) -> tuple[list[float], Pose]:
    theta, position, quaternion = OPTIMISER[name]
    return theta, Pose(np.array(position), np.array(quaternion))


# --- orientation cells --------------------------------------------------------------------

def test_orientation_cells_cover_the_lines_and_neighbour_across_edges() -> None:
    rng = np.random.default_rng(1)
    for level in range(4):
        cells = axis_cells(level)
        assert cells.count == 4 * 4 ** level
        # Every cell has three edge neighbours, each sharing two vertices with it
        # (up to the antipodal identification at the equator).
        degree = np.bincount(cells.edges.ravel(), minlength=cells.count)
        assert np.all(degree == 3)
        for i, j in cells.edges:
            shared = 0
            for p in cells.vertices[i]:
                near = np.minimum(np.linalg.norm(cells.vertices[j] - p, axis=1),
                                  np.linalg.norm(cells.vertices[j] + p, axis=1))
                shared += int(near.min() < 1e-9)
            assert shared >= 2
        # Every axis line lies in the cell that locate() names, within its cap.
        for axis in random_units(rng, 300):
            k = cells.locate(axis_rotation(axis))
            line = axis if axis[2] >= 0 else -axis
            a, b, c = cells.vertices[k]
            dets = [np.linalg.det(np.stack([p, q, line])) for p, q in ((a, b), (b, c), (c, a))]
            assert min(dets) >= -1e-12
            angle = math.acos(min(1.0, abs(float(cells.centres[k] @ axis))))
            assert angle <= cells.radius[k] + 1e-12


# --- distance bounds against brute force -------------------------------------------------

def test_disk_segment_bounds_against_brute_force() -> None:
    rng = np.random.default_rng(2)
    disks, segments = 200, 100  # 20,000 pairs
    c = rng.uniform(-0.1, 0.1, (disks, 3))
    n = random_units(rng, disks)
    a = rng.uniform(-0.15, 0.15, (segments, 3))
    b = a + rng.normal(scale=0.06, size=(segments, 3))
    lower, upper = segment_disk_bounds(a, b, c, n, 0.08, 1e-5)
    t = np.linspace(0.0, 1.0, 801)
    for k in range(segments):
        points = a[k] + t[:, None] * (b[k] - a[k])
        slack = np.linalg.norm(b[k] - a[k]) / 1600.0  # the true minimum is this near
        sampled = point_disk(points, c, n, 0.08).min(axis=1)
        assert np.all(lower[:, k] <= sampled + 1e-12)
        assert np.all(upper[:, k] >= sampled - slack - 1e-12)
        assert np.all(lower[:, k] >= sampled - slack - 2e-5)  # and it is tight


def test_circle_segment_bounds_against_brute_force() -> None:
    rng = np.random.default_rng(3)
    circles, segments = 200, 100
    c = rng.uniform(-0.1, 0.1, (circles, 3))
    n = random_units(rng, circles)
    a = rng.uniform(-0.2, 0.2, (segments, 3))
    b = a + rng.normal(scale=0.08, size=(segments, 3))
    lower, upper = segment_circle_bounds(a, b, c, n, 0.1, 1e-4)
    t = np.linspace(0.0, 1.0, 801)
    for k in range(segments):
        points = a[k] + t[:, None] * (b[k] - a[k])
        slack = np.linalg.norm(b[k] - a[k]) / 1600.0
        sampled = point_circle(points, c, n, 0.1).min(axis=1)
        assert np.all(lower[:, k] <= sampled + 1e-12)
        assert np.all(upper[:, k] >= sampled - slack - 1e-12)


class DiskHand:
    """The paper's disk hand at its θ̄, with brute-force disk collision tests."""

    def __init__(self, theta: list[float]) -> None:
        self.joints = joints(4, 0.113 / math.sqrt(2.0), [0.08] * 3, theta)
        self.segments = [(p, q) for f in self.joints for p, q in itertools.pairwise(f)]
        self.corners = self.joints[:, 0, :]

    def in_palm(self, points: np.ndarray) -> np.ndarray:
        inside = np.ones(len(points), dtype=bool)
        for i in range(4):
            p, q = self.corners[i], self.corners[(i + 1) % 4]
            inside &= (q - p)[0] * (points[:, 1] - p[1]) - (q - p)[1] * (points[:, 0] - p[0]) >= 0
        return inside

    def collides(self, c: np.ndarray, n: np.ndarray, r: float) -> bool:
        """Sufficient test of a collision: a sample of a finger core within the
        finger radius of the disk, or a point of the disk's chord on the palm plane
        inside the palm."""
        t = np.linspace(0.0, 1.0, 400)[:, None]
        for p, q in self.segments:
            if point_disk(p + t * (q - p), c, n, r).min() <= 0.01:
                return True
        w = np.array([0.0, 0.0, 1.0]) - n[2] * n
        if np.linalg.norm(w) > 1e-9 and abs(c[2]) < r:
            w /= np.linalg.norm(w)
            along = np.cross(n, w)  # horizontal chord direction
            foot = c - (c[2] / w[2]) * w if abs(w[2]) > 1e-12 else c
            half = math.sqrt(max(r * r - float(np.linalg.norm(foot - c)) ** 2, 0.0))
            chord = foot + np.linspace(-half, half, 401)[:, None] * along
            if np.any(self.in_palm(chord)):
                return True
        return False

    def clearance_lower(self, c: np.ndarray, n: np.ndarray, r: float) -> float:
        """A lower bound on the clearance: fingers by dense core samples (1-Lipschitz
        slack), the palm by dense disk samples against the filled square."""
        t = np.linspace(0.0, 1.0, 801)[:, None]
        best = math.inf
        for p, q in self.segments:
            slack = float(np.linalg.norm(q - p)) / 1600.0
            best = min(best, point_disk(p + t * (q - p), c, n, r).min() - 0.01 - slack)
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(n, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        rings, spokes = 60, 600
        rad = np.linspace(0.0, r, rings)
        ang = 2 * math.pi * np.arange(spokes) / spokes
        pts = c + (rad[:, None, None] * (np.cos(ang)[None, :, None] * e1
                                         + np.sin(ang)[None, :, None] * e2)).reshape(-1, 3)
        cover = max(r / (rings - 1), r * math.pi / spokes)
        inside = self.in_palm(pts)
        edge = np.min([point_segment(pts, self.corners[i], self.corners[(i + 1) % 4])
                       for i in range(4)], axis=0)
        palm = np.where(inside, np.abs(pts[:, 2]), np.hypot(pts[:, 2], edge))
        return min(best, float(palm.min()) - cover)


PAPER_DISK_THETA = [0.991, 1.240, 1.276]


def paper_disk_bounds() -> ObjectBounds:
    """The prover's bounds for the paper's disk hand at its θ̄."""
    return bounds_of(paper("disk"), PAPER_DISK_THETA)


def moved_pose(rng: np.random.Generator, centre: np.ndarray, axis: np.ndarray,
               edge: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """A pose whose disk points move at most Δ = 4 mm from (centre, axis): a shift
    of up to 2 mm and a tilt of up to 0.02 rad (``edge``: often exactly those)."""
    shift = random_units(rng, 1)[0] * (rng.choice([0.002, rng.uniform(0, 0.002)]) if edge
                                       else rng.uniform(0, 0.002))
    tilt = np.cross(axis, random_units(rng, 1)[0])
    tilt /= max(np.linalg.norm(tilt), 1e-12)
    angle = 0.02 * (rng.choice([1.0, rng.uniform()]) if edge else rng.uniform())
    return centre + shift, math.cos(angle) * axis + math.sin(angle) * tilt


def test_blocked_and_free_disk_cells_hold_what_they_claim() -> None:
    bounds, hand = paper_disk_bounds(), DiskHand(PAPER_DISK_THETA)
    rng = np.random.default_rng(4)
    count = 3000
    c = rng.uniform([-0.15, -0.15, -0.05], [0.15, 0.15, 0.25], (count, 3))
    n = random_units(rng, count)
    delta = np.full(count, 0.004)
    lower, blocked = bounds.classify(c, rotations_of(n), delta)
    free = lower > delta
    assert blocked.sum() > 100 and free.sum() > 100  # both classes are exercised
    checked = 0
    for i in np.nonzero(blocked)[0][:60].tolist() + np.nonzero(free)[0][:30].tolist():
        for _ in range(3):
            centre, axis = moved_pose(rng, c[i], n[i])
            if blocked[i]:
                assert hand.collides(centre, axis, 0.1), (c[i], n[i])
            else:
                assert hand.clearance_lower(centre, axis, 0.1) > -2e-4, (c[i], n[i])
            checked += 1
    assert checked > 200


def test_cells_blocked_only_by_the_depth_bound_collide_everywhere() -> None:
    """The depth bound (pierced capsule, palm crossing; cspace_bounds "Depth"):
    the cells it blocks beyond the distance and crossing tests, checked with this
    file's brute-force collision test at poses moved by up to Δ, most of them at
    the edge (shift 2 mm and tilt 0.02 rad: every disk point moves ≤ 4 mm = Δ)."""
    bounds, hand = paper_disk_bounds(), DiskHand(PAPER_DISK_THETA)
    rng = np.random.default_rng(14)
    count = 20000
    c = rng.uniform([-0.12, -0.12, -0.03], [0.12, 0.12, 0.2], (count, 3))
    n = random_units(rng, count)
    delta = np.full(count, 0.004)
    _, blocked = bounds.classify(c, rotations_of(n), delta)
    plain = paper_disk_bounds()
    plain._disk_depth = lambda c, n: np.zeros(len(c))  # type: ignore[attr-defined]
    _, old = plain.classify(c, rotations_of(n), delta)
    assert not np.any(old & ~blocked)  # the bound only adds blocked cells
    new = np.nonzero(blocked & ~old)[0]
    assert new.size > 50  # exercised
    for i in new[:80].tolist():
        for _ in range(3):
            centre, axis = moved_pose(rng, c[i], n[i], edge=True)
            assert hand.collides(centre, axis, 0.1), (c[i], n[i])

# --- hand-built cases with known answers --------------------------------------------------

def test_sphere_in_a_closed_box_and_its_escape_radius() -> None:
    """The posts stand 0.1·√2 apart (centre to centre), 0.1214 m between their
    surfaces; the lid and palm are farther: a sphere at the box's centre gets out
    iff its radius is below 0.0607 m."""
    gap = 0.5 * (0.1 * math.sqrt(2.0) - 0.02)
    pose = Pose(np.array([0.0, 0.0, 0.1]))
    theta = [math.pi / 2, math.pi / 2]
    caged = prove(box_problem("sphere", 0.07), theta, pose)
    assert caged.verdict is Verdict.CAGED and caged.capture is not None
    # The sphere touches a post once its centre moved 0.1 − 0.07 − 0.01 = 0.02 m sideways.
    assert 0.0 < caged.capture.translation
    escapes = prove(box_problem("sphere", 0.05), theta, pose)
    assert escapes.verdict is Verdict.ESCAPES
    report = verify(box_problem("sphere", 0.07), theta, pose, threshold=True,
                    resolution=0.002)
    assert report.escape_radius is not None
    lo, hi = report.escape_radius
    assert lo is not None and hi is not None
    assert lo <= gap <= hi and hi - lo < 0.01


def test_small_disk_slides_out_between_the_posts() -> None:
    """The gaps between the box's posts are 0.1214 m wide: a flat disk 0.04 m
    across at mid-height slides out between two, clear of palm and lid."""
    pose = Pose(np.array([0.0, 0.0, 0.1]))
    thin = prove(box_problem("disk", 0.02), [math.pi / 2, math.pi / 2], pose)
    assert thin.verdict is Verdict.ESCAPES
    assert thin.path_clearance is not None and thin.path_clearance > 0.0
    assert np.linalg.norm(thin.path[-1].position[:2]) > 0.1 + 0.01 + 0.02  # outside the posts


def test_small_disk_slides_out_between_eight_posts() -> None:
    """Eight posts 0.1 m tall on a circle of radius 0.1 m (surfaces 0.0565 m
    apart) under a lid of bars meeting on the axis: a flat disk 0.05 m across,
    level at mid-height, slides out through a gap, along no grid direction (the
    gaps face 22.5° + k·45°)."""
    problem = problem_from_dict({
        "hand": {"fingers": 8, "link_lengths": [0.1, 0.1], "palm_circumradius": 0.1,
                 "finger_radius": 0.01, "joint_limits": [[0.0, math.pi], [0.0, math.pi]]},
        "object": {"shape": "disk", "radius": 0.025},
        "start": {"theta": [math.pi / 2, math.pi / 2]}}, name="eight_posts")
    gap = 2 * 0.1 * math.sin(math.pi / 8) - 2 * 0.01
    assert 2 * 0.025 < gap  # by hand: the disk is narrower than the gap
    report = prove(problem, [math.pi / 2, math.pi / 2], Pose(np.array([0.0, 0.0, 0.05])))
    assert report.verdict is Verdict.ESCAPES
    end = report.path[-1].position
    assert math.hypot(end[0], end[1]) > 0.1 + 0.01 + 0.025  # outside the posts


def lid_box(radius: float) -> Problem:
    """Eight posts 0.03 m tall (r_f = 2 mm) on a circle of radius 0.1 m, and a
    lid of eight bars meeting on the axis, around a disk of ``radius``."""
    return problem_from_dict({
        "hand": {"fingers": 8, "link_lengths": [0.03, 0.1], "palm_circumradius": 0.1,
                 "finger_radius": 0.002, "joint_limits": [[0.0, math.pi], [0.0, math.pi]]},
        "object": {"shape": "disk", "radius": radius},
        "start": {"theta": [math.pi / 2, math.pi / 2]}}, name="lid_box")


# Why a disk of radius 0.095 cannot leave the lid box, by hand: its centre must
# cross the box's surface (palm, eight side rectangles, eight lid triangles).
# At that moment the disk meets the face's plane in a diameter through the
# centre, whose two halves (0.095 m each) must both miss the hand. Not on the
# palm (the centre is on it). A line through a point of a convex face leaves
# it at two points, one on each side, and only one of them on the face's open
# edge (a side's top, a lid triangle's rim), unless the line is that edge,
# 0.0765 m between post tops, shorter than the diameter. So one half ends on
# a body or stays in the face. On a side rectangle (0.0765 m between post
# axes, 0.03 m tall) it meets the palm edge or a post axis within the
# diagonal, 0.0822 m. On a lid triangle (two bars from the axis to adjacent
# post tops, the rim between) it keeps r_f from both bars' axes, so it lies in
# the triangle less r_f about each: the triangle of the bars' offset lines and
# the rim, of apex angle 45° and legs 0.1 − 2√2 r_f = 0.0943 m, no chord of
# which is longer. And it fits: flat at mid-height it clears the posts by 3 mm.
LID_BOX_CAGED, LID_BOX_ESCAPES = 0.095, 0.03


def test_lid_box_by_hand() -> None:
    chord = 2 * 0.1 * math.sin(math.pi / 8)
    assert math.hypot(chord, 0.03) < LID_BOX_CAGED
    assert 0.1 - 2 * math.sqrt(2) * 0.002 < LID_BOX_CAGED < 0.1 - 0.002
    # The lid triangle less r_f about its bars (x-axis and 45°): apex on the
    # bisector, a leg along y = r_f to the rim through (0.1, 0) and its 45° twin.
    eighth = math.pi / 8
    apex = 0.002 / math.sin(eighth) * np.array([math.cos(eighth), math.sin(eighth)])
    rim = 0.1 * math.cos(eighth) / np.array([math.cos(eighth), math.sin(eighth)])  # axis cuts
    foot = np.array([rim[0] * (1 - 0.002 / rim[1]), 0.002])
    assert np.linalg.norm(foot - apex) == pytest.approx(0.1 - 2 * math.sqrt(2) * 0.002)
    assert np.linalg.norm(foot - apex) < LID_BOX_CAGED
    assert 2 * LID_BOX_ESCAPES < chord - 2 * 0.002  # the small one slides out flat


def test_small_disk_slides_out_of_the_lid_box() -> None:
    theta = [math.pi / 2, math.pi / 2]
    report = verify(lid_box(LID_BOX_ESCAPES), theta, Pose(np.array([0.0, 0.0, 0.015])))
    assert report.verdict is Verdict.ESCAPES


def test_jammed_disk_in_the_lid_box_is_caged() -> None:
    theta = [math.pi / 2, math.pi / 2]
    report = verify(lid_box(LID_BOX_CAGED), theta, Pose(np.array([0.0, 0.0, 0.015])))
    # The cells' first level (1.15 mm × 0.32°, the Δ of 2 mm posts) holds more than
    # 5 M cells of the component; the centre flood's cubes, under 2 mm, prove it.
    assert report.verdict is Verdict.CAGED and report.method is Method.CENTRE_FLOOD
    assert report.capture is not None
    # Flat, the disk is free with its centre up to 3 mm sideways (its rim 0.1 −
    # 0.002 − 0.095 from the posts' surfaces), 13 mm up and 15 mm down: every cube
    # touching those centres is caged with the start. Flat on the lid's bars (z >
    # 0.03 + 0.002), 17 mm above the start, it is free and outside: no capture
    # reaches past that.
    assert 0.003 - 1e-9 <= report.capture.translation <= 0.032 - 0.015


def thick_box(radius: float) -> Problem:
    """Eight posts 0.05 m tall and 0.03 m thick (r_f) on a circle of radius
    0.1 m, a lid of eight bars meeting on the axis, around a disk of ``radius``."""
    return problem_from_dict({
        "hand": {"fingers": 8, "link_lengths": [0.05, 0.1], "palm_circumradius": 0.1,
                 "finger_radius": 0.03, "joint_limits": [[0.0, math.pi], [0.0, math.pi]]},
        "object": {"shape": "disk", "radius": radius},
        "start": {"theta": [math.pi / 2, math.pi / 2]}}, name="thick_box")


def test_a_disk_wider_than_every_window_of_the_thick_box_is_caged() -> None:
    """By hand (the argument of the lid box above): on a side face the free
    window is chord − 2 r_f = 0.0165 m wide and 0.05 m tall, so a half-diameter
    pointing down or sideways meets the palm edge or a post within its
    diagonal, 0.0527 m; on a lid triangle the points 0.03 m from both bars form
    a triangle of height 0.014 m and base 0.0115 m, under 0.016 m across; the
    disk in a face's plane meets a post or a bar. So a disk of radius 0.062 m
    (8 mm from the posts, flat 1 cm above the palm) is caged. Both provers
    must prove it, and a disk 0.014 m across slides out flat between posts."""
    chord = 2 * 0.1 * math.sin(math.pi / 8)
    window = math.hypot(chord - 0.06, 0.05)
    apex = 0.03 / math.sin(math.pi / 8)  # nearest point 0.03 m from both bars
    height = 0.1 * math.cos(math.pi / 8) - apex
    base = chord - 2 * 0.03 / math.sin(3 * math.pi / 8)
    across = max(math.hypot(height, 0.5 * base), base)
    assert max(window, across) < 0.062 < 0.1 - 0.03
    theta = [math.pi / 2, math.pi / 2]
    pose = Pose(np.array([0.0, 0.0, 0.01]))
    report = verify(thick_box(0.062), theta, pose)
    assert report.verdict is Verdict.CAGED and report.capture is not None
    # The rim reaches a post's axis after 0.038 m, deep inside it: no farther.
    assert 0.0 < report.capture.translation < 0.1 - 0.062
    assert certify(thick_box(0.062), theta, pose).caged  # the centre flood, independently
    assert 2 * 0.007 < chord - 0.06
    small = verify(thick_box(0.007), theta, pose)
    assert small.verdict is Verdict.ESCAPES


@pytest.mark.parametrize("shape", ["sphere", "disk"])
def test_open_hand_escapes(shape: str) -> None:
    problem = paper(shape)
    pose = Pose(np.array([0.0, 0.0, 0.15]))
    report = verify(problem, [0.0, 0.0, 0.0], pose)
    assert report.verdict is Verdict.ESCAPES and report.method is Method.CSPACE_CELLS
    assert len(report.escape_path) >= 2


# --- the counterexample, the paper's cages, the opened hands ------------------------------

# docs/reference.md, "What the paper leaves out", item 4.
COUNTEREXAMPLE = PROBLEMS / "disk_counterexample.toml"


def test_disk_counterexample_escapes() -> None:
    problem = load_problem(COUNTEREXAMPLE)
    theta = problem.start_theta
    pose = Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION))
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.ESCAPES
    # Re-checked here: dense poses along the path keep the fingers' cores farther
    # than their radius from the disk, and the disk off the palm.
    segments = [(p, q) for f in joints(4, CEX_PALM_RADIUS, CEX_LINKS, theta)
                for p, q in itertools.pairwise(f)]
    t = np.linspace(0.0, 1.0, 300)[:, None]
    for start, end in itertools.pairwise(report.escape_path):
        assert np.allclose(start.quaternion, end.quaternion)  # a straight slide
        for s in np.linspace(0.0, 1.0, 200):
            c = (1 - s) * start.position + s * end.position
            n = start.rotation[:, 2]
            for p, q in segments:
                assert point_disk(p + t * (q - p), c, n, 0.1).min() > 0.002
    assert np.linalg.norm(report.escape_path[-1].position) > 0.4


@pytest.mark.parametrize("name", ["sphere", "disk"])
def test_optimiser_cage_is_caged_with_a_capture_region(name: str) -> None:
    theta, pose = optimiser_pose(name)
    report = verify(paper(name), theta, pose)
    assert report.verdict is Verdict.CAGED and report.method is Method.CSPACE_CELLS
    assert report.capture is not None and report.capture.translation > 0.0
    if name == "disk":
        assert report.capture.rotation is not None and report.capture.rotation > 0.0
    assert report.cells is not None and report.cells.details.visited > 0


def test_optimiser_ring_cage_is_caged() -> None:
    """The slowest test here (about 30 s): a loose topological cage."""
    theta, pose = optimiser_pose("ring")
    proof = prove(paper("ring"), theta, pose)
    assert proof.verdict is Verdict.CAGED
    assert proof.capture is not None and proof.capture.rotation is not None
    assert proof.capture.translation > 0.01  # loose: centimetres of play


def test_opened_sphere_hand_caged_at_085_and_escapes_at_083() -> None:
    theta, pose = optimiser_pose("sphere")
    caged = prove(paper("sphere"), 0.85 * np.array(theta), pose)
    assert caged.verdict is Verdict.CAGED
    escapes = prove(paper("sphere"), 0.83 * np.array(theta), pose)
    assert escapes.verdict is Verdict.ESCAPES
    assert escapes.path_clearance is not None and escapes.path_clearance > 0.0


def test_opened_ring_hand_escapes_at_084() -> None:
    theta, pose = optimiser_pose("ring")
    proof = prove(paper("ring"), 0.84 * np.array(theta), pose)
    assert proof.verdict is Verdict.ESCAPES
    assert proof.path_clearance is not None and proof.path_clearance > 0.0


def test_box_sphere_verdict_matches_the_gap() -> None:
    """Never a wrong proof: caged only above the closed-form escape radius,
    escapes only below it; a quarter of the radii at least on each side get
    their proof."""
    gap = 0.5 * (0.1 * math.sqrt(2.0) - 0.02)
    reached = reach.counter("test_verify_cspace: box sphere verdict against the gap")

    @settings(max_examples=8, deadline=None, derandomize=True)
    @given(st.floats(0.04, 0.075))
    def check(radius: float) -> None:
        proof = prove(box_problem("sphere", radius), [math.pi / 2, math.pi / 2],
                      Pose(np.array([0.0, 0.0, 0.1])), budget=200_000)
        reached["cases"] += 1
        if proof.verdict is Verdict.CAGED:
            reached["caged"] += 1
            assert radius >= gap - 1e-9
        elif proof.verdict is Verdict.ESCAPES:
            reached["escapes"] += 1
            assert radius <= gap + 1e-9

    check()
    reach.require(reached, "caged", "escapes")


def test_resized_objects_keep_their_centre() -> None:
    resized = resized_object
    ring = paper("ring").object
    smaller = resized(ring, 0.02)
    assert smaller.size == pytest.approx(0.02)
    assert smaller.core_radius == pytest.approx(ring.core_radius)  # type: ignore[attr-defined]
    assert resized(Sphere(0.1), 0.05) == Sphere(0.05)
    assert dataclasses.replace(paper("disk"), object=resized(Disk(0.1), 0.07)).object.size == 0.07


def test_palm_wall_stops_the_centre_only_inside_the_palm() -> None:
    """A vertical move through the palm's plane is no adjacency exactly when the
    face crossed lies inside the palm (here the diamond |x| + |y| ≤ 0.0799 m of
    the paper's disk hand), for any orientation cell."""
    problem = paper("disk")
    bounds = bounds_of(problem, [0.991, 1.240, 1.276])
    grid = next(levels(bounds, 0.001))
    assert grid.wall is not None
    plane = grid.wall.plane
    assert abs(grid.origin[2] + plane * grid.edge) < 1e-12  # z = 0 is a grid plane
    rng = np.random.default_rng(5)
    palm_radius = 0.113 / math.sqrt(2.0)
    for _ in range(300):
        ix, iy = rng.integers(0, grid.counts[0]), rng.integers(0, grid.counts[1])
        o = rng.integers(0, grid.axes.count)
        below = np.array([[ix, iy, plane - 1, o]])
        above = np.array([[ix, iy, plane, o]])
        x0, y0 = grid.origin[0] + ix * grid.edge, grid.origin[1] + iy * grid.edge
        corners = [(x0 + dx, y0 + dy) for dx in (0, grid.edge) for dy in (0, grid.edge)]
        inside = all(abs(x) + abs(y) < palm_radius - 1e-9 for x, y in corners)
        assert bool(grid.wall.barred(below[:, :3], above[:, :3])[0]) == inside
        assert bool(grid.wall.barred(above[:, :3], below[:, :3])[0]) == inside
        side = np.array([[ix + 1, iy, plane - 1, o]])
        assert not grid.wall.barred(below[:, :3], side[:, :3])[0]  # sideways: never walled
