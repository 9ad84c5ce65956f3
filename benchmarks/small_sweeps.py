"""Many small sweeps in one process: a new pool per sweep against one WorkerPool.

An outer loop over hand designs (or an optimiser over them) calls ``sweep()``
many times on small grids. With ``executor="process"`` every call boots its
own workers (about half a second) and builds its CasADi programs
again; a :class:`cageopt.sweep.WorkerPool` boots them once. Measured side by
side, in alternating order, with ``serial`` (no workers at all) alongside:
``--sweeps`` sweeps of 5 × 5 designs (sphere radius × palm side around the
paper's problem, each sweep another finger radius), 2 workers.

Usage: ``python benchmarks/small_sweeps.py [--sweeps 30] [--repeats 3]``.
Writes ``benchmarks/results/small_sweeps.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

import numpy as np
from _common import ROOT, run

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


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    designs = grids(args.sweeps)
    ways = ["process", "worker_pool", "serial"]
    results.update({"sweeps": args.sweeps, "designs_per_sweep": 25, "workers": WORKERS})
    times: dict[str, list[float]] = results.setdefault("times_s", {way: [] for way in ways})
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
                  f"{args.sweeps} sweeps of 25 designs", file=sys.stderr, flush=True)
    medians = {way: statistics.median(v) for way, v in times.items()}
    results.update({"median_s": medians, "same_rows": bool(same), "ratios": {
        "process_over_worker_pool": medians["process"] / medians["worker_pool"],
        "serial_over_worker_pool": medians["serial"] / medians["worker_pool"]}})


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweeps", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=3)
    run("small_sweeps", measure, parser)
