"""The certificate's own decisions on placements whose numbers are exact in
binary: a residual of exactly 0 holds (docs/reference.md: "≥ 0 where it
holds"), a centre on the cage surface has no enclosure number (NaN, kept as
such), and the disk's verdict follows its proof (cageopt.certificate)."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cageopt import Hand, Pose, Problem, certify, load_problem
from cageopt.certificate import CertificateStatus
from cageopt.objects import Torus
from cageopt.proofs import Verdict, centre_flood

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def test_a_residual_of_exactly_zero_holds() -> None:
    """Two flat fingers (palm radius and links 1/4 m): the tips at ρ = 1 m, the
    gap's half 1 m × sin(π/2) = 1 m, and a ring of tube radius (10 − 6)/4 = 1 m:
    (18)'s residual is 1 − 1 = 0 exactly, and (18) is not a failure."""
    flat = Hand(2, np.array([0.25] * 3), 0.25, 0.0625, np.array([[0.0, math.pi]] * 3))
    cert = certify(Problem(flat, Torus(10.0, 6.0), np.zeros(3)), [0.0] * 3,
                   Pose(np.array([0.0, 0.0, 3.0])))
    assert cert.conditions["eq18"] == 0.0
    assert "eq18" not in cert.failures and cert.margin == 0.0


def test_a_centre_on_the_cage_surface_has_no_enclosure_number() -> None:
    """The paper's sphere centred on the palm (z = 0, a face of the cage
    surface): its winding number is undefined, reported as NaN, not enclosed."""
    cert = certify(load_problem(PROBLEMS / "paper_sphere.toml"), [0.3, 0.3, 0.3],
                   Pose(np.zeros(3)))
    assert math.isnan(cert.enclosure) and "enclosure" in cert.failures


@pytest.mark.parametrize(("proven", "status"), [(True, CertificateStatus.CAGED),
                                                (False, CertificateStatus.NOT_CAGED)])
def test_the_disk_verdict_is_its_proofs(monkeypatch: pytest.MonkeyPatch, proven: bool,
                                        status: CertificateStatus) -> None:
    """The paper's disk at its caged pose (tests/test_certify_paper.py), with
    the centre flood replaced by a stand-in that reports ``proven`` (else a
    proven escape, which no cells follow): the certificate's status
    follows it, and carries that proof."""
    stand_in = SimpleNamespace(proven=proven, interrupted=False,
                               verdict=Verdict.CAGED if proven else Verdict.ESCAPES)
    monkeypatch.setattr(centre_flood, "prove_disk_cage", lambda *args, **kwargs: stand_in)
    cert = certify(load_problem(PROBLEMS / "paper_disk.toml"), [0.991, 1.240, 1.276],
                   Pose(np.array([0.0, 0.0, 0.066])))
    assert cert.status is status and cert.disk_proof is stand_in and cert.disk_cells is None
    assert ("disk_proof" in cert.failures) is not proven


def test_fingers_touching_each_other_are_a_self_collision(monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """The paper's sphere, caged (tests/test_certify_paper.py), with the hand's
    self-distance reported as exactly 0 (two links touching): a self-collision,
    as touching the object is a collision; 1e-12 m apart is none."""
    from cageopt import certificate
    from cageopt.collision.clearances import SelfClearance

    sphere = load_problem(PROBLEMS / "paper_sphere.toml")
    for distance, fails in ((0.0, True), (1e-12, False)):
        monkeypatch.setattr(certificate, "self_clearance", lambda *args, d=distance: (
            SelfClearance(d, ("finger1_link2", "finger2_link2"), False)))
        cert = certify(sphere, [1.063, 0.994, 0.402], Pose(np.array([0.0, 0.0, 0.11])))
        assert ("self_collision" in cert.failures) is fails
        assert cert.caged is not fails


def test_an_enclosure_number_within_a_micro_of_an_integer_is_that_integer(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The paper's sphere, caged, with the enclosure number reported as
    1 + 6e-8 (a sum of solid angles or a Gauss integral carries such noise):
    the certificate gives the integer 1 (docs/reference.md: an integer)."""
    from cageopt import certificate

    monkeypatch.setattr(certificate, "enclosure_number", lambda *args: 1.00000006)
    cert = certify(load_problem(PROBLEMS / "paper_sphere.toml"), [1.063, 0.994, 0.402],
                   Pose(np.array([0.0, 0.0, 0.11])))
    assert cert.caged and cert.enclosure == 1.0
    assert cert.to_json()["enclosure"] == 1 and type(cert.to_json()["enclosure"]) is int


def test_a_hand_written_finger_by_finger_is_refused_by_name() -> None:
    """The paper's conditions need its symmetric hand: a hand of [[hand.finger]]
    tables is refused with an error that names the certificate."""
    from cageopt.errors import UnsupportedProblemError
    from cageopt.problem import problem_from_dict

    finger = {"normal": [0.0, 0.0, 1.0], "finger_radius": 0.005,
              "joint_limits": [[0.0, 1.5708]], "link_lengths": [0.06]}
    problem = problem_from_dict({
        "hand": {"coupling": "independent",
                 "palm": [[-0.07, -0.03, 0.0], [0.07, -0.03, 0.0], [0.07, 0.03, 0.0]],
                 "finger": [{**finger, "base": [-0.05, 0.0, 0.0], "direction": [-1.0, 0.0, 0.0]},
                            {**finger, "base": [0.05, 0.0, 0.0], "direction": [1.0, 0.0, 0.0]},
                            {**finger, "base": [0.0, 0.02, 0.0], "direction": [0.0, 1.0, 0.0]}]},
        "object": {"shape": "sphere", "radius": 0.01},
        "start": {"theta": [0.0, 0.0, 0.0]}}, name="three posts")
    with pytest.raises(UnsupportedProblemError) as error:
        certify(problem, [0.5, 0.5, 0.5], Pose(np.array([0.0, 0.0, 0.03])))
    assert str(error.value).startswith(
        "hand.finger: certify (the paper's conditions) takes the paper's symmetric hand")
