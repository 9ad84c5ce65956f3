"""``cageopt sweep`` and ``cageopt plot`` as a user runs them."""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from cli_checks import main_exit_2, run_exit_2

from cageopt.cli import main

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")


def cageopt(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", *args], capture_output=True,
                          text=True, timeout=300, check=False)


@pytest.mark.parametrize(("vary", "named"), [
    ("hand.palm_sid=0.08:0.2:3", "hand.palm_sid"),  # unknown field
    ("hand.palm_side=0.08:0.2:0", "hand.palm_side"),  # empty range
    ("hand.palm_side=0.08:0.2:-4", "hand.palm_side"),  # count < 1
    ("hand.palm_side=", "hand.palm_side"),  # no values
    ("object.radius=big", "object.radius"),  # wrong type
    ("object.shape=1", "object.shape"),  # not a numeric field
    ("hand.fingers=3.5", "hand.fingers"),  # not an integer
    ("hand.palm_side=0.08:0.2", "hand.palm_side"),  # lo:hi without count
    ("hand.palm_side=0.08:0.2:x", "hand.palm_side"),  # count not an integer
    ("hand.palm_side", "--vary"),  # no '='
    ("object.radius=-0.1,0.1", "object.radius"),  # a value the problem refuses
])
def test_bad_vary_is_one_line_exit_2(vary: str, named: str, tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sweep", SPHERE, "--vary", vary, "--out", str(tmp_path / "s"), "--quiet"])
    line = main_exit_2(capsys, code)
    assert named in line, line
    assert not list((tmp_path / "s").glob("part-*"))


def test_bad_vary_in_a_subprocess(tmp_path: Path) -> None:
    result = cageopt("sweep", SPHERE, "--vary", "hand.palm_side=0.2:0.1:0", "--out",
                     str(tmp_path / "s"))
    assert "hand.palm_side" in run_exit_2(result)


def test_sweep_then_plot_heatmap_and_line(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep.parquet"
    code = main(["sweep", SPHERE, "--vary", "hand.palm_side=0.11,0.2",
                 "--vary", "object.radius=0.05:0.1:3", "--out", str(out), "--executor",
                 "serial", "--starts", "2", "--json", "--quiet"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0
    assert summary["designs"] == 6 and summary["computed"] == 6 and summary["errors"] == 0
    # Palm 0.20, r = 0.05: 2 R_p sin(π/4) = 0.2 > 2r, so eq. (12) fails — no cage.
    assert 1 <= summary["no_cage"] and 1 <= summary["caged"]
    heatmap, line = tmp_path / "margin.png", tmp_path / "line.svg"
    assert main(["plot", str(out), "--x", "hand.palm_side", "--y", "object.radius",
                 "-o", str(heatmap)]) == 0
    assert heatmap.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(out), "--x", "object.radius", "--group", "hand.palm_side",
                 "--z", "clearance", "-o", str(line)]) == 0
    assert b"<svg" in line.read_bytes()[:500]
    capsys.readouterr()
    assert main_exit_2(capsys, main(["plot", str(out), "--x", "hand.palm_sid", "-o",
                                        str(heatmap)]))
    assert main_exit_2(capsys, main(["plot", str(out), "--x", "object.radius", "--z",
                                        "status", "-o", str(heatmap)]))
    assert main_exit_2(capsys, main(["plot", str(tmp_path / "none"), "--x", "a", "-o",
                                        str(heatmap)]))


def test_killed_sweep_keeps_finished_rows_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "sweep.parquet"
    command = [sys.executable, "-m", "cageopt", "sweep", SPHERE,
               "--vary", "object.radius=0.08:0.14:12", "--out", str(out), "--executor",
               "serial", "--chunk-size", "2", "--starts", "2", "--quiet", "--json"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while len(list(out.glob("part-*.parquet"))) < 2 and time.monotonic() < deadline:
        if process.poll() is not None:
            break
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.communicate()
    parts = list(out.glob("part-*.parquet"))
    kept = sum(pq.read_metadata(p).num_rows for p in parts)
    assert 4 <= kept, "the sweep should have finished two chunks before the kill"
    if kept == 12:
        pytest.skip("the sweep finished before it could be killed")
    result = subprocess.run(command, capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["designs"] == 12
    assert summary["reused"] == kept and summary["computed"] == 12 - kept


def test_sampled_sweep_and_its_scatter_plot(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sampled"
    code = main(["sweep", SPHERE, "--vary", "hand.palm_side=0.10:0.16:2",
                 "--vary", "object.radius=0.08:0.12:2", "--samples", "5", "--out", str(out),
                 "--executor", "serial", "--starts", "1", "--json", "--quiet"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["designs"] == 5 and summary["errors"] == 0
    import pandas as pd

    frame = pd.read_parquet(out)
    assert len(frame) == 5
    assert frame["hand.palm_side"].between(0.10, 0.16).all()
    assert frame["object.radius"].between(0.08, 0.12).all()
    picture = tmp_path / "scatter.png"
    assert main(["plot", str(out), "--x", "hand.palm_side", "--y", "object.radius", "-o",
                 str(picture)]) == 0
    assert picture.stat().st_size > 1000


# --------------------------------------------------------------------------- edge cases


def test_sigkill_of_a_sweep_leaves_no_worker_behind(tmp_path: Path) -> None:
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "s"
    command = [sys.executable, "-m", "cageopt", "sweep", SPHERE, "--vary",
               "object.radius=0.08:0.14:200", "--out", str(out), "--executor", "process",
               "--workers", "2", "--chunk-size", "1", "--starts", "1", "--quiet"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 15
        workers: list[Any] = []
        while time.monotonic() < deadline and process.poll() is None:
            workers = psutil.Process(process.pid).children(recursive=True)
            if len(workers) >= 3 and list(out.glob("part-*.parquet")):
                break  # two workers and the resource tracker, and the workers are solving
            time.sleep(0.05)
        assert process.poll() is None and len(workers) >= 3, "the sweep did not start its pool"
        # Everything the sweep started, down to grandchildren, taken before the kill.
        started = psutil.Process(process.pid).children(recursive=True)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait()

    def running(child: Any) -> bool:
        try:
            return bool(child.is_running() and child.status() != psutil.STATUS_ZOMBIE)
        except psutil.NoSuchProcess:
            return False

    deadline = time.monotonic() + 5
    while any(running(c) for c in started) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [(c.pid, c.cmdline()) for c in started if running(c)]
    for child in started:  # never leave them to later tests
        with contextlib.suppress(psutil.NoSuchProcess):
            child.kill()
    assert not left, f"still alive 5 s after the sweep was killed: {left}"


def test_bad_scheduler_and_unsupported_shape_are_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "object.radius=0.1",
                                        "--scheduler", "garbage", "--out",
                                        str(tmp_path / "a"), "--quiet"]))
    assert "scheduler" in line
    line = main_exit_2(capsys, main(["sweep", str(PROBLEMS / "mug.toml"), "--vary",
                                        "object.scale=1,-1", "--out",
                                        str(tmp_path / "b"), "--quiet"]))
    assert "object.scale" in line and not (tmp_path / "b").exists()
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "hand.palm_side=0.12,0.14",
                                        "--vary", "hand.palm_circumradius=0.09,0.1", "--out",
                                        str(tmp_path / "c"), "--quiet"]))
    assert "hand.palm_side" in line and "hand.palm_circumradius" in line
    assert not list((tmp_path / "c").glob("part-*"))


def sweep_rows(palms: list[float], radii: list[float]) -> Any:
    """A stored-looking sweep over palm × radius (margin = palm + 10 radius, made up)."""
    import pandas as pd

    rows = [{"key": f"{p}-{r}", "design": i, "status": "caged", "caged": True,
             "margin": p + 10 * r, "hand.palm_side": p, "object.radius": r}
            for i, (r, p) in enumerate((r, p) for r in radii for p in palms)]
    return pd.DataFrame(rows)


def test_a_line_plot_of_two_varied_fields_draws_one_line_per_other_value() -> None:
    pytest.importorskip("matplotlib")
    from cageopt.viz import plot_sweep

    palms, radii = [0.10, 0.12, 0.14], [0.08, 0.1]
    figure = plot_sweep(sweep_rows(palms, radii), "hand.palm_side")
    lines = [ln for ln in figure.axes[0].get_lines()  # not the zero line, not the legend key
             if len(ln.get_xdata()) and not str(ln.get_label()).startswith(("_", "no cage"))]
    assert len(lines) == len(radii)
    for line, radius in zip(lines, radii, strict=True):
        assert list(line.get_xdata()) == palms  # one monotone line, no sawtooth
        np.testing.assert_allclose(line.get_ydata(), [p + 10 * radius for p in palms])
        assert line.get_label() == f"object.radius={radius:.4g}"


def test_plot_group_must_be_a_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "s.parquet"
    sweep_rows([0.1, 0.12], [0.08]).to_parquet(out)
    line = main_exit_2(capsys, main(["plot", str(out), "--x", "hand.palm_side", "--group",
                                        "nope", "-o", str(tmp_path / "p.png")]))
    assert "--group" in line and "nope" in line


def test_ctrl_c_says_what_the_interrupted_sweep_kept(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    import cageopt.sweep as sweep_package
    import cageopt.sweep.run as sweep_module

    out = tmp_path / "sweep"
    command = ["sweep", SPHERE, "--vary", "object.radius=0.08:0.14:6", "--out", str(out),
               "--executor", "serial", "--chunk-size", "2", "--starts", "1", "--quiet"]

    def interrupt(*args: Any, **kwargs: Any) -> Any:
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:  # while the designs are checked
        patch.setattr(sweep_module, "expand", interrupt)
        assert main(command) == 130
    assert capsys.readouterr().err.splitlines() == [
        "cageopt: interrupted while the designs were being checked", "cageopt: interrupted"]
    with monkeypatch.context() as patch:  # while the first chunk is solved
        patch.setattr(sweep_module, "solve_chunk", interrupt)
        assert main(command) == 130
    assert capsys.readouterr().err.splitlines()[0] == (
        "cageopt: interrupted before any design finished; nothing was kept")

    # Another sweep's design in the same directory is not this sweep's.
    assert main(["sweep", SPHERE, "--vary", "object.radius=0.2", "--out", str(out),
                 "--executor", "serial", "--starts", "1", "--quiet"]) == 0
    capsys.readouterr()
    real = sweep_package.sweep

    def after_two_chunks(*args: Any, **kwargs: Any) -> Any:
        finished: list[int] = []

        def progress(done: int, total: int) -> None:
            finished.append(done)
            if len(finished) == 2:
                raise KeyboardInterrupt
        return real(*args, **{**kwargs, "progress": progress})

    monkeypatch.setattr(sweep_package, "sweep", after_two_chunks)
    assert main(command) == 130
    assert capsys.readouterr().err.splitlines()[0] == (
        f"cageopt: 4 finished designs are kept in {out}; rerun the same command to resume")
