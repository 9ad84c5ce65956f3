"""The paper's three configurations are certified
caged, with margins and clearances computed here by hand; the enclosure
counterexample, the open hand, penetration and joint limits are refused.

Every expected number is computed in this file from the paper's formulas and
plain 2-D geometry in a finger's plane, never read back from the code.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cageopt import Hand, Pose, Problem, certify, load_problem
from cageopt.enclosure import cage_surface, winding_number
from cageopt.geometry.linking import linking_number
from cageopt.objects import Sphere

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE_THETA = [1.063, 0.994, 0.402]
DISK_THETA = [0.991, 1.240, 1.276]
RING_THETA = [0.914, 1.069, 0.669]
RING_QUATERNION = [0.7071068, 0.0, 0.7071068, 0.0]
COUNTEREXAMPLE_THETA = [2.928, 0.361, 2.29]
FINGER_RADIUS = 0.01


def problem(name: str) -> Problem:
    return load_problem(PROBLEMS / f"paper_{name}.toml")


def pose(position: list[float], quaternion: list[float] | None = None) -> Pose:
    return Pose(np.array(position, float), np.array(quaternion or [1.0, 0.0, 0.0, 0.0]))


# --- hand computations ------------------------------------------------------------------

def profile(palm_radius: float, lengths: list[float], theta: list[float]) -> np.ndarray:
    """(L+1,) joints of one finger as complex numbers ρ + i z (docs/reference.md)."""
    steps = np.array(lengths) * np.exp(1j * np.cumsum(theta))
    return palm_radius + np.concatenate([[0.0], np.cumsum(steps)])


def joints_3d(fingers: int, chain: np.ndarray) -> np.ndarray:
    """(N, L+1, 3) joints: finger i is the profile in the plane of u_i and e_z."""
    phi = 2 * np.pi * np.arange(fingers) / fingers
    u = np.stack([np.cos(phi), np.sin(phi), np.zeros(fingers)], axis=1)
    return chain.real[None, :, None] * u[:, None, :] + chain.imag[None, :, None] * np.array(
        [0.0, 0.0, 1.0])


def point_segment(p: complex, a: complex, b: complex) -> float:
    """Distance from p to the segment a–b in the plane."""
    ab = b - a
    t = min(max(((p - a) * ab.conjugate()).real / abs(ab) ** 2, 0.0), 1.0)
    return abs(p - (a + t * ab))


def segment_segment(a: complex, b: complex, c: complex, d: complex) -> float:
    """Distance between two non-crossing segments in the plane."""
    def side(p: complex, q: complex, r: complex) -> float:
        return ((q - p).conjugate() * (r - p)).imag

    crossing = side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0
    assert not crossing
    return min(point_segment(a, c, d), point_segment(b, c, d), point_segment(c, a, b),
               point_segment(d, a, b))


def sphere_thresholds(chain: np.ndarray, lengths: list[float], fingers: int, radius: float
                      ) -> dict[str, float]:
    """Smallest sphere radius for which each of (11), (12), (14) holds [m]."""
    d = 2.0 * np.abs(chain.real) * math.sin(math.pi / fingers)

    def leg_sine(j: int) -> float:  # 0-based link j
        return math.sqrt(1.0 - ((d[j] - d[j + 1]) / (2.0 * lengths[j])) ** 2)

    out = {}
    for j in range(1, len(lengths)):  # eq. (11), j = 2 … L
        out[f"eq11_j{j + 1}"] = leg_sine(j) * max(d[j], d[j + 1]) / 2.0

    # Eq. (12) with d'_1(r) of (13): the smallest r where r/s_1 > max(d'_1, d_2)/2, by
    # bisection (the left side grows with r, d'_1 shrinks).
    def holds(r: float) -> bool:
        d1p = (lengths[0] - r) / lengths[0] * abs(d[0] - d[1]) + min(d[0], d[1])
        return r / leg_sine(0) > max(d1p, d[1]) / 2.0

    lo, hi = 0.0, lengths[0]
    assert holds(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    out["eq12"] = hi
    out["eq14"] = abs(chain[-1].real)  # r_c
    return out


def sphere_clearance(chain: np.ndarray, height: float, radius: float) -> float:
    """A sphere centred on the palm axis at ``height``: the centre lies in every
    finger's plane, so distances are 2-D; the palm is below the centre."""
    centre = complex(0.0, height)
    links = min(point_segment(centre, a, b) for a, b in itertools.pairwise(chain))
    return min(height - radius, links - radius - FINGER_RADIUS)


