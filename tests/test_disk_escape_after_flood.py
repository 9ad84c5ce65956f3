"""``certify``'s disk proof after an undecided centre flood: the escape search.

The counterexample of docs/reference.md ("What the paper leaves out", item 4)
satisfies every requirement but the disk proof, and its disk slides out. With
the flood's straight slides turned off, the flood cannot decide it and runs
out of its cells; the escape planner must then prove the escape. Its path is
re-checked here with the tests' own geometry (``own_geometry``: the paper's
kinematics and distances written out, no cageopt code). Deadlines are checked
by the reason the proofs report, never by the wall clock.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import internals
import numpy as np
import pytest
from cli_checks import main_exit_2
from own_geometry import Body, OwnHand
from scipy.spatial.transform import Rotation, Slerp

import cageopt
from cageopt import Pose, load_problem
from cageopt.certificate import CertificateStatus, certify
from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.proofs import Budget, Reason, Verdict
from cageopt.synthesis import Status, synthesize

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
COUNTEREXAMPLE = PROBLEMS / "disk_counterexample.toml"
PAPER_DISK = PROBLEMS / "paper_disk.toml"
# The counterexample's configuration (problems/disk_counterexample.toml's hand).
CEX_THETA = [1.0764007221582028, 1.7004945138587988]
CEX_POSE = Pose(np.array([0.060811183182043094, 0.06081118318204309, 0.095]),
                np.array([0.7071067811865476, -0.5, -0.5, 0.0]))
CEX_HAND = OwnHand(4, 0.0707, [0.1192835277815005, 0.1362616967456372], 0.002, CEX_THETA)
DISK = Body("disk", 0.1)
#: A flood budget far below what the counterexample's flood needs to decide.
FEW_CELLS = 2000


@pytest.fixture
def no_slides(monkeypatch: pytest.MonkeyPatch) -> None:
    """The centre flood without its straight slides: undecided on the counterexample."""
    monkeypatch.setattr(internals.centre_flood, "_slide", lambda *args: None)


def axes_of(quaternions: np.ndarray) -> np.ndarray:
    """(M, 3) disk axes (local z) of (M, 4) quaternions [w, x, y, z]."""
    return Rotation.from_quat(quaternions, scalar_first=True).apply([0.0, 0.0, 1.0])


def assert_escape_path(path: tuple[Pose, ...], start: Pose, hand: OwnHand, body: Body) -> None:
    """The path starts at ``start``, every segment (position linear, orientation
    by slerp) is proven free with the own clearance bounds (pieces of motion
    δ = |Δp| + ρ φ with c_i + c_{i+1} > δ), and it ends where no disk point can
    reach the hand."""
    assert np.allclose(path[0].position, start.position, atol=1e-12)
    assert abs(abs(float(np.dot(path[0].quaternion, start.quaternion))) - 1.0) < 1e-9
    for a, b in itertools.pairwise(path):
        rotations = Rotation.from_quat(np.array([a.quaternion, b.quaternion]),
                                       scalar_first=True)
        angle = float((rotations[0].inv() * rotations[1]).magnitude())
        motion = float(np.linalg.norm(b.position - a.position)) + body.rho * angle
        count = max(1, math.ceil(motion / 5e-4))
        s = np.linspace(0.0, 1.0, count + 1)
        positions = a.position + s[:, None] * (b.position - a.position)
        axes = axes_of(Slerp([0.0, 1.0], rotations)(s).as_quat(scalar_first=True))
        lower = body.clearance(hand, positions, axes)
        assert np.all(lower[:-1] + lower[1:] > motion / count), "a path piece is not free"
    assert np.linalg.norm(path[-1].position) > hand.reach + body.rho


def test_an_unresolved_flood_is_followed_by_a_proven_escape(no_slides: None) -> None:
    problem = load_problem(COUNTEREXAMPLE)
    cert = certify(problem, CEX_THETA, CEX_POSE, budget=FEW_CELLS)
    flood, escape = cert.disk_proof, cert.disk_escape
    assert flood is not None and flood.details_json()["status"] == "unresolved"
    assert escape is not None and escape.verdict is Verdict.ESCAPES
    # Not caged because the escape is proven: the one failure is the disk proof,
    # and the certificate says it escapes.
    assert cert.status is CertificateStatus.NOT_CAGED and not cert.caged
    assert cert.failures == ("disk_proof",)
    assert cert.disk_verdict is Verdict.ESCAPES and not cert.disk_ran_out
    assert_escape_path(escape.path, cert.object_pose, CEX_HAND, DISK)
    payload = cert.to_json()
    assert payload["disk_escape"]["verdict"] == "escapes"
    assert len(payload["disk_escape"]["path"]) == len(escape.path)
    assert payload["disk_proof"]["status"] == "unresolved"


def test_without_the_escape_search_the_flood_alone_answers(no_slides: None) -> None:
    cert = certify(load_problem(COUNTEREXAMPLE), CEX_THETA, CEX_POSE, budget=FEW_CELLS,
                   escape_search=False)
    assert cert.disk_escape is None and cert.disk_verdict is Verdict.UNKNOWN
    assert cert.status is CertificateStatus.NOT_CAGED and cert.disk_ran_out
    with pytest.raises(ProblemError, match="escape_search"):
        certify(load_problem(COUNTEREXAMPLE), CEX_THETA, CEX_POSE,
                escape_search="no")  # type: ignore[arg-type]


def test_without_an_escape_the_proof_stays_unresolved(no_slides: None,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    # The escape planner's deadline has passed when it starts (its clock only:
    # the flood still ends by its cells): it must stop at once, reason time.
    monkeypatch.setattr(internals.se3_escape, "clock", lambda: math.inf)
    problem = load_problem(COUNTEREXAMPLE)
    budget = Budget(cells=FEW_CELLS).within(600.0)
    cert = certify(problem, CEX_THETA, CEX_POSE, budget=budget)
    assert cert.disk_proof is not None and cert.disk_proof.reason is Reason.BUDGET
    escape = cert.disk_escape
    assert escape is not None and escape.verdict is Verdict.UNKNOWN
    assert escape.reason is Reason.TIME and escape.details.iterations == 0
    assert cert.status is CertificateStatus.NOT_CAGED and cert.disk_verdict is Verdict.UNKNOWN
    assert cert.disk_ran_out


def test_a_proven_cage_runs_no_escape_search() -> None:
    cert = certify(load_problem(PAPER_DISK), [0.991, 1.240, 1.276])
    assert cert.caged and cert.disk_escape is None
    assert cert.disk_verdict is Verdict.CAGED and cert.to_json()["disk_escape"] is None


def test_a_flood_out_of_time_leaves_no_time_to_the_escape_search() -> None:
    # The paper's disk is caged, its flood takes far more than a microsecond.
    cert = certify(load_problem(PAPER_DISK), [0.991, 1.240, 1.276], time_limit=1e-6)
    assert not cert.caged and cert.failures == ("disk_proof",)
    assert cert.disk_proof is not None and cert.disk_proof.details_json()["status"] == \
        "out_of_time"
    assert cert.disk_escape is None and cert.disk_ran_out


def test_synthesis_gives_each_proof_its_deadline(monkeypatch: pytest.MonkeyPatch) -> None:
    # The paper's disk is proven caged within the default deadline, never in a microsecond.
    reasons = []
    prove = internals.centre_flood.prove_disk_cage

    def spied(*args: object, **kwargs: object) -> object:
        proof = prove(*args, **kwargs)  # type: ignore[arg-type]
        reasons.append(proof.reason)
        return proof

    monkeypatch.setattr(internals.centre_flood, "prove_disk_cage", spied)
    result = synthesize(load_problem(PAPER_DISK), proof_time_limit=1e-6,
                        margin_tolerance=None)
    assert result.status is Status.NOT_CERTIFIED
    assert reasons and set(reasons) == {Reason.TIME}


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, "10"])
def test_bad_deadlines_are_refused_naming_the_field(value: object) -> None:
    problem = load_problem(PAPER_DISK)
    with pytest.raises(ProblemError, match="proof_time_limit"):
        synthesize(problem, proof_time_limit=value)  # type: ignore[arg-type]
    for certifies in (certify, cageopt.certify):
        with pytest.raises(ProblemError, match="time_limit"):
            certifies(problem, [0.991, 1.240, 1.276], time_limit=value)  # type: ignore[arg-type]


def test_sweep_refuses_a_bad_deadline() -> None:
    from cageopt.sweep import sweep

    with pytest.raises(ProblemError, match="proof_time_limit"):
        sweep(load_problem(PAPER_DISK), {"object.radius": [0.1]}, executor="serial",
              progress=False, proof_time_limit=-1.0)


@pytest.mark.parametrize("command", ["solve", "sweep"])
@pytest.mark.parametrize("value", ["0", "-2", "soon"])
def test_cli_refuses_a_bad_deadline_in_one_line(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path, command: str,
                                                value: str) -> None:
    extra = ["--vary", "object.radius=0.1", "--out", str(tmp_path / "out")] \
        if command == "sweep" else []
    code = main([command, str(PAPER_DISK), *extra, "--proof-time-limit", value])
    assert "--proof-time-limit" in main_exit_2(capsys, code)


def test_a_sweep_gives_each_design_its_proof_deadline() -> None:
    from cageopt.sweep import sweep

    frame = sweep(load_problem(PAPER_DISK), {"object.radius": [0.1]}, executor="serial",
                  progress=False, proof_time_limit=1e-6)
    assert frame.iloc[0]["status"] == "not_certified"


def test_cli_refuses_the_deadline_for_a_mesh(capsys: pytest.CaptureFixture[str]) -> None:
    line = main_exit_2(capsys, main(["solve", str(PROBLEMS / "mug.toml"),
                                     "--proof-time-limit", "5"]))
    assert "--proof-time-limit" in line and "mesh" in line


def test_ctrl_c_during_the_escape_search_gives_no_certificate(
        no_slides: None, monkeypatch: pytest.MonkeyPatch) -> None:
    # As for Ctrl-C in the flood: neither caged nor not caged is known.
    monkeypatch.setattr(internals.se3_escape, "rrt_connect", internals.interrupt)
    with pytest.raises(KeyboardInterrupt):
        certify(load_problem(COUNTEREXAMPLE), CEX_THETA, CEX_POSE, budget=FEW_CELLS)


@pytest.mark.parametrize(("escaped", "spent"), [(True, 0), (False, 1)])
def test_a_candidate_whose_escape_is_proven_spends_no_attempt(
        monkeypatch: pytest.MonkeyPatch, escaped: bool, spent: int) -> None:
    # Stand-ins for the certificates of a candidate's two points: floods that
    # ran out of cells, followed by a proven escape or not.
    from cageopt.candidates import CandidateCertifier

    flood = SimpleNamespace(ran_out=True, proven=False)
    stand_in = SimpleNamespace(caged=False, status=CertificateStatus.NOT_CAGED,
                               disk_proof=flood, disk_ran_out=not escaped)
    certifier = CandidateCertifier(load_problem(PAPER_DISK), None, 3)  # type: ignore[arg-type]
    monkeypatch.setattr(certifier, "certify", lambda point: stand_in)
    certifier.certify_candidate([None, None])  # type: ignore[list-item]
    assert certifier.attempts_left == 3 - spent


def test_a_synthesis_stops_the_escape_search_once_one_found_nothing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Stand-ins for certify: every flood runs out; the first escape search
    # finds an escape, every later one nothing.
    import cageopt.candidates as candidates

    searched = []

    def stand_in(*args: object, escape_search: bool, **kwargs: object) -> SimpleNamespace:
        searched.append(escape_search)
        found = Verdict.ESCAPES if len(searched) == 1 else Verdict.UNKNOWN
        return SimpleNamespace(caged=False, status=CertificateStatus.NOT_CAGED,
                               disk_proof=SimpleNamespace(proven=False, ran_out=True),
                               disk_escape=SimpleNamespace(verdict=found) if escape_search
                               else None)

    monkeypatch.setattr(candidates, "certify", stand_in)
    formulation: Any = SimpleNamespace(pose=lambda placement: None)
    certifier = candidates.CandidateCertifier(load_problem(PAPER_DISK), formulation, None)
    for k in range(candidates.ESCAPE_SEARCHES + 3):  # distinct points: none is a repeat
        outcome: Any = SimpleNamespace(theta=np.zeros(3), placement=np.array([0.1 * k]))
        certifier.certify(outcome)
    searches = 1 + candidates.ESCAPE_SEARCHES  # the one that escaped, then those finding none
    assert searched == [True] * searches + [False] * (len(searched) - searches)
