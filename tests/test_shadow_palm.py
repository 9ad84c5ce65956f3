"""The Shadow hand in its palm frame, as the prover, the collision tests and the
shake scene see it (cageopt.serial_hand's palm frame, cageopt.collision's
``bodies_at``, cageopt.sim.mjcf_hand), and its problem file.

Expected values are the tests' own, from MuJoCo's posed geoms: the palm box's
−y face built from ``geom_xpos``/``geom_xmat``/``geom_size`` (its centre, the
outward normal, the box's x axis), every capsule's ends and every box's inner
capsule from the geom frames, and distances from them with the tests' own
point–segment and point–rectangle distances.
"""

from __future__ import annotations

import importlib.util
import itertools
import json
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_exit_2
from hypothesis import event, given, settings
from hypothesis import strategies as st
from own_geometry import point_segment

from cageopt.errors import ProblemError

mujoco = pytest.importorskip("mujoco")
if importlib.util.find_spec("gymnasium_robotics") is None:
    pytest.skip("the Shadow hand's MJCF comes with gymnasium-robotics (the test extra)",
                allow_module_level=True)

from cageopt.cli import main  # noqa: E402
from cageopt.collision import CONTACT_TOL, bodies_at, clearance  # noqa: E402
from cageopt.objects import Pose, Sphere  # noqa: E402
from cageopt.problem import Problem, load_problem, problem_from_dict  # noqa: E402
from cageopt.serial_hand import SerialHand  # noqa: E402

PROBLEM = Path(__file__).resolve().parents[1] / "problems" / "shadow_sphere.toml"
PALM, FACE = "robot0:palm", "robot0:C_palm0"


@lru_cache(maxsize=1)
def _problem() -> Problem:
    return load_problem(PROBLEM)


def _hand() -> SerialHand:
    hand = _problem().hand
    assert isinstance(hand, SerialHand)
    return hand


@lru_cache(maxsize=1)
def _model() -> Any:
    source = _hand().source
    assert source is not None
    return mujoco.MjModel.from_xml_path(source.path)


