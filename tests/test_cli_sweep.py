"""``cageopt sweep`` and ``cageopt plot`` as a user runs them."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from cageopt.cli import main

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")


def cageopt(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", *args], capture_output=True,
                          text=True, timeout=300, check=False)


def one_error_line(capsys: pytest.CaptureFixture[str], code: int) -> str:
    captured = capsys.readouterr()
    assert code == 2, captured
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    return lines[0]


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
    line = one_error_line(capsys, code)
    assert named in line, line
    assert not list((tmp_path / "s").glob("part-*"))


def test_bad_vary_in_a_subprocess(tmp_path: Path) -> None:
    result = cageopt("sweep", SPHERE, "--vary", "hand.palm_side=0.2:0.1:0", "--out",
                     str(tmp_path / "s"))
    assert result.returncode == 2 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1
    assert "hand.palm_side" in result.stderr and "Traceback" not in result.stderr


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
    assert one_error_line(capsys, main(["plot", str(out), "--x", "hand.palm_sid", "-o",
                                        str(heatmap)]))
    assert one_error_line(capsys, main(["plot", str(out), "--x", "object.radius", "--z",
                                        "status", "-o", str(heatmap)]))
    assert one_error_line(capsys, main(["plot", str(tmp_path / "none"), "--x", "a", "-o",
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
