"""Fuzzing the command line: random bytes, random TOML and random
argument lists built from the real commands and options.

For every case: the exit code is 0, 1 or 2 (never 130, never an escaped
exception); on 2 stdout is empty and stderr is exactly one line; stderr never
holds a traceback; and no case runs away (a per-case guard of
:data:`CASE_LIMIT` seconds catches hangs; it is not a timing assertion).
Expensive commands are made cheap (one start, tiny budgets, a serial sweep).
Most cases run in-process through :func:`cageopt.cli.main`; a handful in a
subprocess, where a traceback would really be printed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from cli_checks import subcommands
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cageopt.cli import COMMANDS, main

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
PAPER = {name: PROBLEMS / f"paper_{name}.toml" for name in ("sphere", "disk", "ring")}
#: Guard against a runaway case [s] (a hang detector, far above any case's cost).
CASE_LIMIT = 60
FUZZ = settings(deadline=None, max_examples=int(os.environ.get("CAGEOPT_FUZZ_EXAMPLES", 30)),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
#: Options the fuzzer leaves alone: a Dask scheduler address or cluster would
#: start network services (sweep's own tests cover them).
SKIPPED = {"-h", "--help", "--scheduler", "--executor", "--workers", "--progress"}
#: Made cheap before the random arguments; a random value may replace them.
CHEAP = {
    "solve": ["--starts", "1", "--no-polish"],
    "plan": ["--max-iterations", "60", "--time-limit", "2"],
    "verify": ["--budget", "40"],
    "sweep": ["--executor", "serial", "--starts", "1", "--no-polish", "--quiet"],
    "render": ["--dpi", "15"],
}
#: Values of options that set a budget: small, or refused.
BUDGET_VALUES = ["-3", "-1", "0", "1", "2", "x", "nan", "inf", "-1.5", "1.5", "", "1e3"]
BUDGETS = {"--starts", "--warm-starts", "--max-iterations", "--time-limit", "--budget",
           "--samples", "--chunk-size", "--dpi", "--step-size", "--resolution",
           "--proof-time-limit"}
OUTPUTS = {"--out", "-o", "--output", "--glb", "--gif"}


# --- running a case ---------------------------------------------------------------------------

class _RunAway(Exception):
    pass


@contextlib.contextmanager
def _guard() -> Iterator[None]:
    def stop(signum: int, frame: Any) -> None:
        raise _RunAway(f"a case ran for more than {CASE_LIMIT} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(CASE_LIMIT)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def check_contract(code: Any, out: str, err: str, argv: list[str]) -> None:
    assert code in (0, 1, 2), (code, argv, err)
    assert "Traceback" not in err, (argv, err)
    if code == 2:
        assert out == "", (argv, out)
        assert len(err.strip().splitlines()) == 1, (argv, err)


def run_in_process(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with _guard(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    check_contract(code, out.getvalue(), err.getvalue(), argv)
    return code, out.getvalue(), err.getvalue()


def run_subprocess(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "cageopt", *argv], capture_output=True,
                          text=True, timeout=CASE_LIMIT, check=False)
    check_contract(done.returncode, done.stdout, done.stderr, argv)


# --- inputs -----------------------------------------------------------------------------------

@pytest.fixture(scope="module", autouse=True)
def _in_a_scratch_folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """Default outputs (``render`` without ``-o`` writes cage.png) land in a folder
    of their own, not in the checkout."""
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path_factory.mktemp("fuzz_cwd"))
        yield

@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Input files of every kind: problems, results (good and broken), a folder, nothing."""
    base = tmp_path_factory.mktemp("fuzz_inputs")
    result = base / "cage.json"
    assert main(["solve", str(PAPER["sphere"]), "--starts", "1", "--out", str(result)]) == 0
    good = json.loads(result.read_text())
    broken = {**good, "theta": [1.0, 2.0]}
    (base / "short.json").write_text(json.dumps(broken))
    (base / "list.json").write_text("[1, 2, 3]")
    (base / "noproblem.json").write_text(json.dumps({"theta": good["theta"]}))
    (base / "empty.toml").write_text("")
    (base / "folder").mkdir()
    (base / "afile").write_text("x")
    return {"sphere": str(PAPER["sphere"]), "disk": str(PAPER["disk"]),
            "ring": str(PAPER["ring"]), "mesh": str(PROBLEMS / "cuboid.toml"),
            "result": str(result), "short": str(base / "short.json"),
            "list": str(base / "list.json"), "noproblem": str(base / "noproblem.json"),
            "empty": str(base / "empty.toml"), "folder": str(base / "folder"),
            "missing": str(base / "missing.toml"), "base": str(base),
            "underfile": str(base / "afile" / "x.png")}


numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.floats(-2.0, 2.0).map(lambda v: f"{v:.4g}"),
                    st.integers(-5, 5).map(str),
                    st.sampled_from(["-0", "-.5", "-1e-07", "1e400", "-inf", "nan"]))
