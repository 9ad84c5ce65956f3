"""``certify``'s disk proof after an undecided centre flood: the cells.

A random disk design (``benchmarks/disk_proof_attempts.py``, seed 2, design 52)
whose centre flood runs out of its cells is proven caged by the cells; an
escape search of the tests' own (``test_disk_proof.escape_found``: slides on
python-fcl clearances) finds no way out of it.
The counterexample of docs/reference.md ("What the paper leaves out", item 4)
satisfies every requirement but the disk proof, and its disk slides out. With
the flood's straight slides turned off, the flood cannot decide it and runs
out of its cells; the cells must then prove the escape, whose path is
re-checked with the tests' own geometry (``own_geometry``: the paper's
kinematics and distances written out, no cageopt code). Deadlines are checked by the reason
the proofs report, never by the wall clock.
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
from own_geometry import CEX_HAND, CEX_POSITION, CEX_QUATERNION, CEX_THETA, Body, OwnHand
from scipy.spatial.transform import Rotation, Slerp
from test_disk_proof import escape_found

import cageopt
from cageopt import Pose, load_problem, problem_from_dict
from cageopt.certificate import CertificateStatus, certify
from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.proofs import Reason, Verdict
from cageopt.synthesis import Status, synthesize

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
COUNTEREXAMPLE = PROBLEMS / "disk_counterexample.toml"
PAPER_DISK = PROBLEMS / "paper_disk.toml"
# The counterexample's configuration (problems/disk_counterexample.toml's hand).
CEX_POSE = Pose(np.array(CEX_POSITION), np.array(CEX_QUATERNION))
DISK = Body("disk", 0.1)
#: A flood budget far below what the counterexample's flood needs to decide.
FEW_CELLS = 2000
#: Seed 2's random design 52 (benchmarks/solver_comparison.py) and its first
#: candidate, whose flood runs out of :data:`DESIGN_CELLS`: the cells prove it
#: caged with 29 k.
DESIGN = {"hand": {"fingers": 3, "finger_radius": 0.005451721692249255,
                   "palm_circumradius": 0.08684165981575288,
                   "link_lengths": [0.07117257442038152, 0.1073091362426538,
                                    0.09302138376375138, 0.0918304650020899],
                   "joint_limits": [[0.0, 1.3159495986815275], [0.0, 1.8594264238671452],
                                    [0.0, 1.5835595092434311], [0.0, 1.8925822137705002]]},
          "object": {"shape": "disk", "radius": 0.14095760559899376},
          "start": {"theta": [0.0, 0.0, 0.0, 0.0]}, "options": {"clearance_min": 0.0}}
DESIGN_THETA = [0.5579172961948194, 1.2583004288064317, 1.1887982891840398,
                1.3250514157212068]
DESIGN_POSE = Pose(np.array([0.0, 0.0, 0.04020925848720973]), np.array([1.0, 0.0, 0.0, 0.0]))
#: A flood budget the design's flood runs out of, and the cells do not.
DESIGN_CELLS = 40_000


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


def design_certificate(**options: Any) -> Any:
    """The certificate of the design's candidate with :data:`DESIGN_CELLS`."""
    return certify(problem_from_dict(DESIGN, name="design52"), DESIGN_THETA, DESIGN_POSE,
                   budget=DESIGN_CELLS, **options)


@pytest.fixture(scope="module")
def design_cert() -> Any:
    """The design's certificate with no patch (the cells prove its cage)."""
    return design_certificate()


def test_cells_after_an_unresolved_flood_prove_the_cage(design_cert: Any) -> None:
    cert = design_cert
    flood, cells = cert.disk_proof, cert.disk_cells
    assert flood is not None and flood.details_json()["status"] == "unresolved"
    assert cells is not None and cells.verdict is Verdict.CAGED
    assert cert.caged and cert.failures == () and cert.proof == "cells"
    assert cert.disk_verdict is Verdict.CAGED and not cert.disk_ran_out
    payload = cert.to_json()
    assert payload["proof"] == "cells" and payload["disk_cells"]["verdict"] == "caged"
    assert payload["disk_cells"]["cells_visited"] <= DESIGN_CELLS
    assert payload["disk_proof"]["status"] == "unresolved"
    # An escape search other than the cells' (straight slides, the axis turning
    # steadily, python-fcl clearances) finds no way out of the proven cage, and
    # finds one from the hand opened to 0.6 θ̄ (it can fail).
    problem = problem_from_dict(DESIGN, name="design52")
    assert not escape_found(problem, np.array(DESIGN_THETA), DESIGN_POSE)
    assert escape_found(problem, 0.6 * np.array(DESIGN_THETA), DESIGN_POSE)


