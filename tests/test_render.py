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
from cli_checks import run_exit_2
from PIL import Image

from cageopt.problem import load_problem
from cageopt.viz import render
from cageopt.viz import scene as viz_scene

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
    assert "CAGED (re-certified)" in run.stdout  # certify_composite ran again
    assert drawn_fraction(png) > 0.03
    scene = trimesh.load(glb)
    assert isinstance(scene, trimesh.Scene)
    names = " ".join(scene.geometry)
    assert "object" in names and "primitive" in names and "palm" in names
    assert len(scene.geometry) == 2 + 2 * 3 + 1  # object, primitive, 6 links, palm


def test_gif_animates_the_approach(tmp_path: Path) -> None:
    problem = load_problem(PROBLEMS / "paper_disk.toml")
    scene = viz_scene.scene_from_problem(problem, np.array([0.991, 1.240, 1.276]))
    out = render.render_gif(scene, tmp_path / "path.gif", frames=3, dpi=40)
    image = Image.open(out)
    assert image.n_frames == 3


def test_ring_scene_has_every_part() -> None:
    problem = load_problem(PROBLEMS / "paper_ring.toml")
    scene = viz_scene.scene_from_problem(problem, np.array([0.914, 1.069, 0.669]))
    parts = viz_scene.scene_parts(scene, cobstacles=True, surface=True)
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
    assert needle in run_exit_2(cageopt("render", *args, "-o", str(tmp_path / "x.png")))


def test_render_json_without_problem_asks_for_one(tmp_path: Path) -> None:
    (tmp_path / "r.json").write_text(json.dumps({"theta": [1, 1, 1]}))
    run = cageopt("render", str(tmp_path / "r.json"), "-o", str(tmp_path / "x.png"))
    assert run.returncode == 2 and "--problem" in run.stderr


def sphere_result(tmp_path: Path, **changes: object) -> Path:
    """A result JSON of the paper's sphere cage (published as caged), the sphere 1 cm
    above the palm (its radius is 0.1 m), with ``changes``."""
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    payload: dict[str, object] = {
        "caged": True, "theta": [1.063, 0.994, 0.402], "margin": 0.01, "clearance": 0.01,
        "object_pose": {"position": [0.0, 0.0, 0.11], "quaternion": [1.0, 0.0, 0.0, 0.0]},
        "problem": problem.to_dict(), "problem_name": "paper_sphere"}
    payload.update(changes)
    path = tmp_path / "result.json"
    path.write_text(json.dumps({k: v for k, v in payload.items() if v != "DROP"}))
    return path


@pytest.mark.parametrize(("changes", "needle"), [
    ({"theta": [1.0, 1.0]}, "theta: expected shape 3"),
    ({"theta": [1.0, "a", 1.0]}, "theta: expected numbers"),
    ({"object_pose": "DROP"}, "object_pose: missing"),
    ({"object_pose": {"position": [0.0, 0.0, 0.1]}}, "object_pose.quaternion: missing"),
    ({"object_pose": {"position": [0, "x", 0], "quaternion": [1, 0, 0, 0]}},
     "object_pose.position: expected numbers"),
    ({"object_pose": {"position": [0, 0, 0.1], "quaternion": [2, 0, 0, 0]}},
     "object_pose.quaternion: must be a unit quaternion"),
    ({"path": [[0.1, 0.2]]}, "path: expected shape nx3"),
    ({"problem": "DROP"}, "--problem"),
])
def test_render_bad_result_json_exits_2(tmp_path: Path, changes: dict[str, object],
                                        needle: str) -> None:
    run = cageopt("render", str(sphere_result(tmp_path, **changes)),
                  "-o", str(tmp_path / "x.png"))
    assert needle in run_exit_2(run)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(("flags", "needle"), [
    (["-o", "x.jpgz"], "--out"),
    (["-o", "x"], "--out"),
    (["--gif", "a.txt"], "--gif"),
    (["--glb", "scene.gltf"], "--glb"),
])
def test_render_bad_output_names_exit_2_before_any_work(tmp_path: Path, flags: list[str],
                                                        needle: str) -> None:
    # The source does not even exist: the output names are checked first.
    args = [str(tmp_path / f) if not f.startswith("-") else f for f in flags]
    run = cageopt("render", str(tmp_path / "nowhere.json"), *args)
    message = run_exit_2(run)
    assert needle in message and "expected a file ending in" in message
    assert list(tmp_path.iterdir()) == []