number_lists = st.lists(numbers, min_size=1, max_size=5).map(",".join)
words = st.text(st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)


def vary_values(draw: Any) -> str:
    field = draw(st.sampled_from(["hand.palm_side", "object.radius", "hand.link_lengths[0]",
                                  "hand.fingers", "hand.finger_radius", "object.shape",
                                  "nothing.here", ""]))
    if draw(st.booleans()):
        count = draw(st.sampled_from(["-1", "0", "1", "2", "x"]))
        spec = f"{draw(numbers)}:{draw(numbers)}:{count}"
    else:
        spec = ",".join(draw(st.lists(numbers, min_size=0, max_size=2)))
    return draw(st.sampled_from([f"{field}={spec}", field, spec]))


@st.composite
def option_value(draw: Any, action: argparse.Action, files: dict[str, str]) -> str:
    flag = action.option_strings[-1]
    if action.choices is not None and draw(st.integers(0, 3)):
        return str(draw(st.sampled_from(sorted(map(str, action.choices)))))
    if flag in BUDGETS:
        return draw(st.sampled_from(BUDGET_VALUES))
    if flag == "--vary":
        return vary_values(draw)
    if flag in OUTPUTS:
        refused = [files["folder"], files["underfile"], f"{files['base']}/x.txt", ""]
        if flag == "--gif":  # a GIF that is written costs seconds: refused names only
            return draw(st.sampled_from(refused))
        case = draw(st.integers(0, 10**6))
        return draw(st.sampled_from([
            f"{files['base']}/out{case}/new/x.json", f"{files['base']}/out{case}/x.png",
            f"{files['base']}/out{case}.glb", f"{files['base']}/out{case}.gif", *refused]))
    if flag in ("--problem",):
        return files[draw(st.sampled_from(sorted(files)))]
    return draw(st.one_of(number_lists, numbers, words,
                          st.sampled_from([files["missing"], files["folder"]])))


@st.composite
def argument_lists(draw: Any, files: dict[str, str]) -> list[str]:
    command = draw(st.sampled_from([*COMMANDS, "nonsense"]))
    if command == "nonsense":
        return [draw(words), *draw(st.lists(words, max_size=3))]
    parser = subcommands()[command]
    if command == "plot":
        source = draw(st.sampled_from([files["base"], files["missing"], files["sphere"],
                                       files["folder"]]))
    else:
        source = files[draw(st.sampled_from([k for k in files if k not in ("base",)]))]
    argv = [command, source, *CHEAP.get(command, [])]
    actions = [a for a in parser._actions if a.option_strings
               and not set(a.option_strings) & SKIPPED]
    for action in draw(st.lists(st.sampled_from(actions), max_size=4)):
        flag = draw(st.sampled_from(action.option_strings))
        if action.nargs == 0:
            argv.append(flag)
        elif draw(st.integers(0, 9)):
            argv += [flag, draw(option_value(action, files))]
        else:
            argv.append(flag)  # a value missing
    if command == "sweep" and "--vary" not in argv and draw(st.booleans()):
        argv += ["--vary", "object.radius=0.1"]
    return argv


angles = st.floats(-0.5, 2.0).map(lambda v: f"{v:.3f}")
coordinates = st.floats(-0.3, 0.3).map(lambda v: f"{v:.3g}")


@st.composite
def plausible_argument_lists(draw: Any, files: dict[str, str]) -> list[str]:
    """Configurations that are mostly valid (negative coordinates included), so
    that cases reach the certificate, the verifier, the planner and the renderer."""
    command = draw(st.sampled_from(["check", "verify", "render", "plan", "solve", "sweep"]))
    source = files[draw(st.sampled_from(["sphere", "disk", "ring", "result"]))]
    argv = [command, source, *CHEAP.get(command, [])]
    if command == "sweep":
        field = draw(st.sampled_from(["hand.palm_side", "hand.finger_radius",
                                      "hand.link_lengths[0]"]))
        values = draw(st.lists(st.floats(-0.05, 0.2).map(lambda v: f"{v:.3f}"), min_size=1,
                               max_size=2, unique=True))
        case = draw(st.integers(0, 10**6))
        return [*argv, "--vary", f"{field}={','.join(values)}", "--out",
                f"{files['base']}/sweep{case}"]
    if command == "render":
        argv += ["-o", f"{files['base']}/plausible.png"]
    if command in ("check", "verify", "render") and (source != files["result"]
                                                     or draw(st.booleans())):
        argv += ["--theta", ",".join(draw(st.lists(angles, min_size=3, max_size=3)))]
    if command != "solve" and draw(st.booleans()):
        argv += ["--position", ",".join(draw(st.lists(coordinates, min_size=3, max_size=3)))]
    if command != "solve" and draw(st.integers(0, 3)) == 0:
        argv += ["--quaternion", ",".join(draw(st.lists(coordinates, min_size=4, max_size=4)))]
    return argv


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(toml_value(v) for v in value) + "]"


