"""The disk certificate: ``certify`` never accepts an
escaping disk, and the paper's disk cages are proven by the centre flood.

Expected values come from this file: distances by dense sampling and plane
geometry written here, escapes by an escape search written here on python-fcl
distances (cageopt.collision), never from the proof's own numpy bounds.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st
from internals import DiskBodies, palm_depth, pierce_depth
from own_geometry import (
    CEX_FINGER_RADIUS,
    CEX_LINKS,
    CEX_PALM_RADIUS,
    CEX_POSITION,
    CEX_QUATERNION,
    CEX_THETA,
    Body,
    OwnHand,
    random_walks,
)
from scipy.spatial.transform import Rotation

from cageopt import Hand, Pose, Problem, certify, load_problem
from cageopt.certificate import CertificateStatus
from cageopt.collision import clearance as fcl_clearance
from cageopt.collision import hand_bodies
from cageopt.geometry.distances import paired_segment_disk_bounds
from cageopt.objects import Disk
from cageopt.placement import place_object
from cageopt.proofs import Budget, Proof, Verdict

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
DISK_THETA = [0.991, 1.240, 1.276]
# The counterexample of docs/reference.md ("What the paper leaves out", item 4).
COUNTEREXAMPLE = PROBLEMS / "disk_counterexample.toml"


def disk_axis(quaternion: list[float]) -> np.ndarray:
    return Rotation.from_quat(quaternion, scalar_first=True).as_matrix()[:, 2]


def quaternion_for(axis: np.ndarray) -> np.ndarray:
    """A unit quaternion [w, x, y, z] turning local z onto ``axis``."""
    rotation, _ = Rotation.align_vectors([axis / np.linalg.norm(axis)], [[0.0, 0.0, 1.0]])
    x, y, z, w = rotation.as_quat()
    return np.array([w, x, y, z])


# --- an escape search of our own (python-fcl distances) -----------------------------------

def escape_found(problem: Problem, theta: np.ndarray, pose: Pose, *, directions: int = 26,
                 max_steps: int = 250) -> bool:
    """Whether the disk provably leaves the hand's reach along a straight slide,
    optionally turning its axis steadily by up to 10°, in any of ``directions``
    directions: each step is at most 0.9 of the current clearance c_k, so with
    c_{k+1} > 0 consecutive poses are closer than c_k + c_{k+1} and the motion
    between them is collision-free. Clearances from python-fcl."""
    hand, obj = problem.hand, problem.object
    joints = hand.joint_positions(theta)
    bodies = hand_bodies(hand, joints)
    reach = float(np.linalg.norm(joints, axis=2).max()) + hand.finger_radius + obj.size
    start_axis = np.array(pose.rotation[:, 2])
    grid = [np.array(v, float) for v in np.ndindex(3, 3, 3) if v != (1, 1, 1)]
    moves = [(d - 1.0) / np.linalg.norm(d - 1.0) for d in grid][:directions]
    helper = np.cross(start_axis, [1.0, 0.0, 0.0] if abs(start_axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    turns = [0.0, math.radians(10.0), -math.radians(10.0)]
    for move in moves:
        for turn in turns:
            position, angle = pose.position.copy(), 0.0
            for _ in range(max_steps):
                axis = Rotation.from_rotvec(angle * helper / np.linalg.norm(helper)).apply(
                    start_axis)
                gap, _ = fcl_clearance(hand, joints, obj, Pose(position, quaternion_for(axis)),
                                       bodies)
                if gap < 1e-6:
                    break
                if float(np.linalg.norm(position)) > reach:
                    return True
                # Slide by s with the axis turning by turn · s / 0.1 rad (up to
                # ±10°): every disk point moves at most s + r |Δangle| = 0.9 gap.
                rate = turn / 0.1
                step = 0.9 * gap / (1.0 + obj.size * abs(rate))
                position = position + step * move
                angle = float(np.clip(angle + rate * step, -abs(turn), abs(turn)))
    return False


# --- the counterexample ---------------------------------------------------------------------

def test_counterexample_is_not_caged_by_the_api_and_the_residuals_still_hold() -> None:
    problem = load_problem(COUNTEREXAMPLE)
    cert = certify(problem, CEX_THETA, Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION)))
    assert not cert.caged and cert.status is CertificateStatus.NOT_CAGED
    assert cert.failures == ("disk_proof",)  # nothing else fails
    assert all(value >= 0.0 for value in cert.conditions.values())  # the paper's all hold
    assert cert.enclosure == 1 and cert.proof == "centre_flood"
    assert cert.disk_proof is not None and cert.disk_proof.verdict is Verdict.ESCAPES
    # The slide it names is the one of docs/reference.md: along (cos 45°, sin 45°, 0).
    assert cert.disk_proof.details.point is not None
    assert np.allclose(cert.disk_proof.details.point, [math.sqrt(0.5), math.sqrt(0.5), 0.0])
    # And our own escape search (fcl distances) finds an escape too: it can fail.
    assert escape_found(problem, np.array(CEX_THETA), cert.object_pose)


def test_counterexample_check_cli_says_not_caged_naming_the_proof(
        capsys: pytest.CaptureFixture[str]) -> None:
    from cageopt.cli import main

    args = ["check", str(COUNTEREXAMPLE), "--theta", ",".join(map(str, CEX_THETA)),
            "--position=" + ",".join(map(str, CEX_POSITION)),
            "--quaternion=" + ",".join(map(str, CEX_QUATERNION))]
    assert main([*args, "--json"]) == 1
    payload = json.loads(capsys.readouterr().out)
    assert payload["caged"] is False and payload["status"] == "not_caged"
    assert payload["failures"] == ["disk_proof"]
    assert payload["proof"] == "centre_flood"
    assert payload["disk_proof"]["status"] == "escapes"
    assert "slides out" in payload["disk_proof"]["reason"]
    assert min(payload["conditions"].values()) >= 0.0
    assert main(args) == 1
    text = capsys.readouterr().out
    assert "NOT CAGED (fails: disk_proof)" in text and "slides out" in text


def test_prove_false_is_unproven_never_caged() -> None:
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    cert = certify(problem, [1.147231, 1.2507664, 1.38936445], prove=False)
    assert cert.status is CertificateStatus.UNPROVEN and not cert.caged
    assert cert.failures == () and cert.disk_proof is None
    assert cert.to_json()["status"] == "unproven"


def test_composite_through_a_disk_primitive_inherits_the_proof() -> None:
    """A thin coin mesh at the counterexample's pose: its disk primitive is
    refused by the disk proof, so the composite is not caged."""
    from cageopt.mesh.composite import certify_composite
    from cageopt.mesh_objects import load as meshes

    hand = Hand(4, np.array(CEX_LINKS), CEX_PALM_RADIUS, CEX_FINGER_RADIUS,
                np.array([CEX_THETA, CEX_THETA]).T.copy())
    coin = meshes.MeshObject(meshes.cylinder(0.1, 0.0005), primitive="disk")
    problem = Problem(hand, coin, np.array(CEX_THETA))
    cert = certify_composite(problem, CEX_THETA,
                             Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION)))
    assert not cert.caged
    assert "primitive:disk_proof" in cert.failures
    assert cert.primitive_certificate.proof == "centre_flood"


# --- the paper's disk -----------------------------------------------------------------------

def test_optimisers_paper_disk_cage_is_proven() -> None:
    from cageopt.synthesis import Status, synthesize

    problem = load_problem(PROBLEMS / "paper_disk.toml")
    result = synthesize(problem)
    assert result.status is Status.CAGED and result.certificate is not None
    proof = result.certificate.disk_proof
    assert proof is not None and proof.proven
    again = certify(problem, result.theta, result.object_pose)  # independent re-check
    assert again.caged and again.disk_proof is not None and again.disk_proof.proven
    assert not escape_found(problem, np.asarray(result.theta), result.object_pose)


def test_papers_own_disk_theta_is_proven() -> None:
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    cert = certify(problem, DISK_THETA)
    assert cert.caged, cert.disk_proof
    assert cert.disk_proof is not None and cert.disk_proof.proven
    assert cert.disk_proof.details.cubes > 1 and cert.disk_proof.details.walls > 0


# --- the hypothesis test: caged means no escape -----------------------------------------

#: Set CAGEOPT_TRUST_PAPER_DISK=1 to treat today's verdict (the paper's conditions and
#: winding only: prove=False, UNPROVEN) as caged: the test then fails (see the report).
TRUST_PAPER = os.environ.get("CAGEOPT_TRUST_PAPER_DISK") == "1"


@st.composite
def disk_cases(draw: st.DrawFn) -> tuple[Problem, np.ndarray, Pose]:
    """Two-link hands around the counterexample's with the fingertips closed (the
    second joint angle solves ρ_tip ≈ 0), disks placed on the palm axis, then
    tilted and shifted, or put in the mirror plane of a gap like the
    counterexample's."""
    fingers = draw(st.sampled_from([3, 4, 5]))
    first_link, palm = draw(st.floats(0.09, 0.15)), draw(st.floats(0.06, 0.085))
    first = draw(st.floats(0.95, 1.25))
    inward = palm + first_link * math.cos(first)  # the second link must come back this far
    links = np.array([first_link, inward + draw(st.floats(0.005, 0.06))])
    reach = -inward / links[1]
    second = math.acos(reach) - first + draw(st.floats(-0.03, 0.03))
    theta = np.array([first, second])
    hand = Hand(fingers, links, palm, draw(st.floats(0.002, 0.01)),
                np.array([[0.0, math.pi]] * 2))
    problem = Problem(hand, Disk(draw(st.floats(0.08, 0.11))), theta)
    placed = place_object(problem, hand.joint_positions(theta))
    mode = draw(st.sampled_from(["placed", "tilted", "mirror"]))
    tilt = draw(st.floats(0.0, math.radians(35.0)))
    azimuth = draw(st.floats(0.0, 2.0 * math.pi))
    if mode == "mirror":  # the counterexample's family: standing across a gap's mirror plane
        mirror = math.pi / fingers
        rho = draw(st.floats(0.0, 0.09))
        position = np.array([rho * math.cos(mirror), rho * math.sin(mirror),
                             float(placed.position[2]) + draw(st.floats(-0.02, 0.03))])
        base = np.array([-math.sin(mirror), math.cos(mirror), 0.0])
    else:
        shift = 0.0 if mode == "placed" else 0.01
        position = placed.position + shift * np.array([draw(st.floats(-1, 1)) for _ in range(3)])
        base = np.array([0.0, 0.0, 1.0])
        tilt = 0.0 if mode == "placed" else tilt
    u = unit(np.cross(base, [1.0, 0.0, 0.0] if abs(base[0]) < 0.9 else [0.0, 1.0, 0.0]))
    v = np.cross(base, u)
    axis = math.cos(tilt) * base + math.sin(tilt) * (math.cos(azimuth) * u + math.sin(azimuth) * v)
    return problem, theta, Pose(position, quaternion_for(axis))


