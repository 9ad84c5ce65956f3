"""Many small sweeps in one process: a new pool per sweep against one WorkerPool.

An outer loop over hand designs (or an optimiser over them) calls ``sweep()``
many times on small grids. With ``executor="process"`` every call boots its
own workers (about 0.5 s each on this machine) and builds its CasADi programs
again; a :class:`cageopt.sweep.WorkerPool` boots them once. Measured side by
side, in alternating order, with ``serial`` (no workers at all) alongside:
``--sweeps`` sweeps of 5 × 5 designs (sphere radius × palm side around the
paper's problem, each sweep another finger radius), 2 workers.

Usage: ``python benchmarks/small_sweeps.py [--sweeps 30] [--repeats 3]``.
Writes ``benchmarks/results/small_sweeps.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from typing import Any

import numpy as np
from _common import RESULTS, ROOT, write_results

from cageopt.sweep import WorkerPool, sweep

PROBLEM = ROOT / "problems" / "paper_sphere.toml"
WORKERS = 2


def grids(count: int) -> list[dict[str, Any]]:
    return [{"hand.palm_side": np.linspace(0.12, 0.16, 5),
             "object.radius": np.linspace(0.09, 0.13, 5),
             "hand.finger_radius": [float(radius)]}
            for radius in np.linspace(0.008, 0.012, count)]


def run_all(how: str, designs: list[dict[str, Any]]) -> tuple[float, list[Any]]:
    """Seconds for every sweep of ``designs`` one after the other, and the frames."""
    started = time.perf_counter()
    if how == "worker_pool":
        with WorkerPool(workers=WORKERS) as pool:
            frames = [sweep(PROBLEM, grid, executor=pool, progress=False) for grid in designs]
    else:
        frames = [sweep(PROBLEM, grid, executor=how, workers=WORKERS, progress=False)
                  for grid in designs]
    return time.perf_counter() - started, frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    designs = grids(args.sweeps)
    ways = ["process", "worker_pool", "serial"]
    times: dict[str, list[float]] = {way: [] for way in ways}
    reference: list[Any] | None = None
    same = True
    for repeat in range(args.repeats):
        for way in ways if repeat % 2 == 0 else ways[::-1]:
            seconds, frames = run_all(way, designs)
            times[way].append(seconds)
            if reference is None:
                reference = frames
            same = same and all(
                a["status"].tolist() == b["status"].tolist()
                and np.allclose(a["margin"], b["margin"], atol=1e-9, equal_nan=True)
                for a, b in zip(frames, reference, strict=True))
            print(f"[{repeat + 1}/{args.repeats}] {way:12s} {seconds:6.2f} s for "
                  f"{args.sweeps} sweeps of 25 designs (load {os.getloadavg()[0]:.1f})",
                  flush=True)
    medians = {way: statistics.median(v) for way, v in times.items()}
    ratios = {"process_over_worker_pool": medians["process"] / medians["worker_pool"],
              "serial_over_worker_pool": medians["serial"] / medians["worker_pool"]}
    print("medians: " + ", ".join(f"{k} {v:.2f} s" for k, v in medians.items()))
    print("ratios: " + ", ".join(f"{k} {v:.2f}" for k, v in ratios.items()))
    payload = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                           "load_average_1min_at_end": os.getloadavg()[0]},
               "sweeps": args.sweeps, "designs_per_sweep": 25, "workers": WORKERS,
               "times_s": times, "median_s": medians, "ratios": ratios,
               "same_rows": bool(same)}
    lines = ["# Many small sweeps: a new pool per sweep vs one WorkerPool", "",
             f"{args.sweeps} sweeps of 5 × 5 designs one after the other, {WORKERS} workers; "
             f"median of {args.repeats} interleaved repeats; machine: {os.cpu_count()} vCPUs "
             f"(1-min load {payload['machine']['load_average_1min_at_end']:.1f} at the end).",
             "", "| executor | total [s] | per sweep [s] |", "|---|---|---|"]
    lines += [f"| {way} | {medians[way]:.2f} | {medians[way] / args.sweeps:.3f} |"
              for way in ways]
    lines += ["", f"A new pool per sweep takes {ratios['process_over_worker_pool']:.1f}× the "
              f"time of one WorkerPool; serial takes {ratios['serial_over_worker_pool']:.1f}×. "
              f"Same rows from all three: {same}."]
    write_results("small_sweeps", payload, "\n".join(lines) + "\n")
    print(f"wrote {RESULTS / 'small_sweeps.json'} and .md")


if __name__ == "__main__":
    main()
