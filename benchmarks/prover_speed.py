"""The disk proof's speed, in one run: this tree against a reference tree, and
the ratios the prover is held to.

* ``certify`` of the optimiser's paper-disk cage with and without the proof,
  and of the paper's own disk θ̄ with it, in this tree and in a reference
  tree checked out beside it (each tree in its own subprocess, alternating
  which goes first; the fastest of the repeats, each the median of several
  calls after a warm-up, so that a process's one-off costs — the kernels'
  loading — are left out: they are measured apart, ``cold_s``);
* per proof (this tree): cells, cells per second, and the peak of Python's
  allocations during it (``tracemalloc``: numpy's arrays included), on the
  numpy path and on the compiled kernels;
* a 2-worker process-pool sweep of 100 disk designs (with their proofs)
  against one of 100 sphere designs, in pairs that alternate which goes first:
  designs per second, end to end and in the steady state (first chunk to
  last), and their ratios' medians over the pairs;
* the paper's RRT (``cageopt plan --method rrt``) on the paper's disk and
  sphere problems over 20 seeds: proven cages and the median time.

Times of one process's work (the certify calls, the proofs, the RRT runs)
are its CPU time (``time.process_time``): on a machine shared with other
work they measure the work, where wall time measures the other work too.
The sweeps, which run in parallel, are timed by the wall clock.

Usage: ``python benchmarks/prover_speed.py --base REV [--repeats 2] [--seeds 20]``.
Writes ``benchmarks/results/prover_speed.json``. Not a test: the numbers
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
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

#: What one subprocess runs: one JSON object of seconds by case on stdout.
_MEASURE = """
import json, sys, time
began = time.perf_counter()
from cageopt import certify, load_problem
from cageopt.synthesis import synthesize
problem = load_problem(sys.argv[1])
paper = json.loads(sys.argv[2])
cage = synthesize(problem, starts=8, seed=0)  # the optimiser's cage
def median(call, count):
    times = []
    for _ in range(count):
        t = time.process_time()
        result = call()
        times.append(time.process_time() - t)
    return sorted(times)[len(times) // 2], result.status.value
cold = time.process_time()
certify(problem, paper)  # the first proof of the process (loads what it needs)
cold = time.process_time() - cold
out = {"cold_s": [cold, ""], "synthesis_process_s": [time.perf_counter() - began, ""]}
out["certify optimiser prove=False"] = median(
    lambda: certify(problem, cage.theta, cage.object_pose, prove=False), 50)
out["certify optimiser prove=True"] = median(
    lambda: certify(problem, cage.theta, cage.object_pose), 10)
out["certify paper prove=True"] = median(lambda: certify(problem, paper), 3)
print(json.dumps(out))
"""


def measured(tree: Path) -> dict[str, list[Any]]:
    env = {**os.environ, "PYTHONPATH": str(tree), "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, "-c", _MEASURE,
                           str(ROOT / "problems" / "paper_disk.toml"),
                           json.dumps(PAPER_THETA["disk"])], cwd=tree, env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout)


def trees(base: str, repeats: int) -> dict[str, Any]:
    """Both trees' cases, the fastest repeat of each, and the ratios."""
    runs: dict[str, list[dict[str, list[Any]]]] = {"base": [], "new": []}
    with tempfile.TemporaryDirectory() as folder:
        reference = Path(folder) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(reference), base], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            for repeat in range(repeats):
                order = [("base", reference), ("new", ROOT)]
                for label, tree in order if repeat % 2 == 0 else order[::-1]:
                    runs[label].append(measured(tree))
                    stop_if_interrupted()
                    print(f"repeat {repeat + 1}/{repeats}: {label} done", file=sys.stderr,
                          flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(reference)], cwd=ROOT,
                           check=False, capture_output=True)
    best = {label: {case: min(r[case][0] for r in runs[label]) for case in runs[label][0]}
            for label in runs}
    verdicts = {label: {case: runs[label][0][case][1] for case in runs[label][0]}
                for label in runs}
    with_proof, without = "certify optimiser prove=True", "certify optimiser prove=False"
    return {"runs": runs, "best": best, "verdicts": verdicts,
            "optimiser_ratio": {label: best[label][with_proof] / best[label][without]
                                for label in best},
            "paper_speedup": best["base"]["certify paper prove=True"]
            / best["new"]["certify paper prove=True"]}


def proofs() -> list[dict[str, Any]]:
    """Cells, cells/s and peak allocations of the centre flood (this tree), on
    the numpy path and on the compiled kernels, each after a warm-up."""
    import tracemalloc

    from cageopt import certify, kernels, load_problem
    from cageopt.proofs import prove_disk_cage
    from cageopt.synthesis import synthesize

    problem = load_problem(ROOT / "problems" / "paper_disk.toml")
    cage = synthesize(problem, starts=8, seed=0)
    paper = np.array(PAPER_THETA["disk"])
    rows = []
    for path in ("numpy", "kernels"):
        kernels.use_compiled(path == "kernels")
        for name, theta, pose in (("optimiser", cage.theta, cage.object_pose),
                                  ("paper", paper,
                                   certify(problem, paper, prove=False).object_pose)):
            prove_disk_cage(problem, theta, pose)  # warm
            began = time.process_time()
            proof = prove_disk_cage(problem, theta, pose)
            seconds = time.process_time() - began
            tracemalloc.start()
            prove_disk_cage(problem, theta, pose)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            rows.append({"cage": name, "path": path, "verdict": proof.verdict.value,
                         "cells": proof.details.cells, "cubes": proof.details.cubes,
                         "seconds": seconds, "cells_per_s": proof.details.cells / seconds,
                         "peak_bytes": peak})
            stop_if_interrupted()
    kernels.use_compiled(None)
    return rows


