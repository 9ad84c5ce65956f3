"""The MJCF scene: it loads in MuJoCo, its bodies are the hand's and the object's
(checked against the kinematics formula of docs/reference.md, written out here),
and its timestep keeps a finger from being tunnelled through."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt.hand import Hand
from cageopt.objects import Disk, Pose, Sphere, Torus
from cageopt.problem import load_problem

mujoco = pytest.importorskip("mujoco")

from cageopt.sim.scene import (  # noqa: E402
    DISK_THICKNESS,
    ContactModel,
    escape_radius,
    palm_thickness,
    scene_xml,
)
from cageopt.sim.shake import ShakeSettings, speed_bound  # noqa: E402

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
PAPER = {  # the paper's reported θ̄ and a pose inside each hand
    "sphere": ([1.063, 0.994, 0.402], [0.0, 0.0, 0.12], [1.0, 0.0, 0.0, 0.0]),
    "disk": ([0.991, 1.240, 1.276], [0.0, 0.0, 0.07], [1.0, 0.0, 0.0, 0.0]),
    "ring": ([0.914, 1.069, 0.669], [0.0, 0.0, 0.19], [0.7071068, 0.0, 0.7071068, 0.0]),
}


def joints_by_formula(fingers: int, palm_radius: float, lengths: list[float],
                      theta: list[float]) -> np.ndarray:
    """(N, L+1, 3) joint positions: b_i = R_p u_i, p_{j+1} = p_j + l_j (cos ψ_j u_i
    + sin ψ_j e_z), ψ_j = θ_1 + … + θ_j (docs/reference.md, eqs. 9–10)."""
    out = np.zeros((fingers, len(lengths) + 1, 3))
    for i in range(fingers):
        phi = 2.0 * math.pi * i / fingers
        u = np.array([math.cos(phi), math.sin(phi), 0.0])
        p = palm_radius * u
        out[i, 0] = p
        psi = 0.0
        for j, (length, angle) in enumerate(zip(lengths, theta, strict=True)):
            psi += angle
            p = p + length * (math.cos(psi) * u + math.sin(psi) * np.array([0.0, 0.0, 1.0]))
            out[i, j + 1] = p
    return out


def compiled(hand: Hand, obj, theta, pose: Pose, joints: bool = True):
    contact = ContactModel.for_speed(hand, 5.0)
    model = mujoco.MjModel.from_xml_string(scene_xml(hand, obj, np.asarray(theta), pose, contact,
                                                     joints=joints))
    data = mujoco.MjData(model)
    if joints:
        mujoco.mj_resetDataKeyframe(model, data, model.key("cage").id)
    mujoco.mj_forward(model, data)
    return model, data


def capsule_ends(model, data, name: str) -> tuple[np.ndarray, np.ndarray, float]:
    g = model.geom(name).id
    assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
    centre, axis = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)[:, 2]
    half = model.geom_size[g][1]
    return centre - half * axis, centre + half * axis, float(model.geom_size[g][0])


def check_links(hand: Hand, model, data, theta) -> None:
    expected = joints_by_formula(hand.fingers, hand.palm_radius, hand.link_lengths.tolist(),
                                 list(theta))
    capsules = [model.geom(g).name for g in range(model.ngeom)
                if model.geom(g).name.startswith("finger")]
    assert len(capsules) == hand.fingers * hand.links
    for i in range(hand.fingers):
        for j in range(hand.links):
            a, b, radius = capsule_ends(model, data, f"finger{i + 1}_link{j + 1}")
            # The capsule's axis runs from joint j to joint j+1 (either way round).
            if np.linalg.norm(a - expected[i, j]) > np.linalg.norm(b - expected[i, j]):
                a, b = b, a
            assert np.linalg.norm(a - expected[i, j]) < 1e-9
            assert np.linalg.norm(b - expected[i, j + 1]) < 1e-9
            assert radius == pytest.approx(hand.finger_radius, abs=1e-15)


@pytest.mark.parametrize("shape", ["sphere", "disk", "ring"])
def test_exported_scene_loads_with_the_hands_links_and_a_free_object(shape: str) -> None:
    problem = load_problem(PROBLEMS / f"paper_{shape}.toml")
    theta, position, quaternion = PAPER[shape]
    pose = Pose(np.array(position), np.array(quaternion))
    model, data = compiled(problem.hand, problem.object, theta, pose)
    check_links(problem.hand, model, data, theta)
    body = model.body("object").id
    assert model.body_jntnum[body] == 1
    assert model.jnt_type[model.body_jntadr[body]] == mujoco.mjtJoint.mjJNT_FREE
    # One hinge per finger joint, held at θ̄ by the keyframe and the actuators.
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == problem.hand.fingers * problem.hand.links
    assert np.allclose(data.qpos[:len(hinges)], np.tile(theta, problem.hand.fingers))
    assert np.allclose(data.ctrl, np.tile(theta, problem.hand.fingers))
    assert np.allclose(data.xpos[body], position) and model.nu == len(hinges)
    assert model.opt.gravity.tolist() == [0.0, 0.0, 0.0]


@settings(max_examples=15, deadline=None)
@given(st.lists(st.floats(0.0, 1.5708), min_size=3, max_size=3),
       st.integers(3, 6), st.floats(0.04, 0.12))
def test_capsules_follow_the_kinematics_at_any_theta(theta: list[float], fingers: int,
                                                     palm_radius: float) -> None:
    hand = Hand(fingers, np.array([0.1, 0.08, 0.06]), palm_radius, 0.005,
                np.array([[0.0, 1.5708]] * 3))
    model, data = compiled(hand, Sphere(0.05), theta, Pose(np.array([0.0, 0.0, 0.3])),
                           joints=False)
    check_links(hand, model, data, theta)
    assert model.njnt == 1  # the shake scene: only the object moves


def test_welded_and_jointed_scenes_put_the_links_in_the_same_place() -> None:
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    theta, position, _ = PAPER["sphere"]
    pose = Pose(np.array(position))
    a = compiled(problem.hand, problem.object, theta, pose, joints=True)
    b = compiled(problem.hand, problem.object, theta, pose, joints=False)
    for name in ("finger1_link1", "finger3_link3"):
        assert np.allclose(capsule_ends(*a, name)[:2], capsule_ends(*b, name)[:2], atol=1e-12)


def test_the_exported_actuators_hold_the_cage_under_a_push() -> None:
    from cageopt.synthesis import synthesize

    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    result = synthesize(problem, starts=2)
    hand, sphere = problem.hand, problem.object
    contact = ContactModel.for_speed(hand, speed_bound(sphere, escape_radius(hand, sphere),
                                                       ShakeSettings()))
    model = mujoco.MjModel.from_xml_string(scene_xml(hand, sphere, result.theta,
                                                     result.object_pose, contact))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("cage").id)
    body, hinges = model.body("object").id, hand.fingers * hand.links
    push = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    deviation = 0.0
    for _ in range(math.ceil(0.5 / model.opt.timestep)):
        data.xfrc_applied[body, :3] = model.body_mass[body] * 10.0 * push  # 10 m/s²
        mujoco.mj_step(model, data)
        deviation = max(deviation, float(np.abs(data.qpos[:hinges]
                                                - np.tile(result.theta, hand.fingers)).max()))
    assert deviation < 2e-3  # rad: the fingers hold
    # ... and so does the cage: the sphere is still within a finger length of its start.
    assert np.linalg.norm(data.qpos[hinges:hinges + 3] - result.object_pose.position) < 0.1


def test_ring_is_a_chain_of_capsules_within_a_tenth_of_a_millimetre_of_the_torus() -> None:
    ring = Torus(0.3, 0.1)  # core radius R = 0.1, tube radius a = 0.05
    hand = load_problem(PROBLEMS / "paper_ring.toml").hand
    model, data = compiled(hand, ring, [0.0, 0.0, 0.0], Pose(np.array([0.0, 0.0, 0.5])),
                           joints=False)
    names = [model.geom(g).name for g in range(model.ngeom)
             if model.geom(g).name.startswith("object")]
    # Fewest chords whose sagitta R (1 - cos(π/K)) is at most 0.1 mm.
    k = next(k for k in range(3, 1000) if 0.1 * (1.0 - math.cos(math.pi / k)) <= 1e-4)
    assert len(names) == k
    starts, ends = [], []
    for name in names:
        a, b, radius = capsule_ends(model, data, name)
        assert radius == pytest.approx(0.05)
        starts.append(a)
        ends.append(b)
    starts, ends = np.array(starts) - [0, 0, 0.5], np.array(ends) - [0, 0, 0.5]
    # Points on the true torus surface, and their distance to the capsule chain's surface.
    alpha, beta = np.meshgrid(np.linspace(0, 2 * math.pi, 721), np.linspace(0, 2 * math.pi, 13))
    alpha, beta = alpha.ravel(), beta.ravel()
    ring_r = 0.1 + 0.05 * np.cos(beta)
    points = np.stack([ring_r * np.cos(alpha), ring_r * np.sin(alpha), 0.05 * np.sin(beta)], 1)
    d = ends - starts
    t = np.clip(np.einsum("mkc,kc->mk", points[:, None] - starts, d) / (d * d).sum(1), 0, 1)
    nearest = np.linalg.norm(points[:, None] - (starts + t[..., None] * d), axis=2).min(axis=1)
    gap = np.abs(nearest - 0.05)
    assert gap.max() <= 1e-4 + 1e-9
    assert gap.max() > 1e-5  # the polygon is visible: the check can see a deviation


def test_disk_and_palm_thicknesses() -> None:
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    model, data = compiled(problem.hand, Disk(0.1), PAPER["disk"][0],
                           Pose(np.array([0.0, 0.0, 0.07])))
    g = model.geom("object").id
    assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert model.geom_size[g][:2].tolist() == pytest.approx([0.1, 0.5 * DISK_THICKNESS])
    palm = model.geom("palm").id
    assert model.geom_type[palm] == mujoco.mjtGeom.mjGEOM_MESH
    start, count = model.mesh_vertadr[0], model.mesh_vertnum[0]
    local = model.mesh_vert[start:start + count].astype(float)
    world = data.geom_xpos[palm] + local @ data.geom_xmat[palm].reshape(3, 3).T
    # The plate: the square palm of side 0.113 (circumradius side / √2) at z = 0 and
    # again one palm thickness below (MuJoCo stores vertices as float32).
    radius = 0.113 / math.sqrt(2.0)
    square = [[radius * math.cos(a), radius * math.sin(a)] for a in np.arange(4) * math.pi / 2]
    thickness = palm_thickness(problem.hand)
    expected = np.array([[x, y, z] for z in (0.0, -thickness) for x, y in square])
    assert thickness == pytest.approx(2 * 0.01)
    assert len(world) == 8
    assert np.abs(world[:, None] - expected[None]).max(axis=2).min(axis=1).max() < 1e-6


def _fire_disk_at_a_finger(timestep: float | None) -> float:
    """Lowest height [m] of a flat disk fired down at a flat finger's middle link
    at the shake's speed bound; the link's axis is at z = 0."""
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    hand, disk = problem.hand, Disk(0.02)
    speed = speed_bound(disk, escape_radius(hand, disk), ShakeSettings())
    contact = ContactModel.for_speed(hand, speed)
    if timestep is not None:
        contact = ContactModel(timestep, 4 * timestep)
    x = hand.palm_radius + hand.link_lengths[0] + 0.5 * hand.link_lengths[1]
    start = Pose(np.array([x, 0.0, 0.03]))
    model = mujoco.MjModel.from_xml_string(scene_xml(hand, disk, np.zeros(3), start, contact,
                                                     joints=False))
    data = mujoco.MjData(model)
    data.qvel[2] = -speed
    lowest = math.inf
    for _ in range(math.ceil(0.05 / contact.timestep)):
        mujoco.mj_step(model, data)
        lowest = min(lowest, float(data.qpos[2]))
    return lowest


def test_a_finger_is_not_tunnelled_through_at_the_shake_speed() -> None:
    # The 1 mm disk bounces off the 10 mm-radius capsule of the paper's disk hand.
    assert _fire_disk_at_a_finger(None) > 0.0
    # The same shot with steps far longer than the chosen ones passes through: the
    # check above can fail.
    assert _fire_disk_at_a_finger(0.02) < 0.0


@settings(max_examples=30, deadline=None)
@given(st.floats(1e-3, 0.05), st.floats(0.05, 100.0))
def test_no_step_moves_a_point_more_than_a_quarter_finger_diameter(finger_radius: float,
                                                                   speed: float) -> None:
    hand = Hand(4, np.array([0.1, 0.1]), 0.2, finger_radius, np.array([[0.0, 1.0]] * 2))
    contact = ContactModel.for_speed(hand, speed)
    assert speed * contact.timestep <= 0.25 * 2.0 * finger_radius * (1 + 1e-12)
    assert contact.timestep <= 1e-3
    assert contact.timeconst >= 2.0 * contact.timestep  # MuJoCo's stability limit