# --- the paper's configurations are caged ------------------------------------------------

def test_sphere_caged_with_hand_margin_and_clearance() -> None:
    prob = problem("sphere")
    chain = profile(0.1412 / math.sqrt(2.0), [0.1] * 3, SPHERE_THETA)
    thresholds = sphere_thresholds(chain, [0.1] * 3, 4, 0.1)
    assert max(thresholds, key=thresholds.__getitem__) == "eq11_j2"  # eq. (11), j = 2 binds
    margin = 0.1 - max(thresholds.values())
    assert margin == pytest.approx(0.00091, abs=1e-5)

    cert = certify(prob, SPHERE_THETA, pose([0.0, 0.0, 0.11]))
    assert cert.caged, cert.failures
    assert not cert.pose_chosen
    assert cert.margin == pytest.approx(margin, abs=1e-9)
    assert cert.binding == "eq11_j2"
    for name, threshold in thresholds.items():
        assert cert.conditions[name] == pytest.approx(0.1 - threshold, abs=1e-9), name
    assert cert.clearance == pytest.approx(sphere_clearance(chain, 0.11, 0.1), abs=1e-7)
    assert cert.clearance > 0 and cert.conditions["eq7"] == cert.clearance
    assert cert.enclosure == pytest.approx(1.0)


def test_disk_caged_with_hand_margin_and_clearance() -> None:
    prob = problem("disk")
    palm_radius = 0.113 / math.sqrt(2.0)
    chain = profile(palm_radius, [0.08] * 3, DISK_THETA)
    joints = joints_3d(4, chain)
    links = 3
    # (16): joint j and k ≠ j of one finger; (17): joint j of finger i and k of i+1,
    # with the paper's ranges j = 1 … L, k = 1 … L+1.
    same = [np.linalg.norm(joints[0, j] - joints[0, k])
            for j in range(links) for k in range(links + 1) if k != j]
    adjacent = [np.linalg.norm(joints[0, j] - joints[1, k])
                for j in range(links) for k in range(links + 1)]
    margin = 0.1 - max(same + adjacent) / 2.0
    assert margin == pytest.approx(0.0125, abs=1e-4)
    # Thick-finger (15): adjacent tips within two finger radii.
    eq15 = FINGER_RADIUS - abs(chain[-1].real) * math.sin(math.pi / 4)
    assert eq15 > 0

    cert = certify(prob, DISK_THETA, pose([0.0, 0.0, 0.066]))
    assert cert.caged, cert.failures
    assert cert.margin == pytest.approx(margin, abs=1e-9)
    assert cert.conditions["eq15"] == pytest.approx(eq15, abs=1e-12)
    # The disk's trace in a finger's plane is the segment ρ ∈ [−r, r] at its height, and
    # the disk point nearest to any point of that plane lies on it: 2-D distances.
    trace = (complex(-0.1, 0.066), complex(0.1, 0.066))
    fingers = min(segment_segment(a, b, *trace)
                  for a, b in itertools.pairwise(chain))
    expected = min(0.066, fingers - FINGER_RADIUS)
    assert cert.clearance == pytest.approx(expected, abs=1e-6)
    assert cert.enclosure == pytest.approx(1.0)


