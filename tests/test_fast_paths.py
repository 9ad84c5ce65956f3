"""The fast paths of ``certify`` and ``synthesize`` against slow references.

* the ring's linking number by crossings of the core polygon against the
  Gauss integral (:func:`cageopt.geometry.linking.linking_number`) on random loops;
* object clearance and hand self-clearance (one array operation, fcl only
  where a bound says it can matter) against every pair measured one by one
  (:func:`cageopt.collision.pair_distances`, pairs listed here from
  docs/reference.md's rules), on random hands, configurations and poses;
* the placement scan's clearance of many positions against one ``clearance``
  call per position;
* the cage surface against the triangles written out here;
* synthesis on the paper problems: margins as before the speed work (main at
  7d04b01, to 1e-6 m), the ring stopping at the margin's upper bound, and the
  IPOPT fallback rule.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cageopt import load_problem, problem_from_dict
from cageopt.collision import hand_bodies, object_bodies, pair_distances
from cageopt.collision.clearances import clearance, clearance_function, self_clearance
from cageopt.enclosure import cage_surface, hand_loop, polygon_linking_numbers
from cageopt.errors import ProblemError
from cageopt.geometry.linking import linking_number
from cageopt.objects import Pose
from cageopt.synthesis import Status, synthesize

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
#: Margins [m] of synthesize() on main at 7d04b01, before the speed work.
MAIN_MARGINS = {"sphere": 0.022211083001689433, "disk": 0.020249575720351132,
                "ring": 0.049999900302492996}


def random_problem(shape: str, rng: np.random.Generator):
    links = int(rng.integers(1, 5))
    hand = {"link_lengths": [float(v) for v in rng.uniform(0.03, 0.15, links)],
            "joint_limits": [[-0.3, 2.0]] * links, "finger_radius": float(rng.uniform(0.004, 0.02))}
    if shape == "ring":
        hand.update(fingers=2, palm_length=float(rng.uniform(0.08, 0.3)))
        core, tube = float(rng.uniform(0.04, 0.2)), float(rng.uniform(0.02, 0.06))
        quaternion = rng.normal(size=4)
        obj = {"shape": "ring", "outer_diameter": 2 * core + tube,
               "inner_diameter": 2 * core - tube,
               "quaternion": list(quaternion / np.linalg.norm(quaternion))}
    else:
        hand.update(fingers=int(rng.integers(3, 7)),
                    palm_circumradius=float(rng.uniform(0.06, 0.15)))
        obj = {"shape": shape, "radius": float(rng.uniform(0.03, 0.18))}
    return problem_from_dict({"hand": hand, "object": obj, "start": {"theta": [0.0] * links}})


seeds = st.integers(0, 2**32 - 1)
shapes = st.sampled_from(["sphere", "disk", "ring"])


@settings(max_examples=150, deadline=None)
@given(seeds)
def test_polygon_linking_number_is_the_gauss_integral(seed):
    rng = np.random.default_rng(seed)
    problem = random_problem("ring", rng)
    hand, ring = problem.hand, problem.object
    joints = hand.joint_positions(rng.uniform(-0.3, 2.0, hand.links))
    loop = hand_loop(joints)
    rotation = Pose(np.zeros(3), problem.orientation).rotation
    centre = rng.uniform([-0.1, -0.1, 0.0], [0.1, 0.1, 0.4])
    core = ring.core_polyline(256)[0] @ rotation.T + centre
    gauss = linking_number(loop, core)
    fast = polygon_linking_numbers(loop, centre[None], rotation, ring.core_radius, 256)[0]
    if abs(gauss - round(gauss)) > 1e-6:  # the loop meets the core: undefined, NaN or noise
        return
    assert fast == round(gauss)


def test_polygon_linking_number_is_nan_on_the_core():
    # A loop through a core vertex (angle 0 on the circle of radius 1).
    loop = np.array([[1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [3.0, 0.0, 1.0], [3.0, 0.0, -1.0]])
    assert np.isnan(polygon_linking_numbers(loop, np.zeros((1, 3)), np.eye(3), 1.0, 256)[0])
    # Through the middle: linked once.
    inner = loop - [1.0, 0.0, 0.0]
    assert abs(polygon_linking_numbers(inner, np.zeros((1, 3)), np.eye(3), 1.0, 256)[0]) == 1


def reference_self_pairs(hand, bodies, joints):
    """Pairs self-collision must check (docs/reference.md), listed independently."""
    tips = joints[:, -1]
    touch = {(a, b) for a in range(hand.fingers) for b in range(a + 1, hand.fingers)
             if np.linalg.norm(tips[a] - tips[b]) <= 2 * hand.finger_radius + 1e-12}
    last = hand.links - 1
    pairs = []
    for i, a in enumerate(bodies):
        for b in bodies[i + 1:]:
            if a.finger < 0:
                keep = b.link >= 1
            elif a.finger == b.finger:
                keep = abs(a.link - b.link) >= 2
            else:
                keep = not (a.link == b.link == last and (a.finger, b.finger) in touch)
            if keep:
                pairs.append((a, b))
    return pairs


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seeds, shapes)
def test_clearances_equal_every_pair_measured_one_by_one(seed, shape):
    rng = np.random.default_rng(seed)
    problem = random_problem(shape, rng)
    hand = problem.hand
    joints = hand.joint_positions(rng.uniform(-0.3, 2.0, hand.links))
    pose = Pose(rng.uniform([-0.05, -0.05, -0.05], [0.05, 0.05, 0.4]), problem.orientation)
    bodies = hand_bodies(hand, joints)
    pieces = object_bodies(problem.object, pose)
    pairs = [(b, p) for b in bodies for p in pieces]
    slow = pair_distances(pairs)
    gap, name = clearance(hand, joints, problem.object, pose)
    assert gap == pytest.approx(float(slow.min()), abs=1e-12)
    assert name == pairs[int(np.argmin(slow))][0].name or abs(
        slow[[k for k, (b, _) in enumerate(pairs) if b.name == name]].min() - slow.min()) < 1e-12

    self_pairs = reference_self_pairs(hand, hand_bodies(hand, joints), joints)
    fast = self_clearance(hand, joints)
    if self_pairs:
        assert fast.distance == pytest.approx(float(pair_distances(self_pairs).min()), abs=1e-12)
    else:
        assert fast.distance == math.inf


@settings(max_examples=30, deadline=None)
@given(seeds, st.sampled_from(["sphere", "ring"]))
def test_scan_clearances_equal_one_clearance_per_position(seed, shape):
    rng = np.random.default_rng(seed)
    problem = random_problem(shape, rng)
    hand = problem.hand
    joints = hand.joint_positions(rng.uniform(-0.3, 2.0, hand.links))
    positions = np.column_stack([np.zeros((7, 2)), rng.uniform(0.0, 0.4, 7)])
    scan = clearance_function(hand, joints, problem.object, problem.orientation)(positions)
    one = [clearance(hand, joints, problem.object, Pose(p, problem.orientation))[0]
           for p in positions]
    # Exact equality failed once in a full run (not reproduced alone): the two
    # orders of evaluation may differ in the last bits (fcl pairs among them).
    np.testing.assert_allclose(scan, one, rtol=0.0, atol=1e-12)


def test_cage_surface_is_the_written_out_triangles():
    rng = np.random.default_rng(3)
    joints = rng.normal(size=(4, 3, 3))
    n, count = 4, 3
    expected = []
    for i in range(n):
        k = (i + 1) % n
        expected.append((joints[:, 0].mean(axis=0), joints[k, 0], joints[i, 0]))
        for j in range(count - 1):
            expected += [(joints[i, j], joints[k, j], joints[k, j + 1]),
                         (joints[i, j], joints[k, j + 1], joints[i, j + 1])]
    for i in range(n):
        expected.append((joints[:, -1].mean(axis=0), joints[i, -1], joints[(i + 1) % n, -1]))
    assert np.array_equal(cage_surface(joints), np.array(expected))


@pytest.mark.parametrize("shape", sorted(MAIN_MARGINS))
def test_paper_margins_are_those_before_the_speed_work(shape):
    result = synthesize(load_problem(PROBLEMS / f"paper_{shape}.toml"))
    assert result.status is Status.CAGED
    assert result.margin == pytest.approx(MAIN_MARGINS[shape], abs=1e-6)


def test_ring_stops_at_the_margins_upper_bound():
    problem = load_problem(PROBLEMS / "paper_ring.toml")
    result = synthesize(problem, margin_tolerance=None)  # the max-margin synthesis' stop
    # eq. (18): the margin is d_ring/2 - d_tip/2 <= d_ring/2 = 0.05 m; start 0 reaches it.
    assert len(result.starts) == 1
    assert result.margin == pytest.approx(0.05, abs=1e-6)


def test_no_ipopt_when_every_sqp_optimum_has_no_margin():
    data = copy.deepcopy(load_problem(PROBLEMS / "paper_sphere.toml").to_dict())
    data["object"]["radius"] = 0.01  # eq. (12) needs r > ~0.03 however the fingers bend
    problem = problem_from_dict(data)
    skipped = synthesize(problem, starts=3)
    old = synthesize(problem, starts=3, fallback="uncertified")
    assert {s.solver for s in skipped.starts} == {"sqp"}
    assert "ipopt" in {s.solver for s in old.starts}
    assert skipped.status is old.status is Status.NO_CAGE
    with pytest.raises(ProblemError, match="fallback"):
        synthesize(problem, fallback="never")


def test_progress_says_done_when_the_starts_stop_early():
    calls = []
    synthesize(load_problem(PROBLEMS / "paper_ring.toml"), margin_tolerance=None,
               progress=lambda done, total: calls.append((done, total)))
    assert calls[-1][0] == calls[-1][1] == 1  # one start ran, and the last call says so
