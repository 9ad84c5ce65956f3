"""The two NLP methods (SQP and IPOPT) and the fallback between them.

SQP and IPOPT are independent algorithms on the same program: on the paper's
problems they must reach the same certified optimum. The fallback policy is
tested by making SQP fail on purpose.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import cageopt.candidates as candidates_module
from cageopt import ProblemError, certify, load_problem, problem_from_dict
from cageopt.certificate import CertificateStatus
from cageopt.formulation import formulate
from cageopt.nlp import CageProgram, SolverStatus, cage_program
from cageopt.synthesis import Status, synthesize

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


def paper(shape: str):
    return load_problem(PROBLEMS / f"paper_{shape}.toml")


@pytest.mark.parametrize("shape", ["sphere", "disk", "ring"])
def test_sqp_and_ipopt_reach_the_same_certified_optimum(shape):
    problem = paper(shape)
    by_sqp = synthesize(problem, solver="sqp")
    by_ipopt = synthesize(problem, solver="ipopt")
    assert by_sqp.status is Status.CAGED and by_ipopt.status is Status.CAGED
    assert {s.solver for s in by_sqp.starts} == {"sqp"}
    assert {s.solver for s in by_ipopt.starts} == {"ipopt"}
    assert by_sqp.margin == pytest.approx(by_ipopt.margin, abs=1e-6)
    for result in (by_sqp, by_ipopt):
        assert certify(problem, result.theta, result.object_pose).caged


def test_auto_falls_back_to_ipopt_when_no_sqp_start_converges(monkeypatch):
    solve = CageProgram.solve

    def sqp_always_fails(self, *args, **kwargs):
        outcome = solve(self, *args, **kwargs)
        if outcome.solver == "sqp":
            return replace(outcome, status=SolverStatus.ERROR)
        return outcome

    monkeypatch.setattr(CageProgram, "solve", sqp_always_fails)
    auto = synthesize(paper("sphere"), starts=2)
    assert [(s.solver, s.index) for s in auto.starts] == [
        ("sqp", 0), ("sqp", 1), ("ipopt", 0), ("ipopt", 1)]
    assert auto.status is Status.CAGED
    assert certify(paper("sphere"), auto.theta, auto.object_pose).caged
    only_sqp = synthesize(paper("sphere"), starts=2, solver="sqp")
    assert only_sqp.status is Status.SOLVER_FAILED
    assert {s.solver for s in only_sqp.starts} == {"sqp"}


def test_no_fallback_when_sqp_converges():
    result = synthesize(paper("disk"))
    assert {s.solver for s in result.starts} == {"sqp"}
    assert any(s.status.converged for s in result.starts)


def test_sqp_reports_an_unreachable_clearance_as_infeasible():
    """With 0.5 m of required clearance no placement fits inside a hand of
    0.3 m links: the elastic slack stays positive, and that is reported as
    infeasibility, never as a converged margin."""
    problem = paper("sphere")
    formulation = formulate(problem)
    parameters = replace(formulation.parameters, clearance=0.5)
    program = cage_program("sphere", problem.hand.fingers, problem.hand.links)
    lower, upper = formulation.theta_bounds
    rng = np.random.default_rng(3)
    for theta0 in [0.5 * (lower + upper), *rng.uniform(lower, upper, (4, len(lower)))]:
        outcome = program.solve(parameters, theta0, formulation.placement_guess,
                                formulation.theta_bounds, formulation.placement_bounds, "sqp")
        assert outcome.status is SolverStatus.INFEASIBLE, outcome.solver_status
    no_cage = synthesize(replace(problem, clearance_min=0.5))
    assert no_cage.status is Status.NO_CAGE
    assert "clearance" in no_cage.blocking


def test_unknown_solver_names_the_field():
    with pytest.raises(ProblemError, match="solver"):
        synthesize(paper("sphere"), solver="snopt")


def scaled(problem, factor: float):
    """The problem with every length multiplied by ``factor``."""
    data = copy.deepcopy(problem.to_dict())
    hand, obj = data["hand"], data["object"]
    hand["link_lengths"] = [factor * v for v in hand["link_lengths"]]
    hand["finger_radius"] *= factor
    for key in ("palm_side", "palm_circumradius", "palm_length"):
        if key in hand:
            hand[key] *= factor
    for key in ("radius", "outer_diameter", "inner_diameter"):
        if key in obj:
            obj[key] *= factor
    return problem_from_dict(data, name=f"{problem.name}_x{factor}")


@pytest.mark.parametrize("shape", ["disk", "ring"])
def test_a_hundred_times_smaller_hand_cages_with_a_hundred_times_smaller_margin(shape):
    """Caging is scale-free except for the fixed 1e-5 m certification
    tolerance, so the scaled problem's margin is the full-size margin / 100,
    up to that tolerance."""
    full = synthesize(paper(shape))
    small = synthesize(scaled(paper(shape), 0.01))
    assert small.status is Status.CAGED, small.blocking
    assert small.margin == pytest.approx(full.margin / 100, abs=2e-5)


def test_sqp_answers_on_eq15_stay_certifiable_and_refusals_fall_back(monkeypatch):
    """A disk design on which SQP's answers ended 5e-10 on the wrong side of
    eq. (15) (its tolerance) until that row kept a pad: SQP alone must now
    cage it, at IPOPT's margin; and when the certificate refuses every SQP
    candidate, the default must go on to IPOPT and report its cage."""
    data = copy.deepcopy(paper("disk").to_dict())
    data["hand"]["finger_radius"] = 0.016
    data["object"]["radius"] = 0.11818
    problem = problem_from_dict(data, name="thick_fingers")
    by_ipopt = synthesize(problem, solver="ipopt")
    by_sqp = synthesize(problem, solver="sqp")
    assert by_ipopt.status is Status.CAGED and by_sqp.status is Status.CAGED
    assert by_sqp.margin == pytest.approx(by_ipopt.margin, abs=1e-6)
    assert certify(problem, by_sqp.theta, by_sqp.object_pose).conditions["eq15"] >= 0.0

    real = candidates_module.certify
    refused: list[bool] = []

    def refuse_sqp_candidates(problem, theta, pose=None, **options):
        certificate = real(problem, theta, pose, **options)
        if not any(s.solver == "ipopt" for s in calls):  # still in the SQP pass
            refused.append(True)
            return replace(certificate, status=CertificateStatus.NOT_CAGED,
                           failures=("refused_by_test",))
        return certificate

    calls: list = []
    solve = CageProgram.solve

    def recording_solve(self, *args, **kwargs):
        outcome = solve(self, *args, **kwargs)
        calls.append(outcome)
        return outcome

    monkeypatch.setattr(candidates_module, "certify", refuse_sqp_candidates)
    monkeypatch.setattr(CageProgram, "solve", recording_solve)
    auto = synthesize(problem)
    assert refused and {s.solver for s in auto.starts} == {"sqp", "ipopt"}
    assert auto.status is Status.CAGED
    assert auto.margin == pytest.approx(by_ipopt.margin, abs=1e-6)
    assert real(problem, auto.theta, auto.object_pose).caged
