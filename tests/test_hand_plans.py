"""``plan`` for hands written finger by finger and read from MJCF
(cageopt.planners.hands): the motion bound, the edge proof and the paths.

Expected values are the tests' own: the thumb hand's finger chains from its
problem file's numbers (planar chains, tomllib), capsule–sphere distances from
``own_geometry.point_segment``, and for the Shadow hand MuJoCo's own posed
geoms (capsules, boxes as boxes) with a point–box distance written here. The
goal is re-proven by the public ``cageopt.verify``.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import itertools
import json
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output
from hypothesis import event, given, settings
from hypothesis import strategies as st
from own_geometry import point_segment

import cageopt
from cageopt.cli import main
from cageopt.objects import Pose
from cageopt.planners.hands import HandClearance, HandMotion
from cageopt.planners.motion import certified_walk
from cageopt.problem import Problem, load_problem
from cageopt.trajectory import trajectory

ROOT = Path(__file__).resolve().parents[1]
THUMB = ROOT / "problems" / "thumb_sphere.toml"
SHADOW = ROOT / "problems" / "shadow_sphere.toml"
#: States per edge the tests look at between the path's own states.
DENSE = 60
#: A start of the thumb hand clear of its sphere whose straight segment to the
#: cage cuts the sphere (the test checks both; found by sampling the limits).
SWINGING = (1.1450, 0.0199, 1.0187, 0.4162, 1.0612, 1.5580, 0.5474, 0.8752, 0.8739)


@lru_cache(maxsize=1)
def _thumb() -> Problem:
    return load_problem(THUMB)


@lru_cache(maxsize=1)
def _thumb_plan() -> Any:
    return cageopt.plan(_thumb(), "optimise", 0)


@lru_cache(maxsize=1)
def _fingers() -> list[dict[str, Any]]:
    return tomllib.loads(THUMB.read_text())["hand"]["finger"]


def _own_chains(theta: np.ndarray) -> list[np.ndarray]:
    """The thumb hand's joints (4, 3) per finger, from the file's numbers."""
    chains = []
    for k, finger in enumerate(_fingers()):
        d, n = (np.array(finger[key]) / np.linalg.norm(finger[key])
                for key in ("direction", "normal"))
        points, psi = [np.array(finger["base"], float)], 0.0
        for angle, length in zip(theta[3 * k:3 * k + 3], finger["link_lengths"], strict=True):
            psi += angle
            points.append(points[-1] + length * (np.cos(psi) * d + np.sin(psi) * n))
        chains.append(np.array(points))
    return chains


def _own_clearance(theta: np.ndarray, centre: np.ndarray, radius: float) -> float:
    """The sphere's clearance from the thumb hand's links (the palm is below it)."""
    fingers = _fingers()
    gaps = [float(point_segment(centre[None], chain[j], chain[j + 1])[0])
            - f["finger_radius"] - radius
            for chain, f in zip(_own_chains(theta), fingers, strict=True) for j in range(3)]
    return min(gaps)


def _dense(path: np.ndarray) -> np.ndarray:
    """The path's states and DENSE states on every edge between them."""
    steps = np.linspace(0.0, 1.0, DENSE + 1)[:, None]
    return np.concatenate([a + steps * (b - a) for a, b in itertools.pairwise(path)]
                          + [path[-1:]])


def test_the_rrt_connect_approach_reports_progress(monkeypatch: Any) -> None:
    """plan's progress callback hears the approach of a hand written finger by
    finger: (iterations, nodes of both trees, elapsed [s]), iterations rising
    and never past the search's own count."""
    import cageopt.proofs.rrt_connect as search

    monkeypatch.setattr(search, "PROGRESS_EVERY", 0.0)  # every iteration
    calls: list[tuple[int, int, float]] = []
    moved = dataclasses.replace(_thumb(), start_theta=np.array(SWINGING))
    plan = cageopt.plan(moved, "optimise", 0, progress=lambda *args: calls.append(args))
    assert plan.caged and plan.stats.extra["approach"] == "rrt_connect" and calls
    iterations = [call[0] for call in calls]
    assert iterations == sorted(iterations) and iterations[-1] <= plan.stats.iterations
    assert all(nodes >= 2 and elapsed >= 0.0 for _, nodes, elapsed in calls)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 8), st.floats(-0.05, 0.05).filter(lambda v: abs(v) > 1e-4),
       st.floats(0.0, 1.0))
