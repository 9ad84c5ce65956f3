"""``verify`` of mesh objects: the cases with known answers (tests/mesh_cases.py),
random poses and hands against our own escape search and trimesh's own
distances, and the shipped mesh problems."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from escape_checks import rrt_escape
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mesh_cases import (
    LOWER_BALL,
    PLUS_HEIGHT,
    SPAN,
    UPPER_BALL,
    Answer,
    MeshCase,
    cube_in_a_box,
    dumbbell_through_the_roof,
    l_block_that_must_turn,
    plus_through_the_windows,
)
from mesh_paths import path_is_free
from scipy.spatial.transform import Rotation

import cageopt.mesh.verification  # noqa: F401  (registers the mesh's verify)
from cageopt.collision import MeshClearance
from cageopt.geometry.hand_shape import HandShape
from cageopt.mesh.cell_bounds import prover_mesh
from cageopt.mesh.verification import INNER_BALLS, ball_candidates
from cageopt.objects import Pose
from cageopt.proofs import Budget, Method, Verdict
from cageopt.verify import VerifyReport, verify


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("verify_mesh")


def escape_is_free(case: MeshCase, report: VerifyReport, theta: np.ndarray) -> bool:
    path = report.escape_path
    positions = np.array([p.position for p in path])
    quaternions = np.array([p.quaternion for p in path])
    return path_is_free(case.mesh, case.problem.hand, theta, positions, quaternions)


def largest_turn(path: tuple[Pose, ...]) -> float:
    """The largest rotation angle [deg] of a path's poses from its first."""
    turns = Rotation.from_quat([p.quaternion for p in path], scalar_first=True)
    return float(np.degrees((turns[0].inv() * turns).magnitude()).max())


def test_the_cube_in_a_box_is_caged_through_the_ball_it_contains(folder: Path) -> None:
    case = cube_in_a_box(folder)
    assert case.answer is Answer.CAGED
    report = verify(case.problem, case.theta, case.pose)
    assert report.verdict is Verdict.CAGED and report.method is Method.CONTAINED_PRIMITIVE
    # The capture: the ball's own, within the cube's 4.3 mm start clearance plus
    # the room the ball has (its cage's margin is 0.015 m); any turn of a ball.
    assert report.capture is not None
    assert 0.0 < report.capture.translation < 0.02
    assert report.capture.rotation == pytest.approx(math.pi)
    assert report.to_json()["stats"]["primitive"]["primitive"] == "sphere"


def test_the_cube_escapes_from_the_opened_box_along_a_free_path(folder: Path) -> None:
    case = cube_in_a_box(folder)
    theta = np.array([math.pi / 2.0, 0.0])  # top links straight up: the roof is open
    report = verify(case.problem, theta, case.pose)
    assert report.verdict is Verdict.ESCAPES
    assert escape_is_free(case, report, theta)


def test_the_l_block_escapes_and_its_proven_path_turns(folder: Path) -> None:
    case = l_block_that_must_turn(folder)
    assert case.answer is Answer.ESCAPES
    report = verify(case.problem, case.theta, case.pose, budget=Budget(cells=20_000))
    assert report.verdict is Verdict.ESCAPES
    # No straight translation gets it out (tests/test_mesh_cases.py proves it): the
    # proven path must turn it.
    assert largest_turn(report.escape_path) > 20.0
    assert escape_is_free(case, report, case.theta)
    # It ends beyond the hand's reach.
    centre, radius = HandShape.of(case.problem.hand, case.theta).bounding_sphere()
    reach = float(np.linalg.norm(case.mesh.vertices, axis=1).max())
    assert np.linalg.norm(report.escape_path[-1].position - centre) > radius + reach


def test_the_dumbbell_is_caged_through_its_small_ball_not_its_largest(folder: Path) -> None:
    case = dumbbell_through_the_roof(folder)
    report = verify(case.problem, case.theta, case.pose, budget=Budget(cells=20_000))
    assert report.verdict is Verdict.CAGED and report.method is Method.CONTAINED_PRIMITIVE
    primitive = report.to_json()["stats"]["primitive"]
    # The largest ball (the upper one, above the hand) leaves straight up.
    assert primitive["primitive_verdict"] == "escapes"
    assert primitive["size"] == pytest.approx(UPPER_BALL, rel=0.01)
    # The ball that holds it: the lower one, centred at the mesh's origin (the
    # icosphere's facets lie up to 0.6 % inside its radius).
    caged = [ball for ball in primitive["balls"] if ball["verdict"] == "caged"]
    assert len(caged) == 1 and primitive["balls"][-1] is caged[0]
    assert np.linalg.norm(caged[0]["centre"]) < 0.005
    assert 0.99 * LOWER_BALL < caged[0]["radius"] <= LOWER_BALL
    # The cells never ran: the ball decided it.
    assert report.cells is None


