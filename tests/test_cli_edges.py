"""The CLI's edges: no option is ever abbreviated (``--start 4`` is not
``--starts 4``, for every option of every command), ``--method optimize``
beside ``optimise``, install hints in the README's style, and the one
``--progress`` flag of the commands that may run long."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest
from cli_checks import main_exit_2, main_output, subcommands

from cageopt.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
SPHERE = str(ROOT / "problems" / "paper_sphere.toml")

#: Arguments with which each command's parser accepts its input (no work is done).
BASE = {
    "check": [SPHERE], "solve": [SPHERE], "plan": [SPHERE], "verify": [SPHERE],
    "pareto": [SPHERE],
    "sweep": [SPHERE, "--vary", "object.radius=0.1:0.2:2", "--out", "s"],
    "plot": ["s", "--x", "object.radius", "-o", "p.png"], "render": [SPHERE],
    "simulate": [SPHERE],
}


def _abbreviations(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.Action]]:
    """Each long option's name less its last letter, when that prefix
    abbreviates this option alone (argparse would have read it as the option)."""
    names = parser._option_string_actions
    found = []
    for name, action in names.items():
        prefix = name[:-1]
        if not name.startswith("--") or len(prefix) < 3 or prefix in names:
            continue
        if [other for other in names if other.startswith(prefix)] == [name]:
            found.append((prefix, action))
    return found


def test_every_command_is_tested() -> None:
    assert set(BASE) == set(subcommands())


@pytest.mark.parametrize("command", sorted(BASE))
def test_no_option_of_any_command_is_abbreviated(command: str,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    parser = build_parser()
    parser.parse_args([command, *BASE[command]])  # the base is accepted
    abbreviations = _abbreviations(subcommands()[command])
    assert abbreviations, command  # each command has options a prefix would pick
    for prefix, action in abbreviations:
        value = [] if action.nargs == 0 else ["1"]
        with pytest.raises(SystemExit) as stop:
            parser.parse_args([command, *BASE[command], prefix, *value])
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert f"unrecognized arguments: {prefix}" in err, (prefix, err)


def test_start_is_not_starts(capsys: pytest.CaptureFixture[str]) -> None:
    line = main_exit_2(capsys, main(["solve", SPHERE, "--start", "4"]))
    assert "--start" in line and "unrecognized" in line
    line = main_exit_2(capsys, main(["solve", SPHERE, "--start=4"]))
    assert "--start=4" in line


def test_optimize_is_optimise(capsys: pytest.CaptureFixture[str]) -> None:
    from cageopt import load_problem, plan

    code, payload, _ = main_output(capsys, "plan", SPHERE, "--method", "optimize", "--json")
    assert code == 0 and payload["method"] == "optimise"
    result = plan(load_problem(SPHERE), "optimize")
    assert result.method == "optimise" and result.caged


def test_install_hints_are_the_readmes(capsys: pytest.CaptureFixture[str],
                                       monkeypatch: pytest.MonkeyPatch) -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "-c requirements/lock.txt" in readme and "pip install -e" in readme
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now fails
    line = main_exit_2(capsys, main(["simulate", SPHERE, "--theta", "1.063,0.994,0.402"]))
    assert "pip install -e '.[sim]' -c requirements/lock.txt" in line
    assert "cageopt[sim]" not in line


# --- progress ---------------------------------------------------------------------------------

LONG = ("solve", "plan", "render", "simulate")


@pytest.mark.parametrize("command", LONG)
def test_one_progress_flag_for_every_long_command(command: str) -> None:
    parser = subcommands()[command]
    action = parser._option_string_actions["--progress"]
    assert "--no-progress" in action.option_strings and action.default is None


@pytest.mark.parametrize("flag", [["--exhaustive"], ["--proof-attempts", "2"]])
def test_solve_refuses_the_options_a_mesh_does_not_take(flag: list[str],
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    line = main_exit_2(capsys, main(["solve", str(ROOT / "problems" / "cuboid.toml"), *flag]))
    assert line.endswith(f"{flag[0]}: applies to spheres, disks and rings, not to meshes")
