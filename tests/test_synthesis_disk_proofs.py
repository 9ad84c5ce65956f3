"""A synthesis does not prove a disk point again, nor candidates after enough ran out of cells.

The proof's cell budget is shrunk to a few cells, so that every proof of the
paper's disk runs out; the proofs are counted by a spy on the prover itself
(``cageopt.proofs.centre_flood.prove_disk_cage``), not by the synthesis' own counters.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_checks import main_exit_2, main_output

import cageopt.certificate as certificate
import cageopt.proofs.centre_flood as disk_proof
from cageopt import load_problem
from cageopt.certificate import CertificateStatus
from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.proofs.cascade import CellProver
from cageopt.synthesis import DISK_PROOF_ATTEMPTS, Status, synthesize

PAPER_DISK = Path(__file__).resolve().parents[1] / "problems" / "paper_disk.toml"
#: The certificate's words for a proof that ran out of cells, and one that holds.
UNRESOLVED, PROVEN = "unresolved", "proven"


@pytest.fixture
def proofs(monkeypatch):
    """Every disk proof, in order: (its status in the certificate, the (θ̄ [rad],
    position [m]) it proved at)."""
    seen: list[tuple[str, np.ndarray]] = []
    prove = disk_proof.prove_disk_cage

    def counted(problem, theta, pose, **kwargs):
        proof = prove(problem, theta, pose, **kwargs)
        seen.append((proof.details_json()["status"], np.concatenate([theta, pose.position])))
        return proof

    monkeypatch.setattr(disk_proof, "prove_disk_cage", counted)
    return seen


@pytest.fixture
def starved(monkeypatch):
    """Proofs of at most 40 cells: the paper disk's cage cannot be proven in them,
    by the flood nor by the cells that follow it."""
    monkeypatch.setattr(disk_proof, "DEFAULT_CELLS", 40)
    monkeypatch.setattr(certificate, "LAST_DISK_CELLS", CellProver(cells=40))


def statuses(proofs) -> list[str]:
    return [status for status, _ in proofs]


def test_proving_stops_after_the_candidate_whose_proof_ran_out(proofs, starved):
    # Without the polish each candidate is one point, so one proof.
    result = synthesize(load_problem(PAPER_DISK), strategy="exhaustive", polish=False,
                        disk_proof_attempts=1)
    assert statuses(proofs) == [UNRESOLVED]
    assert result.status is Status.NOT_CERTIFIED and not result.caged
    # 8 starts and the IPOPT fallback: far more candidates than attempts,
    # every later one certified without the proof.
    assert result.proofs_skipped >= 2
    assert result.to_json()["proofs_skipped"] == result.proofs_skipped


def test_the_limit_counts_candidates_not_proofs(proofs, starved):
    # With the polish the first candidate is two points (polished, then its
    # own), both proven before its one attempt is spent.
    synthesize(load_problem(PAPER_DISK), strategy="exhaustive", disk_proof_attempts=1)
    assert statuses(proofs) == [UNRESOLVED] * 2


def test_a_failed_proof_is_not_run_again_at_the_same_point(proofs, starved, monkeypatch):
    import cageopt.candidates as candidates

    calls = []
    real = candidates.certify
    monkeypatch.setattr(candidates, "certify",
                        lambda *args, **kwargs: calls.append(1) or real(*args, **kwargs))
    result = synthesize(load_problem(PAPER_DISK), strategy="exhaustive",
                        disk_proof_attempts=None)
    assert result.status is Status.NOT_CERTIFIED
    assert set(statuses(proofs)) == {UNRESOLVED}
    points = [point for _, point in proofs]
    assert all(np.max(np.abs(a - b)) > 1e-6 for k, a in enumerate(points) for b in points[:k])
    # Every start that was certified is a candidate of one or two points
    # (polished, own); most polish to a point already refused.
    candidates_tried = sum(s.certified is not None for s in result.starts)
    assert len(proofs) < candidates_tried
    # A candidate's own point is certified only after its polished point ran a
    # proof (not after a repeat): at most one own point per proof.
    assert candidates_tried <= len(calls) <= candidates_tried + len(proofs)


@pytest.mark.parametrize("shape", ["sphere", "ring"])
def test_spheres_and_rings_are_not_affected(shape):
    problem = load_problem(PAPER_DISK.with_name(f"paper_{shape}.toml"))
    default, none_proven = synthesize(problem), synthesize(problem, disk_proof_attempts=0)
    assert none_proven.status is default.status is Status.CAGED
    np.testing.assert_array_equal(none_proven.theta, default.theta)
    assert none_proven.margin == default.margin and none_proven.proofs_skipped == 0


def test_without_a_limit_more_points_are_proven(proofs, starved):
    synthesize(load_problem(PAPER_DISK), strategy="exhaustive", polish=False,
               disk_proof_attempts=1)
    limited = len(proofs)
    proofs.clear()
    result = synthesize(load_problem(PAPER_DISK), strategy="exhaustive", polish=False,
                        disk_proof_attempts=None)
    assert len(proofs) > limited
    assert result.status is Status.NOT_CERTIFIED


def test_no_attempts_proves_nothing_and_cages_nothing(proofs, capsys):
    from cageopt.sweep.run import _reason

    result = synthesize(load_problem(PAPER_DISK), disk_proof_attempts=0)
    assert proofs == []
    assert result.status is Status.NOT_CERTIFIED and result.proofs_skipped >= 1
    assert result.certificate is not None
    assert result.certificate.status is CertificateStatus.UNPROVEN
    assert _reason(result).startswith("certificate refused: disk proof not run")
    code, text, _ = main_output(capsys, "solve", str(PAPER_DISK), "--proof-attempts", "0")
    assert code == 1 and "the disk proof was not run" in text and len(proofs) == 0


def test_a_proof_that_succeeds_is_not_affected(proofs):
    result = synthesize(load_problem(PAPER_DISK))
    assert result.status is Status.CAGED and result.proofs_skipped == 0
    assert statuses(proofs) == [PROVEN]


def test_a_negative_limit_is_refused():
    with pytest.raises(ProblemError, match="disk_proof_attempts"):
        synthesize(load_problem(PAPER_DISK), disk_proof_attempts=-1)


@pytest.mark.parametrize("value", ["-1", "two"])
def test_cli_refuses_a_bad_limit_in_one_line(capsys, value):
    line = main_exit_2(capsys, main(["solve", str(PAPER_DISK), "--proof-attempts", value]))
    assert "--proof-attempts" in line


def test_cli_says_how_many_candidates_were_not_proven(capsys, proofs, starved):
    code, text, _ = main_output(capsys, "solve", str(PAPER_DISK), "--proof-attempts", "1",
                                "--no-polish")
    assert code == 1 and len(proofs) == 1
    assert "NOT CERTIFIED" in text and "not proven" in text
    proofs.clear()
    code, payload, _ = main_output(capsys, "solve", str(PAPER_DISK), "--proof-attempts", "all",
                                   "--no-polish", "--json")
    assert code == 1 and payload["status"] == "not_certified" and len(proofs) > 1


def test_a_sweep_row_says_the_proofs_ran_out(proofs, starved):
    from cageopt.sweep import sweep

    frame = sweep(load_problem(PAPER_DISK), {"object.radius": [0.08]}, executor="serial",
                  progress=False)
    row = frame.iloc[0]
    assert row["status"] == "not_certified"
    assert 1 <= len(proofs) <= 2 * DISK_PROOF_ATTEMPTS  # up to two points per candidate
    assert "disk_proof" in row["reason"] and "not proven" in row["reason"]


def test_cli_refuses_the_limit_for_a_mesh(capsys, tmp_path):
    mesh = Path(__file__).resolve().parents[1] / "problems" / "mug.toml"
    line = main_exit_2(capsys, main(["solve", str(mesh), "--proof-attempts", "1"]))
    assert "--proof-attempts" in line and "mesh" in line
