"""``plan`` of mesh objects: the planners' mesh collision test against trimesh's own
distances, and plans of the shipped mesh problems that end at a proven cage along
a path free under trimesh's checks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import reach
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from mesh_paths import hand_path_is_free, trimesh_clearance
from scipy.spatial.transform import Rotation

from cageopt import load_problem, plan
from cageopt.collision import MeshHandCollider
from cageopt.objects import Pose
from cageopt.planners import PlanResult, PlanStatus
from cageopt.planners.motion import joints_batch
from cageopt.problem import Problem
from cageopt.proofs import Verdict

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("cuboid", "ellipsoid", "mug")


@pytest.fixture(scope="module")
def problems() -> dict[str, Problem]:
    return {name: load_problem(ROOT / "problems" / f"{name}.toml") for name in SHIPPED}


# --- the collision test ------------------------------------------------------------------

NEAREST = reach.counter("test_plan_mesh: the mesh collision test against trimesh")


@settings(max_examples=30, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(name=st.sampled_from(SHIPPED),
       theta=st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3),
       toward=st.integers(0, 5), offset=st.floats(0.0, 0.05),
       lift=st.floats(0.0, 0.12), turn=st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3))
def test_the_mesh_collision_test_agrees_with_trimesh(
        problems: dict[str, Problem], name: str, theta: list[float], toward: int,
        offset: float, lift: float, turn: list[float]) -> None:
    """The planners' clearance of a mesh is a lower bound on trimesh's estimate, and
    at most the estimate's sampling step below it where the hand is outside. The
    mesh is pushed towards one finger, so that each finger is the nearest body."""
    problem = problems[name]
    hand = problem.paper_hand("plan")
    toward %= hand.fingers
    angles = hand.joint_limits[:, 0] + np.array(theta) * np.ptp(hand.joint_limits, axis=1)
    mesh = problem.object.mesh  # type: ignore[attr-defined]
    # The mesh over the palm: its lowest point `lift` above it, turned, pushed to a finger.
    quaternion = Rotation.from_rotvec(turn).as_quat(scalar_first=True)
    rotation = Rotation.from_rotvec(turn).as_matrix()
    low = float((np.asarray(mesh.vertices) @ rotation.T)[:, 2].min())
    position = offset * hand.finger_directions[toward]
    position[2] = 0.012 + lift - low
    collider = MeshHandCollider(hand, np.asarray(mesh.vertices), np.asarray(mesh.faces),
                                Pose(position, quaternion))
    bound = collider.clearance(joints_batch(hand, angles[None])[0])
    estimate, nearest, slack = trimesh_clearance(mesh, hand, angles, position, quaternion)
    NEAREST["cases"] += 1
    if estimate <= 0.0:  # they meet: any bound ≤ 0 says so
        NEAREST["touching"] += 1
        assert bound <= 0.0
        return
    assert bound <= estimate + 1e-7
    if estimate > slack:
        assert bound >= estimate - slack - 1e-7
    NEAREST["the finger pushed to" if nearest == toward else "another body"] += 1
    event(f"nearest: {'the finger pushed to' if nearest == toward else 'another body'}")


def test_the_random_collision_tests_reached_each_pushed_finger_and_contact() -> None:
    """The collision test above met the finger the mesh was pushed to as the nearest
    body in a quarter of its cases (a checker that skipped one finger is too large
    there), and met contacts."""
    reach.require(NEAREST, "the finger pushed to")
    reach.require(NEAREST, "touching", share=0.1)


# --- plans of the shipped mesh problems --------------------------------------------------


@pytest.fixture(scope="module")
def plans(problems: dict[str, Problem]) -> dict[str, PlanResult]:
    return {name: plan(problem) for name, problem in problems.items()}


def _mesh_path_free(problem: Problem, result: PlanResult) -> bool:
    pose = result.object_pose
    return hand_path_is_free(problem.object.mesh,  # type: ignore[attr-defined]
                             problem.paper_hand("plan"), np.asarray(pose.position),
                             np.asarray(pose.quaternion), result.path)


@pytest.mark.parametrize("name", SHIPPED)
def test_the_optimised_plan_ends_at_a_proven_cage_along_a_free_path(
        problems: dict[str, Problem], plans: dict[str, PlanResult], name: str) -> None:
    result, problem = plans[name], problems[name]
    assert result.status is PlanStatus.CAGED and result.caged
    goal = result.certificate
    assert goal is not None and goal.caged
    report = goal.proof  # type: ignore[attr-defined]
    assert report.verdict is Verdict.CAGED
    assert np.allclose(result.path[0], problem.start_theta)
    assert np.allclose(result.path[-1], goal.certificate.theta)  # type: ignore[attr-defined]
    assert result.stats.path_certified is True and result.stats.path_min_clearance > 0.0
    assert _mesh_path_free(problem, result)


def test_the_paper_rrt_plans_the_cuboid_to_a_proven_cage(
        problems: dict[str, Problem]) -> None:
    problem = problems["cuboid"]
    result = plan(problem, "rrt", seed=3, time_limit=120.0)
    assert result.status is PlanStatus.CAGED and len(result.path) > 2
    assert result.certificate is not None and result.certificate.caged
    assert result.certificate.proof.verdict is Verdict.CAGED  # type: ignore[attr-defined]
    # The default pose: the mesh's lowest point a finger's diameter above the palm.
    mesh = problem.object.mesh  # type: ignore[attr-defined]
    lowest = result.object_pose.apply(np.asarray(mesh.vertices))[:, 2].min()
    assert lowest == pytest.approx(2.0 * problem.hand.finger_radius)
    assert _mesh_path_free(problem, result)


def test_a_path_through_the_mesh_is_caught_by_the_trimesh_check(
        problems: dict[str, Problem], plans: dict[str, PlanResult]) -> None:
    """The independent check can fail: the cuboid's cage with the fingers closed
    further cuts into the box."""
    result = plans["cuboid"]
    closed = np.array([result.path[0], result.path[-1] + 0.3])
    moved = PlanResult(result.status, result.method, closed, result.certificate,
                       result.object_pose, result.stats)
    assert not _mesh_path_free(problems["cuboid"], moved)


def test_a_mesh_plan_refuses_the_paper_polyhedra_and_gravity(
        capsys: pytest.CaptureFixture[str]) -> None:
    from cli_checks import main_exit_2

    from cageopt.cli import main

    cuboid = str(ROOT / "problems" / "cuboid.toml")
    for extra, field in ((["--method", "rrt", "--geometry", "paper"], "geometry"),
                         (["--gravity", "palm-up"], "--gravity")):
        assert field in main_exit_2(capsys, main(["plan", cuboid, *extra]))


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``cageopt plan problems/cuboid.toml --out … --trajectory …``'s result file."""
    from cageopt.cli import main

    folder = tmp_path_factory.mktemp("mesh-plan")
    out, timed = folder / "cuboid-plan.json", folder / "cuboid.csv"
    assert main(["plan", str(ROOT / "problems" / "cuboid.toml"), "--out", str(out),
                 "--trajectory", str(timed)]) == 0
    saved = json.loads(out.read_text())
    assert saved["status"] == "caged" and saved["goal_proof"]["verdict"] == "caged"
    assert len(saved["path"]) >= 2 and timed.read_text().count("\n") >= 3
    return out