def test_the_balls_tried_are_bounded_largest_first_none_inside_another(folder: Path) -> None:
    case = dumbbell_through_the_roof(folder)
    obj = prover_mesh(case.problem.object)
    assert obj.spheres is not None
    centres, radii = obj.spheres.centres, obj.spheres.radii
    top = np.array([0.0, 0.0, SPAN]) - obj.offset  # the upper ball's centre, prover frame
    picked = ball_candidates(obj, top, UPPER_BALL)
    assert 1 <= len(picked) <= INNER_BALLS < len(radii)
    # Largest first, and none centred in the upper ball or in one picked before.
    assert list(radii[picked]) == sorted(radii[picked], reverse=True)
    taken = [(top, UPPER_BALL)]
    for k in picked:
        assert all(np.linalg.norm(centres[k] - c) >= r for c, r in taken)
        taken.append((centres[k], radii[k]))
    # The first is the lower ball (centred at the mesh's origin).
    assert np.linalg.norm(centres[picked[0]] + obj.offset) < 0.005
    # Every larger ball not picked is centred in one that was (or in the upper ball).
    for k in np.flatnonzero(radii >= radii[picked].min()):
        assert k in picked or any(np.linalg.norm(centres[k] - c) < r for c, r in taken)


def test_the_plus_is_caged_by_the_so3_cells_though_no_ball_inside_it_is(
        folder: Path) -> None:
    case = plus_through_the_windows(folder)
    assert case.answer is Answer.CAGED  # tests/test_mesh_cases.py: no inner ball is caged
    report = verify(case.problem, case.theta, case.pose, budget=Budget(cells=60_000))
    assert report.verdict is Verdict.CAGED and report.method is Method.CSPACE_CELLS
    primitive = report.attempt(Method.CONTAINED_PRIMITIVE)
    assert primitive is not None and primitive.verdict is Verdict.UNKNOWN
    assert report.to_json()["stats"]["primitive"]["primitive"] == "sphere"
    # The component is small: the plus cannot spin (12° turns all collide).
    cells = report.cells
    assert cells is not None and cells.details.visited < 60_000
    capture = report.capture
    assert capture is not None and capture.rotation is not None
    assert 0.0 <= capture.rotation < math.radians(12.0)
    assert 0.0 <= capture.translation < 0.02
    # The inner balls tried after the primitive lie in the plus's slab: none caged.
    balls = report.to_json()["stats"]["primitive"]["balls"]
    assert balls and all(ball["verdict"] != "caged" for ball in balls)
    assert max(ball["radius"] for ball in balls) <= 0.5 * PLUS_HEIGHT


def test_the_plus_escapes_once_the_roof_opens(folder: Path) -> None:
    case = plus_through_the_windows(folder)
    theta = np.array([math.pi / 2.0, 0.0])  # top links straight up
    report = verify(case.problem, theta, case.pose, budget=Budget(cells=20_000))
    assert report.verdict is Verdict.ESCAPES
    assert escape_is_free(case, report, theta)


def test_the_mesh_threshold_brackets_a_scale(folder: Path) -> None:
    case = cube_in_a_box(folder)
    report = verify(case.problem, case.theta, case.pose, threshold=True,
                    budget=Budget(cells=2000, planner=200))
    assert report.verdict is Verdict.CAGED and report.bracket is not None
    lo, hi = report.bracket.lo, report.bracket.hi
    # The true escape scale: a cube passes a side window (0.06 m between the posts'
    # surfaces) face on, and no opening is wider, so it is 0.06 / 0.11 = 0.545.
    assert hi is not None and 0.545 < hi <= 1.0
    assert lo is not None and 0.3 < lo < 0.546
    # No scale above the start's room (1 + c/ρ, c = 4.3 mm, ρ ≥ 0.055 m) is tried.
    assert max(scale for scale, _ in report.bracket.tests) <= 1.0 + 0.0043 / 0.055


# --- random poses and hands -------------------------------------------------------------

COUNTS = {"caged": 0, "escapes": 0, "unknown": 0}


@pytest.fixture(scope="module")
def cube(folder: Path) -> MeshCase:
    return cube_in_a_box(folder)


