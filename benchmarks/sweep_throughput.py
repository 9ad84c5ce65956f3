"""Sweep throughput on the paper's sphere problem: 1 and 2 workers, pool and Dask.

Measures, in one run and side by side, on one grid of designs around the
paper's sphere problem (palm side × sphere radius, mostly caged):

* designs/s and certified (caged) designs/s, end to end (pool or cluster
  start-up included) for the local process pool and a local Dask cluster with
  1 and 2 workers, and serial in-process; the same on an already running local
  Dask cluster (``dask-client``); the 1 → 2 worker scaling, end to end and in
  the steady state (from the first finished chunk to the last, which leaves
  out the start-up: worker processes booting, designs being checked);
* the default solver (SQP, IPOPT as fallback) against IPOPT alone, 2 workers;
* the warm-start policy: every design of the sweep against a standalone
  ``synthesize(starts=8)`` of it (status and margin);
* where the time of one design goes: NLP solves, polish, certificate,
  and the rest (formulation, sweep bookkeeping) for a cold and a warm design.

Usage: ``python benchmarks/sweep_throughput.py [--size 48] [--repeats 2] [--skip-policy]``.
Writes ``benchmarks/results/sweep_throughput.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt.problem import load_problem, problem_from_dict
from cageopt.sweep import sweep
from cageopt.synthesis import synthesize

PROBLEM = ROOT / "problems" / "paper_sphere.toml"
TARGET = 100.0  # certified designs/s with 2 workers: the target


def grid(size: int) -> dict[str, Any]:
    return {"hand.palm_side": np.linspace(0.10, 0.18, size),
            "object.radius": np.linspace(0.08, 0.14, size)}


def _import_cageopt() -> None:
    import cageopt.sweep  # noqa: F401


def timed_sweep(executor: str, workers: int | None, size: int, out: Path | None = None,
        polish: bool = True, solver: str = "auto") -> dict[str, Any]:
    """One timed sweep. ``dask-client``: a local cluster started (and its workers
    importing cageopt) before the clock starts — a user's running cluster."""
    stamps: list[tuple[float, int]] = []  # (time since start [s], designs done)
    started = time.perf_counter()

    def tick(done: int, total: int) -> None:
        stamps.append((time.perf_counter() - started, done))

    if executor != "dask-client":
        frame = sweep(PROBLEM, grid(size), executor=executor, workers=workers,
                      progress=tick, out=out, polish=polish, solver=solver)
        wall = time.perf_counter() - started
    else:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            client.run(_import_cageopt)
            started = time.perf_counter()
            frame = sweep(PROBLEM, grid(size), executor=client, progress=tick, out=out,
                          polish=polish, solver=solver)
            wall = time.perf_counter() - started
    caged = int(frame["caged"].sum())
    (first, done_first), (last, done_last) = stamps[0], stamps[-1]
    return {"executor": executor, "workers": workers or 1, "polish": polish,
            "solver": solver, "designs": len(frame),
            "first_chunk_s": first,
            "steady_designs_per_s": (done_last - done_first) / max(last - first, 1e-9),
            "caged": caged, "errors": int((frame["status"] == "error").sum()),
            "wall_s": wall, "designs_per_s": len(frame) / wall, "certified_per_s": caged / wall,
            "design_time_s_sum": float(frame["time_s"].sum()),
            "warm_fraction": float(frame["warm"].mean()),
            "frame": frame}


def policy(frame: Any) -> dict[str, Any]:
    """The sweep's rows against a cold standalone synthesis of every design."""
    base = load_problem(PROBLEM).to_dict()
    mismatched, worst, standalone = [], 0.0, 0.0
    for _, row in frame.iterrows():
        data = {**base, "hand": {**base["hand"], "palm_side": float(row["hand.palm_side"])},
                "object": {**base["object"], "radius": float(row["object.radius"])}}
        started = time.perf_counter()
        alone = synthesize(problem_from_dict(data), starts=8)
        standalone += time.perf_counter() - started
        gap = abs(alone.margin - row["margin"]) if alone.caged and row["caged"] else 0.0
        worst = max(worst, gap)
        if alone.status.value != row["status"] or gap > 1e-6:
            mismatched.append({"palm_side": row["hand.palm_side"], "radius": row["object.radius"],
                               "sweep": [row["status"], row["margin"]],
                               "alone": [alone.status.value, alone.margin]})
    return {"designs": len(frame), "mismatches": len(mismatched), "worst_margin_gap_m": worst,
            "examples": mismatched[:5], "standalone_s": standalone,
            "sweep_design_time_s": float(frame["time_s"].sum())}


