"""Negative values after options, one --seed and one --out
rule, result files in place of ``PROBLEM --theta …``, one table of exit codes,
--version and the top-level help, messages that name the file.

Every test here failed on main before the change (checked on 7d04b01).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import pytest
from cli_checks import main_exit_2, main_output, run_exit_2, subcommands
from hypothesis import given, settings
from hypothesis import strategies as st

from cageopt.certificate import certify
from cageopt.cli import COMMANDS, build_parser, main
from cageopt.objects import Pose
from cageopt.problem import load_problem

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
SPHERE = str(PROBLEMS / "paper_sphere.toml")
RING = str(PROBLEMS / "paper_ring.toml")
CUBOID = str(PROBLEMS / "cuboid.toml")
PAPER_DISK = PROBLEMS / "paper_disk.toml"
#: The paper's sphere cage (Sec. VI.A).
SPHERE_THETA = "1.063,0.994,0.402"
#: The ring cage ``solve`` prints, with its position's tiny negative x.
RING_THETA, RING_POSITION = "1.2533,0.6349,1.2533", "-4.06e-07,0.0,0.19"


def cageopt(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cageopt", *args], capture_output=True,
                          text=True, timeout=300, check=False)


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, dict]:
    code, payload, err = main_output(capsys, *args)
    assert "Traceback" not in err, err
    assert isinstance(payload, dict), payload
    return code, payload


# --- 1. negative numbers after an option ------------------------------------------------------

#: Every comma-list option of every command (the options whose metavar is a list).
COMMA_OPTIONS = {
    "check": {"--theta", "--position", "--quaternion"},
    "solve": {"--gravity"},
    "sweep": {"--gravity"},
    "verify": {"--theta", "--position", "--quaternion", "--gravity"},
    "render": {"--theta", "--position", "--quaternion"},
    "plan": {"--position", "--quaternion", "--gravity"},
    "pareto": {"--levels"},
    "simulate": {"--theta", "--position", "--quaternion"},
}


def test_the_comma_list_options_are_the_ones_tested() -> None:
    found = {name: {option for action in parser._actions for option in action.option_strings
                    if option.startswith("--") and "," in str(action.metavar or "")}
             for name, parser in subcommands().items()}
    assert {name: options for name, options in found.items() if options} == COMMA_OPTIONS


@pytest.mark.parametrize(("command", "option"), sorted(
    (command, option) for command, options in COMMA_OPTIONS.items() for option in options))
def test_every_comma_list_option_takes_a_leading_minus(command: str, option: str) -> None:
    parser = build_parser()
    value = "-0.25,-1e-07,-.5" + (",0" if option == "--quaternion" else "")
    required = ["--vary", "object.radius=0.1", "--out", "unused"] if command == "sweep" else []
    args = parser.parse_args([command, SPHERE, *required, option, value])
    assert getattr(args, option[2:]) == value
    args = parser.parse_args([command, SPHERE, *required, f"{option}={value}"])
    assert getattr(args, option[2:]) == value


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-10, 10, allow_nan=False), min_size=1, max_size=4))
def test_any_number_list_reaches_the_option_unchanged(values: list[float]) -> None:
    text = ",".join(repr(v) for v in values)
    args = build_parser().parse_args(["check", SPHERE, "--position", text, "--theta", text])
    assert args.position == text and args.theta == text


def test_the_ring_position_solve_prints_is_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    code, payload = run_json(capsys, "check", RING, "--theta", RING_THETA, "--position",
                             RING_POSITION, "--json")
    assert code == 0 and payload["caged"] is True
    assert payload["object_pose"]["position"] == [-4.06e-07, 0.0, 0.19]


def test_a_missing_value_is_still_refused(capsys: pytest.CaptureFixture[str]) -> None:
    # --json is an option, not a value: argparse's own one-line refusal.
    line = main_exit_2(capsys, main(["check", SPHERE, "--theta", "--json"]))
    assert "--theta" in line and "expected one argument" in line


# --- 2. --seed --------------------------------------------------------------------------------

@pytest.mark.parametrize("command", [
    ["solve", SPHERE], ["plan", SPHERE], ["verify", SPHERE, "--theta", SPHERE_THETA],
    ["sweep", SPHERE, "--vary", "object.radius=0.1", "--out", "{tmp}/s"]])
@pytest.mark.parametrize("seed", ["-1", "-7"])
def test_negative_seed_is_one_line_exit_2(command: list[str], seed: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    args = [a.replace("{tmp}", str(tmp_path)) for a in command]
    line = main_exit_2(capsys, main([*args, "--seed", seed]))
    assert line == f"cageopt: error: --seed: must be >= 0, got {seed}"
    assert list(tmp_path.iterdir()) == []


def test_every_seed_flag_is_the_shared_one() -> None:
    from cageopt.cli._common import seed

    seeds = {name: [a for a in parser._actions if "--seed" in a.option_strings]
             for name, parser in subcommands().items()}
    with_seed = {name for name, actions in seeds.items() if actions}
    assert with_seed >= {"solve", "plan", "verify", "sweep"}
    assert all(actions[0].type is seed for actions in seeds.values() if actions)


# --- 3. one rule for every --out / -o ---------------------------------------------------------

#: Every output-file flag: (command line with {out}, the flag).
OUTPUTS = [
    (["solve", SPHERE, "--starts", "1", "--out", "{out}"], "--out"),
    (["plan", SPHERE, "--method", "rrt", "--max-iterations", "300", "--out", "{out}"],
     "--out"),
    (["render", SPHERE, "--theta", SPHERE_THETA, "--dpi", "20", "-o", "{out}"], "--out"),
    (["render", SPHERE, "--theta", SPHERE_THETA, "--dpi", "20", "-o", "{tmp}/x.png",
      "--glb", "{out}"], "--glb"),
    (["render", SPHERE, "--theta", SPHERE_THETA, "--dpi", "20", "-o", "{tmp}/x.png",
      "--gif", "{out}"], "--gif"),
    (["plot", "{tmp}/nosweep", "--x", "object.radius", "-o", "{out}"], "-o"),
]
def _name(args: list[str], flag: str) -> str:
    """A file name the output ``flag`` of the command ``args`` accepts."""
    suffix = {"--glb": "glb", "--gif": "gif"}.get(flag)
    return "out." + (suffix or ("png" if args[0] in ("render", "plot") else "json"))


def _fill(args: list[str], tmp: Path, out: Path) -> list[str]:
    return [a.replace("{tmp}", str(tmp)).replace("{out}", str(out)) for a in args]


@pytest.mark.parametrize(("args", "flag"), OUTPUTS)
def test_an_output_onto_a_folder_is_refused(args: list[str], flag: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / _name(args, flag)
    folder.mkdir()
    line = main_exit_2(capsys, main(_fill(args, tmp_path, folder)))
    assert flag in line and str(folder) in line and "folder" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == [folder.name]  # nothing written


@pytest.mark.parametrize(("args", "flag"), OUTPUTS)
def test_an_output_under_a_file_is_refused(args: list[str], flag: str, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    out = blocker / "sub" / _name(args, flag)
    line = main_exit_2(capsys, main(_fill(args, tmp_path, out)))
    assert flag in line and str(blocker) in line


# plot's and --gif's files cost a sweep and seconds of frames; the rule is the same helper's.
@pytest.mark.parametrize(("args", "flag"), [o for o in OUTPUTS
                                            if o[0][0] != "plot" and o[1] != "--gif"])
def test_missing_parent_folders_are_created(args: list[str], flag: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "deeper" / _name(args, flag)
    code = main(_fill(args, tmp_path, out))
    capsys.readouterr()
    assert code == 0
    assert out.is_file() and out.stat().st_size > 0


@pytest.mark.parametrize("command", ["solve", "plan", "render", "plot"])
def test_the_rule_is_in_the_help(command: str) -> None:
    assert "missing parent folders are created; an existing folder is refused" in " ".join(
        subcommands()[command].format_help().split())


# --- 4. results round-trip between commands ---------------------------------------------------

@pytest.fixture(scope="module")
def sphere_result(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("result") / "cage.json"
    done = cageopt("solve", SPHERE, "--starts", "2", "--out", str(out), "--json")
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout)


def test_solve_out_embeds_the_problem(sphere_result: tuple[Path, dict]) -> None:
    out, _ = sphere_result
    saved = json.loads(out.read_text())
    assert saved["problem_name"] == "paper_sphere"
    assert saved["problem"]["object"] == {"shape": "sphere", "radius": 0.1}
    assert saved["problem"]["hand"]["link_lengths"] == [0.1, 0.1, 0.1]


@pytest.mark.parametrize("command", ["check", "verify"])
def test_check_and_verify_take_a_result(command: str, sphere_result: tuple[Path, dict],
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out, solved = sphere_result
    code, payload = run_json(capsys, command, str(out), "--json")
    assert code == 0
    if command == "check":
        assert payload["caged"] is True and payload["theta"] == solved["theta"]
        assert payload["object_pose"] == solved["object_pose"]
    else:
        assert payload["verdict"] == "caged" and payload["theta"] == solved["theta"]


def test_flags_override_the_result(sphere_result: tuple[Path, dict],
                                   capsys: pytest.CaptureFixture[str]) -> None:
    out, solved = sphere_result
    # θ = 0: every link flat in the palm plane, nothing above the sphere: not a cage.
    code, payload = run_json(capsys, "check", str(out), "--theta", "0,0,0", "--json")
    assert code == 1 and payload["theta"] == [0.0, 0.0, 0.0]
    assert payload["object_pose"] == solved["object_pose"]  # the pose stays the result's
    # Lifted 1 m above the palm the sphere is out of the hand.
    x, y, z = solved["object_pose"]["position"]
    code, payload = run_json(capsys, "check", str(out), "--position", f"{x},{y},{z + 1}",
                             "--json")
    assert code == 1 and payload["object_pose"]["position"] == pytest.approx([x, y, z + 1])


def test_the_verdict_of_a_result_is_not_trusted(tmp_path: Path, sphere_result: tuple[Path, dict],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    lie = json.loads(sphere_result[0].read_text())
    lie.update(theta=[0.0, 0.0, 0.0], caged=True, status="caged", margin=1.0)
    path = tmp_path / "lie.json"
    path.write_text(json.dumps(lie))
    code, payload = run_json(capsys, "check", str(path), "--json")
    assert code == 1 and payload["caged"] is False


def test_plan_takes_a_result_and_writes_one(tmp_path: Path, sphere_result: tuple[Path, dict],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    out, solved = sphere_result
    planned = tmp_path / "plan.json"
    code, payload = run_json(capsys, "plan", str(out), "--method", "rrt", "--max-iterations",
                             "2000", "--seed", "3", "--out", str(planned), "--json")
    assert code == 0 and payload["caged"] is True
    # The result's pose fixes the object, as --position/--quaternion would.
    assert payload["object_pose"] == solved["object_pose"]
    saved = json.loads(planned.read_text())
    assert saved["path"] == payload["path"] and saved["problem_name"] == "paper_sphere"
    # plan --out goes on to check (re-certified independently here) and render.
    pose = Pose(saved["object_pose"]["position"], saved["object_pose"]["quaternion"])
    assert certify(load_problem(SPHERE), saved["theta"], pose).caged
    code, checked = run_json(capsys, "check", str(planned), "--json")
    assert code == 0 and checked["theta"] == saved["theta"]
    assert main(["render", str(planned), "-o", str(tmp_path / "p.png"), "--dpi", "20"]) == 0


def test_a_mesh_result_carries_an_absolute_mesh_path(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cuboid.json"
    code = main(["solve", CUBOID, "--starts", "1", "--out", str(out)])
    capsys.readouterr()
    assert code == 0
    mesh = json.loads(out.read_text())["problem"]["object"]["path"]
    assert Path(mesh).is_absolute() and Path(mesh).is_file()
    moved = tmp_path / "elsewhere" / "cuboid.json"  # no mesh next to it
    moved.parent.mkdir()
    shutil.move(out, moved)
    code, payload = run_json(capsys, "check", str(moved), "--json")
    assert code == 0 and payload["caged"] is True


def test_a_problem_file_still_needs_theta(capsys: pytest.CaptureFixture[str]) -> None:
    assert "--theta" in main_exit_2(capsys, main(["check", SPHERE]))


def test_a_bad_result_names_the_field_and_file(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "r.json"
    path.write_text(json.dumps({"problem": load_problem(SPHERE).to_dict(), "theta": [1, 1]}))
    line = main_exit_2(capsys, main(["verify", str(path)]))
    assert str(path) in line and "theta" in line


# --- 5. one table of exit codes ---------------------------------------------------------------

def test_render_exits_1_for_what_is_not_a_cage(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", SPHERE, "--theta", "0,0,0", "-o", str(tmp_path / "o.png"),
                 "--dpi", "20"]) == 1
    assert "not caged" in capsys.readouterr().out
    assert main(["render", SPHERE, "--theta", SPHERE_THETA, "-o", str(tmp_path / "c.png"),
                 "--dpi", "20"]) == 0


def test_the_table_is_in_every_help_and_in_the_docs() -> None:
    from cageopt.cli import exit_codes

    top = build_parser().format_help()
    assert "exit codes:" in top
    for command, parser in subcommands().items():
        text = " ".join(parser.format_help().split())
        ok, no = exit_codes.MEANINGS[command]
        assert f"0 {ok}" in text and f"1 {no}" in text and "2 bad input" in text, command
        assert f"{command} 0 {ok}" in " ".join(top.split())
    docs = (ROOT / "docs" / "exit-codes.md").read_text()
    assert docs == exit_codes.markdown(COMMANDS), (
        "docs/exit-codes.md is out of date: write cageopt.cli.exit_codes.markdown(COMMANDS)")
    for command in COMMANDS:
        assert f"| `{command}` |" in docs


# --- 6. --version, the top-level help, one header ---------------------------------------------

def test_version_and_plain_help() -> None:
    done = cageopt("--version")
    assert done.returncode == 0 and done.stdout.strip() == f"cageopt {version('cageopt')}"
    done = cageopt("--help")
    assert done.returncode == 0
    assert "``" not in done.stdout and "examples:" in done.stdout
    assert "exit codes:" in done.stdout


def test_solve_prints_one_header() -> None:
    done = cageopt("solve", SPHERE, "--starts", "2")
    assert done.returncode == 0, done.stderr
    headers = [line for line in done.stdout.splitlines() if line.startswith("paper_sphere:")]
    assert len(headers) == 1 and "CAGED" in headers[0], done.stdout


def test_plan_prints_one_header(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plan", SPHERE, "--method", "rrt", "--max-iterations", "2000"]) == 0
    out = capsys.readouterr().out
    assert len([line for line in out.splitlines() if line.startswith("paper_sphere:")]) == 1


# --- 7. messages name the file ----------------------------------------------------------------

@pytest.mark.parametrize("args", [
    ["sweep", CUBOID, "--vary", "object.scale=-1,1", "--out", "{tmp}/s", "--quiet"],
    ["sweep", SPHERE, "--vary", "object.radius=-0.1,0.1", "--out", "{tmp}/s", "--quiet"],
])
def test_errors_about_a_problem_name_its_file(args: list[str], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    problem = args[1]
    line = main_exit_2(capsys, main([a.replace("{tmp}", str(tmp_path)) for a in args]))
    assert problem in line


def test_a_flag_error_names_the_flag_not_the_file(capsys: pytest.CaptureFixture[str]) -> None:
    line = main_exit_2(capsys, main(["check", SPHERE, "--theta", "1,2"]))
    assert line.startswith("cageopt: error: --theta:") and SPHERE not in line


def test_in_a_subprocess_too() -> None:
    line = run_exit_2(cageopt("solve", SPHERE, "--seed", "-1"))
    assert line == "cageopt: error: --seed: must be >= 0, got -1"
    done = cageopt("check", RING, "--theta", RING_THETA, "--position", RING_POSITION)
    assert done.returncode == 0, done.stderr
    assert "CAGED" in done.stdout


def test_a_pose_the_optimiser_refuses_is_named_after_its_flag(
        capsys: pytest.CaptureFixture[str]) -> None:
    # Off the palm axis: the optimiser's refusal is about --position, not the file's field.
    line = main_exit_2(capsys, main(["plan", str(PAPER_DISK), "--position", "-0.2,0.1,0.1"]))
    assert line.startswith("cageopt: error: --position:") and "palm axis" in line


def test_an_api_parameter_is_named_as_its_flag(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    # sweep() says "out: … is a file"; the command line knows it as --out, not the problem's.
    taken = tmp_path / "taken"
    taken.write_text("x")
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "object.radius=0.1", "--out",
                                     str(taken), "--executor", "serial", "--quiet"]))
    assert line.startswith("cageopt: error: --out:") and SPHERE not in line


def test_solve_says_a_result_is_not_a_problem(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    result = tmp_path / "r.json"
    result.write_text("{}")
    line = main_exit_2(capsys, main(["solve", str(result)]))
    assert str(result) in line and "problem file (TOML)" in line