def _posed(theta: np.ndarray, wrist: tuple[float, float]) -> Any:
    """MuJoCo's data at θ̄ (through the hand's coupling), the file's held joints
    and a wrist posture (which must not move anything in the palm frame)."""
    hand, model = _hand(), _model()
    data = mujoco.MjData(model)
    angles = np.concatenate(hand.joint_angles(theta))
    for name, value in zip(hand.names, angles, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    data.qpos[model.joint("robot0:LFJ4").qposadr[0]] = 0.0
    for name, value in zip(("robot0:WRJ0", "robot0:WRJ1"), wrist, strict=True):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return data


def _face_frame(data: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The palm box's −y face in the world: its centre, its half sizes (x, z) and
    the axes (x along the box's x, z the outward normal −y_box)."""
    model = _model()
    g = model.geom(FACE).id
    axes, half = data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
    normal = -axes[:, 1]
    centre = data.geom_xpos[g] + half[1] * normal
    x_axis = axes[:, 0]
    frame = np.column_stack([x_axis, np.cross(normal, x_axis), normal])
    return centre, np.array([half[0], half[2]]), frame


def _world_capsules(data: Any) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Every collision geom of the palm and below, as MuJoCo poses it: a capsule's
    ends and radius, a box's largest inner capsule along its longest side."""
    model = _model()
    palm = model.body(PALM).id
    found = []
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        while body not in (palm, 0):
            body = model.body_parentid[body]
        if body != palm or not (model.geom_contype[g] or model.geom_conaffinity[g]):
            continue
        centre, axes, size = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
            found.append((centre - size[1] * axes[:, 2], centre + size[1] * axes[:, 2],
                          float(size[0])))
        else:
            assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            longest = int(np.argmax(size))
            radius = float(min(size[k] for k in range(3) if k != longest))
            half = float(size[longest]) - radius
            found.append((centre - half * axes[:, longest], centre + half * axes[:, longest],
                          radius))
    return found


def _theta(seed: int) -> np.ndarray:
    lo, hi = _hand().coordinate_limits.T
    return np.random.default_rng(seed).uniform(lo, hi)


def _wrist(seed: int) -> tuple[float, float]:
    rng = np.random.default_rng(seed + 1)
    return float(rng.uniform(-0.6, 0.4)), float(rng.uniform(-0.4, 0.1))


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_palm_frame_is_the_palm_face(seed: int) -> None:
    """The polygon is the face's rectangle at z = 0, +z out of the palm, and every
    capsule the prover gets is MuJoCo's, seen from the face."""
    theta, hand = _theta(seed), _hand()
    data = _posed(theta, _wrist(seed))
    centre, half, frame = _face_frame(data)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * half
    expected = np.column_stack([corners, np.zeros(4)])
    np.testing.assert_allclose(hand.palm_vertices, expected, atol=1e-12)
    starts, ends, radii = hand.segments(theta)
    theirs = _world_capsules(data)
    assert len(theirs) == len(radii)
    for k, (a, b, r) in enumerate(theirs):
        ours = [centre + frame @ starts[k], centre + frame @ ends[k]]
        gap = min(np.abs(ours[0] - a).max() + np.abs(ours[1] - b).max(),
                  np.abs(ours[0] - b).max() + np.abs(ours[1] - a).max())
        assert gap < 1e-12 and radii[k] == r
    # The fingers curl out of the palm: the fingertips of a closed hand are above it.
    closed = hand.segments(hand.coordinate_limits[:, 1])[1]
    assert closed[[4, 7, 10]][:, 2].min() > 0.0  # index, middle, ring distal capsules


def _point_capsule_core(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    if np.array_equal(a, b):  # the file's 1 mm boxes: spheres
        return float(np.linalg.norm(point - a))
    return float(point_segment(point[None], a, b)[0])


def _own_clearance(data: Any, centre: np.ndarray, radius: float) -> float:
    """The sphere's clearance [m] from MuJoCo's posed bodies: every capsule and
    the face's rectangle (the palm box's inner capsule is one of the capsules)."""
    face_centre, half, frame = _face_frame(data)
    world = face_centre + frame @ centre
    best = min(_point_capsule_core(world, a, b) - r for a, b, r in _world_capsules(data))
    local = frame.T @ (world - face_centre)
    outside = np.maximum(np.abs(local[:2]) - half, 0.0)
    return min(best, float(np.hypot(np.linalg.norm(outside), local[2]))) - radius


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-0.06, 0.06), st.floats(-0.06, 0.12),
       st.floats(-0.04, 0.08))
def test_bodies_are_every_capsule_and_the_face(seed: int, x: float, y: float, z: float) -> None:
    """``bodies_at`` (the certificate's distances, the escape planner's collision
    test) measures exactly the file's bodies: the distance of a sphere to them is
    the tests' own."""
    theta, hand, centre = _theta(seed), _hand(), np.array([x, y, z])
    data = _posed(theta, _wrist(seed))
    bodies = bodies_at(hand, theta)
    assert len(bodies) == 1 + len(hand.layout)
    ours, name = clearance(hand, np.zeros((0, 1, 3)), Sphere(0.005), Pose(centre), bodies)
    event("palm" if name == "palm" else "finger")
    # The face is measured by fcl (GJK on a thin prism): within its 1e-6 m contact tolerance.
    tolerance = CONTACT_TOL if name == "palm" else 1e-9
    assert ours == pytest.approx(_own_clearance(data, centre, 0.005), abs=tolerance)


def test_the_shake_scene_holds_the_files_geoms_posed() -> None:
    """The shake scene's baked geoms, read back by MuJoCo, sit where the hand's
    capsules are (palm frame): the same posture through the two kinematics."""
    from cageopt.sim.mjcf_hand import posed_geoms

    theta, hand = _theta(7), _hand()
    starts, ends, _ = hand.segments(theta)
    geoms = posed_geoms(hand, theta)
    assert len(geoms) == len(starts)
    for k, (kind, size, position, quaternion, _) in enumerate(geoms):
        axes = np.zeros(9)
        mujoco.mju_quat2Mat(axes, quaternion)
        axes = axes.reshape(3, 3)
        if kind == "capsule":
            ours = sorted([tuple(starts[k]), tuple(ends[k])])
            theirs = sorted([tuple(position - size[1] * axes[:, 2]),
                             tuple(position + size[1] * axes[:, 2])])
            np.testing.assert_allclose(ours, theirs, atol=1e-12)
        else:  # the inner capsule lies inside the baked box
            for end in (starts[k], ends[k]):
                assert np.all(np.abs(axes.T @ (end - position)) <= size + 1e-12)


def _table(**change: Any) -> dict[str, Any]:
    hand = {"package": "gymnasium_robotics", "mjcf": "envs/assets/hand/reach.xml",
            "palm": PALM, "palm_face": FACE, "palm_normal": [0.0, -1.0, 0.0],
            "fixed": {"robot0:LFJ4": 0.0}}
    hand.update(change)
    return {"hand": hand, "object": {"shape": "sphere", "radius": 0.013,
                                     "position": [0.0, 0.03, 0.02]},
            "start": {"theta": [0.0] * 17}}


@pytest.mark.parametrize(("change", "field"), [
    ({"package": "no_such_package_of_hands"}, "hand.package"),
    ({"palm_face": "robot0:C_ffproximal"}, "hand.palm_face.robot0:C_ffproximal"),
    ({"palm_face": "nothing"}, "hand.palm_face"),
    ({"palm_normal": [0.0, 0.0]}, "hand.palm_normal"),
    ({"fixed": {"robot0:nothing": 0.0}}, "hand.fixed.robot0:nothing"),
])
def test_bad_serial_fields_are_one_line_exit_2(tmp_path: Path, capsys: Any,
                                               change: dict[str, Any], field: str) -> None:
    with pytest.raises(ProblemError) as error:
        problem_from_dict(_table(**change))
    assert error.value.field == field
    file = tmp_path / "bad.toml"
    lines = [f"{key} = {_toml(value)}" for key, value in _table(**change)["hand"].items()]
    file.write_text("[hand]\n" + "\n".join(lines) + "\n[object]\nshape = \"sphere\"\n"
                    "radius = 0.013\nposition = [0.0, 0.03, 0.02]\n[start]\n"
                    f"theta = {[0.0] * 17}\n")
    assert field in main_exit_2(capsys, main(["verify", str(file), "--theta", ",".join("0" * 17)]))


def _toml(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, dict):
        return "{ " + ", ".join(f'"{k}" = {_toml(v)}' for k, v in value.items()) + " }"
    return repr(value)


def test_the_problem_round_trips() -> None:
    problem = _problem()
    again = problem_from_dict(problem.to_dict())
    np.testing.assert_array_equal(again.hand.segments(_theta(3))[0],
                                  problem.hand.segments(_theta(3))[0])


def _own_widest(distance: np.ndarray) -> np.ndarray:
    """The widest way out by union-find: cells join in order of falling distance;
    a component's cells get the distance at which it first meets the boundary."""
    shape, flat = distance.shape, distance.reshape(-1)
    parent = list(range(flat.size))
    best = np.full(flat.size, -np.inf)
    members: dict[int, list[int]] = {k: [k] for k in range(flat.size)}
    free: dict[int, bool] = {}

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    def out(root_k: int, level: float) -> None:
        for m in members[root_k]:
            if best[m] == -np.inf:
                best[m] = level
        members[root_k] = []

    for k in np.argsort(-flat, kind="stable"):
        index = np.unravel_index(k, shape)
        edge = any(i in (0, n - 1) for i, n in zip(index, shape, strict=True))
        free[k] = edge
        for axis in range(3):
            for step in (-1, 1):
                other = list(index)
                other[axis] += step
                if not 0 <= other[axis] < shape[axis]:
                    continue
                j = int(np.ravel_multi_index(other, shape))
                if j not in free:
                    continue
                a, b = root(k), root(j)
                if a != b:
                    parent[b] = a
                    members[a] += members.pop(b)
                    free[a] = free.get(a, False) or free.get(b, False) or edge
        r = root(k)
        if free.get(r) or edge:
            free[r] = True
            out(r, float(flat[k]))
    return best.reshape(shape)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 7))
