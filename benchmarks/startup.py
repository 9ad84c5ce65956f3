"""Speed to answer: the wall time of one ``cageopt solve`` / ``cageopt check``
process against the bare ``python -c "import numpy, casadi"``.

Every case is a fresh process, timed from spawn to exit; the cases run
interleaved (one of each per round, so a change of machine load hits all of
them alike) and the medians are reported, with their ratio to the bare import:

* ``bare`` — ``import numpy, casadi``;
* ``solve, warm cache`` — ``solve problems/paper_sphere.toml`` with the built
  program in the cache folder (the usual case from the second run on);
* ``solve, cold cache`` — the same with an empty cache folder each time
  (builds the program, then stores it);
* ``solve, no cache`` — ``CAGEOPT_NO_CACHE=1``;
* ``check, pose given`` — ``check`` of the solve's θ and pose;
* ``check, pose free`` — ``check`` of the solve's θ, the object placed by
  ``certify`` (48 heights scanned, then refined);
* ``import cageopt`` — for reference;

every process runs with bytecode, as pip installs it (one untimed round
first writes it).
* with ``--baseline DIR`` (a source tree of another version, e.g.
  ``git worktree add /tmp/base main``) the same solve and check from there,
  side by side.

Usage: ``python benchmarks/startup.py [--repeats 11] [--baseline DIR]``.
Writes ``benchmarks/results/startup.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import ROOT, run

PROBLEM = ROOT / "problems" / "paper_sphere.toml"

#: The entry point as the ``cageopt`` script runs it.
CLI = "import sys; from cageopt.cli import main; sys.exit(main())"

#: The targets: ratios to the bare import.
TARGETS = {"solve, warm cache": 1.8, "check, pose given": 1.5, "check, pose free": 1.5}


def timed(argv: list[str], env: dict[str, str]) -> float:
    started = time.perf_counter()
    # A neutral folder: with ``-c`` the working folder comes first on sys.path.
    done = subprocess.run(argv, env=env, cwd=tempfile.gettempdir(), stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - started
    if done.returncode not in (0, 1):
        raise SystemExit(f"{argv}: exit {done.returncode}: {done.stderr.strip()}")
    return elapsed


def configuration(env: dict[str, str]) -> tuple[str, str, str]:
    """θ, position and quaternion of the certified cage of the paper's sphere."""
    done = subprocess.run([sys.executable, "-c", CLI, "solve", str(PROBLEM), "--json"], env=env,
                          cwd=tempfile.gettempdir(), capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    pose = result["object_pose"]
    return (",".join(repr(v) for v in result["theta"]),
            ",".join(repr(v) for v in pose["position"]),
            ",".join(repr(v) for v in pose["quaternion"]))


def cases(baseline: Path | None, cache: Path, fresh: Path) -> dict[str, Any]:
    """name → (argv, environment, per-run setup)."""
    # As installed by pip: with bytecode (PYTHONDONTWRITEBYTECODE would make
    # every process compile cageopt's sources again, ~50 ms).
    drop = ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE")
    base_env = {k: v for k, v in os.environ.items()
                if not k.startswith("CAGEOPT_") and k not in drop}
    warm = {**base_env, "CAGEOPT_CACHE_DIR": str(cache)}
    theta, position, quaternion = configuration(warm)  # also fills the warm cache
    solve = [sys.executable, "-c", CLI, "solve", str(PROBLEM)]
    check = [sys.executable, "-c", CLI, "check", str(PROBLEM), "--theta", theta]
    given = [*check, "--position", position, "--quaternion", quaternion]

    def empty_cache() -> None:
        shutil.rmtree(fresh, ignore_errors=True)

    table: dict[str, Any] = {
        "bare": ([sys.executable, "-c", "import numpy, casadi"], base_env, None),
        "import cageopt": ([sys.executable, "-c", "import cageopt"], warm, None),
        "solve, warm cache": (solve, warm, None),
        "solve, cold cache": (solve, {**base_env, "CAGEOPT_CACHE_DIR": str(fresh)}, empty_cache),
        "solve, no cache": (solve, {**base_env, "CAGEOPT_NO_CACHE": "1"}, None),
        "check, pose given": (given, warm, None),
        "check, pose free": (check, warm, None),
    }
    if baseline is not None:
        old = {**base_env, "PYTHONPATH": str(baseline)}
        table["baseline: solve"] = (solve, old, None)
        table["baseline: check, pose given"] = (given, old, None)
        table["baseline: check, pose free"] = (check, old, None)
    return table


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results.update({"repeats": args.repeats,
                    "baseline": str(args.baseline) if args.baseline else None})
    with tempfile.TemporaryDirectory() as folder:
        table = cases(args.baseline, Path(folder) / "warm", Path(folder) / "fresh")
        times: dict[str, list[float]] = results.setdefault("times_s", {n: [] for n in table})
        for argv, env, setup in table.values():  # untimed: writes bytecode, warms disks
            if setup is not None:
                setup()
            timed(argv, env)
        for _ in range(args.repeats):
            for name, (argv, env, setup) in table.items():
                if setup is not None:
                    setup()
                times[name].append(timed(argv, env))
    bare = statistics.median(times["bare"])
    results["rows"] = [{"case": name, "median_s": statistics.median(t), "min_s": min(t),
                        "max_s": max(t), "ratio_to_bare": statistics.median(t) / bare,
                        "target": TARGETS.get(name)} for name, t in times.items()]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--baseline", type=Path, help="source tree of the version to compare")
    run("startup", measure, parser)