def test_ring_caged_with_hand_margin_and_clearance() -> None:
    prob = problem("ring")
    chain = profile(0.1, [0.1] * 3, RING_THETA)
    gap = 2.0 * abs(chain[-1].real)  # the two tips mirror each other about the axis
    assert gap == pytest.approx(0.0655, abs=1e-3)
    margin = (0.1 - gap) / 2.0
    assert margin == pytest.approx(0.0173, abs=1e-4)

    cert = certify(prob, RING_THETA, pose([0.0, 0.0, 0.2], RING_QUATERNION))
    assert cert.caged, cert.failures
    assert cert.margin == pytest.approx(margin, abs=1e-9)
    assert abs(cert.enclosure) == pytest.approx(1.0)  # Hopf link
    # Upright ring: its core circle (radius 0.1, centre height 0.2) lies in the y–z plane
    # and meets the fingers' x–z plane at heights 0.1 and 0.3. A point of that plane is
    # nearest the circle at whichever of the two it is nearer.
    crossings = (complex(0.0, 0.1), complex(0.0, 0.3))
    segments = [*itertools.pairwise(chain)]
    fingers = min(point_segment(p, a, b) for p in crossings for a, b in segments)
    palm = min(point_segment(p, complex(-0.1, 0.0), complex(0.1, 0.0)) for p in crossings)
    expected = min(fingers - FINGER_RADIUS, palm) - 0.05
    # The fcl ring is a chain of capsules along 96 chords, inflated by their sagitta s so
    # that it contains the ring: chord points lie up to s inside the core circle, so the
    # distance is a lower bound at most 2 s below the truth.
    sagitta = 0.1 * (1.0 - math.cos(math.pi / 96))
    assert expected - 2.0 * sagitta - 1e-7 <= cert.clearance <= expected + 1e-7


@pytest.mark.parametrize(("name", "theta"), [("sphere", SPHERE_THETA), ("disk", DISK_THETA),
                                             ("ring", RING_THETA)])
def test_paper_configurations_caged_with_automatic_placement(name: str,
                                                             theta: list[float]) -> None:
    cert = certify(problem(name), theta)
    assert cert.caged, cert.failures
    assert cert.pose_chosen
    assert cert.clearance > 0


# --- refusals ------------------------------------------------------------------------------

def widened(prob: Problem, limits: list[list[float]]) -> Problem:
    return dataclasses.replace(prob, hand=dataclasses.replace(
        prob.hand, joint_limits=np.array(limits)))


def test_enclosure_counterexample() -> None:
    prob = widened(problem("sphere"), [[0.0, math.pi]] * 3)
    chain = profile(0.1412 / math.sqrt(2.0), [0.1] * 3, COUNTEREXAMPLE_THETA)
    thresholds = sphere_thresholds(chain, [0.1] * 3, 4, 0.1)
    assert all(t < 0.1 for t in thresholds.values())  # (11), (12), (14) all hold
    expected_clearance = sphere_clearance(chain, 0.15, 0.1)
    assert expected_clearance > 0  # and the sphere is clear of the hand

    cert = certify(prob, COUNTEREXAMPLE_THETA, pose([0.0, 0.0, 0.15]))
    for name in ("eq11_j2", "eq11_j3", "eq12", "eq14"):
        assert cert.conditions[name] >= 0, name
    assert cert.clearance == pytest.approx(expected_clearance, abs=1e-7)
    assert not cert.caged
    assert "enclosure" in cert.failures
    assert "eq7" not in cert.failures and "joint_limits" not in cert.failures
    assert cert.enclosure == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("name", ["sphere", "disk", "ring"])
def test_open_hand_not_caged(name: str) -> None:
    cert = certify(problem(name), [0.0, 0.0, 0.0])
    assert not cert.caged
    assert cert.failures


def test_open_hand_sphere_fails_eq14() -> None:
    cert = certify(problem("sphere"), [0.0, 0.0, 0.0], pose([0.0, 0.0, 0.11]))
    assert not cert.caged
    # r_c = R_p + 3 l = 0.3998 > r: eq. (14) fails by that much.
    assert "eq14" in cert.failures
    assert cert.conditions["eq14"] == pytest.approx(0.1 - (0.1412 / math.sqrt(2) + 0.3))


def test_finger_penetrating_object_names_eq7() -> None:
    chain = profile(0.1412 / math.sqrt(2.0), [0.1] * 3, SPHERE_THETA)
    expected = sphere_clearance(chain, 0.125, 0.1)
    assert expected < 0  # the fingertips dig into the sphere
    cert = certify(problem("sphere"), SPHERE_THETA, pose([0.0, 0.0, 0.125]))
    assert not cert.caged
    assert cert.failures == ("eq7",)
    assert cert.clearance == pytest.approx(expected, abs=1e-6)
    assert cert.clearance_body.startswith("finger")