def test_check_reads_a_mesh_plan_result(plan_file: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    from cageopt.cli import main

    assert main(["check", str(plan_file)]) == 0
    assert capsys.readouterr().out.startswith("cuboid: CAGED")


def test_verify_reads_a_mesh_plan_result(plan_file: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    from cageopt.cli import main

    capsys.readouterr()
    assert main(["verify", str(plan_file), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["verdict"] == "caged" and report["method"] == "contained-primitive"
    saved = json.loads(plan_file.read_text())
    assert report["theta"] == saved["path"][-1]


def test_render_draws_a_mesh_plan_result(plan_file: Path, tmp_path: Path) -> None:
    from cageopt.cli import main

    assert main(["render", str(plan_file), "--out", str(tmp_path / "cuboid.png")]) == 0
    assert (tmp_path / "cuboid.png").stat().st_size > 0


def test_simulate_shakes_a_mesh_plan_result(plan_file: Path) -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("coacd")
    from cageopt.cli import main

    assert main(["simulate", str(plan_file)]) == 0


def test_the_optimisers_cage_is_the_goal_only_when_the_cascade_proves_it(
        problems: dict[str, Problem], plans: dict[str, PlanResult],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """With the cascade's report of an opened hand (a proven escape) in place of its
    own, the certificate still holds but the plan stops at the start: goal_not_proven."""
    import cageopt.mesh.design as design
    from cageopt import verify

    problem, cage = problems["cuboid"], plans["cuboid"]
    goal = cage.certificate
    opened = verify(problem, 0.5 * cage.theta, cage.object_pose)
    assert opened.verdict is Verdict.ESCAPES
    assert not design.MeshGoal(goal.certificate, opened).caged  # type: ignore[union-attr]
    monkeypatch.setattr(design, "verify_mesh", lambda *args: opened)
    result = plan(problem)
    assert result.status is PlanStatus.GOAL_NOT_PROVEN and not result.caged
    assert result.status.exit_code == 1 and len(result.path) == 1
    assert result.certificate is not None and result.certificate.certificate.caged  # type: ignore[attr-defined]
    assert result.to_json()["goal_proof"]["verdict"] == "escapes"
