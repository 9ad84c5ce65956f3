"""The cell decomposition's disk bounds, compiled: this tree against a
reference tree, and against its own numpy path, in one run.

Two proofs of the paper's disk hand opened step by step (the shake table's
steps), each in its own subprocess, the trees and paths alternating which
goes first, their CPU time (``time.process_time``) after a warm-up proof in
the same process (so that loading numba is left out):

* ``prove_cells`` — the uniform levels of cells on the hand at 0.85 θ̄,
  stopped by a budget of cells: the same cells on every tree and path, so
  cells per second compare the bounds' speed directly;
* ``prove_adaptive`` — the leak-directed refinement on the hand at 0.8 θ̄
  (one of the steps still ``unknown``), stopped by a proof deadline: the
  cells it classifies in that time (the work it gets through).

Usage: ``python benchmarks/cell_kernels.py --base REV [--repeats 2]
[--cells 2000000] [--seconds 60]``. Writes ``benchmarks/results/cell_kernels.json``.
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

#: The start of both proofs: the disk parallel to the palm on its axis [m].
START_HEIGHT = 0.06597133248418457
#: What one subprocess runs: one proof, as one JSON object on stdout.
_MEASURE = """
import json, sys, time
import numpy as np
from cageopt import kernels, load_problem
from cageopt.objects import Pose
from cageopt.proofs.adaptive import prove_adaptive
from cageopt.proofs.budget import clock
from cageopt.proofs.cells import default_resolution, prove_cells
kind, path, cells, seconds, theta, height = sys.argv[1:7]
kernels.use_compiled(path == "kernels")
problem = load_problem("problems/paper_disk.toml")
pose = Pose(np.array([0.0, 0.0, float(height)]))
resolution = default_resolution(problem)
theta = np.array(json.loads(theta))
def proof(cells, seconds):
    if kind == "cells":
        return prove_cells(problem, 0.85 * theta, pose, budget=cells, resolution=resolution)
    return prove_adaptive(problem, 0.8 * theta, pose, budget=10**9, resolution=resolution,
                          deadline=clock() + seconds)
proof(20_000, 2.0)  # warm: numba's machine code loaded, numpy's paths taken once
began = time.process_time()
done = proof(int(cells), float(seconds))
spent = time.process_time() - began
levels = done.details.levels
print(json.dumps({"verdict": done.verdict.value, "cells": done.details.visited,
                  "evaluated": sum(level.evaluated for level in levels), "cpu_s": spent}))
"""


def measured(tree: Path, kind: str, path: str, args: argparse.Namespace) -> dict[str, Any]:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", _MEASURE, kind, path, str(args.cells),
                           str(args.seconds), json.dumps(PAPER_THETA["disk"]),
                           repr(START_HEIGHT)], cwd=tree, env=env, check=True,
                          capture_output=True, text=True)
    return dict(json.loads(done.stdout))


def _cases(reference: Path) -> list[tuple[str, Path, str]]:
    return [("reference, kernels", reference, "kernels"), ("this tree, kernels", ROOT, "kernels"),
            ("this tree, numpy", ROOT, "numpy")]


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results.update(base=args.base, cells_budget=args.cells, seconds=args.seconds)
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {"cells": {}, "adaptive": {}}
    with tempfile.TemporaryDirectory() as folder:
        reference = Path(folder) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(reference), args.base],
                       cwd=ROOT, check=True, capture_output=True)
        try:
            for repeat in range(args.repeats):
                for kind in runs:
                    cases = _cases(reference)
                    for label, tree, path in cases if repeat % 2 == 0 else cases[::-1]:
                        runs[kind].setdefault(label, []).append(measured(tree, kind, path, args))
                        stop_if_interrupted()
                        print(f"repeat {repeat + 1}/{args.repeats}: {kind}, {label}",
                              file=sys.stderr, flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(reference)], cwd=ROOT,
                           check=False, capture_output=True)
    results["runs"] = runs
    summarise(results)


def summarise(results: dict[str, Any]) -> None:
    """Each proof's medians over its repeats, and the ratios of the rates; the
    uniform cells must be the same cells on every tree and path."""
    runs = results["runs"]
    uniform = {r["cells"] for done in runs["cells"].values() for r in done}
    if len(uniform) != 1:
        raise SystemExit(f"the uniform cells differ between trees or paths: {sorted(uniform)}")
    results["rows"] = rows = []
    for kind, labels in runs.items():
        for label, done in labels.items():
            rows.append({"proof": kind, "case": label,
                         "verdicts": sorted({r["verdict"] for r in done}),
                         **{key: statistics.median(r[key] for r in done)
                            for key in ("cells", "evaluated", "cpu_s")},
                         "evaluated_per_cpu_s": statistics.median(r["evaluated"] / r["cpu_s"]
                                                                  for r in done)})
    for kind in runs:
        rate = {r["case"]: r["evaluated_per_cpu_s"] for r in rows if r["proof"] == kind}
        results[f"{kind}_over_reference"] = rate["this tree, kernels"] / rate["reference, kernels"]
        results[f"{kind}_over_numpy"] = rate["this tree, kernels"] / rate["this tree, numpy"]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the reference tree's revision")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--cells", type=int, default=2_000_000)
    parser.add_argument("--seconds", type=float, default=60.0)
    run("cell_kernels", measure, parser)
