"""The escape height under gravity (cageopt.proofs.escape_height, verify --gravity).

Known answers from hand geometry (tests/own_geometry.py rebuilds the hand):

* an open flat hand under a sphere, palm up: h = 0 (it rolls off level);
* the paper's sphere hand opened to 0.83 of the optimiser's θ̄: palm down
  h = 0 (it drops out through the tips); palm up it is held, below the rise
  that clears the tips (its side walls are only 0.43 mm thick in the space
  of the centre, so the bracket stays wide at cells of millimetres);
* a cup of straight-ish fingers (θ̄ = [1.35, 0.2, 0]) whose tips leave a
  16 mm gap over the sphere and whose side walls are over 20 mm thick, palm
  up: h is the rise that takes the centre over the pass between two adjacent
  fingertips, ``z_tip + √((r + r_f)² − (d/2)²) − z₀`` (d the distance between
  adjacent tips: the pass is the top of the circle where the two tips' grown
  spheres meet), bracketed within a cell or two;
* the optimiser's cage: h = ∞.

And a property: for random hands, spheres, poses and gravity, lower ≤ upper,
the upper bound's path is collision-free under the tests' own geometry, and
its highest pose is the upper bound.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cageopt import Pose, load_problem
from cageopt.cli import main
from cageopt.objects import Sphere
from cageopt.problem import Problem
from cageopt.proofs.escape_height import escape_height
from cageopt.proofs.height_result import EscapeHeight, Hold, gravity_vector
from cageopt.verify import verify
from tests import reach
from tests.cli_checks import main_exit_2, main_output
from tests.own_geometry import OwnHand, paper_sphere_hand, sphere_moves_free

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
#: The optimiser's sphere cage (`cageopt solve problems/paper_sphere.toml --json`).
OPTIMISER_THETA = [1.4689537284339576, 0.10184259836093813, 0.9305030217812651]
START = Pose(np.array([0.0, 0.0, 0.12026432579050171]))
CUP_THETA = [1.35, 0.2, 0.0]
#: The paper sphere hand's finger radius and the sphere's radius [m].
FINGER_RADIUS, RADIUS = 0.01, 0.1


def paper_sphere(radius: float = RADIUS) -> Problem:
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    return problem if radius == RADIUS else dataclasses.replace(problem, object=Sphere(radius))


def path_is_free(hand: OwnHand, radius: float, path: tuple[Pose, ...]) -> bool:
    """Every segment of the path proven collision-free by the tests' own distances."""
    return all(sphere_moves_free(hand, radius, a.position, b.position)
               for a, b in itertools.pairwise(path))


def rise_of(path: tuple[Pose, ...], gravity: np.ndarray) -> float:
    """The largest rise [m] of the centre along the path against gravity."""
    up = -gravity / np.linalg.norm(gravity)
    heights = [float(np.asarray(p.position) @ up) for p in path]
    return max(heights) - heights[0]


def ends_away(hand: OwnHand, radius: float, path: tuple[Pose, ...]) -> bool:
    """The last pose lies farther from the hand than the sphere's radius."""
    return bool(hand.sphere_clearance(np.asarray(path[-1].position)[None], radius)[0] > 0.05)


def tip_pass_rise(theta: list[float], start_height: float) -> float:
    """The rise [m] over the pass between two adjacent fingertips (module docstring)."""
    tips = paper_sphere_hand(theta).joints[:, -1, :]
    gap = float(np.linalg.norm(tips[0] - tips[1]))
    grown = RADIUS + FINGER_RADIUS
    return float(tips[0, 2]) + math.sqrt(grown ** 2 - (gap / 2.0) ** 2) - start_height


def height(theta: list[float], gravity: str, **options: float) -> EscapeHeight:
    return escape_height(paper_sphere(), theta, START, gravity_vector(gravity), **options)


# --- known answers --------------------------------------------------------------------------

def test_open_flat_hand_palm_up_rolls_off_level() -> None:
    start = Pose(np.array([0.0, 0.0, RADIUS + FINGER_RADIUS + 0.005]))
    found = escape_height(paper_sphere(), [0.0, 0.0, 0.0], start, gravity_vector("palm-up"))
    assert found.hold is Hold.FALLS_OUT
    assert found.lower == found.upper == 0.0
    assert rise_of(found.path, found.gravity) <= 1e-12
    hand = paper_sphere_hand([0.0, 0.0, 0.0])
    assert path_is_free(hand, RADIUS, found.path) and ends_away(hand, RADIUS, found.path)