@settings(max_examples=8, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(top=st.one_of(st.floats(0.0, 0.2), st.floats(0.9, math.pi / 2.0)),
       shift=st.tuples(*[st.floats(-0.002, 0.002)] * 3), turn=st.floats(-4.0, 4.0))
def test_random_cube_poses_agree_with_our_search_and_trimesh(
        cube: MeshCase, top: float, shift: tuple[float, float, float], turn: float) -> None:
    theta = np.array([math.pi / 2.0, top])
    q = Rotation.from_euler("z", turn, degrees=True).as_quat(scalar_first=True)
    pose = Pose(cube.pose.position + np.array(shift), q)
    clearance = MeshClearance(cube.problem.hand, theta, np.asarray(cube.mesh.vertices),
                              np.asarray(cube.mesh.faces), np.zeros(3))
    if not clearance.lower(pose.position[None], q[None])[0] > 0.0:
        event("start collides")
        return
    report = verify(cube.problem, theta, pose, budget=Budget(cells=2000, planner=200))
    COUNTS[report.verdict.value] += 1
    event(report.verdict.value)
    if report.verdict is Verdict.CAGED:
        centre, radius = HandShape.of(cube.problem.hand, theta).bounding_sphere()
        found = rrt_escape(clearance, pose.position, q, centre, radius, iterations=200,
                           step=0.003)
        assert not found.escaped
    elif report.verdict is Verdict.ESCAPES:
        assert escape_is_free(cube, report, theta)


def test_both_branches_of_the_random_test_were_reached() -> None:
    total = sum(COUNTS.values())
    if total == 0:
        pytest.skip("the random test did not run")
    assert COUNTS["caged"] >= total / 4 and COUNTS["escapes"] >= total / 4, COUNTS


# --- the shipped mesh problems ------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]
#: θ̄ and the mesh's pose of each shipped problem's synthesised cage (``cageopt solve
#: problems/NAME.toml --out``; re-solving takes 10–30 s each).
SHIPPED = {
    "cuboid": ([1.42971495, 0.14108137, 0.56077820], [0.0, 0.0, 0.16098002],
               [1.0, 0.0, 0.0, 0.0]),
    "ellipsoid": ([0.98905957, 1.16153880, 1.03643559], [0.0, 0.0, 0.06685466],
                  [0.70710678, 0.0, 0.0, 0.70710678]),
    "mug": ([1.07409927, 0.99339297, 1.07409878], [0.0, 0.0, 0.24583248],
            [0.5, -0.5, 0.5, 0.5]),
}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_the_shipped_mesh_cages_are_proven_and_their_opened_hands_escape(name: str) -> None:
    from cageopt import load_problem

    problem = load_problem(ROOT / "problems" / f"{name}.toml")
    theta, position, quaternion = (np.array(v) for v in SHIPPED[name])
    pose = Pose(position, quaternion)
    caged = verify(problem, theta, pose)
    assert caged.verdict is Verdict.CAGED and caged.method is Method.CONTAINED_PRIMITIVE
    assert caged.capture is not None and caged.capture.translation > 0.0
    opened = verify(problem, 0.5 * theta, pose)
    assert opened.verdict is Verdict.ESCAPES
    mesh = problem.object.mesh  # type: ignore[attr-defined]
    path = opened.escape_path
    assert path_is_free(mesh, problem.hand, 0.5 * theta, np.array([p.position for p in path]),
                        np.array([p.quaternion for p in path]), step=0.005)


def test_a_solved_mesh_result_goes_through_check_verify_render_and_simulate(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from cageopt.cli import main

    out = tmp_path / "cuboid.json"
    assert main(["solve", str(ROOT / "problems" / "cuboid.toml"), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["verify", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["verdict"] == "caged" and report["method"] == "contained-primitive"
    assert report["stats"]["primitive"]["primitive"] == "sphere"
    assert main(["check", str(out)]) == 0
    assert main(["render", str(out), "--out", str(tmp_path / "cuboid.png")]) == 0
    assert (tmp_path / "cuboid.png").stat().st_size > 0
    capsys.readouterr()
    # An opened hand from the same result: escapes, exit 1, with its path.
    theta = ",".join(f"{0.5 * v:.6f}" for v in json.loads(out.read_text())["theta"])
    assert main(["verify", str(out), "--theta", theta, "--json"]) == 1
    opened = json.loads(capsys.readouterr().out)
    assert opened["verdict"] == "escapes" and len(opened["escape_path"]) >= 2
    pytest.importorskip("mujoco")
    pytest.importorskip("coacd")
    assert main(["simulate", str(out)]) == 0
