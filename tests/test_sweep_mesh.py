"""``sweep`` over a mesh problem: ``object.scale`` (the mesh's scale factor), each
design's cage proven by the mesh's verify cascade, and the verdicts the hand's
geometry predicts."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_checks import main_exit_2

from cageopt import load_problem, problem_from_dict
from cageopt.cli import main
from cageopt.errors import ProblemError

ROOT = Path(__file__).resolve().parents[1]
CUBOID = ROOT / "problems" / "cuboid.toml"


def test_a_mesh_problem_takes_a_scale_and_keeps_it_in_its_dict() -> None:
    problem = load_problem(CUBOID)
    data = problem.to_dict()
    assert "scale" not in data["object"]  # 1 unless the file says
    data["object"]["scale"] = 1.5
    scaled = problem_from_dict(data)
    assert np.allclose(scaled.object.mesh.extents,  # type: ignore[attr-defined]
                       1.5 * problem.object.mesh.extents)  # type: ignore[attr-defined]
    assert scaled.to_dict()["object"]["scale"] == 1.5
    for bad in (0.0, -1.0, float("nan"), "big", True):
        data["object"]["scale"] = bad
        with pytest.raises(ProblemError, match=r"object\.scale"):
            problem_from_dict(data)


def test_a_sweep_over_the_cuboid_scale_proves_the_cage_that_fits(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Scale 1 is the shipped cage (proven caged). At scale 2 the box stands taller
    than any point of the hand can rise above the palm (each link rises at most its
    length, a capsule its radius more): nothing of the hand lies above the box, which
    leaves upwards, so no design there is caged."""
    import pandas as pd

    problem = load_problem(CUBOID)
    hand = problem.paper_hand("test")
    highest = float(np.sum(hand.link_lengths)) + float(hand.finger_radius)
    smallest_side = float(problem.object.mesh.extents.min())  # type: ignore[attr-defined]
    assert 2.0 * smallest_side > highest  # so the box at scale 2 cannot be caged
    out = tmp_path / "sweep"
    code = main(["sweep", str(CUBOID), "--vary", "object.scale=1.0,2.0", "--out", str(out),
                 "--executor", "serial", "--json", "--quiet"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["designs"] == 2 and summary["caged"] == 1 and summary["errors"] == 0
    frame = pd.read_parquet(out).sort_values("object.scale")
    fits, too_tall = frame.to_dict("records")
    assert fits["caged"] and fits["status"] == "caged" and fits["verdict"] == "caged"
    assert fits["margin"] > 0.0 and fits["clearance"] > 0.0 and fits["verify_time_s"] > 0.0
    assert not too_tall["caged"] and too_tall["status"] != "caged"
    assert pd.isna(too_tall["verdict"]) or too_tall["verdict"] in ("unknown", "escapes")
    assert all(row["time_s"] > 0.0 for row in (fits, too_tall))


def test_a_mesh_sweep_refuses_bad_scales_and_budgets(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    out = str(tmp_path / "never")
    for extra, field in ((["--vary", "object.scale=0,1"], "object.scale"),
                         (["--vary", "object.scale=1", "--verify-time-limit", "0"],
                          "--verify-time-limit"),
                         (["--vary", "object.scale=1", "--gravity", "palm-up"], "gravity")):
        line = main_exit_2(capsys, main(["sweep", str(CUBOID), *extra, "--out", out,
                                         "--executor", "serial", "--quiet"]))
        assert field in line
    sphere = str(ROOT / "problems" / "paper_sphere.toml")
    assert "object.scale" in main_exit_2(capsys, main(["sweep", sphere, "--vary",
                                                       "object.scale=1,2", "--out", out]))
