"""The README's and the docs' own commands and snippets: their Python blocks run
as scripts exactly as printed, the README is the front door (at most 200
lines, the fresh-machine commands first, links that resolve), and its install
commands use the lock."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
PAGES = {"README.md": README} | {f"docs/{p.name}": p.read_text()
                                 for p in sorted((ROOT / "docs").glob("*.md"))}
SNIPPETS = [(page, block) for page, text in PAGES.items()
            for block in re.findall(r"```python\n(.*?)```", text, re.S)]
SWEEP_BLOCKS = [block for _, block in SNIPPETS if "sweep(" in block]


def test_the_docs_have_sweep_snippets_and_the_readme_an_api_snippet() -> None:
    assert len(SWEEP_BLOCKS) >= 2
    assert any(page == "README.md" and "synthesize(" in block for page, block in SNIPPETS)


def _run_as_script(block: str, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    script = tmp_path / "snippet.py"
    script.write_text(block)
    (tmp_path / "problems").symlink_to(ROOT / "problems")
    return subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, check=False)


@pytest.mark.parametrize("index", range(len(SWEEP_BLOCKS)))
def test_readme_sweep_snippet_runs_as_a_script(index: int, tmp_path: Path) -> None:
    run = _run_as_script(SWEEP_BLOCKS[index], tmp_path)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr and "cannot start" not in run.stderr, run.stderr
    assert "caged" in run.stdout


def test_readme_api_snippet_runs_and_certifies_its_cage(tmp_path: Path) -> None:
    block = next(block for page, block in SNIPPETS
                 if page == "README.md" and "synthesize(" in block)
    run = _run_as_script(block, tmp_path)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert lines[0].startswith("True ") and lines[-1] == "True", run.stdout


def test_readme_fits_on_a_few_screens_and_starts_with_the_two_commands() -> None:
    lines = README.splitlines()
    assert len(lines) <= 200
    commands = [n for n, line in enumerate(lines) if line.startswith("python3 -m venv")]
    assert len(commands) == 2 and commands[1] < 30, commands
    assert lines[commands[0]].endswith("cageopt solve problems/paper_sphere.toml")
    ci = (ROOT / ".ci" / "run").read_text()
    assert lines[commands[1]] in ci.splitlines()  # exactly what CI runs


def test_links_between_the_pages_resolve() -> None:
    broken = []
    for page, text in PAGES.items():
        folder = (ROOT / page).parent
        prose = re.sub(r"`[^`\n]*`", "", text)  # not code: TABLES[NAME](data)
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", prose):
            if not target.startswith(("http://", "https://")) and not (folder / target).exists():
                broken.append(f"{page}: {target}")
    assert broken == []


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