def test_the_widest_way_out_is_the_bottleneck(seed: int, size: int) -> None:
    """The search's escape threshold on a grid is the union-find bottleneck."""
    from cageopt.posture_search.serial import widest_way_out

    rng = np.random.default_rng(seed)
    distance = rng.uniform(-1.0, 1.0, (size, size + 1, size - 1))
    if size > 4:  # a walled pocket: a low shell round a high centre
        distance[1:-1, 1:-1, 1:-1] = -0.9
        distance[2:-2, 2:-2, 2:-2] = rng.uniform(0.5, 1.0, (size - 4, size - 3, size - 5))
        event("pocket")
    np.testing.assert_array_equal(widest_way_out(distance), _own_widest(distance))


def _cage() -> tuple[np.ndarray, Pose]:
    """The cage ``solve problems/shadow_sphere.toml`` found (the search), kept as data."""
    data = json.loads((Path(__file__).parent / "data" / "shadow_cage.json").read_text())
    return np.array(data["theta"]), Pose(np.array(data["position"]))


def test_the_solved_cage_is_proven_and_stays_in_mujoco() -> None:
    from cageopt.proofs import Verdict
    from cageopt.sim.shake import shake
    from cageopt.verify import verify

    problem, (theta, pose) = _problem(), _cage()
    assert problem.hand.within_limits(theta)
    own = _own_clearance(_posed(theta, (0.0, 0.0)), pose.position, 0.013)
    assert own > 0.0  # the start is free in the file's own bodies
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.CAGED and report.capture is not None
    assert report.capture.translation > 0.0
    outcome = shake(problem, theta, pose)
    assert outcome.tests >= 26 and not outcome.escaped_tests


