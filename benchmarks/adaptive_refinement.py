"""Leak-directed refinement beside the uniform levels, in one run: verdict,
cells visited, time, cells per second and peak allocations of each proof.

Cases: the paper's sphere hand opened to 0.9, 0.88 and 0.85 of θ̄ (the last
at the shake table's pose: the uniform levels leave it undecided) and the
paper's disk hand opened to 0.85 (the shake table's pose; undecided by
every prover). Variants: the uniform levels (``prove_cells``), and the
refinement finding 1, 8 or 32 exit cells per round (``leaks``), resumed;
and 32 leaks flooded again from the start after each refinement.

Each proof runs in a process of its own; its peak memory is the growth of
that process' peak resident set over the proof.

Usage: ``python benchmarks/adaptive_refinement.py [--seconds 60]``: the
deadline of each proof. Writes ``benchmarks/results/adaptive_refinement.json``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

from cageopt import Pose, certify, load_problem
from cageopt.proofs.adaptive import prove_adaptive
from cageopt.proofs.budget import clock
from cageopt.proofs.cells import default_resolution, prove_cells

SPHERE_THETA = np.array(PAPER_THETA["sphere"])
DISK_THETA = np.array(PAPER_THETA["disk"])
#: (name, problem file, θ̄, start position or None: placed by certify)
CASES = [
    ("sphere 0.90 θ̄", "paper_sphere", 0.90 * SPHERE_THETA, None),
    ("sphere 0.88 θ̄", "paper_sphere", 0.88 * SPHERE_THETA, None),
    ("sphere 0.85 θ̄", "paper_sphere", 0.85 * SPHERE_THETA, [0.0, 0.0, 0.10731446710696461]),
    ("disk 0.85 θ̄", "paper_disk", 0.85 * DISK_THETA, [0.0, 0.0, 0.06597133248418457]),
]
#: (name, leaks per round or None for the uniform levels, resumed)
VARIANTS = [("uniform", None, True), ("leaks 1", 1, True), ("leaks 8", 8, True),
            ("leaks 32", 32, True), ("leaks 32, from the start", 32, False)]
BUDGET = 2_000_000


def _one(case: tuple[str, str, np.ndarray, Any], variant: tuple[str, int | None, bool],
         seconds: float) -> dict[str, Any]:
    name, file, theta, position = case
    problem = load_problem(f"problems/{file}.toml")
    pose = (certify(problem, theta, prove=False).object_pose if position is None
            else Pose(np.array(position)))
    resolution = default_resolution(problem)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # [kB]
    began = time.perf_counter()
    deadline = clock() + seconds
    if variant[1] is None:
        proof = prove_cells(problem, theta, pose, budget=BUDGET, resolution=resolution,
                            deadline=deadline)
    else:
        proof = prove_adaptive(problem, theta, pose, budget=BUDGET, resolution=resolution,
                               deadline=deadline, leaks=variant[1], resume=variant[2])
    elapsed = time.perf_counter() - began
    peak = 1e3 * (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss)
    visited = proof.details.visited
    return {"case": name, "variant": variant[0], "verdict": proof.verdict.value,
            "reason": None if proof.reason is None else proof.reason.value,
            "cells": visited, "time_s": elapsed, "cells_per_s": visited / elapsed,
            "peak_mb": peak / 1e6,
            "finest_mm": 1e3 * min((level.cell_size for level in proof.details.levels),
                                   default=0.0)}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["seconds"] = args.seconds
    results["rows"] = rows = []
    for c in range(len(CASES)):
        for v in range(len(VARIANTS)):
            done = subprocess.run([sys.executable, __file__, "--row", str(c), str(v),
                                   "--seconds", str(args.seconds)], cwd=ROOT, check=True,
                                  capture_output=True, text=True)
            row = json.loads(done.stdout)
            rows.append(row)
            print(f"{row['case']:>14} {row['variant']:>24}: {row['verdict']:<8} "
                  f"{row['cells']:>9,} cells {row['time_s']:7.2f} s", file=sys.stderr,
                  flush=True)
            stop_if_interrupted()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--row", type=int, nargs=2, help="one proof (case, variant), as JSON")
    known, _ = parser.parse_known_args()
    if known.row is not None:
        print(json.dumps(_one(CASES[known.row[0]], VARIANTS[known.row[1]], known.seconds)))
        sys.exit(0)
    run("adaptive_refinement", measure, parser)