def test_an_unresolved_flood_is_followed_by_a_proven_escape(no_slides: None) -> None:
    problem = load_problem(COUNTEREXAMPLE)
    cert = certify(problem, CEX_THETA, CEX_POSE, budget=FEW_CELLS)
    flood, cells = cert.disk_proof, cert.disk_cells
    assert flood is not None and flood.details_json()["status"] == "unresolved"
    assert cells is not None and cells.verdict is Verdict.ESCAPES
    # Not caged because the escape is proven: the one failure is the disk proof,
    # and the certificate says the cells proved it escapes.
    assert cert.status is CertificateStatus.NOT_CAGED and not cert.caged
    assert cert.failures == ("disk_proof",) and cert.proof == "cells"
    assert cert.disk_verdict is Verdict.ESCAPES and not cert.disk_ran_out
    assert_escape_path(cells.path, cert.object_pose, CEX_HAND, DISK)
    payload = cert.to_json()
    assert payload["disk_cells"]["verdict"] == "escapes"
    assert len(payload["disk_cells"]["path"]) == len(cells.path)
    assert payload["disk_proof"]["status"] == "unresolved"


def test_without_the_escalation_the_flood_alone_answers() -> None:
    cert = design_certificate(escalate=False)
    assert cert.disk_cells is None and cert.disk_verdict is Verdict.UNKNOWN
    assert cert.status is CertificateStatus.NOT_CAGED and cert.disk_ran_out
    assert cert.proof == "centre_flood"
    with pytest.raises(ProblemError, match="escalate"):
        design_certificate(escalate="no")


def test_the_cells_stop_at_the_proofs_deadline(monkeypatch: pytest.MonkeyPatch) -> None:
    # The deadline passes once the flood is over (the flood's clock and the
    # cells' are one): the cells, which prove this cage otherwise, must stop
    # with reason time, and the certificate is not caged.
    over = []
    prove = internals.centre_flood.prove_disk_cage

    def flood_then_late(*args: object, **kwargs: object) -> object:
        proof = prove(*args, **kwargs)  # type: ignore[arg-type]
        over.append(True)
        return proof

    clock = internals.flood_engine.clock
    monkeypatch.setattr(internals.centre_flood, "prove_disk_cage", flood_then_late)
    monkeypatch.setattr(internals.flood_engine, "clock", lambda: math.inf if over else clock())
    cert = design_certificate(time_limit=600.0)
    assert cert.disk_proof is not None and cert.disk_proof.reason is Reason.BUDGET
    cells = cert.disk_cells
    assert cells is not None and cells.verdict is Verdict.UNKNOWN and cells.reason is Reason.TIME
    assert cert.status is CertificateStatus.NOT_CAGED and cert.disk_verdict is Verdict.UNKNOWN
    assert cert.disk_ran_out and cert.proof == "centre_flood"


