"""Max-margin synthesis: certified results, beyond the paper, honest failures.

Expected values come from outside the code under test: the paper's own
configurations (their margins computed here by hand), hand geometry, and a
second call of ``certify``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from cageopt import UnsupportedProblemError, certify, load_problem, problem_from_dict
from cageopt.objects import Pose
from cageopt.synthesis import Status, synthesize

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
PAPER_THETA = {
    "sphere": [1.063, 0.994, 0.402],
    "disk": [0.991, 1.240, 1.276],
    "ring": [0.914, 1.069, 0.669],
}


def paper(shape: str):
    return load_problem(PROBLEMS / f"paper_{shape}.toml")


def variant(shape: str, edit):
    data = copy.deepcopy(paper(shape).to_dict())
    edit(data)
    return problem_from_dict(data, name=f"{shape}_variant")


def hand_sphere_margin(theta, side=0.1412, length=0.1, radius=0.1):
    """Eqs. (11), (12), (14) for the paper's square-palm hand, by hand."""
    rho, psi = [side / math.sqrt(2.0)], 0.0
    for angle in theta:
        psi += angle
        rho.append(rho[-1] + length * math.cos(psi))
    d = [2.0 * abs(r) * math.sin(math.pi / 4) for r in rho]

    def leg_sine(a, b):
        return math.sqrt(1.0 - ((a - b) / (2 * length)) ** 2)

    thresholds = [max(d[j], d[j + 1]) / 2 * leg_sine(d[j], d[j + 1]) for j in (1, 2)]
    s1 = leg_sine(d[0], d[1])
    thresholds.append(max(s1 * d[0] / (2 + s1 * (d[0] - d[1]) / length), s1 * d[1] / 2))
    thresholds.append(abs(rho[3]))
    return radius - max(thresholds)


@pytest.fixture(scope="module")
def solved():
    return {shape: synthesize(paper(shape)) for shape in PAPER_THETA}


@pytest.mark.parametrize("shape", sorted(PAPER_THETA))
def test_paper_problem_gives_a_certified_cage(solved, shape):
    result = solved[shape]
    assert result.status is Status.CAGED
    again = certify(paper(shape), result.theta, result.object_pose)  # independent re-check
    assert again.caged, again.failures
    assert again.margin == pytest.approx(result.margin, abs=1e-12)
    assert again.clearance > 0.0
    lo, hi = paper(shape).hand.joint_limits.T
    assert np.all(result.theta >= lo) and np.all(result.theta <= hi)


@pytest.mark.parametrize("shape,factor", [("sphere", 10.0), ("disk", 1.3), ("ring", 2.0)])
def test_margin_well_above_the_papers_configuration(solved, shape, factor):
    papers = certify(paper(shape), PAPER_THETA[shape])
    assert papers.caged
    assert solved[shape].margin > factor * papers.margin


def test_sphere_margin_matches_hand_computation(solved):
    result = solved["sphere"]
    assert result.margin == pytest.approx(hand_sphere_margin(result.theta), abs=1e-9)
    # The paper's own configuration, for scale: below 1 mm.
    assert 0.0 < hand_sphere_margin(PAPER_THETA["sphere"]) < 1e-3


def test_ring_margin_is_at_most_the_tube_radius(solved):
    # (18): margin = (d_ring - gap) / 2 <= d_ring / 2 = 0.05, reached when the tips meet.
    result = solved["ring"]
    assert result.margin <= 0.05 + 1e-12
    assert result.margin == pytest.approx(0.05, abs=1e-6)


def test_same_seed_same_answer():
    problem = paper("disk")
    first, second = synthesize(problem, starts=4, seed=7), synthesize(problem, starts=4, seed=7)
    assert first.status is second.status
    np.testing.assert_array_equal(first.theta, second.theta)
    np.testing.assert_array_equal(first.object_pose.position, second.object_pose.position)
    assert [s.margin for s in first.starts] == [s.margin for s in second.starts]


def test_fixed_object_position_is_respected():
    problem = variant("sphere", lambda d: d["object"].update(position=[0.0, 0.0, 0.15]))
    result = synthesize(problem, starts=4)
    assert result.status is Status.CAGED
    np.testing.assert_allclose(result.object_pose.position, [0.0, 0.0, 0.15], atol=0)
    assert certify(problem, result.theta).caged  # certify uses the problem's fixed pose


def test_fixed_ring_position_is_respected():
    problem = variant("ring", lambda d: d["object"].update(position=[0.0, 0.0, 0.2]))
    result = synthesize(problem, starts=4)
    assert result.status is Status.CAGED
    np.testing.assert_allclose(result.object_pose.position, [0.0, 0.0, 0.2], atol=0)


def test_sphere_too_small_is_no_cage():
    # d_1 = palm side 0.1412: eq. (12) needs r > ~s1 d1 / 3 > 0.03 however the fingers bend.
    problem = variant("sphere", lambda d: d["object"].update(radius=0.01))
    result = synthesize(problem, starts=4)
    assert result.status is Status.NO_CAGE
    assert not result.caged
    assert "sufficient conditions" in result.blocking
    assert result.margin < 0


def test_tight_joint_limits_is_no_cage_naming_the_limits():
    problem = variant("sphere", lambda d: d["hand"].update(joint_limits=[[0.0, 0.2]] * 3))
    result = synthesize(problem, starts=4)
    assert result.status is Status.NO_CAGE
    assert "joint limits" in result.blocking


def test_fixed_position_inside_the_palm_is_no_cage_by_clearance():
    # Centre 0.05 above the palm: the sphere of radius 0.1 cuts through it.
    problem = variant("sphere", lambda d: d["object"].update(position=[0.0, 0.0, 0.05]))
    result = synthesize(problem, starts=3)
    assert result.status is Status.NO_CAGE
    assert result.blocking == "clearance"
    assert result.certificate is None


def test_clearance_min_is_kept():
    problem = variant("sphere", lambda d: d["options"].update(clearance_min=0.01))
    result = synthesize(problem, starts=3)
    assert result.status is Status.CAGED
    assert result.clearance >= 0.01
    assert result.margin < synthesize(paper("sphere"), starts=3).margin  # a real trade-off


def test_off_axis_fixed_sphere_is_refused_clearly():
    problem = variant("sphere", lambda d: d["object"].update(position=[0.01, 0.0, 0.15]))
    with pytest.raises(UnsupportedProblemError, match=r"object\.position"):
        synthesize(problem)


def test_warm_start_from_the_optimum_converges_to_it(solved):
    result = solved["sphere"]
    warm = synthesize(paper("sphere"), starts=1, warm_start=(result.theta, result.object_pose))
    assert warm.status is Status.CAGED
    assert warm.margin == pytest.approx(result.margin, abs=1e-7)
    assert warm.starts[0].index == -1


def test_result_pose_is_on_the_palm_axis(solved):
    pose: Pose = solved["disk"].object_pose
    assert pose.position[0] == 0.0 and pose.position[1] == 0.0
    assert pose.position[2] > 0.0


def test_interrupted_synthesis_keeps_the_finished_starts():
    def stop_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    result = synthesize(paper("sphere"), starts=6, progress=stop_after_two)
    assert result.interrupted
    assert len(result.starts) == 2
    assert result.status is Status.CAGED  # both finished starts reach the optimum
    assert certify(paper("sphere"), result.theta, result.object_pose).caged
