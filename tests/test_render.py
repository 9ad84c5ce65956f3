"""``cageopt render``: PNG, GLB and GIF files that contain a picture."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from cageopt.problem import load_problem
from cageopt.viz import render

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE_THETA = "1.063,0.994,0.402"


def cageopt(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", *args], capture_output=True,
                          text=True, timeout=300, check=False,
                          env={**os.environ, "MPLBACKEND": "Agg"})


def drawn_fraction(png: Path) -> float:
    """Fraction of pixels that differ from the background (the corner colour)."""
    pixels = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    background = pixels[0, 0]
    return float(np.any(np.abs(pixels - background) > 8, axis=2).mean())


def test_render_problem_writes_a_png_that_is_not_blank(tmp_path: Path) -> None:
    out = tmp_path / "cage.png"
    run = cageopt("render", str(PROBLEMS / "paper_sphere.toml"), "--theta", SPHERE_THETA,
                  "-o", str(out), "--surface", "--cobstacles", "--dpi", "60")
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 10_000
    assert drawn_fraction(out) > 0.05
    assert Image.open(out).size[0] > 500  # three views side by side


def test_render_mesh_result_from_solve(tmp_path: Path) -> None:
    result = tmp_path / "mug.json"
    run = cageopt("solve", str(PROBLEMS / "mug.toml"), "--starts", "3", "--json",
                  "--out", str(result))
    assert run.returncode == 0, run.stderr
    payload = json.loads(run.stdout)
    assert payload["caged"] is True
    primitive = payload["primitive"]
    assert primitive["shape"] == "ring"
    assert {"outer_diameter", "inner_diameter", "tube_diameter", "pose"} <= primitive.keys()
    assert len(payload["composite"]["argument"]) == 3
    png, glb = tmp_path / "mug.png", tmp_path / "mug.glb"
    run = cageopt("render", str(result), "-o", str(png), "--glb", str(glb), "--dpi", "60")
    assert run.returncode == 0, run.stderr
    assert drawn_fraction(png) > 0.03
    scene = trimesh.load(glb)
    assert isinstance(scene, trimesh.Scene)
    names = " ".join(scene.geometry)
    assert "object" in names and "primitive" in names and "palm" in names
    assert len(scene.geometry) == 2 + 2 * 3 + 1  # object, primitive, 6 links, palm


def test_gif_animates_the_approach(tmp_path: Path) -> None:
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    scene = render.scene_from_problem(problem, np.array([0.991, 1.240, 1.276]))
    out = render.render_gif(scene, tmp_path / "path.gif", frames=3, dpi=40)
    image = Image.open(out)
    assert image.n_frames == 3


def test_ring_scene_has_every_part() -> None:
    problem = load_problem(PROBLEMS / "paper_ring.toml")
    scene = render.scene_from_problem(problem, np.array([0.914, 1.069, 0.669]))
    parts = render.scene_parts(scene, cobstacles=True, surface=True)
    names = [part.name for part in parts]
    assert names.count("cobstacle") == 6 and "surface" in names and "object" in names
    # The torus is drawn where certify placed it, with its core radius.
    torus = next(p.mesh for p in parts if p.name == "object")
    assert torus.extents.max() == pytest.approx(0.3, rel=0.01)  # outer diameter


@pytest.mark.parametrize(("args", "needle"), [
    (["nowhere.json"], "file not found"),
    (["{bad}", "--theta", "1,2"], "--theta"),
])
def test_render_bad_input_exits_2(tmp_path: Path, args: list[str], needle: str) -> None:
    args = [str(PROBLEMS / "paper_sphere.toml") if a == "{bad}" else a for a in args]
    run = cageopt("render", *args, "-o", str(tmp_path / "x.png"))
    assert run.returncode == 2
    assert needle in run.stderr and len(run.stderr.strip().splitlines()) == 1


def test_render_json_without_problem_asks_for_one(tmp_path: Path) -> None:
    (tmp_path / "r.json").write_text(json.dumps({"theta": [1, 1, 1]}))
    run = cageopt("render", str(tmp_path / "r.json"), "-o", str(tmp_path / "x.png"))
    assert run.returncode == 2 and "--problem" in run.stderr
