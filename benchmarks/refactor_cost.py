"""The prover's cost against a reference tree: ``verify`` and ``certify`` of the
paper's cages (the paper's θ̄ and the optimiser's), this tree against another
commit checked out beside it, in one run.

Each repeat runs both trees in their own subprocess (``PYTHONPATH`` set to the
tree), alternating which goes first; a subprocess finds the optimiser's cages
(not timed), warms every case up once, then times each: the median of as many
calls as fill about a second (at most 50). The ratio per case is this tree's
fastest repeat divided by the reference's: on a machine shared with other jobs
a repeat is slower whenever another process shares its core, and the fastest
is the least disturbed (the medians are kept too). Only the
public API is called (``cageopt.certify``, ``cageopt.verify.verify``, which
both trees have).

Usage: ``python benchmarks/refactor_cost.py --base REV [--repeats 5]``: the
reference tree is a temporary ``git worktree`` of REV (removed at the end).
Writes ``benchmarks/results/refactor_cost.json``. Not a test: the numbers
depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

#: What one subprocess runs; one JSON object of [seconds, verdict] by case on stdout.
_MEASURE = """
import json, sys, time
from cageopt import certify, load_problem
from cageopt.synthesis import synthesize
from cageopt.verify import verify
problems, paper = sys.argv[1], json.loads(sys.argv[2])
cases = []
for shape, theta in paper.items():
    problem = load_problem(f"{problems}/paper_{shape}.toml")
    cage = synthesize(problem, starts=8, seed=0)  # the optimiser's cage (not timed)
    for source, th, pose in (("paper", theta, None), ("optimiser", cage.theta, cage.object_pose)):
        for call in (certify, verify):
            cases.append((f"{call.__name__} {shape}-{source}", call, problem, th, pose))
def timed(case, calls=1):
    _, call, problem, theta, pose = case
    times = []
    for _ in range(calls):
        began = time.perf_counter()
        result = call(problem, theta, pose)
        times.append(time.perf_counter() - began)
    return sorted(times)[len(times) // 2], (result.status if call is certify
                                           else result.verdict).value
# Warm-up, and as many calls of each case as fill about a second (median of them).
calls = {case[0]: max(1, min(50, round(1.0 / max(timed(case)[0], 1e-3)))) for case in cases}
print(json.dumps({case[0]: timed(case, calls[case[0]]) for case in cases}))
"""


def measured(tree: Path) -> dict[str, list[Any]]:
    """One subprocess in ``tree``: [seconds, verdict] by case."""
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-c", _MEASURE, str(ROOT / "problems"),
                           json.dumps(PAPER_THETA)], cwd=tree, env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout)


def rows(runs: dict[str, list[dict[str, list[Any]]]]) -> list[dict[str, Any]]:
    """Per case: the fastest repeat of both trees and their ratio, the medians,
    and the verdicts."""
    out = []
    for case in runs["base"][0]:
        base = [r[case][0] for r in runs["base"]]
        new = [r[case][0] for r in runs["new"]]
        out.append({"case": case, "base_s": min(base), "new_s": min(new),
                    "ratio": min(new) / min(base),
                    "base_median_s": statistics.median(base),
                    "new_median_s": statistics.median(new),
                    "base_verdict": runs["base"][0][case][1],
                    "new_verdict": runs["new"][0][case][1],
                    "base_runs": base, "new_runs": new})
    return out


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["base"] = subprocess.run(["git", "rev-parse", args.base], cwd=ROOT, check=True,
                                     capture_output=True, text=True).stdout.strip()
    results["repeats"] = args.repeats
    runs: dict[str, list[dict[str, list[Any]]]] = {"base": [], "new": []}
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), results["base"]],
                       cwd=ROOT, check=True, capture_output=True)
        try:
            for repeat in range(args.repeats):
                order = [("base", base), ("new", ROOT)]
                for label, tree in order if repeat % 2 == 0 else order[::-1]:
                    runs[label].append(measured(tree))
                    stop_if_interrupted()
                    print(f"repeat {repeat + 1}/{args.repeats}: {label} done", file=sys.stderr,
                          flush=True)
                results["rows"] = rows(runs)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                           check=False, capture_output=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the reference commit")
    parser.add_argument("--repeats", type=int, default=5, help="runs of each tree")
    run("refactor_cost", measure, parser)