def test_opened_hand_palm_down_drops_out_through_the_tips() -> None:
    theta = list(0.83 * np.array(OPTIMISER_THETA))
    found = height(theta, "palm-down")
    assert found.hold is Hold.FALLS_OUT and found.upper == 0.0
    # "Down" is +z, towards the fingertips: the path never comes nearer the palm.
    assert min(float(p.position[2]) for p in found.path) >= START.position[2] - 1e-12
    assert path_is_free(paper_sphere_hand(theta), RADIUS, found.path)


def test_opened_hand_palm_up_is_held_below_the_rise_over_the_tips() -> None:
    theta = list(0.83 * np.array(OPTIMISER_THETA))
    found = height(theta, "palm-up", resolution=0.009)
    assert found.hold is Hold.HELD
    assert 0.0 < found.lower <= tip_pass_rise(theta, float(START.position[2]))
    assert found.lower <= found.upper
    # No worse than straight up the axis until wholly above the hand, then level.
    over_the_top = (paper_sphere_hand(theta).joints[..., 2].max() + FINGER_RADIUS + RADIUS
                    - float(START.position[2]))
    assert found.upper <= over_the_top + 2.0 * found.cell_size
    assert path_is_free(paper_sphere_hand(theta), RADIUS, found.path)


def test_cup_palm_up_is_bracketed_around_the_rise_over_the_tips() -> None:
    rise = tip_pass_rise(CUP_THETA, float(START.position[2]))
    found = height(CUP_THETA, "palm-up", resolution=0.009)
    assert found.hold is Hold.HELD
    assert found.lower <= rise <= found.upper
    assert rise - found.lower <= found.cell_size
    assert found.upper - rise <= 2.0 * found.cell_size
    assert found.highest is not None
    assert rise_of(found.path, found.gravity) == pytest.approx(found.upper, abs=1e-12)
    hand = paper_sphere_hand(CUP_THETA)
    assert path_is_free(hand, RADIUS, found.path) and ends_away(hand, RADIUS, found.path)


def test_the_cage_has_no_escape_height() -> None:
    report = verify(paper_sphere(), OPTIMISER_THETA, START, gravity="palm-up", mass=0.5)
    assert report.escape_height is not None and report.escape_height.hold is Hold.CAGED
    assert math.isinf(report.escape_height.lower)
    assert report.escape_height.to_json()["caged"] is True
    # Without the verify cascade, the cells prove it themselves.
    found = height(OPTIMISER_THETA, "palm-up")
    assert found.hold is Hold.CAGED and math.isinf(found.lower) and not found.path


def test_energy_is_mass_times_gravity_times_height() -> None:
    report = verify(paper_sphere(), CUP_THETA, START, gravity="0,0,-5", mass=2.0,
                    resolution=0.018)
    found = report.escape_height
    assert found is not None and found.energy_lower is not None
    assert found.energy_lower == pytest.approx(2.0 * 5.0 * found.lower)
    assert found.energy_upper == pytest.approx(2.0 * 5.0 * found.upper)


# --- random hands ---------------------------------------------------------------------------