def test_the_motion_bound_holds_and_is_tight_for_a_straight_finger(
        coordinate: int, step: float, closing: float) -> None:
    """No joint of the thumb hand (its own chains) moves more than D(Δ); a
    single joint of a straight finger moves the tip by D(Δ) to first order."""
    hand = _thumb().hand
    lo, hi = hand.coordinate_limits.T
    theta = lo + closing * (hi - lo)
    straight = theta.copy()
    straight[coordinate - coordinate % 3 + 1:coordinate - coordinate % 3 + 3] = 0.0
    motion = HandMotion.of(hand)
    for base in (theta, straight):
        delta = np.zeros(9)
        delta[coordinate] = step
        moved = max(float(np.linalg.norm(a - b, axis=1).max()) for a, b in
                    zip(_own_chains(base + delta), _own_chains(base), strict=True))
        assert moved <= motion.bound(delta) * (1 + 1e-9)
    event("tight")
    assert moved >= motion.bound(delta) * (1 - abs(step))  # the straight finger's tip


def test_an_edge_through_the_sphere_is_not_proven_and_the_plan_goes_around() -> None:
    """A start whose straight segment to the goal cuts the sphere (in the tests'
    own geometry): the edge proof refuses the segment, and the plan's every
    dense state is clear, ending at a goal the public verify proves."""
    problem, plan = _thumb(), _thumb_plan()
    assert plan.caged
    goal, pose = plan.path[-1], plan.object_pose
    centre, radius = np.asarray(pose.position), problem.object.size
    start = np.array(SWINGING)
    assert _own_clearance(start, centre, radius) > 0.0
    assert min(_own_clearance(s, centre, radius) for s in _dense(np.array([start, goal]))) < 0.0
    walk = certified_walk(HandClearance(problem, pose), HandMotion.of(problem.hand).bound,
                          problem.hand.finger_radius, start, goal)
    assert not walk.free
    moved = dataclasses.replace(problem, start_theta=start)
    around = cageopt.plan(moved, "optimise", 0)
    assert around.caged and around.stats.extra["approach"] == "rrt_connect"
    np.testing.assert_array_equal(around.path[-1], goal)  # the same cage, from the new start
    np.testing.assert_array_equal(around.path[0], start)
    assert min(_own_clearance(s, centre, radius) for s in _dense(around.path)) > 0.0
    report = cageopt.verify(moved, around.path[-1], around.object_pose)
    assert report.caged


# --- The Shadow hand (MuJoCo's own geoms) -----------------------------------------------------

def _shadow() -> tuple[Any, Problem]:
    mujoco = pytest.importorskip("mujoco")
    if importlib.util.find_spec("gymnasium_robotics") is None:
        pytest.skip("the Shadow hand's MJCF comes with gymnasium-robotics (the test extra)")
    return mujoco, load_problem(SHADOW)


def _point_box(point: np.ndarray, centre: np.ndarray, axes: np.ndarray, half: np.ndarray
               ) -> float:
    q = np.abs(axes.T @ (point - centre)) - half
    return float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0))


def _mujoco_geoms(mujoco: Any, model: Any, problem: Problem, theta: np.ndarray
                  ) -> tuple[Any, list[int], int]:
    """MuJoCo's data at θ̄ (the file's held joints at their values), the
    collision geoms of the palm body and below, and the palm body's id."""
    hand = problem.hand
    data = mujoco.MjData(model)
    for name, value in zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    palm = model.body("robot0:palm").id
    geoms = []
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        while body not in (palm, 0):
            body = model.body_parentid[body]
        if body == palm and (model.geom_contype[g] or model.geom_conaffinity[g]):
            geoms.append(g)
    return data, geoms, palm