def test_render_recertifies_instead_of_trusting_the_result(tmp_path: Path) -> None:
    # At θ = 0 every link lies flat in the palm plane z = 0 (ψ_j = 0), so nothing
    # is above the sphere and it escapes upwards: not a cage, whatever the file says.
    lie = sphere_result(tmp_path, theta=[0.0, 0.0, 0.0], caged=True)
    run = cageopt("render", str(lie), "-o", str(tmp_path / "lie.png"), "--dpi", "30")
    assert run.returncode == 1, run.stderr  # drawn, but not a cage (docs/exit-codes.md)
    assert "not caged (re-certified)" in run.stdout and "claims caged = true" in run.stdout
    # The paper's own cage (its Sec. VI.A) stays caged even when the file says otherwise.
    modest = sphere_result(tmp_path, caged=False)
    run = cageopt("render", str(modest), "-o", str(tmp_path / "cage.png"), "--dpi", "30")
    assert run.returncode == 0, run.stderr
    assert "CAGED (re-certified)" in run.stdout


def test_scene_from_payload_takes_the_verdict_of_the_recheck(tmp_path: Path) -> None:
    problem = load_problem(PROBLEMS / "paper_sphere.toml")
    payload = json.loads(sphere_result(tmp_path, theta=[0.0, 0.0, 0.0]).read_text())
    scene = viz_scene.scene_from_payload(payload, problem)
    assert scene.caged is False and "not caged" in scene.notes


def _drawn_whole(scene: viz_scene.Scene, theta: np.ndarray, dpi: int,
                 heading: str) -> Image.Image:
    """One frame drawn the plain way: whole figure, every panel redrawn."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    parts = viz_scene.scene_parts(scene, theta)
    start = viz_scene.scene_parts(scene, np.zeros_like(theta))
    centre, half = render._bounds([*parts, *start])
    fig = Figure(figsize=render.GIF_SIZE, dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    for k, view in enumerate(render.VIEWS[:2]):
        render.draw(fig.add_subplot(1, 2, k + 1, projection="3d"), parts, view, centre, half)
    fig.suptitle(heading, fontsize=9)
    canvas.draw()
    return Image.frombuffer("RGBA", canvas.get_width_height(), bytes(canvas.buffer_rgba()),
                            "raw", "RGBA", 0, 1).convert("RGB")


def test_gif_frames_are_the_whole_redraw_and_report_progress(tmp_path: Path) -> None:
    problem = load_problem(PROBLEMS / "paper_ring.toml")
    theta = np.array([0.914, 1.069, 0.669])
    scene = viz_scene.scene_from_problem(problem, theta)
    calls: list[tuple[int, int]] = []
    out = render.render_gif(scene, tmp_path / "ring.gif", frames=4, dpi=50,
                            progress=lambda done, total: calls.append((done, total)))
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    gif = Image.open(out)
    assert gif.n_frames == 4
    gif.seek(3)
    last = np.asarray(gif.convert("RGB"), dtype=int)
    heading = f"{scene.title}\nθ = [{', '.join(f'{v:.3f}' for v in theta)}] rad   (4/4)"
    whole = np.asarray(_drawn_whole(scene, theta, 50, heading), dtype=int)
    # The same picture up to the GIF's palette (and the scale bar, drawn under
    # the parts there): next to no pixel differs visibly (the hand in the
    # first frame's pose differs in 0.7 % of them).
    assert last.shape == whole.shape
    assert np.mean(np.abs(last - whole).max(axis=2) > 40) < 0.001
    gif.seek(0)  # the hand moved: the first frame is another picture
    first = np.asarray(gif.convert("RGB"), dtype=int)
    assert np.mean(np.abs(first - last).max(axis=2) > 40) > 0.003


def test_render_shows_progress_on_a_terminal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    import io

    from cageopt.cli import main

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    from cageopt import progress

    stderr = Terminal()
    monkeypatch.setattr(sys, "stderr", stderr)
    # The paper's own θ̄: a loose cage, whose disk proof takes tenths of a second
    # with the kernels: the line is redrawn every 2 ms here, so that it shows.
    monkeypatch.setattr(progress, "TERMINAL_INTERVAL", 0.002)
    code = main(["render", str(PROBLEMS / "paper_disk.toml"), "--theta", "0.991,1.240,1.276",
                 "-o", str(tmp_path / "d.png"), "--dpi", "30"])
    assert code == 0
    shown = stderr.getvalue()
    assert "\rrender: certifying the configuration › disk proof [" in shown
    assert shown.endswith("\r\x1b[K")  # cleared before the verdict is printed
    assert "CAGED" in capsys.readouterr().out