def timed_sweep(shape: str, grid: dict[str, Any]) -> dict[str, Any]:
    """One 2-worker process-pool sweep of the paper's ``shape`` problem."""
    from cageopt.sweep import sweep

    stamps: list[tuple[float, int]] = []
    began = time.perf_counter()

    def tick(done: int, total: int) -> None:
        stamps.append((time.perf_counter() - began, done))

    frame = sweep(ROOT / "problems" / f"paper_{shape}.toml", grid, executor="process",
                  workers=2, progress=tick)
    wall = time.perf_counter() - began
    (first, done_first), (last, done_last) = stamps[0], stamps[-1]
    return {"designs": len(frame), "caged": int(frame["caged"].sum()), "wall_s": wall,
            "designs_per_s": len(frame) / wall,
            "steady_designs_per_s": (done_last - done_first) / max(last - first, 1e-9),
            "statuses": frame["status"].value_counts().to_dict()}


def sweeps(size_disk: int, size_sphere: int, pairs: int) -> dict[str, Any]:
    """2-worker process-pool sweeps of disk and sphere designs, ``pairs`` times,
    the shape that goes first alternating (the first sweep of a process loads
    what the second finds loaded); the ratios are the medians of the pairs'."""
    grids = {"disk": {"hand.palm_side": np.linspace(0.10, 0.13, size_disk),
                      "object.radius": np.linspace(0.09, 0.11, size_disk)},
             "sphere": {"hand.palm_side": np.linspace(0.10, 0.18, size_sphere),
                        "object.radius": np.linspace(0.08, 0.14, size_sphere)}}
    runs: list[dict[str, Any]] = []
    for pair in range(pairs):
        order = ("disk", "sphere") if pair % 2 == 0 else ("sphere", "disk")
        run_pair: dict[str, Any] = {"first": order[0]}
        for shape in order:
            run_pair[shape] = timed_sweep(shape, grids[shape])
            print(f"sweep {shape} (pair {pair}): "
                  f"{run_pair[shape]['designs_per_s']:.2f} designs/s", file=sys.stderr)
            stop_if_interrupted()
        for key, rate in (("disk_over_sphere", "designs_per_s"),
                          ("disk_over_sphere_steady", "steady_designs_per_s")):
            run_pair[key] = run_pair["disk"][rate] / run_pair["sphere"][rate]
        runs.append(run_pair)
    out: dict[str, Any] = {"pairs": runs, "disk": runs[0]["disk"], "sphere": runs[0]["sphere"]}
    for key in ("disk_over_sphere", "disk_over_sphere_steady"):
        out[key] = statistics.median(r[key] for r in runs)
    return out


def rrts(seeds: int) -> dict[str, Any]:
    """The paper's RRT on the paper's disk and sphere, ``seeds`` seeds each."""
    from cageopt import load_problem
    from cageopt.planners.result import PlanStatus
    from cageopt.planners.rrt import RRTOptions, rrt

    out: dict[str, Any] = {}
    for shape in ("disk", "sphere"):
        problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
        rows = []
        for seed in range(seeds):
            began, cpu = time.perf_counter(), time.process_time()
            result = rrt(problem, seed=seed, options=RRTOptions(time_limit=60.0))
            rows.append({"seed": seed, "status": result.status.value,
                         "time_s": time.process_time() - cpu,
                         "wall_s": time.perf_counter() - began,
                         "certify_calls": result.stats.certify_calls,
                         "proofs": result.stats.proofs,
                         "proofs_skipped": result.stats.proofs_skipped})
            stop_if_interrupted()
            print(f"rrt {shape} seed {seed}: {rows[-1]['status']} "
                  f"{rows[-1]['time_s']:.2f} s", file=sys.stderr, flush=True)
        out[shape] = {"runs": rows,
                      "caged": sum(r["status"] == PlanStatus.CAGED.value for r in rows),
                      "median_s": statistics.median(r["time_s"] for r in rows),
                      "median_wall_s": statistics.median(r["wall_s"] for r in rows)}
    out["disk_over_sphere_median"] = out["disk"]["median_s"] / out["sphere"]["median_s"]
    return out


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["base"] = subprocess.run(["git", "rev-parse", args.base], cwd=ROOT, check=True,
                                     capture_output=True, text=True).stdout.strip()
    results["trees"] = trees(results["base"], args.repeats)
    results["proofs"] = proofs()
    results["sweeps"] = sweeps(args.disk_grid, args.sphere_grid, args.sweep_pairs)
    results["rrt"] = rrts(args.seeds)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", required=True, help="the reference commit")
    parser.add_argument("--repeats", type=int, default=2, help="runs of each tree")
    parser.add_argument("--seeds", type=int, default=20, help="RRT seeds per problem")
    parser.add_argument("--disk-grid", type=int, default=10, help="disk designs per axis")
    parser.add_argument("--sphere-grid", type=int, default=10, help="sphere designs per axis")
    parser.add_argument("--sweep-pairs", type=int, default=4,
                        help="disk and sphere sweeps, alternating which goes first")
    run("prover_speed", measure, parser)