def test_random_hands_bracket_and_path() -> None:
    """lower ≤ upper always; the path is free under our geometry and rises by upper."""
    reached = reach.counter("test_escape_height: random hands")

    @settings(max_examples=16, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(st.floats(1.2, 1.45), st.floats(0.1, 0.35), st.floats(0.0, 0.3),
           st.floats(0.09, 0.105), st.floats(0.0, 0.02), st.floats(-0.01, 0.01),
           st.sampled_from(["up", "tilt", "up", "down"]))
    def check(theta1: float, theta2: float, theta3: float, radius: float, lift: float,
              side: float, facing: str) -> None:
        theta = [theta1, theta2, theta3]  # cups, open at the top: mostly held palm up
        hand = paper_sphere_hand(theta)
        centre = np.array([side, 0.0, radius + 0.005 + lift])
        assume(hand.sphere_clearance(centre[None], radius)[0] > 0.002)
        gravity = {"up": np.array([0.0, 0.0, -9.8]), "down": np.array([0.0, 0.0, 9.8]),
                   "tilt": np.array([3.0, 1.0, -9.0])}[facing]
        found = escape_height(paper_sphere(radius), theta, Pose(centre), gravity,
                              resolution=radius / 8.0, budget=200_000)
        reached["cases"] += 1
        assert 0.0 <= found.lower <= found.upper
        if found.path:
            reached["path"] += 1
            assert path_is_free(hand, radius, found.path)
            assert ends_away(hand, radius, found.path)
            assert rise_of(found.path, gravity) == pytest.approx(found.upper, abs=1e-12)
        if 0.0 < found.lower < math.inf:  # a lower bound that a path could contradict
            reached["held"] += 1

    check()
    reach.require(reached, "path", "held")


# --- the command line -----------------------------------------------------------------------

def test_cli_gravity_json_and_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    theta = ",".join(str(v) for v in CUP_THETA)
    args = ["verify", str(PROBLEMS / "paper_sphere.toml"), "--theta", theta,
            "--position", "0,0,0.1203", "--resolution", "0.018"]
    code, payload, _ = main_output(capsys, *args, "--gravity", "palm-up", "--mass", "0.2",
                                   "--json")
    assert code == 1  # the verdict is still the cage's: it escapes
    block = payload["escape_height"]
    assert block["hold"] == "held" and 0.0 < block["lower"] <= block["upper"]
    assert block["energy_lower"] == pytest.approx(0.2 * 9.80665 * block["lower"])
    for extra, field in ((["--gravity", "sideways"], "--gravity"),
                         (["--gravity", "0,0,0"], "--gravity"), (["--mass", "1"], "--mass"),
                         (["--gravity", "palm-up", "--mass", "-1"], "--mass")):
        assert field in main_exit_2(capsys, main([*args, *extra]))


def test_a_cells_lowest_height_is_its_lowest_centre() -> None:
    """Every centre in a leaf is at least ``low`` high, and a corner is exactly that
    (the lower bound's argument): random points of random leaves of two levels of
    the tree, tilted gravity."""
    from cageopt.proofs.adaptive import Tree, tagged
    from cageopt.proofs.cells import levels
    from cageopt.proofs.height_tree import TreeCeiling
    from cageopt.proofs.paths import Exits
    from tests.internals import bounds_of

    problem = paper_sphere()
    bounds = bounds_of(problem, CUP_THETA)
    tree = Tree(list(levels(bounds, 0.01)), Exits(bounds))
    rng = np.random.default_rng(3)
    up = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    space = TreeCeiling(tree, up)
    for level in (0, len(tree.grids) - 1):
        grid = tree.grids[level]
        cells = np.stack([rng.integers(0, int(n), 200) for n in grid.counts]
                         + [np.zeros(200, dtype=np.int64)], axis=1)
        low = space.low(tagged(level, grid.key(cells)))
        corners = grid.origin + grid.edge * cells[:, :3]
        inside = corners[:, None, :] + grid.edge * rng.random((200, 50, 3))
        assert np.all(inside @ up >= low[:, None] - 1e-12)
        offsets = grid.edge * np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T
        lowest = ((corners[:, None, :] + offsets[None]) @ up).min(axis=1)
        assert np.allclose(lowest, low, atol=1e-12)


def test_ctrl_c_in_the_escape_height_keeps_the_bracket_so_far() -> None:
    """A real SIGINT during the bisection's second flood: exit 130, one JSON
    object, the escape proven before it, the first flood's level and the lower
    bound of the first ceiling proven kept."""
    from tests.test_verify_interrupt import interrupted_run

    argv = [str(PROBLEMS / "paper_sphere.toml"), "--theta", ",".join(map(str, CUP_THETA)),
            "--position", "0,0,0.1203", "--gravity", "palm-up", "--json"]
    code, out, err = interrupted_run(argv, "cageopt.proofs.escape_height", "refine_until_settled",
                                     calls=2)
    assert code == 130
    payload = json.loads(out)
    assert payload["verdict"] == "interrupted" and payload["interrupted_in"] == "escape height"
    assert payload["decided"] == "escapes"
    block = payload["escape_height"]
    assert block["hold"] == "interrupted" and len(block["levels"]) == 1
    assert 0.0 < block["lower"] <= tip_pass_rise(CUP_THETA, 0.1203)
    assert len(err) == 1 and "in the escape height; escapes was proven" in err[0]


def test_solve_with_gravity_returns_a_held_posture_when_no_cage_exists(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Joint limits that leave the fingertips open (θ3 ≤ 0.05): no cage, but palm up
    the sphere is held below the rise over two adjacent tips of the posture found."""
    text = (PROBLEMS / "paper_sphere.toml").read_text().replace(
        "joint_limits = [[0.0, 1.5708], [0.0, 1.5708], [0.0, 1.5708]]",
        "joint_limits = [[0.0, 1.35], [0.0, 0.2], [0.0, 0.05]]")
    problem_file = tmp_path / "limited.toml"
    problem_file.write_text(text)
    code, payload, _ = main_output(capsys, "solve", str(problem_file), "--gravity", "palm-up",
                                   "--height-resolution", "0.009", "--json")
    assert code == 0 and payload["caged"] is False and payload["status"] == "held"
    held = payload["held"]
    theta = held["theta"]
    assert all(0.0 <= v <= top + 1e-12 for v, top in zip(theta, (1.35, 0.2, 0.05),
                                                          strict=True))
    start = held["object_pose"]["position"]
    block = held["escape_height"]
    assert 0.0 < block["lower"] <= tip_pass_rise(theta, start[2])
    assert block["lower"] <= block["upper"]
    path = tuple(Pose(np.array(p["position"]), np.array(p["quaternion"]))
                 for p in block["path"])
    assert path and path_is_free(paper_sphere_hand(theta), RADIUS, path)


@pytest.mark.parametrize(("extra", "field"), [
    (("--gravity", "palm-up", "--height-resolution", "-0.01"), "--height-resolution"),
    (("--height-resolution", "0.01"), "--height-resolution")])
def test_solve_refuses_a_bad_height_resolution(extra: tuple[str, ...], field: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    line = main_exit_2(capsys, main(["solve", str(PROBLEMS / "paper_sphere.toml"), *extra]))
    assert field in line


def test_an_approach_path_is_held_before_it_is_caged() -> None:
    """The hand closing from flat to the cup (held palm up, not caged: it escapes
    over the tips), then on to the optimiser's cage, palm up: the flat hand lets the
    sphere roll off, the cup holds it, and the first caged state comes after the cup."""
    from cageopt.holding import path_heights

    cup, cage = np.array(CUP_THETA), np.array(OPTIMISER_THETA)
    path = np.concatenate([np.linspace(0.0, 1.0, 6)[:, None] * cup[None],
                           cup + np.linspace(0.2, 1.0, 5)[:, None] * (cage - cup)[None]])
    heights = path_heights(paper_sphere(), path, START, gravity_vector("palm-up"),
                           min_height=0.01)
    assert heights.indices == tuple(range(11))
    assert heights.heights[0].hold is Hold.FALLS_OUT
    assert heights.heights[5].hold is Hold.HELD and heights.heights[5].lower > 0.01
    assert heights.first_held is not None and heights.first_held <= 5
    assert all(h.lower <= 0.01 for h in heights.heights[:heights.first_held])
    assert heights.first_caged is not None and heights.first_caged > 5
    assert heights.heights[-1].hold is Hold.CAGED


def test_cli_plan_gravity(capsys: pytest.CaptureFixture[str]) -> None:
    sphere = str(PROBLEMS / "paper_sphere.toml")
    code, payload, _ = main_output(capsys, "plan", sphere, "--gravity", "palm-up", "--json")
    assert code == 0 and payload["status"] == "caged"
    block = payload["escape_heights"]
    assert block["first_caged"] == len(payload["path"]) - 1
    assert block["states"][0]["hold"] == "falls-out"  # the open flat hand
    for extra, field in ((["--min-height", "0.01"], "--min-height"),
                         (["--gravity", "palm-up", "--min-height", "-1"], "--min-height"),
                         (["--gravity", "up"], "--gravity")):
        assert field in main_exit_2(capsys, main(["plan", sphere, *extra]))


def test_api_bad_gravity_and_mass_name_the_field() -> None:
    from cageopt.errors import ProblemError

    problem = paper_sphere()
    for options, field in (({"gravity": "sideways"}, "gravity"), ({"gravity": [0, 0]}, "gravity"),
                           ({"gravity": [0.0, 0.0, math.nan]}, "gravity"),
                           ({"mass": 1.0}, "mass"), ({"gravity": "palm-up", "mass": 0}, "mass")):
        with pytest.raises(ProblemError) as caught:
            verify(problem, CUP_THETA, START, **options)
        assert caught.value.field == field


def test_a_sweep_records_the_escape_height(tmp_path: Path) -> None:
    """A cage's row holds h = ∞; a design without a cage holds its best candidate's
    bracket; a sweep without gravity has the columns empty."""
    from cageopt.sweep import sweep

    grid = {"hand.joint_limits": [[[0.0, 1.5708], [0.0, 1.5708], [0.0, 1.5708]],
                                  [[0.0, 1.35], [0.0, 0.2], [0.0, 0.05]]]}
    frame = sweep(paper_sphere(), grid, executor="serial", out=tmp_path / "g", starts=2,
                  progress=False, gravity="palm-up")
    caged = frame[frame["caged"]]
    open_ = frame[~frame["caged"]]
    assert len(caged) == 1 and len(open_) == 1
    assert caged["hold"].iloc[0] == "caged" and math.isinf(caged["escape_lower"].iloc[0])
    lower, upper = open_["escape_lower"].iloc[0], open_["escape_upper"].iloc[0]
    assert open_["hold"].iloc[0] in ("held", "falls-out", "undecided")
    assert 0.0 <= lower <= upper
    plain = sweep(paper_sphere(), grid, executor="serial", out=tmp_path / "p", starts=2,
                  progress=False)
    assert plain["hold"].isna().all()
