"""The Python API's edges: what ``from cageopt import …`` gives (and what
``import cageopt`` loads), one ``certify``/``synthesize`` for every object
kind, the two forms of a pose, arguments of the wrong type refused naming
them, a missing file that is a FileNotFoundError, statuses equal to strings."""

from __future__ import annotations

import errno
import json
import subprocess
import sys
from enum import Enum
from pathlib import Path

import numpy as np
import pytest

import cageopt
from cageopt import Pose, ProblemError, certify, load_problem, plan, synthesize, verify
from cageopt.certificate import Certificate, CertificateStatus
from cageopt.mesh.composite import CompositeCertificate, CompositeResult
from cageopt.nlp import SolverStatus
from cageopt.planners import PlanStatus
from cageopt.proofs import Verdict
from cageopt.synthesis import Status, SynthesisResult

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
SPHERE = load_problem(PROBLEMS / "paper_sphere.toml")
THETA = (1.469, 0.1018, 0.416)  # the sphere's max-margin cage
AT = ((0.0, 0.0, 0.1267), (1.0, 0.0, 0.0, 0.0))  # where solve puts the sphere

_FRESH = """
import json, sys
import cageopt
light = sorted(m for m in sys.modules if m.split('.')[0] in
               ('casadi', 'fcl', 'scipy', 'trimesh', 'matplotlib', 'pandas', 'cvxpy'))
{first}
from cageopt import load_problem, certify, synthesize, verify, plan
problem = load_problem('problems/paper_sphere.toml')
report = verify(problem, [1.469, 0.1018, 0.416])
print(json.dumps({{"light": light, "verdict": str(report.verdict.value),
                   "caged": certify(problem, [1.469, 0.1018, 0.416]).caged,
                   "plan": plan.__module__, "synthesize": synthesize.__module__}}))
"""


@pytest.mark.parametrize("first", ["", "import cageopt.proofs.centre_flood, cageopt.verify"])
def test_the_five_entry_points_import_from_cageopt(first: str) -> None:
    """``verify`` is callable whether or not its package was imported before."""
    done = subprocess.run([sys.executable, "-c", _FRESH.format(first=first)], cwd=ROOT,
                          check=True, capture_output=True, text=True, timeout=300)
    report = json.loads(done.stdout)
    assert report["light"] == []  # `import cageopt` loads the model only
    assert report["verdict"] == "caged" and report["caged"] is True
    assert report["plan"] == "cageopt.api" and report["synthesize"] == "cageopt.api"


def test_the_verify_package_is_still_a_package() -> None:
    import cageopt.verify as package

    assert package is verify and callable(package)
    assert package.VerifyReport is not None and package.verify is not package
    assert set(cageopt.__all__) >= {"load_problem", "certify", "synthesize", "verify", "plan"}


@pytest.fixture(scope="module")
def cuboid() -> cageopt.Problem:
    return load_problem(PROBLEMS / "cuboid.toml")


def test_one_certify_and_one_synthesize_for_every_object_kind(cuboid: cageopt.Problem) -> None:
    result = synthesize(cuboid, starts=2)
    assert isinstance(result, CompositeResult) and result.status == "caged"
    again = certify(cuboid, result.theta, result.object_pose)
    assert isinstance(again, CompositeCertificate) and again.caged
    assert again.status == "caged" and again.margin == pytest.approx(result.margin)
    plain = certify(SPHERE, THETA)
    assert isinstance(plain, Certificate) and plain.caged
    assert isinstance(synthesize(SPHERE, starts=1), SynthesisResult)
    with pytest.raises(ProblemError) as refused:
        synthesize(cuboid, strategy="exhaustive")
    assert refused.value.field == "strategy" and "meshes" in str(refused.value)
    from cageopt.certificate import certify as certify_shape
    from cageopt.errors import UnsupportedProblemError

    with pytest.raises(UnsupportedProblemError) as unsupported:
        certify_shape(cuboid, THETA)
    assert "cageopt.certify" in str(unsupported.value)
    assert "certify_composite" not in str(unsupported.value)


def test_a_pose_is_a_pose_or_a_position_quaternion_pair() -> None:
    expected = certify(SPHERE, THETA, Pose(np.array(AT[0]), np.array(AT[1])))
    for given in (AT, list(AT), (np.array(AT[0]), np.array(AT[1]))):
        got = certify(SPHERE, THETA, given)
        assert got.clearance == expected.clearance and got.caged is expected.caged
        np.testing.assert_array_equal(got.object_pose.position, AT[0])
    result = plan(SPHERE, object_pose=AT)
    np.testing.assert_array_equal(result.object_pose.position, AT[0])
    report = verify(SPHERE, THETA, AT)
    np.testing.assert_array_equal(report.object_pose.position, AT[0])


