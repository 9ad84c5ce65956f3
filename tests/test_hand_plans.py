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
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from own_geometry import point_segment

import cageopt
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
        d, n = np.array(finger["direction"]), np.array(finger["normal"])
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
    return np.concatenate([a + steps * (b - a) for a, b in zip(path[:-1], path[1:],
                                                              strict=True)] + [path[-1:]])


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


def _mujoco_clearance(mujoco: Any, model: Any, problem: Problem, theta: np.ndarray,
                      centre: np.ndarray) -> float:
    """The sphere's clearance from every collision geom of the palm and below,
    posed by MuJoCo at θ̄ (the file's held joints at their values)."""
    hand = problem.hand
    data = mujoco.MjData(model)
    for name, value in zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    palm = model.body("robot0:palm").id
    rotation, origin = data.xmat[palm].reshape(3, 3), data.xpos[palm]
    world = origin + rotation @ (hand.palm_origin + hand.palm_rotation @ centre)
    gaps = []
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        while body not in (palm, 0):
            body = model.body_parentid[body]
        if body != palm or not (model.geom_contype[g] or model.geom_conaffinity[g]):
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


def test_the_shadow_hand_plans_a_path_clear_in_mujoco(tmp_path: Path) -> None:
    """RRT-Connect in the Shadow hand's 17 coordinates: every dense state clear
    of the sphere in MuJoCo's own geoms (boxes as boxes), the goal proven by the
    public verify, and the trajectory's joint names the file's own."""
    mujoco, problem = _shadow()
    hand = problem.hand
    assert hand.source is not None
    model = mujoco.MjModel.from_xml_path(hand.source.path)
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
