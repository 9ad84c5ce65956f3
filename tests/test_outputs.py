"""Every output agrees with itself: ``caged`` is true exactly when the status
says caged (mesh results included, each solve of a mesh too), a mesh that
touches the hand is never called caged, a mesh solve without a cage says why
in text as the other shapes do, verdicts read in upper case, primitives read
as words, and whole numbers are JSON integers.

Expected values come from the geometry written here (a box's distance to the
finger axes, the hand's reach from its sizes), not from the code's numbers.
"""

from __future__ import annotations

import itertools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_checks import main_output

from cageopt.certificate import CertificateStatus
from cageopt.mesh_objects import load as meshes
from cageopt.synthesis import Status

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
CUBOID = str(PROBLEMS / "cuboid.toml")
TOUCHING = "1.43,0.14,0.56"  # the cuboid's sphere caged, a finger on the box

VERDICTS = {v.value for v in CertificateStatus}
STATUSES = {s.value for s in Status}


def box_gap(theta: list[float], centre: np.ndarray) -> float:
    """Smallest distance [m] from the cuboid (0.2 × 0.2 × 0.22 m, axis-aligned,
    at ``centre``) to the surface of a finger capsule, by the paper's
    kinematics (eqs. 9–10) written out here, sampled densely along each link."""
    side, lengths, radius, fingers = 0.12, [0.13, 0.13, 0.13], 0.01, 6
    half = np.array([0.1, 0.1, 0.11])
    rho, z, psi = [side], [0.0], 0.0  # hexagon: circumradius = side
    for angle, length in zip(theta, lengths, strict=True):
        psi += angle
        rho.append(rho[-1] + length * np.cos(psi))
        z.append(z[-1] + length * np.sin(psi))
    t = np.linspace(0.0, 1.0, 400)
    best = np.inf
    for i in range(fingers):
        u = np.array([np.cos(2 * np.pi * i / fingers), np.sin(2 * np.pi * i / fingers), 0.0])
        joints = np.array([r * u + np.array([0.0, 0.0, h]) for r, h in zip(rho, z, strict=True)])
        for a, b in itertools.pairwise(joints):
            points = a + t[:, None] * (b - a)
            outside = np.maximum(np.abs(points - centre) - half, 0.0)
            best = min(best, float(np.linalg.norm(outside, axis=1).min()))
    return best - radius


def test_a_mesh_touching_the_hand_is_not_caged_in_any_field(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, payload, _ = main_output(capsys, "check", CUBOID, "--theta", TOUCHING, "--json")
    centre = np.array(payload["object_pose"]["position"])
    assert box_gap([1.43, 0.14, 0.56], centre) <= 1e-4  # the box touches (sampled: an upper bound)
    assert code == 1 and payload["caged"] is False
    assert payload["status"] == "not_caged" and "mesh_collision" in payload["failures"]
    assert payload["composite"]["primitive_status"] == "caged"  # the primitive alone is caged
    code, text, _ = main_output(capsys, "check", CUBOID, "--theta", TOUCHING)
    assert text.startswith("cuboid: NOT CAGED (fails: mesh_collision)")


@pytest.fixture(scope="module")
def cuboid_solve(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Any], str]:
    from cageopt.cli import main

    out = tmp_path_factory.mktemp("cuboid") / "cuboid.json"
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()) as text:
        assert main(["solve", CUBOID, "--out", str(out)]) == 0
    return json.loads(out.read_text()), text.getvalue()


def test_caged_is_true_exactly_when_the_status_says_so(
        capsys: pytest.CaptureFixture[str], cuboid_solve: tuple[dict[str, Any], str]) -> None:
    payload, _ = cuboid_solve
    results = [payload, *payload["attempts"]]
    for theta in (TOUCHING, "0,0,0", ",".join(f"{v:.6f}" for v in payload["theta"])):
        results.append(main_output(capsys, "check", CUBOID, "--theta", theta, "--json")[1])
    for path in (PROBLEMS / "paper_sphere.toml", PROBLEMS / "paper_ring.toml"):
        results.append(main_output(capsys, "solve", str(path), "--json", "--starts", "2")[1])
    assert {r["status"] for r in results} >= {"caged", "not_caged", "not_certified"}
    for result in results:
        assert result["status"] in VERDICTS | STATUSES
        assert result["caged"] is (result["status"] == "caged"), result


