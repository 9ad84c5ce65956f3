"""Progress on stderr (cageopt.progress and the commands that use it): one
line redrawn by time on a terminal and cleared at the end, new lines only when
it changed elsewhere, nothing without a listener; ``solve``, ``render`` and
``plan`` report their stages when asked, and not with ``--json``."""

from __future__ import annotations

import io
import re
import threading
from collections.abc import Callable
from pathlib import Path

import pytest

from cageopt import progress
from cageopt.cli import _common, main

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def wait_until(condition: Callable[[], bool]) -> None:
    """Until ``condition()`` holds (the drawing thread runs on its own)."""
    done = threading.Event()
    for _ in range(2000):
        if condition():
            return
        done.wait(0.005)
    raise AssertionError("the progress line was never drawn")


@pytest.fixture
def draws(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Fast intervals, and every line drawn (its text) recorded."""
    monkeypatch.setattr(progress, "TERMINAL_INTERVAL", 0.002)
    monkeypatch.setattr(progress, "LOG_INTERVAL", 0.002)
    seen: list[str] = []
    original = progress._Line.draw

    def draw(line: progress._Line) -> None:
        seen.append(line.text())
        original(line)

    monkeypatch.setattr(progress._Line, "draw", draw)
    return seen


def test_a_terminal_sees_one_line_redrawn_in_place_then_cleared(draws: list[str]) -> None:
    stream = Terminal()
    with progress.reporting("solve", stream=stream):
        with progress.step("certifying candidate 1"):
            progress.count(3, 8, "starts")
            with progress.step("disk proof"):
                wait_until(lambda: "disk proof" in stream.getvalue())
            wait_until(lambda: re.search(r"starts \[\d+ s\]\x1b\[K$", stream.getvalue()))
    text = stream.getvalue()
    assert re.search(r"\rsolve: certifying candidate 1 3/8 starts › disk proof \[\d+ s\]\x1b\[K",
                     text)
    assert "\n" not in text and text.endswith("\r\x1b[K")  # cleared for what follows


def test_a_log_gets_a_line_only_when_it_changed(draws: list[str]) -> None:
    stream = io.StringIO()
    with progress.reporting("plan", stream=stream):
        with progress.step("rrt"):
            progress.note("200 iterations")
            wait_until(lambda: len(draws) >= 20)  # many ticks, one change
            progress.note("400 iterations")
            wait_until(lambda: "400" in stream.getvalue())
    lines = [re.sub(r" \[\d+ s\]$", "", line) for line in stream.getvalue().splitlines()]
    assert lines == ["plan: rrt 200 iterations", "plan: rrt 400 iterations"]


def test_without_a_listener_nothing_is_drawn(capsys: pytest.CaptureFixture[str],
                                             draws: list[str]) -> None:
    with progress.step("disk proof"):
        progress.note("1/2")
        assert not progress.listening()
    stream = Terminal()
    with progress.reporting("solve", enabled=False, stream=stream), progress.step("x"):
        assert not progress.listening()
    assert stream.getvalue() == "" and capsys.readouterr().err == "" and draws == []


def test_ctrl_c_stops_the_line_and_clears_it(draws: list[str]) -> None:
    stream = Terminal()
    with pytest.raises(KeyboardInterrupt), progress.reporting("verify", stream=stream):
        with progress.step("cells"):
            wait_until(lambda: "cells" in stream.getvalue())
            raise KeyboardInterrupt
    assert stream.getvalue().endswith("\r\x1b[K")
    assert not any(t.name == "cageopt-progress" for t in threading.enumerate())


@pytest.mark.parametrize(("terminal", "json", "flag", "shown"), [
    (True, False, None, True), (True, True, None, False), (False, False, None, False),
    (True, True, True, True), (False, False, True, True), (True, False, False, False),
])
def test_progress_is_on_for_a_terminal_off_with_json_unless_asked(
        monkeypatch: pytest.MonkeyPatch, terminal: bool, json: bool, flag: bool | None,
        shown: bool) -> None:
    import argparse
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: terminal, raising=False)
    args = argparse.Namespace(json=json, progress=flag)
    assert _common.progress_wanted(args) is shown


@pytest.fixture
def stages(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The stages and notes the commands report (to whatever listener)."""
    seen: list[str] = []
    push, note = progress._Line.push, progress._Line.note
    monkeypatch.setattr(progress._Line, "push",
                        lambda line, text: (seen.append(text), push(line, text))[-1])
    monkeypatch.setattr(progress._Line, "note",
                        lambda line, text: (seen.append(text), note(line, text))[-1])
    return seen


DISK = str(PROBLEMS / "paper_disk.toml")


def test_solve_reports_starts_candidates_and_the_disk_proof(
        capsys: pytest.CaptureFixture[str], stages: list[str]) -> None:
    assert main(["solve", DISK, "--json"]) == 0
    assert stages == []  # --json: no progress unless asked
    assert main(["solve", DISK, "--json", "--progress"]) == 0
    assert "1/8 sqp starts" in stages and "disk proof" in stages
    assert any(s.startswith("certifying candidate 1 (margin") for s in stages)


def test_a_mesh_solve_reports_its_solves(capsys: pytest.CaptureFixture[str],
                                         stages: list[str]) -> None:
    assert main(["solve", str(PROBLEMS / "cuboid.toml"), "--progress", "--starts", "2"]) == 0
    assert stages[0] == "fitting the primitive"
    assert "solve 1 (primitive clearance 0.0000 m)" in stages
    assert "checking the mesh at solve 1" in stages


def test_render_and_plan_report_their_stages(capsys: pytest.CaptureFixture[str],
                                             stages: list[str], tmp_path: Path) -> None:
    sphere = str(PROBLEMS / "paper_sphere.toml")
    gif = tmp_path / "a.gif"
    assert main(["render", sphere, "--theta", "1.469,0.1018,0.416", "-o",
                 str(tmp_path / "a.png"), "--gif", str(gif), "--progress"]) == 0
    assert stages[0] == "certifying the configuration"
    assert f"writing {gif}" in stages and "30/30 frames" in stages
    stages.clear()
    assert main(["plan", sphere, "--progress"]) == 0
    assert stages[0] == "optimising the cage" and "1/8 sqp starts" in stages
