"""The README's own commands and snippets: its Python blocks that call sweep()
run as scripts exactly as printed, and its install commands use the lock."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
SWEEP_BLOCKS = [block for block in re.findall(r"```python\n(.*?)```", README, re.S)
                if "sweep(" in block]


def test_the_readme_has_sweep_snippets() -> None:
    assert len(SWEEP_BLOCKS) >= 2


@pytest.mark.parametrize("index", range(len(SWEEP_BLOCKS)))
def test_readme_sweep_snippet_runs_as_a_script(index: int, tmp_path: Path) -> None:
    script = tmp_path / "snippet.py"
    script.write_text(SWEEP_BLOCKS[index])
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300, check=False)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "cannot start" not in run.stderr, run.stderr
    assert "caged" in run.stdout


def test_install_commands_use_the_lock() -> None:
    commands = [line for line in README.splitlines()
                if line.startswith("python3 -m venv") and "pip install" in line]  # the two
    assert commands and all("-c requirements/lock.txt" in line for line in commands), commands
    assert "-c requirements/lock.txt" in (ROOT / ".ci" / "run").read_text()


def test_the_lock_pins_every_dependency_within_its_range() -> None:
    import tomllib

    from packaging.requirements import Requirement

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = {}
    for line in (ROOT / "requirements" / "lock.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    assert "cageopt" not in pins and "torch" not in pins
    extras = project["optional-dependencies"]
    for text in project["dependencies"] + extras["test"] + extras["dev"]:
        requirement = Requirement(text)
        name = re.sub(r"[-_.]+", "-", requirement.name).lower()
        assert name in pins, f"{name} is not in requirements/lock.txt"
        assert requirement.specifier.contains(pins[name]), (text, pins[name])


def test_nothing_points_outside_the_repository() -> None:
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    outside = [name for name in tracked if name.endswith((".md", ".py", ".toml", ".sh"))
               and re.search(r"\.\./shared|conventions\.md", (ROOT / name).read_text())
               and name != "tests/test_readme.py"]
    assert outside == []