def test_each_solve_of_a_mesh_says_what_it_found(cuboid_solve: tuple[dict[str, Any], str]
                                                 ) -> None:
    payload, text = cuboid_solve
    lines = [line for line in text.splitlines() if re.match(r"^    \d\.\d{4} m ", line)]
    assert len(lines) == len(payload["attempts"]) >= 2
    touched = 0
    for attempt, line in zip(payload["attempts"], lines, strict=True):
        assert attempt["primitive_status"] == "caged"  # every solve cages the sphere here
        if "mesh_collision" in attempt["failures"]:
            touched += 1
            assert attempt["mesh_clearance"] <= 1e-5 and attempt["status"] == "not_certified"
            assert "mesh fails mesh_collision" in line and line.endswith(": NOT CERTIFIED")
        else:
            assert attempt["mesh_clearance"] > 1e-5
            assert "mesh free" in line and line.endswith(": CAGED")
    assert touched >= 1
    assert "-> caged" not in text and "nan" not in text


def test_a_mesh_report_reads_like_the_others(cuboid_solve: tuple[dict[str, Any], str]) -> None:
    _, text = cuboid_solve
    first, primitive = text.splitlines()[:2]
    assert first.startswith("cuboid: CAGED  (mesh through its sphere primitive, ")
    assert primitive.startswith("  primitive          sphere, radius 0.1 m  (chebyshev-lp")
    assert "{" not in text and "'" not in text  # no Python dicts or reprs


def test_a_mesh_in_millimetres_says_why_and_asks_about_units(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    meshes.cuboid(np.array([200.0, 200.0, 220.0])).export(tmp_path / "box_mm.stl")
    text = (PROBLEMS / "cuboid.toml").read_text().replace(
        'path = "meshes/cuboid.stl"', f'path = "{tmp_path / "box_mm.stl"}"')
    problem = tmp_path / "box_mm.toml"
    problem.write_text(text)
    code, report, _ = main_output(capsys, "solve", str(problem))
    assert code == 1
    lines = report.splitlines()
    assert lines[0].startswith("box_mm: NO CAGE  (mesh through its sphere primitive, 1 solve,")
    assert "  blocked by: enclosure" in lines
    reach = 0.12 + 3 * 0.13  # hexagon palm: circumradius = side; plus the three links [m]
    hint = next(line for line in lines if line.startswith("  hint: "))
    assert f"{reach:.4g} m" in hint and "millimetres" in hint and "200 m" in hint
    assert "nan" not in report
    code, payload, _ = main_output(capsys, "solve", str(problem), "--json")
    assert payload["blocking"] == "enclosure" and payload["hints"] == [hint[len("  hint: "):]]


@pytest.mark.parametrize(("problem", "theta", "extra", "winding"), [
    ("paper_sphere.toml", "1.469,0.1018,0.416", [], 1),  # the centre inside the cage surface
    ("paper_disk.toml", "0,0,0", [], 0),  # an open hand encloses nothing
    ("paper_ring.toml", "1.2533,0.6349,1.2533", ["--position", "-4.06e-07,0.0,0.19"], 1),
    ("cuboid.toml", TOUCHING, [], 1),
])
def test_whole_numbers_are_json_integers(capsys: pytest.CaptureFixture[str], problem: str,
                                         theta: str, extra: list[str], winding: int) -> None:
    from cageopt.cli import main

    main(["check", str(PROBLEMS / problem), "--theta", theta, "--json", *extra])
    raw = capsys.readouterr().out
    payload = json.loads(raw)
    assert type(payload["enclosure"]) is int
    assert re.search(r'"enclosure": -?\d+[,}]', raw)
    assert abs(payload["enclosure"]) == winding