def profile(repeats: int = 30) -> dict[str, Any]:
    """Median time split of a cold (starts=8) and a warm design (the warm start
    alone, as the sweep does by default), the variants interleaved so that the
    neighbours' load hits all alike."""
    problem = load_problem(PROBLEM)
    data = problem.to_dict()
    data["hand"]["palm_side"] = 0.13
    neighbour = problem_from_dict(data)
    synthesize(problem, starts=1)  # build the program outside the timing
    warm_from = synthesize(problem, starts=8)
    warm = (warm_from.theta, warm_from.object_pose)
    calls = {"cold": lambda: synthesize(neighbour, starts=8),
             "warm": lambda: synthesize(neighbour, starts=0, warm_start=warm),
             "warm_no_polish": lambda: synthesize(neighbour, starts=0, polish=False,
                                                  warm_start=warm)}
    keys = ("total", "solves", "polish", "certify", "other", "warm_start_solve")
    parts: dict[str, dict[str, list[float]]] = {n: {k: [] for k in keys} for n in calls}
    solves_per: dict[str, int] = {}
    for _ in range(repeats):
        for name, call in calls.items():
            result = call()
            solves = sum(s.time_s for s in result.starts)
            polish = result.polish.time_s if result.polish else 0.0
            certify = result.certificate.time_s if result.certificate else 0.0
            record = parts[name]
            record["total"].append(result.time_s)
            record["solves"].append(solves)
            record["polish"].append(polish)
            record["certify"].append(certify)
            record["other"].append(result.time_s - solves - polish - certify)
            record["warm_start_solve"].append(sum(s.time_s for s in result.starts
                                                  if s.index == -1))
            solves_per[name] = len(result.starts) + (result.polish is not None)
    split: dict[str, Any] = {}
    for name in calls:
        split[name] = {k: statistics.median(v) for k, v in parts[name].items()}
        split[name]["nlp_solves"] = solves_per[name]
    return split


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["grid"] = {k: [float(v[0]), float(v[-1]), len(v)] for k, v in grid(args.size).items()}
    results["target_certified_per_s_2_workers"] = TARGET
    configs = (("serial", None, True, "auto"), ("process", 1, True, "auto"),
               ("process", 2, True, "auto"), ("dask", 1, True, "auto"),
               ("dask", 2, True, "auto"), ("dask-client", 1, True, "auto"),
               ("dask-client", 2, True, "auto"), ("process", 2, False, "auto"),
               ("process", 2, True, "ipopt"))
    trials: dict[tuple[str, int | None, bool, str], list[dict[str, Any]]] = {
        c: [] for c in configs}
    with tempfile.TemporaryDirectory() as scratch:
        # Interleaved repeats, best of N: the machine is shared, so a slow run
        # measures the neighbours, not the sweep.
        for repeat in range(args.repeats):
            for executor, workers, polish, solver in configs:
                load = os.getloadavg()[0]
                result = timed_sweep(executor, workers, args.size, polish=polish, solver=solver,
                             out=Path(scratch) / f"{executor}{workers}{polish}{solver}{repeat}")
                stop_if_interrupted()
                result["load_before"] = load
                trials[(executor, workers, polish, solver)].append(result)
                print(f"[{repeat + 1}/{args.repeats}] {executor:8s} workers={result['workers']} "
                      f"polish={polish} solver={solver}: {result['designs']} designs in "
                      f"{result['wall_s']:.1f} s = {result['designs_per_s']:.1f} designs/s, "
                      f"{result['certified_per_s']:.1f} certified/s, steady "
                      f"{result['steady_designs_per_s']:.1f}/s (load {load:.1f})",
                      file=sys.stderr, flush=True)
    runs = []
    for config in configs:
        best = min(trials[config], key=lambda r: r["wall_s"])
        best["wall_s_all"] = [r["wall_s"] for r in trials[config]]
        best["designs_per_s_median"] = statistics.median(
            r["designs_per_s"] for r in trials[config])
        best["steady_designs_per_s_median"] = statistics.median(
            r["steady_designs_per_s"] for r in trials[config])
        runs.append(best)
    by = {(r["executor"], r["workers"]): r for r in runs
          if r["polish"] and r["solver"] == "auto"}
    reference = by[("process", 2)]["frame"]
    same = all(np.allclose(r["frame"]["margin"], reference["margin"], atol=1e-9,
                           equal_nan=True) for r in by.values())
    unpolished = next(r for r in runs if not r["polish"])
    by_ipopt = next(r for r in runs if r["solver"] == "ipopt")
    ratios = {
        "pool_2_over_1": by[("process", 2)]["designs_per_s"] / by[("process", 1)]["designs_per_s"],
        "pool_2_over_1_steady": by[("process", 2)]["steady_designs_per_s"]
        / by[("process", 1)]["steady_designs_per_s"],
        "running_dask_2_over_1_steady": by[("dask-client", 2)]["steady_designs_per_s"]
        / by[("dask-client", 1)]["steady_designs_per_s"],
        "dask_2_over_1": by[("dask", 2)]["designs_per_s"] / by[("dask", 1)]["designs_per_s"],
        "dask_over_pool_2": by[("dask", 2)]["designs_per_s"]
        / by[("process", 2)]["designs_per_s"],
        "running_dask_2_over_1": by[("dask-client", 2)]["designs_per_s"]
        / by[("dask-client", 1)]["designs_per_s"],
        "running_dask_over_pool_2": by[("dask-client", 2)]["designs_per_s"]
        / by[("process", 2)]["designs_per_s"],
        "pool_2_over_serial": by[("process", 2)]["designs_per_s"]
        / by[("serial", 1)]["designs_per_s"],
        "certified_2_workers_over_target": by[("process", 2)]["certified_per_s"] / TARGET,
        "no_polish_over_polish_pool_2": unpolished["designs_per_s"]
        / by[("process", 2)]["designs_per_s"],
        "default_over_ipopt_alone_pool_2": by[("process", 2)]["designs_per_s"]
        / by_ipopt["designs_per_s"],
    }
    results.update({"runs": [{k: v for k, v in r.items() if k != "frame"} for r in runs],
                    "same_rows_all_executors": bool(same), "ratios": ratios})
    results["profile_one_design_s"] = profile()
    results["warm_policy"] = None if args.skip_policy else policy(by[("serial", 1)]["frame"])


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=48, help="grid points per field")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved repeats (best of)")
    parser.add_argument("--skip-policy", action="store_true")
    run("sweep_throughput", measure, parser)
