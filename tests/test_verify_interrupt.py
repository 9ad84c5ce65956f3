"""Ctrl-C anywhere in ``cageopt verify``: a real SIGINT to a subprocess.

Each case makes one phase of the cascade slow (a stand-in that waits, in the
subprocess only, after the phase's real work has begun) and sends SIGINT once
the phase has started: exit 130, one line on stderr, and with ``--json`` one
object whose verdict is ``interrupted``, naming the phase and keeping what was
decided before it (the cage, the bracket so far).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PROBLEMS = ROOT / "problems"
PAPER = {"sphere": "1.063,0.994,0.402", "disk": "0.991,1.240,1.276"}
#: The optimiser's paper-disk cage (caged by the cells in a fraction of a second).
DISK_CAGE = ("1.1472309979767017,1.2507664012672766,1.389364451399348", "0,0,0.06893014319738175")
MARKER = "phase started"

#: Runs the CLI with ``module.name`` replaced by a stand-in that calls the real one
#: ``calls`` times, then says so on stderr and waits for the signal.
_RUN = """
import sys, time
import importlib
module = importlib.import_module({module!r})
owner = getattr(module, {owner!r}) if {owner!r} else module
real = getattr(owner, {name!r})
count = [0]

def stand_in(*args, **kwargs):
    count[0] += 1
    if count[0] > {calls}:
        print({marker!r}, file=sys.stderr, flush=True)
        while True:
            time.sleep(0.02)
    return real(*args, **kwargs)

setattr(owner, {name!r}, stand_in)
from cageopt.cli import main
sys.exit(main(sys.argv[1:]))
"""


def interrupted_run(argv: list[str], module: str, name: str, owner: str = "",
                    calls: int = 0) -> tuple[int, str, list[str]]:
    """Run ``cageopt verify ARGV`` with the slow stand-in, SIGINT it once the phase
    started: (exit code, stdout, stderr lines other than the marker)."""
    code = _RUN.format(module=module, owner=owner, name=name, calls=calls, marker=MARKER)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    process = subprocess.Popen([sys.executable, "-c", code, "verify", *argv], cwd=ROOT,
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    assert process.stderr is not None
    lines = []
    deadline = time.monotonic() + 600
    for line in process.stderr:
        if line.strip() == MARKER:
            break
        lines.append(line.rstrip("\n"))
        assert time.monotonic() < deadline
    else:
        process.wait()
        pytest.fail(f"the phase never started: {lines}")
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    return process.returncode, out, lines + err.splitlines()


CASES = [
    # (shape, args, module, owner, name, phase, what ran before it)
    ("disk", [], "cageopt.proofs.cells", "LevelSpace", "classify", "cells", []),
    ("disk", [], "cageopt.proofs.se3_escape", "_Poses", "sample", "planner", ["cells"]),
    ("disk", [], "cageopt.proofs.centre_flood", "", "search_cubes", "centre flood",
     ["cells", "se3"]),
    ("sphere", [], "cageopt.proofs.cells", "LevelSpace", "classify", "cells", []),
    ("sphere", ["--budget", "20"], "cageopt.proofs.voxels", "", "_reaches_boundary", "voxels",
     ["cells"]),
]
#: Where each phase's numbers are in the JSON (``cells`` at the top of ``stats``).
_KEYS = {"cells": "cells", "se3": "se3", "planner": "se3", "centre flood": "centre_flood",
         "voxels": "voxels"}


@pytest.mark.parametrize(("shape", "args", "module", "owner", "name", "phase", "before"), CASES)
def test_ctrl_c_in_a_phase_is_exit_130_and_one_json_object(
        shape: str, args: list[str], module: str, owner: str, name: str, phase: str,
        before: list[str]) -> None:
    argv = [str(PROBLEMS / f"paper_{shape}.toml"), "--theta", PAPER[shape], "--json", *args]
    code, out, err = interrupted_run(argv, module, name, owner)
    assert code == 130
    payload = json.loads(out)  # exactly one object
    assert payload["verdict"] == "interrupted" and payload["interrupted_in"] == phase
    assert payload["decided"] in ("unknown", "interrupted")  # nothing was proven yet
    # What ran before the phase is kept; nothing after it ran.
    ran = {"cells"} if payload["cells"] is not None else set()
    ran |= {key for key in ("se3", "centre_flood", "voxels") if key in payload["stats"]}
    assert ran == {_KEYS[p] for p in [*before, phase]}
    if before:
        assert payload["cells"] is not None and payload["cells"]["visited"] > 0
    assert len(err) == 1 and err[0].startswith("cageopt verify: interrupted (Ctrl-C) in the "
                                               + phase)


def test_ctrl_c_without_json_prints_the_report_and_one_line() -> None:
    argv = [str(PROBLEMS / "paper_disk.toml"), "--theta", PAPER["disk"]]
    code, out, err = interrupted_run(argv, "cageopt.proofs.centre_flood", "search_cubes")
    assert code == 130
    assert "INTERRUPTED" in out and "centre flood" in out
    assert len(err) == 1 and "interrupted (Ctrl-C) in the centre flood" in err[0]
    assert "Traceback" not in out + "\n".join(err)


@pytest.mark.parametrize(("shape", "extra"), [
    ("sphere", ["--theta", PAPER["sphere"]]),
    ("disk", ["--theta", DISK_CAGE[0], "--position", DISK_CAGE[1]]),
])
def test_ctrl_c_in_the_bracket_keeps_the_cage_and_the_bracket_so_far(
        shape: str, extra: list[str]) -> None:
    """The first bisection test runs, the second is interrupted: the cage stays
    proven (``decided``), and the bracket holds the first test's verdict."""
    argv = [str(PROBLEMS / f"paper_{shape}.toml"), *extra, "--threshold", "--json"]
    code, out, err = interrupted_run(argv, "cageopt.proofs.threshold", "decide", calls=1)
    assert code == 130
    payload = json.loads(out)
    assert payload["verdict"] == "interrupted" and payload["interrupted_in"] == "threshold"
    assert payload["decided"] == "caged" and payload["capture"]["translation"] > 0.0
    tests = payload["stats"]["threshold_tests"]
    assert len(tests) == 2 and tests[0][1] == "caged"  # the start's size, and one more
    _, hi = payload["escape_radius"]
    assert hi is not None and hi <= tests[0][0]  # caged at the start's size, at least
    assert len(err) == 1 and "in the threshold; caged was proven" in err[0]


def test_a_real_ctrl_c_during_the_paper_disks_bracket() -> None:
    """The issue's command, with SIGINT once the verification has started (its
    first progress line): one JSON object and exit 130, wherever it landed."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    process = subprocess.Popen(
        [sys.executable, "-m", "cageopt", "verify", str(PROBLEMS / "paper_disk.toml"),
         "--theta", PAPER["disk"], "--threshold", "--json", "--progress"], cwd=ROOT, env=env,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    first = process.stderr.readline()
    assert first.startswith("verify: verifying")  # progress: the work has begun
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130
    payload = json.loads(out)
    assert payload["verdict"] == "interrupted" and payload["interrupted_in"]
    assert err.splitlines()[-1].startswith("cageopt verify: interrupted (Ctrl-C)")
    assert "Traceback" not in err
