"""``verify`` of mesh objects, side by side in one run: the shipped mesh
problems' synthesised cages (cuboid, ellipsoid, mug) and the same hands opened
to ``--open`` × θ̄, then the hand-built cases of tests/mesh_cases.py (the cube
in a box, the L block that must turn, the dumbbell through the roof, the plus
through the windows).

For each: the verdict, the deciding method, the wall and CPU time, the time of
every attempt of the cascade (the contained primitive with the inner balls it
tried, the SO(3) cells, the escape planner), the cells visited and cells per
second. ``--cells`` is the cells' budget.

Usage: ``python benchmarks/mesh_verify.py [--open 0.5] [--cells 1000000]``.
Writes ``benchmarks/results/mesh_verify.json``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt import load_problem, synthesize, verify
from cageopt.proofs import Budget

sys.path.insert(0, str(ROOT / "tests"))

#: The shipped mesh problems.
PROBLEMS = ("cuboid", "ellipsoid", "mug")


def attempts(report: Any) -> list[dict[str, Any]]:
    """Every attempt of the cascade: method, verdict, time, cells."""
    rows = []
    for proof in report.outcome.attempts:
        visited = getattr(proof.details, "visited", None)
        balls = [{"radius": ball.radius, "verdict": ball.verdict.value}
                 for ball in getattr(proof.details, "balls", ())]
        rows.append({"method": proof.method.value, "verdict": proof.verdict.value,
                     "reason": None if proof.reason is None else proof.reason.value,
                     "time_s": proof.time_s, "cells": visited,
                     "cells_per_s": None if not visited else visited / max(proof.time_s, 1e-9),
                     "balls": balls})
    return rows


def measured(name: str, hand: str, problem: Any, theta: Any, pose: Any,
             budget: Budget) -> dict[str, Any]:
    print(f"  {name} ({hand})", file=sys.stderr, flush=True)
    began, cpu = time.perf_counter(), time.process_time()
    report = verify(problem, theta, pose, budget=budget)
    wall, cpu = time.perf_counter() - began, time.process_time() - cpu
    stop_if_interrupted()
    return {"case": name, "hand": hand, "verdict": report.verdict.value,
            "method": None if report.method is None else report.method.value,
            "time_s": wall, "cpu_s": cpu, "path_poses": len(report.escape_path),
            "attempts": attempts(report)}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    budget = Budget(cells=args.cells)
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for name in PROBLEMS:
        problem = load_problem(ROOT / "problems" / f"{name}.toml")
        began = time.perf_counter()
        solved = synthesize(problem)
        solve_s = time.perf_counter() - began
        stop_if_interrupted()
        theta = np.asarray(solved.theta)
        row = measured(name, "synthesised θ̄", problem, theta, solved.object_pose, budget)
        row["solve_s"] = solve_s
        rows.append(row)
        rows.append(measured(name, f"opened to {args.open} θ̄", problem, args.open * theta,
                             solved.object_pose, budget))
    from mesh_cases import CASES

    folder = Path(tempfile.mkdtemp())
    for name, build in CASES.items():
        case = build(folder)
        rows.append(measured(name, "box hand", case.problem, case.theta, case.pose, budget))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--open", type=float, default=0.5, help="opened hand: this × θ̄")
    parser.add_argument("--cells", type=int, default=1_000_000, help="the cells' budget")
    run("mesh_verify", measure, parser)


if __name__ == "__main__":
    main()
