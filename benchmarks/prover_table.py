"""The configuration-space prover (``cageopt.verify``) on the paper's
three cages, at the paper's θ̄ and at the optimiser's: verdict, the method that
proved it (``cspace-cells``, or the second proofs ``centre_flood`` for a disk
and ``linking`` for a ring), time, cells visited, memory, the capture region,
and the true escape size bracketed by bisection (``--threshold``) beside the
size the paper's conditions certify.

Sizes: sphere and disk radius, ring tube radius d_ring/2 (as the certified
size, r − margin). The bracket is only run for configurations the prover
decides (``caged`` or ``escapes``): on an ``unknown`` one it would spend the
budget a dozen times over.

Usage: ``python benchmarks/prover_table.py [--budget N] [--no-optimiser]``.
Writes ``benchmarks/results/prover_table.json``. Not a test: the times depend
on the machine and its load.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

from cageopt import load_problem
from cageopt.problem import Problem
from cageopt.proofs.budget import CELLS as DEFAULT_CELL_BUDGET
from cageopt.synthesis import Status, synthesize
from cageopt.verify import verify


def _row(problem: Problem, source: str, theta: Any, pose: Any, budget: int,
         bracket_budget: int) -> dict[str, Any]:
    started = time.perf_counter()
    report = verify(problem, theta, pose, budget=budget)
    payload = report.to_json()
    cells = payload["cells"] or {}
    row: dict[str, Any] = {
        "problem": problem.name, "shape": problem.object.shape, "source": source,
        "theta": [float(v) for v in np.asarray(theta)],
        "object_pose": report.object_pose.to_json(), "size": problem.object.size,
        "certified": report.certified_radius, "verdict": report.verdict.value,
        "method": payload["method"], "reason": cells.get("reason"),
        "time_s": report.time_s, "wall_s": time.perf_counter() - started,
        "cells_visited": cells.get("visited"), "cells_blocked": cells.get("blocked"),
        "cells_mixed": cells.get("mixed"), "cells_free": cells.get("free"),
        "cell_size": cells.get("cell_size"), "cell_angle": cells.get("cell_angle"),
        "memory_bytes": cells.get("memory_bytes"), "capture": payload["capture"],
        "linking_number": report.linking_number,
        "path_clearance": payload["stats"].get("path_clearance"),
        "centre_flood": payload["stats"].get("centre_flood"),
        "linking": payload["stats"].get("linking"),
    }
    if report.verdict.value != "unknown":
        bracketed = verify(problem, theta, report.object_pose, budget=bracket_budget,
                           threshold=True)
        lo, hi = bracketed.escape_radius or (None, None)
        row.update({"escape_lo": lo, "escape_hi": hi, "threshold_time_s": bracketed.time_s,
                    "threshold_tests": bracketed.to_json()["stats"].get("threshold_tests", [])})
    return row


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["meta"] = {"budget": args.budget, "bracket_budget": args.bracket_budget}
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for shape, theta in PAPER_THETA.items():
        problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
        jobs = [("paper", theta, None)]
        if not args.no_optimiser:
            result = synthesize(problem, starts=8, seed=0)
            stop_if_interrupted()
            if result.status is Status.CAGED:
                jobs.append(("optimiser", result.theta, result.object_pose))
        for source, th, pose in jobs:
            row = _row(problem, source, th, pose, args.budget, args.bracket_budget)
            stop_if_interrupted()
            rows.append(row)
            print(f"{shape:6s} {source:9s} {row['verdict']:8s} {row['time_s']:.2f} s, "
                  f"{row['cells_visited']} cells, bracket "
                  f"[{row.get('escape_lo')}, {row.get('escape_hi')}]", file=sys.stderr,
                  flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=DEFAULT_CELL_BUDGET,
                        help="cells visited per proof")
    parser.add_argument("--bracket-budget", type=int, default=DEFAULT_CELL_BUDGET,
                        help="cells visited per bisection test")
    parser.add_argument("--no-optimiser", action="store_true",
                        help="only the paper's configurations")
    run("prover_table", measure, parser)