def counterexample_case() -> tuple[Problem, np.ndarray, Pose]:
    hand = Hand(4, np.array(CEX_LINKS), CEX_PALM_RADIUS, CEX_FINGER_RADIUS,
                np.array([[0.0, math.pi]] * 2))
    theta = np.array(CEX_THETA)
    return (Problem(hand, Disk(0.1), theta), theta,
            Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION)))


@st.composite
def box_cases(draw: st.DrawFn) -> tuple[Problem, np.ndarray, Pose]:
    """Six thick posts (r_f 26–30 mm, 45–60 mm tall) on a circle of 0.1 m under a
    lid of bars meeting on the axis, around a flat disk halfway between the palm
    and the bars: most of these are caged (like the thick box of
    tests/test_verify_cspace.py), and the flood proves them within its budget."""
    fingers = 6
    finger, post = draw(st.floats(0.026, 0.03)), draw(st.floats(0.045, 0.06))
    # 8–12 mm from the posts: more than half a flood cube (r_f / 4) of play.
    radius = 0.1 - finger - draw(st.floats(0.008, 0.012))
    hand = Hand(fingers, np.array([post, 0.1]), 0.1, finger, np.array([[0.0, math.pi]] * 2))
    theta = np.array([0.5 * math.pi, 0.5 * math.pi])
    height = 0.5 * (post - finger) + draw(st.floats(-0.003, 0.003))
    return Problem(hand, Disk(radius), theta), theta, Pose(np.array([0.0, 0.0, height]))