def test_joint_limit_violation_named() -> None:
    prob = widened(problem("sphere"), [[0.0, 1.0], [0.0, 1.5708], [0.0, 1.5708]])
    cert = certify(prob, SPHERE_THETA, pose([0.0, 0.0, 0.11]))  # θ_1 = 1.063 > 1.0
    assert not cert.caged
    assert cert.failures == ("joint_limits",)
    assert "joint_limits" in certify(problem("sphere"), COUNTEREXAMPLE_THETA,
                                     pose([0.0, 0.0, 0.15])).failures


def test_ring_far_away_not_linked() -> None:
    cert = certify(problem("ring"), RING_THETA, pose([0.0, 0.0, 1.0], RING_QUATERNION))
    assert cert.enclosure == pytest.approx(0.0, abs=1e-6)
    assert not cert.caged
    assert "enclosure" in cert.failures


# --- enclosure numbers on constructed geometry ----------------------------------------------

def square_loop(centre: list[float], axis: int, size: float) -> np.ndarray:
    """A closed square of side 2·size around ``centre``, normal to coordinate ``axis``."""
    a, b = [k for k in range(3) if k != axis]
    corners = []
    for s, t in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        point = np.array(centre, float)
        point[a] += s * size
        point[b] += t * size
        corners.append(point)
    return np.array(corners)


def test_linking_number_of_constructed_loops() -> None:
    first = square_loop([0.0, 0.0, 0.0], 2, 1.0)
    linked = square_loop([1.0, 0.0, 0.0], 1, 0.5)  # passes through the first square once
    apart = square_loop([3.0, 0.0, 0.0], 1, 0.5)
    assert abs(linking_number(first, linked)) == pytest.approx(1.0, abs=1e-9)
    assert linking_number(first, linked) == pytest.approx(-linking_number(first, linked[::-1]))
    assert linking_number(first, apart) == pytest.approx(0.0, abs=1e-9)


def box_hand(links: int) -> tuple[np.ndarray, float, float]:
    """Four vertical fingers (θ_1 = π/2): the cage surface is the square prism
    |x| + |y| ≤ R_p, 0 ≤ z ≤ h; with a second link folded flat inward to the axis
    the top is closed by the links themselves (degenerate tip polygon)."""
    palm, height = 0.1, 0.2
    if links == 1:
        hand = Hand(4, np.array([height]), palm, FINGER_RADIUS, np.array([[0.0, 3.2]]))
        theta = [math.pi / 2]
    else:
        hand = Hand(4, np.array([height, palm]), palm, FINGER_RADIUS,
                    np.array([[0.0, 3.2], [0.0, 3.2]]))
        theta = [math.pi / 2, math.pi / 2]
    return cage_surface(hand.joint_positions(theta)), palm, height


def test_winding_number_inside_and_outside() -> None:
    """The winding number about points of the box hands: 1 inside the prism, 0
    outside; a quarter of the points at least on each side."""
    reached = reach.counter("test_certify_paper: winding number inside and outside")

    def check(near: bool, links: int, x: float, y: float, z: float) -> None:
        triangles, palm, height = box_hand(links)
        if near:  # half the points drawn near the prism (~4/5 of them inside), half beside it
            x, y, z = 0.375 * x, 0.375 * y, 0.5 * (z + 0.1)
        else:
            x = math.copysign(0.12 + 0.5 * abs(x), x)
        faces = (palm - abs(x) - abs(y), z, height - z)  # all > 0 exactly inside the prism
        assume(min(abs(f) for f in faces) > 1e-3)  # off the surface's planes
        number = winding_number(np.array([x, y, z]), triangles)
        expected = 1.0 if min(faces) > 0 else 0.0
        reached["cases"] += 1
        reached["inside" if expected else "outside"] += 1
        assert number == pytest.approx(expected, abs=1e-9)

    for near in (True, False):  # as many points near the prism as beside it
        settings(max_examples=30, deadline=None)(given(
            st.just(near), st.sampled_from([1, 2]), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2),
            st.floats(-0.1, 0.3))(check))()
    reach.require(reached, "inside", "outside")