def test_the_opened_hand_is_a_proven_escape_along_a_free_path() -> None:
    """Every pose of the escape, densely between the path's poses, is free in the
    tests' own geometry of the file's bodies, and the last is out of reach."""
    from cageopt.proofs import Verdict
    from cageopt.verify import verify

    problem, (_, pose) = _problem(), _cage()
    theta = np.zeros(problem.hand.coordinates)
    report = verify(problem, theta, pose)
    assert report.verdict is Verdict.ESCAPES
    proof = report.proof
    assert proof is not None and len(proof.path) >= 2
    data = _posed(theta, (0.0, 0.0))
    positions = np.array([p.position for p in proof.path])
    for a, b in itertools.pairwise(positions):
        steps = max(2, int(np.linalg.norm(b - a) / 2e-4) + 1)
        for t in np.linspace(0.0, 1.0, steps):
            assert _own_clearance(data, a + t * (b - a), 0.013) > 0.0
    assert _own_clearance(data, positions[-1], 0.013) > 0.05


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_a_tied_joint_stays_in_its_own_range(seed: int) -> None:
    """Anywhere within the coordinates' limits, every joint (a tendon's follower
    too) is within the range the file gives it."""
    hand, model = _hand(), _model()
    rng = np.random.default_rng(seed)
    lo, hi = hand.coordinate_limits.T
    theta = np.where(rng.random(len(lo)) < 0.3, hi, rng.uniform(lo, hi))  # often at the top
    for name, value in zip(hand.names, np.concatenate(hand.joint_angles(theta)), strict=True):
        low, high = model.jnt_range[model.joint(name).id]
        assert low - 1e-12 <= value <= high + 1e-12, name
    assert hand.within_limits(theta)