def _world(data: Any, palm: int, problem: Problem, point: np.ndarray) -> np.ndarray:
    """A palm-frame point [m] in MuJoCo's world."""
    hand = problem.hand
    rotation, origin = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    return origin + rotation @ (hand.palm_origin + hand.palm_rotation @ point)


def _mujoco_clearance(mujoco: Any, model: Any, problem: Problem, theta: np.ndarray,
                      centre: np.ndarray, fingers_only: bool = False) -> float:
    """The sphere's clearance from every collision geom of the palm and below
    (or of the fingers only), posed by MuJoCo at θ̄."""
    data, geoms, palm = _mujoco_geoms(mujoco, model, problem, theta)
    world = _world(data, palm, problem, centre)
    gaps = []
    for g in geoms:
        if fingers_only and model.geom_bodyid[g] == palm:
            continue
        x, axes, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            gaps.append(float(point_segment(world[None], x - size[1] * axes[:, 2],
                                            x + size[1] * axes[:, 2])[0]) - size[0])
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            gaps.append(float(np.linalg.norm(world - x)) - size[0])
        else:
            assert kind == mujoco.mjtGeom.mjGEOM_BOX
            gaps.append(_point_box(world, x, axes, size[:3]))
    return min(gaps) - problem.object.size


@lru_cache(maxsize=1)
def _shadow_model() -> tuple[Any, Any, Problem]:
    mujoco, problem = _shadow()
    assert problem.hand.source is not None
    return mujoco, mujoco.MjModel.from_xml_path(problem.hand.source.path), problem


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_shadow_hands_bodies_move_within_the_bound(seed: int) -> None:
    """Every collision geom's corner points (MuJoCo's posed geoms) move less than
    D(Δθ̄) along a random joint-space step, and the real bodies' clearance is
    never above MuJoCo's: each grown capsule contains its geom (the little
    finger's metacarpal box, probed at its corners)."""
    mujoco, model, problem = _shadow_model()
    hand = problem.hand
    rng = np.random.default_rng(seed)
    lo, hi = hand.coordinate_limits.T
    theta = rng.uniform(lo, hi)
    step = rng.normal(0.0, 0.05, len(theta))
    if seed % 2:  # one coordinate alone: the bound of its joint is nearly met
        step *= np.arange(len(theta)) == seed % len(theta)
        event("one coordinate")
    step = np.clip(theta + step, lo, hi) - theta

    def ends(at: np.ndarray) -> np.ndarray:
        """Every geom's segment ends in the world: a capsule's own, a box's inner
        capsule's along its longest side."""
        data, geoms, _ = _mujoco_geoms(mujoco, model, problem, at)
        points = []
        for g in geoms:
            size, axes = model.geom_size[g], data.geom_xmat[g].reshape(3, 3)
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                k = int(np.argmax(size))
                half = size[k] - min(size[j] for j in range(3) if j != k)
            else:
                k, half = 2, size[1]
            points += [data.geom_xpos[g] - half * axes[:, k], data.geom_xpos[g] + half * axes[:, k]]
        return np.array(points)

    moved = float(np.linalg.norm(ends(theta + step) - ends(theta), axis=1).max())
    assert moved <= HandMotion.of(hand).bound(step) * (1 + 1e-9)
    data, _, palm = _mujoco_geoms(mujoco, model, problem, theta)
    box = model.geom("robot0:C_lfmetacarpal").id
    signs = np.array(list(itertools.product((-1, 1), repeat=3)))
    world = data.geom_xpos[box] + (signs * model.geom_size[box]) @ data.geom_xmat[box].reshape(
        3, 3).T
    rotation, origin = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    outward = world - data.geom_xpos[box]
    probes = world + 0.002 * outward / np.linalg.norm(outward, axis=1)[:, None]
    for probe in probes:  # into the palm frame, where the hand measures
        local = hand.palm_rotation.T @ (rotation.T @ (probe - origin) - hand.palm_origin)
        ours = HandClearance(problem, Pose(local))(theta)
        theirs = _mujoco_clearance(mujoco, model, problem, theta, local, fingers_only=True)
        assert ours <= theirs + 1e-12
        event("the grown capsule nearer by > 1 mm" if theirs - ours > 1e-3 else "within 1 mm")