def test_winding_number_paper_sphere_hand() -> None:
    hand = problem("sphere").hand
    triangles = cage_surface(hand.joint_positions(SPHERE_THETA))
    assert winding_number(np.array([0.0, 0.0, 0.11]), triangles) == pytest.approx(1.0)
    for outside in ([0.0, 0.0, 0.5], [0.3, 0.0, 0.1], [0.0, 0.0, -0.05]):
        assert winding_number(np.array(outside), triangles) == pytest.approx(0.0, abs=1e-9)


def test_placing_the_ring_prints_no_numerical_warnings() -> None:
    # Heights where the ring is not enclosed must score a finite sentinel: -inf
    # makes scipy's bounded search print "invalid value" warnings on stderr.
    import warnings

    problem = load_problem(PROBLEMS / "paper_ring.toml")
    for theta in ([0.179, 0.615, 0.812], [1.094, 0.46, 0.002]):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            certify(problem, theta)


# --- the certificate's record, its hints and its arguments ------------------------------

#: The fields of a certificate's JSON object (docs/reference.md).
JSON_FIELDS = {"caged", "theta", "margin", "binding", "clearance", "clearance_body",
               "self_clearance", "tip_contact", "object_pose", "pose_chosen", "conditions",
               "enclosure", "failures", "status", "proof", "disk_proof", "disk_cells", "time_s",
               "hints"}


def test_a_caged_certificate_records_its_numbers_and_gives_no_hint() -> None:
    """The paper's sphere at (0, 0, 0.11) (caged, test above): the pose was given,
    the four fingers stay apart and their tips do not touch, there is no disk
    proof and no hint, the time lies within the call's; the JSON object has the
    fields of docs/reference.md, the winding number 1 as an integer."""
    import time

    began = time.perf_counter()
    cert = certify(problem("sphere"), SPHERE_THETA, pose([0.0, 0.0, 0.11]))
    elapsed = time.perf_counter() - began
    assert cert.caged and cert.pose_chosen is False and cert.tip_contact is False
    assert cert.self_clearance > 0.0 and cert.disk_proof is None and cert.hints == ()
    assert 0.0 < cert.time_s <= elapsed
    payload = cert.to_json()
    assert set(payload) == JSON_FIELDS
    assert payload["caged"] is True and payload["status"] == "caged"
    assert payload["theta"] == SPHERE_THETA and payload["object_pose"] == cert.object_pose.to_json()
    assert payload["enclosure"] == 1 and type(payload["enclosure"]) is int
    assert payload["disk_proof"] is None and payload["hints"] == [] and payload["failures"] == []
    assert payload["pose_chosen"] is False and payload["tip_contact"] is False
    assert payload["proof"] == "conditions" and payload["binding"] == "eq11_j2"
    for name in ("margin", "clearance", "clearance_body", "self_clearance", "time_s"):
        assert payload[name] == getattr(cert, name), name
    assert payload["conditions"] == cert.conditions
    # The same hand with joint 1's range a full turn on: the same cage, θ_1 beyond a
    # full turn, and still no hint (hints explain failures only).
    theta = [SPHERE_THETA[0] + 2 * math.pi, *SPHERE_THETA[1:]]
    turned_hand = dataclasses.replace(problem("sphere").hand, joint_limits=np.array(
        [[2 * math.pi, 2 * math.pi + 1.5708], [0.0, 1.5708], [0.0, 1.5708]]))
    turned = Problem(turned_hand, problem("sphere").object, np.array(theta))
    again = certify(turned, theta, pose([0.0, 0.0, 0.11]))
    assert again.caged and again.hints == ()


def test_whole_numbers_are_integers_in_json_and_others_are_kept() -> None:
    from cageopt.certificate import integral

    assert integral(2.0) == 2 and type(integral(2.0)) is int
    assert integral(-1.0) == -1 and type(integral(-1.0)) is int
    assert integral(0.25) == 0.25 and type(integral(0.25)) is float
    assert integral(math.inf) is None and integral(math.nan) is None