def test_the_search_scores_the_cage_above_the_opened_hand() -> None:
    """The search's score sees the solved cage's pocket and none in the opened hand."""
    from cageopt.posture_search.serial import SerialScorer

    problem, (theta, _) = _problem(), _cage()
    scorer = SerialScorer(problem)
    _, caged, _ = scorer.score(theta)
    _, opened, _ = scorer.score(np.zeros(problem.hand.coordinates))
    assert caged > 0.0 > opened


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_the_search_distance_follows_each_compass_step(seed: int) -> None:
    """The score's distances, kept from call to call and updated where a capsule
    moved, are MuJoCo's bodies' distances after every one-coordinate step of a walk."""
    from cageopt.posture_search.serial import SerialScorer

    scorer, hand = SerialScorer(_problem()), _hand()
    rng = np.random.default_rng(seed)
    lo, hi = hand.coordinate_limits.T
    theta = _theta(seed)
    picked = rng.choice(len(scorer.points), 12, replace=False)
    capsules = len(hand.segments(theta)[0])
    before = hand.segments(theta)[1]
    for _ in range(4):
        ends = hand.segments(theta)[1]
        moved = int(np.any(ends != before, axis=1).sum())
        event("some capsules moved, some kept" if 0 < moved < capsules else "other step")
        before = ends
        distance = scorer.distance(theta)
        data = _posed(theta, (0.0, 0.0))
        for k in picked:
            own = _own_clearance(data, scorer.points[k], 0.0)
            assert distance[k] == pytest.approx(own, abs=1e-9)
        k = int(rng.integers(len(theta)))
        theta = theta.copy()
        theta[k] = rng.uniform(lo[k], hi[k])


def _own_clearances(data: Any, centres: np.ndarray, radius: float) -> np.ndarray:
    """:func:`_own_clearance` of (M, 3) palm-frame centres at once [m]."""
    face_centre, half, frame = _face_frame(data)
    world = face_centre + centres @ frame.T
    best = np.min([(np.linalg.norm(world - a, axis=1) if np.array_equal(a, b)  # 1 mm boxes
                    else point_segment(world, a, b)) - r for a, b, r in _world_capsules(data)],
                  axis=0)
    local = centres  # the palm frame is the face's frame
    outside = np.linalg.norm(np.maximum(np.abs(local[:, :2]) - half, 0.0), axis=1)
    return np.minimum(best, np.hypot(outside, local[:, 2])) - radius


def test_a_torus_by_the_opened_hand_escapes_by_the_cells_along_a_free_path() -> None:
    """A torus takes the cells for a serial hand (the linking argument's loop is the
    paper hand's), and its escape translates it clear of MuJoCo's posed bodies."""
    from cageopt.objects import Torus
    from cageopt.proofs import Method, Verdict
    from cageopt.verify import verify

    data = _problem().to_dict()
    data["object"] = {"shape": "ring", "outer_diameter": 0.024, "inner_diameter": 0.012,
                      "position": data["object"]["position"]}
    problem = problem_from_dict(data)
    torus, theta = problem.object, np.zeros(problem.hand.coordinates)
    assert isinstance(torus, Torus)
    report = verify(problem, theta)
    proof = report.proof
    assert report.verdict is Verdict.ESCAPES and proof is not None
    assert proof.method is Method.CSPACE_CELLS and report.linking_number is None
    posed = _posed(theta, (0.0, 0.0))
    angles = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    core = torus.core_radius * np.stack([np.cos(angles), np.sin(angles), 0 * angles], 1)
    cover = 2.0 * torus.core_radius * np.sin(np.pi / 720)  # the nearest sample's distance
    tube = 0.5 * torus.tube_diameter
    for a, b in itertools.pairwise(proof.path):
        # A translation: each core point moves along a segment, 1-Lipschitz in it.
        assert np.array_equal(a.quaternion, b.quaternion)
        rotation = Pose(np.zeros(3), a.quaternion).rotation
        step = 1e-3
        for t in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b.position - a.position)
                                                    / step) + 1)):
            centre = a.position + t * (b.position - a.position)
            own = _own_clearances(posed, centre + core @ rotation.T, tube).min()
            assert own - cover - step > 0.0
    last = proof.path[-1]
    assert _own_clearance(posed, last.position, torus.reach) > 0.05