def toml_text(document: dict[str, dict[str, Any]]) -> str:
    return "\n".join(f"[{name}]\n" + "".join(f"{json.dumps(key)} = {toml_value(v)}\n"
                                             for key, v in table.items())
                     for name, table in document.items())


scalars = st.one_of(st.floats(), st.integers(-10**20, 10**20), st.booleans(),
                    st.text(max_size=8), st.sampled_from([0.1, -0.1, 0.0, 1e-300, 3, 2, 1]))
toml_values = st.one_of(scalars, st.lists(scalars, max_size=4),
                        st.lists(st.lists(st.floats(-7, 7), max_size=3), max_size=4))
KEYS = ["fingers", "link_lengths", "palm_side", "palm_circumradius", "palm_length",
        "finger_radius", "joint_limits", "shape", "radius", "outer_diameter", "inner_diameter",
        "position", "quaternion", "path", "primitive", "theta", "clearance_min", "typo"]


@st.composite
def problem_documents(draw: Any) -> dict[str, dict[str, Any]]:
    """A paper problem with one to three fields replaced, removed or added."""
    document = tomllib.loads(PAPER[draw(st.sampled_from(sorted(PAPER)))].read_text())
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from(["hand", "object", "start", "options", "extra"]))
        entries = document.setdefault(table, {})
        # Mostly a key the table has (deep validation), sometimes any key (unknown keys).
        key = draw(st.sampled_from(sorted(entries) or KEYS) if draw(st.integers(0, 3))
                   else st.sampled_from(KEYS))
        if draw(st.integers(0, 4)) == 0:
            entries.pop(key, None)
        elif draw(st.integers(0, 9)) == 0:
            document.pop(table, None)
        else:
            entries[key] = draw(toml_values)
    return document


# --- the properties ---------------------------------------------------------------------------

@FUZZ
@given(data=st.data())
def test_random_argument_lists(files: dict[str, str], data: st.DataObject) -> None:
    run_in_process(data.draw(argument_lists(files)))


@FUZZ
@given(data=st.data())
def test_plausible_argument_lists(files: dict[str, str], data: st.DataObject) -> None:
    run_in_process(data.draw(plausible_argument_lists(files)))


@FUZZ
@given(document=problem_documents(), command=st.sampled_from(["check", "solve"]))
def test_random_problem_files(files: dict[str, str], document: dict[str, dict[str, Any]],
                              command: str) -> None:
    path = Path(files["base"]) / "random.toml"
    path.write_text(toml_text(document), encoding="utf-8")
    extra = ["--theta", "1.063,0.994,0.402"] if command == "check" else CHEAP["solve"]
    run_in_process([command, str(path), *extra])


@FUZZ
@given(content=st.one_of(st.binary(max_size=300),
                         st.binary(max_size=60).map(lambda b: b"[hand]\nfingers = " + b),
                         st.binary(max_size=60).map(lambda b: b'{"theta": ' + b)),
       suffix=st.sampled_from([".toml", ".json", "", ".stl"]),
       command=st.sampled_from(["check", "verify", "render", "plan", "plot"]))
def test_random_bytes(files: dict[str, str], content: bytes, suffix: str, command: str) -> None:
    path = Path(files["base"]) / f"bytes{suffix}"
    path.write_bytes(content)
    extra = {"check": ["--theta", "1,1,1"], "verify": ["--theta", "1,1,1", "--budget", "20"],
             "render": ["-o", f"{files['base']}/bytes.png", "--dpi", "15"],
             "plan": ["--max-iterations", "30"], "plot": ["--x", "object.radius", "-o",
                                                         f"{files['base']}/plot.png"]}[command]
    run_in_process([command, str(path), *extra])


SUBPROCESS_CASES = [
    ["solve", "{bytes}", "--starts", "1"],
    ["check", "{ring}", "--theta", "1.2533,0.6349,1.2533", "--position", "-4.06e-07,0.0,0.19"],
    ["plan", "{sphere}", "--seed", "-1"],
    ["verify", "{result}", "--budget", "0"],
    ["solve", "{sphere}", "--starts", "1", "--out", "{folder}"],
    ["render", "{short}", "-o", "{base}/s.png"],
    ["sweep", "{sphere}", "--vary", "object.radius=-0.1", "--out", "{base}/sw", "--quiet"],
]


@pytest.mark.parametrize("argv", SUBPROCESS_CASES, ids=lambda argv: " ".join(argv[:2]))
def test_subprocess_cases(files: dict[str, str], argv: list[str]) -> None:
    (Path(files["base"]) / "bytes.toml").write_bytes(b"\xff\xfe\x00[hand]\xc3")
    filled = {**files, "bytes": str(Path(files["base"]) / "bytes.toml")}
    run_subprocess([a.format(**filled) for a in argv])