@pytest.mark.parametrize(("pose", "field"), [
    ((0.0, 0.0, 0.11), "object_pose"),
    ("0,0,0.11", "object_pose"),
    ({"position": [0, 0, 0.11]}, "object_pose"),
    (((0.0, 0.0), (1.0, 0.0, 0.0, 0.0)), "object_pose.position"),
    (((0.0, 0.0, 0.11), (2.0, 0.0, 0.0, 0.0)), "object_pose.quaternion"),
])
def test_anything_else_is_refused_in_one_line_naming_the_pose(pose: object,
                                                              field: str) -> None:
    with pytest.raises(ProblemError) as refused:
        certify(SPHERE, THETA, pose)
    assert refused.value.field == field and "\n" not in str(refused.value)


@pytest.mark.parametrize(("call", "field", "shown"), [
    (lambda: synthesize(SPHERE, starts="8"), "starts", "'8'"),
    (lambda: synthesize(SPHERE, starts=2.0), "starts", "2.0"),
    (lambda: synthesize(SPHERE, seed=-1), "seed", "-1"),
    (lambda: synthesize(SPHERE, polish="no"), "polish", "'no'"),
    (lambda: synthesize(SPHERE, solver=1), "solver", "1"),
    (lambda: synthesize(SPHERE, progress=5), "progress", "5"),
    (lambda: synthesize(SPHERE, disk_proof_attempts="all"), "disk_proof_attempts", "'all'"),
    (lambda: synthesize(SPHERE, warm_start=THETA), "warm_start", "pair"),
    (lambda: synthesize("problems/paper_sphere.toml"), "problem", "'problems/paper_sphere"),
    (lambda: certify("problems/paper_sphere.toml", THETA), "problem", "Problem"),
    (lambda: certify(SPHERE, "1,2,3"), "theta", "str"),
    (lambda: certify(SPHERE, THETA, prove="yes"), "prove", "'yes'"),
    (lambda: certify(SPHERE, THETA, budget=1.5), "budget", "1.5"),
    (lambda: verify("problems/paper_sphere.toml", THETA), "problem", "Problem"),
    (lambda: verify(SPHERE, THETA, "0,0,0.11"), "object_pose", "str"),
    (lambda: plan(SPHERE, seed="0"), "seed", "'0'"),
    (lambda: plan(SPHERE, method=3), "method", "3"),
    (lambda: plan(SPHERE, starts=0), "starts", "0"),
])
def test_wrong_argument_types_are_refused_naming_the_argument(call: object, field: str,
                                                              shown: str) -> None:
    with pytest.raises(ProblemError) as refused:
        call()  # type: ignore[operator]
    assert refused.value.field == field, refused.value
    assert shown in str(refused.value) and "\n" not in str(refused.value)


def test_a_missing_file_is_a_file_not_found_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError) as missing:
        load_problem("nosuch.toml")
    error = missing.value
    assert isinstance(error, ProblemError) and error.errno == errno.ENOENT
    assert error.filename == "nosuch.toml"
    assert str(error) == "nosuch.toml: problem: file not found"
    mesh = tmp_path / "mesh.toml"
    mesh.write_text((PROBLEMS / "cuboid.toml").read_text().replace("meshes/cuboid.stl",
                                                                   "meshes/none.stl"))
    with pytest.raises(FileNotFoundError, match="mesh file not found"):
        load_problem(mesh)


def test_statuses_compare_equal_to_their_strings() -> None:
    result = synthesize(SPHERE, starts=2)
    assert result.status == "caged" and result.certificate is not None
    assert result.certificate.status == "caged" and result.starts[0].status == "optimal"
    assert plan(SPHERE).status == "caged"
    enums: list[type[Enum]] = [Status, CertificateStatus, Verdict, SolverStatus, PlanStatus]
    try:
        from cageopt.sim.shake import ShakeVerdict

        enums.append(ShakeVerdict)
    except ImportError:  # without MuJoCo
        pass
    for kind in enums:
        for member in kind:
            assert member == member.value and str(member) == member.value
            assert f"{member}" == member.value and json.dumps(member) == f'"{member.value}"'
            assert kind(member.value) is member
    payload = json.loads(json.dumps(result.to_json()))
    assert payload["status"] == "caged" and payload["starts"][0]["status"] == "optimal"