def test_without_a_deadline_the_cells_get_the_proofs_default(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # No time limit and no deadline in the budget: the cells after the flood
    # still stop, at PROOF_SECONDS (made tiny here) instead of running minutes.
    monkeypatch.setattr("cageopt.certificate.PROOF_SECONDS", 1e-9)
    cert = design_certificate()
    cells = cert.disk_cells
    assert cells is not None and cells.verdict is Verdict.UNKNOWN and cells.reason is Reason.TIME
    assert cert.status is CertificateStatus.NOT_CAGED
    assert cert.to_json()["disk_cells"]["reason"] == "time"


def test_the_cells_json_carries_each_field_of_their_proof(design_cert: Any) -> None:
    cert = design_cert
    cells, payload = cert.disk_cells, cert.to_json()["disk_cells"]
    assert cells is not None
    assert payload["verdict"] == "caged" and payload["reason"] is None
    assert payload["summary"] == cells.summary and payload["summary"]
    assert payload["resolution"] == cells.resolution > 0.0
    assert payload["time_s"] == cells.time_s > 0.0
    assert payload["path"] == []  # a cage has no escape path


def test_an_integer_budget_keeps_the_time_limit() -> None:
    # The flood's deadline passes at once: it ends for time, and no cells follow.
    cert = design_certificate(time_limit=1e-9)
    assert cert.disk_proof is not None and cert.disk_proof.reason is Reason.TIME
    assert cert.disk_cells is None and not cert.caged


def test_a_bad_escalate_is_refused_naming_the_field() -> None:
    with pytest.raises(ProblemError, match=r"^escalate"):
        design_certificate(escalate="yes")


def test_a_proven_cage_runs_no_cells() -> None:
    cert = certify(load_problem(PAPER_DISK), [0.991, 1.240, 1.276])
    assert cert.caged and cert.disk_cells is None and cert.proof == "centre_flood"
    assert cert.disk_verdict is Verdict.CAGED and cert.to_json()["disk_cells"] is None


def test_a_flood_out_of_time_leaves_no_time_to_the_cells() -> None:
    # The paper's disk is caged, its flood takes far more than a microsecond.
    cert = certify(load_problem(PAPER_DISK), [0.991, 1.240, 1.276], time_limit=1e-6)
    assert not cert.caged and cert.failures == ("disk_proof",)
    assert cert.disk_proof is not None and cert.disk_proof.details_json()["status"] == \
        "out_of_time"
    assert cert.disk_cells is None and cert.disk_ran_out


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


def test_ctrl_c_during_the_cells_gives_no_certificate(monkeypatch: pytest.MonkeyPatch) -> None:
    # As for Ctrl-C in the flood: neither caged nor not caged is known.
    monkeypatch.setattr(internals.cell_engine, "flood", internals.interrupt)
    with pytest.raises(KeyboardInterrupt):
        design_certificate()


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


def test_a_synthesis_stops_the_cells_once_one_run_decided_nothing(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Stand-ins for certify: every flood runs out; the first run of the cells
    # proves an escape, every later one nothing.
    import cageopt.candidates as candidates

    escalated = []

    def stand_in(*args: object, escalate: bool, **kwargs: object) -> SimpleNamespace:
        escalated.append(escalate)
        found = Verdict.ESCAPES if len(escalated) == 1 else Verdict.UNKNOWN
        return SimpleNamespace(caged=False, status=CertificateStatus.NOT_CAGED,
                               disk_proof=SimpleNamespace(proven=False, ran_out=True),
                               disk_cells=SimpleNamespace(verdict=found) if escalate else None)

    monkeypatch.setattr(candidates, "certify", stand_in)
    formulation: Any = SimpleNamespace(pose=lambda placement: None)
    certifier = candidates.CandidateCertifier(load_problem(PAPER_DISK), formulation, None)
    for k in range(candidates.ESCALATIONS + 3):  # distinct points: none is a repeat
        outcome: Any = SimpleNamespace(theta=np.zeros(3), placement=np.array([0.1 * k]))
        certifier.certify(outcome)
    runs = 1 + candidates.ESCALATIONS  # the one that escaped, then those deciding nothing
    assert escalated == [True] * runs + [False] * (len(escalated) - runs)


def test_the_planners_goal_test_proves_by_the_flood_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    # The RRT's goal test gives its proofs a cell budget tuned for the flood; the
    # cells after its failed proofs would only add their time (planners/goal.py).
    import cageopt.planners.goal as goal

    escalations = []

    def spied(*args: Any, **kwargs: Any) -> Any:
        if kwargs.get("prove", True):
            escalations.append(kwargs.get("escalate", True))
        return certify(*args, **kwargs)

    monkeypatch.setattr(goal, "certify", spied)
    # This cage's flood needs about 190 k cells, more than the goal test's budget
    # here; its first candidate is proven (not taken as a record) here.
    monkeypatch.setattr(goal, "GOAL_PROOF_CELLS", 50_000)
    monkeypatch.setattr(goal, "UNPROVEN_FIRST", 0)
    problem = load_problem(PAPER_DISK)
    pose = certify(problem, [0.991, 1.240, 1.276], prove=False).object_pose
    assert goal.caging_goal(problem, pose)(np.array([0.991, 1.240, 1.276])) is None
    assert escalations == [False]