def test_touching_is_not_collision_free_and_folded_fingers_collide() -> None:
    """A flat three-fingered hand (links 0.25 m, r_f = 1/16 m, all numbers exact
    in binary): a sphere of r = 1/8 m centred 3/16 m above finger 1's first link
    touches it (distance 3/16 − 1/8 − 1/16 = 0 exactly): eq. (7) fails; raised by
    1e-12 m it does not. Four fingers at (π/2, π/2, 0) fold their last two links
    across the palm axis at z = 0.1 and run through each other: self-collision."""
    flat = Hand(3, np.array([0.25, 0.25, 0.25]), 0.25, 0.0625, np.array([[0.0, math.pi]] * 3))
    sphere = Problem(flat, Sphere(0.125), np.zeros(3))
    touching = certify(sphere, [0.0] * 3, pose([0.5, 0.0, 0.1875]))
    assert touching.clearance == 0.0 and "eq7" in touching.failures
    assert "eq7" not in certify(sphere, [0.0] * 3, pose([0.5, 0.0, 0.1875 + 1e-12])).failures
    folded = Hand(4, np.array([0.1] * 3), 0.1, 0.01, np.array([[0.0, math.pi]] * 3))
    cert = certify(Problem(folded, Sphere(0.02), np.zeros(3)), [math.pi / 2, math.pi / 2, 0.0],
                   pose([0.0, 0.0, 0.05]))
    assert cert.self_clearance < 0.0 and "self_collision" in cert.failures


def test_a_failed_certificate_gives_the_hints_that_apply() -> None:
    """θ̄ of the paper's sphere in degrees (60.9°, …) is beyond a full turn: a hint
    on the angles; the sphere placed below the palm: a hint on the placement."""
    degrees = [math.degrees(v) for v in SPHERE_THETA]
    cert = certify(problem("sphere"), degrees, pose([0.0, 0.0, 0.11]))
    assert not cert.caged and len(cert.hints) == 1
    assert cert.hints[0].startswith("theta [60.9") and "degrees?" in cert.hints[0]
    below = certify(problem("sphere"), SPHERE_THETA, pose([0.0, 0.0, -0.2]))
    assert not below.caged and below.hints == (
        "the object is at z = -0.2 m, at or below the palm (z = 0): the fingers close above "
        "the palm, towards +z of the palm frame",)


def test_bad_arguments_are_named() -> None:
    """By ``cageopt.certify`` and by the certificate module it calls alike."""
    from cageopt.certificate import certify as certify_shape
    from cageopt.errors import ProblemError

    sphere = problem("sphere")
    for check in (certify, certify_shape):
        with pytest.raises(ProblemError) as error:
            check("paper_sphere.toml", SPHERE_THETA)
        assert error.value.field == "problem"
        assert error.value.reason.startswith("expected a Problem (cageopt.load_problem), got")
    with pytest.raises(ProblemError) as error:
        certify(sphere, SPHERE_THETA, prove="yes")
    assert error.value.field == "prove"
    for budget in (0, True, "5", 2.0):
        with pytest.raises(ProblemError) as error:
            certify(sphere, SPHERE_THETA, budget=budget)
        assert error.value.field == "budget", budget


def test_the_disk_proof_runs_by_default_within_the_budget_given() -> None:
    """The paper's disk (caged, test above) with one cell of budget: the centre
    flood runs (by default, in the certificate module itself as through
    ``cageopt.certify``) and stops at its budget: not caged, for want of the disk
    proof alone; given as a Budget or as a number of cells alike."""
    from cageopt.certificate import certify as certify_shape
    from cageopt.proofs import Budget, Reason

    for budget, check in ((1, certify_shape), (Budget(cells=1), certify)):
        cert = check(problem("disk"), DISK_THETA, pose([0.0, 0.0, 0.066]), budget=budget)
        assert cert.status.value == "not_caged" and cert.failures == ("disk_proof",)
        assert cert.disk_proof is not None and cert.disk_proof.reason is Reason.BUDGET
        assert cert.to_json()["disk_proof"] == cert.disk_proof.details_json()