def test_the_shadow_hand_plans_a_path_clear_in_mujoco(tmp_path: Path) -> None:
    """RRT-Connect in the Shadow hand's 17 coordinates: every dense state clear
    of the sphere in MuJoCo's own geoms (boxes as boxes), the goal proven by the
    public verify, and the trajectory's joint names the file's own."""
    mujoco, model, problem = _shadow_model()
    hand = problem.hand
    plan = cageopt.plan(problem, "rrt", 0)
    assert plan.caged and plan.stats.path_certified
    centre = np.asarray(plan.object_pose.position)
    gaps = [_mujoco_clearance(mujoco, model, problem, s, centre) for s in _dense(plan.path)]
    assert min(gaps) > 0.0
    assert cageopt.verify(problem, plan.path[-1], plan.object_pose).caged
    motion = trajectory(hand, plan.path)
    for name, column in zip(motion.names, motion.positions.T, strict=True):
        joint = model.joint(name)  # KeyError for a name the file does not have
        lo, hi = model.jnt_range[joint.id]
        assert lo - 1e-9 <= column.min() and column.max() <= hi + 1e-9
    assert len(motion.names) == model.njnt - 3  # the two wrist joints and the held LFJ4


# --- The command line ---------------------------------------------------------------------------

def test_plan_check_and_render_take_the_thumb_hand(tmp_path: Path, capsys: Any) -> None:
    """``plan --trajectory`` writes the plan's path as the hand's joints over time,
    ``check`` of the plan's result agrees field by field with the tests' own
    geometry, a coordinate past its limit fails that field, and ``render`` draws it."""
    out, motion = tmp_path / "plan.json", tmp_path / "motion.csv"
    code, text, _ = main_output(capsys, "plan", str(THUMB), "--out", str(out),
                                "--trajectory", str(motion))
    assert code == 0 and "CAGED" in text
    plan = json.loads(out.read_text())
    rows = np.loadtxt(motion, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows[[0, -1], 1:], np.array(plan["path"])[[0, -1]])
    code, checked, _ = main_output(capsys, "check", str(out), "--json")
    assert code == 0 and checked["caged"]
    centre = np.array(checked["object_pose"]["position"])
    own = _own_clearance(np.array(checked["theta"]), centre, _thumb().object.size)
    assert checked["clearance"] == pytest.approx(own, abs=1e-12)
    past = list(checked["theta"])
    past[4] = 1.6  # finger 2's second joint, past π/2
    code, text, _ = main_output(capsys, "check", str(THUMB), "--theta",
                                ",".join(map(str, past)), "--position",
                                ",".join(map(str, centre)))
    assert code == 1 and "theta              FAILS  coordinate 5 = 1.6000" in text
    code, text, _ = main_output(capsys, "render", str(out), "-o", str(tmp_path / "cage.png"))
    assert code == 0 and "CAGED" in text and (tmp_path / "cage.png").stat().st_size > 0


def test_check_names_the_theta_of_the_wrong_length(capsys: Any) -> None:
    assert "--theta" in main_exit_2(capsys, main(["check", str(THUMB), "--theta", "0,0"]))


def test_plan_refuses_gravity_for_these_hands(capsys: Any) -> None:
    """The escape height is the paper hand's: said in one line, before any work."""
    message = main_exit_2(capsys, main(["plan", str(THUMB), "--gravity", "palm-up"]))
    assert "--gravity" in message
