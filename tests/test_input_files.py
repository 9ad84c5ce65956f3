"""Files that are not what a command expects: one line naming the file, exit 2,
in every command that reads a problem (the loader refuses them, so all inherit it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from cli_checks import run_exit_2

PAPER_SPHERE = Path(__file__).resolve().parent.parent / "problems" / "paper_sphere.toml"

COMMANDS = {
    "solve": [],
    "check": ["--theta", "1,1,1"],
    "sweep": ["--vary", "object.radius=0.1,0.12", "--out", "{tmp}/sweep", "--executor",
              "serial"],
    "render": ["--theta", "1,1,1", "-o", "{tmp}/cage.png"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_latin1_problem_file_is_one_line_in_every_command(command: str, tmp_path: Path) -> None:
    problem = tmp_path / "latin1.toml"
    problem.write_bytes(b"# r\xe9sum\xe9 of the design\n" + PAPER_SPHERE.read_bytes())
    extra = [a.format(tmp=tmp_path) for a in COMMANDS[command]]
    run = subprocess.run([sys.executable, "-m", "cageopt", command, str(problem), *extra],
                         capture_output=True, text=True, timeout=120, check=False)
    line = run_exit_2(run)
    assert str(problem) in line and "not UTF-8" in line and "line 1" in line
    assert not (tmp_path / "sweep").exists()  # refused before any work