def in_flood(proof: Proof, start: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(K,) whether each centre lies in a closed cube of the flood's component U
    (cube o is centred at the start + (0, 0, lift) + side · o)."""
    flood = proof.details
    assert flood.component is not None
    cubes = {tuple(o) for o in flood.component}
    scaled = (centres - start - np.array([0.0, 0.0, flood.lift])) / flood.cube + 0.5
    return np.array([any(tuple(np.floor(x + e).astype(int)) in cubes for e in (-1e-9, 1e-9))
                     for x in scaled])


def own_hand(problem: Problem, theta: np.ndarray) -> OwnHand:
    hand = problem.hand
    return OwnHand(hand.fingers, float(hand.palm_radius), [float(v) for v in hand.link_lengths],
                   float(hand.finger_radius), [float(v) for v in theta])


def test_whenever_certify_says_caged_no_escape_is_found() -> None:
    """Soundness of the disk's cage proof against searches of our own: from a
    proven start, no straight slide (python-fcl) and no random walk in position ×
    axis (the tests' own geometry) gets out, and every pose the walks reach has
    its centre in the flood's component U (what the proof claims: a cube that a
    free motion enters is never a wall). At least a quarter of the cases are
    proven caged."""
    reached = reach.counter("test_disk_proof: certify's caged against our searches")

    @settings(max_examples=6, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
    @given(st.one_of(disk_cases(), box_cases(), box_cases()))
    @example(counterexample_case())
    def check(case: tuple[Problem, np.ndarray, Pose]) -> None:
        problem, theta, pose = case
        cert = certify(problem, theta, pose, prove=not TRUST_PAPER, budget=Budget(cells=60_000))
        said_caged = cert.caged or (TRUST_PAPER and cert.status is CertificateStatus.UNPROVEN)
        event(cert.status.value if cert.disk_proof is None
              else cert.disk_proof.details_json()["status"])
        reached["cases"] += 1
        if not said_caged:
            return
        reached["caged"] += 1
        axis = np.asarray(pose.rotation[:, 2])
        if problem.hand.fingers < 6:  # the counterexample's family: slides first
            assert not escape_found(problem, theta, pose)
        walks = random_walks(own_hand(problem, theta), Body("disk", problem.object.size),
                             pose.position, axis, walkers=12, steps=50)
        assert not walks.escaped
        if cert.disk_proof is not None and cert.proof == "centre_flood":
            assert in_flood(cert.disk_proof, pose.position, walks.centres).all()

    check()
    reach.require(reached, "caged")


# --- the bounds the proof rests on ------------------------------------------------------

def sampled_disk_distance(points: np.ndarray, centre: np.ndarray, normal: np.ndarray,
                          radius: float) -> np.ndarray:
    """Point–disk distances written out here: height above the plane and the
    radial excess beyond the rim."""
    rel = points - centre
    height = rel @ normal
    radial = np.linalg.norm(rel - np.outer(height, normal), axis=1)
    return np.hypot(height, np.maximum(radial - radius, 0.0))


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


vectors = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=200, deadline=None)
@given(vectors, vectors, vectors, vectors.filter(lambda v: np.linalg.norm(v) > 0.1),
       st.floats(0.01, 0.5))
def test_segment_disk_bounds_bracket_the_sampled_distance(a: np.ndarray, b: np.ndarray,
                                                          c: np.ndarray, n: np.ndarray,
                                                          radius: float) -> None:
    n = unit(n)
    lower, upper = paired_segment_disk_bounds(a[None], b[None], c[None], n[None], radius, 30)
    t = np.linspace(0.0, 1.0, 20001)[:, None]
    sampled = sampled_disk_distance(a + t * (b - a), c, n, radius)
    # The true minimum lies within |b − a| / 20000 of the sampled one (1-Lipschitz).
    slack = float(np.linalg.norm(b - a)) / 20000 + 1e-12
    assert lower[0] <= sampled.min() + 1e-12
    assert upper[0] >= sampled.min() - slack
    assert upper[0] - lower[0] <= 1e-5 * float(np.linalg.norm(b - a)) + slack


def perturbed(centre: np.ndarray, normal: np.ndarray, radius: float, budget: float,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A disk every point of which is within ``budget`` of the given one's:
    shift by s, turn by an angle φ with s + 2 r sin(φ/2) ≤ budget."""
    share = rng.uniform(0.0, 1.0)
    shift = share * budget * unit(rng.normal(size=3))
    angle = 2.0 * math.asin(min(1.0, (1.0 - share) * budget / (2.0 * radius)))
    turned = Rotation.from_rotvec(angle * unit(np.cross(normal, rng.normal(size=3)))).apply(normal)
    return centre + shift, turned


def pierced(a: np.ndarray, b: np.ndarray, centre: np.ndarray, normal: np.ndarray,
            radius: float) -> bool:
    """Whether the segment a–b crosses the disk (plane crossing inside the rim)."""
    ha, hb = (a - centre) @ normal, (b - centre) @ normal
    if ha * hb > 0.0:
        return False
    t = ha / (ha - hb) if ha != hb else 0.0
    return float(np.linalg.norm(a + t * (b - a) - centre)) <= radius


def test_depth_bounds_survive_every_motion_below_them() -> None:
    """Where the pierce or palm depth bound is δ > 0, every disk moved by less
    than δ still meets the capsule (its axis within r_f) or the palm; at least
    a quarter of the draws have disks of each kind to check."""
    reached = reach.counter("test_disk_proof: depth bounds survive motions below them")

    @settings(max_examples=60, deadline=None)
    @given(st.integers(0, 2**32 - 1))
    def check(seed: int) -> None:
        rng = np.random.default_rng(seed)
        hand = Hand(4, np.array([0.1, 0.1]), 0.08, 0.01, np.array([[0.0, 3.0]] * 2))
        theta = rng.uniform([0.6, 0.6], [1.6, 1.6])
        bodies = DiskBodies.of(hand, hand.joint_positions(theta))
        centres = rng.uniform([-0.15, -0.15, -0.05], [0.15, 0.15, 0.2], size=(400, 3))
        normals = rng.normal(size=(400, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        radius = 0.1
        pierce = pierce_depth(bodies, centres, normals, radius)
        palm = palm_depth(bodies, centres, normals, radius)
        square = np.asarray(hand.palm_vertices)
        reached["cases"] += 1
        reached["pierced"] += bool(np.any(pierce > 1e-4))
        reached["palm"] += bool(np.any(palm > 1e-4))
        for k in np.flatnonzero(pierce > 1e-4)[:20]:
            c, n = perturbed(centres[k], normals[k], radius, 0.999 * pierce[k], rng)
            # Hits some capsule: a link's axis within r_f of the disk (sampled: an upper bound).
            t = np.linspace(0.0, 1.0, 4001)[:, None]
            near = min(sampled_disk_distance(a + t * (b - a), c, n, radius).min()
                       for a, b in zip(bodies.starts, bodies.ends, strict=True))
            assert near <= hand.finger_radius + 1e-12
        for k in np.flatnonzero(palm > 1e-4)[:20]:
            c, n = perturbed(centres[k], normals[k], radius, 0.999 * palm[k], rng)
            # Meets the palm square: its edges or diagonals pierce the disk, or the
            # disk's chord in z = 0 has a point inside the square (sampled).
            chords = [(square[i], square[(i + 1) % 4]) for i in range(4)] + [(square[0],
                                                                               square[2])]
            hits = any(pierced(a, b, c, n, radius) for a, b in chords)
            assert hits or chord_inside(c, n, radius, hand)

    check()
    reach.require(reached, "pierced", "palm")


def chord_inside(centre: np.ndarray, normal: np.ndarray, radius: float, hand: Hand) -> bool:
    """Whether the disk's chord in z = 0 has a sampled point inside the palm."""
    d = unit(np.cross(normal, [0.0, 0.0, 1.0]))
    horizontal = normal.copy()
    horizontal[2] = 0.0
    foot = centre - np.array([0, 0, centre[2]]) + (
        normal[2] * centre[2] / (horizontal @ horizontal)) * horizontal
    s = np.linspace(-radius, radius, 2001)[:, None]
    points = foot + s * d
    points = points[np.linalg.norm(points - centre, axis=1) <= radius]
    apothem = hand.palm_radius * math.cos(math.pi / 4)
    angles = np.pi / 4 + np.arange(4) * np.pi / 2
    outward = np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=1)
    return bool(((points @ outward.T).max(axis=1) <= apothem).any())


def test_the_flood_does_not_step_through_the_palm() -> None:
    """The palm wall of the centre flood: a step across z = 0 is barred exactly
    when the two cubes' common set lies strictly inside the palm polygon (the
    square with corners (±0.1, 0), (0, ±0.1): |x| + |y| < 0.1 inside), by hand."""
    from internals import palm_wall as _palm_wall

    from cageopt.geometry.grids import NEIGHBOURS as _NEIGHBOURS
    from cageopt.hand import Hand

    hand = Hand(fingers=4, link_lengths=(0.1,), palm_radius=0.1, finger_radius=0.01,
                joint_limits=((0.0, math.pi),))
    side, span = 0.01, 20
    origin = np.array([0.0, 0.0, 0.005])  # cube k = span spans z ∈ [0, 0.01]: z = 0 is a face
    steps = _palm_wall(hand, origin, side, span)
    down = int(np.nonzero((_NEIGHBOURS == [0, 0, -1]).all(axis=1))[0][0])
    level = int(np.nonzero((_NEIGHBOURS == [1, 0, 0]).all(axis=1))[0][0])
    # Over the palm's centre: barred straight down, free sideways.
    centre_cube = np.array([[span, span, span]])
    assert not steps(centre_cube)[0, down] and steps(centre_cube)[0, level]
    # x ∈ [0.085, 0.095], y ∈ [−0.005, 0.005]: the corner (0.095, 0.005) is on the edge.
    assert steps(np.array([[span + 9, span, span]]))[0, down]
    # x ∈ [0.075, 0.085]: |x| + |y| ≤ 0.09 at every corner, inside.
    assert not steps(np.array([[span + 8, span, span]]))[0, down]
    # From below, the same.
    assert not steps(np.array([[span + 8, span, span - 1]]))[0, 25 - down]
    # Two fingers: the palm is a segment, nothing is barred.
    pair = Hand(fingers=2, link_lengths=(0.1,), palm_radius=0.1, finger_radius=0.01,
                joint_limits=((0.0, math.pi),))
    assert _palm_wall(pair, origin, side, span)(centre_cube).all()
