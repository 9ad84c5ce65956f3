"""1 → 2 worker scaling of a sweep, against the machine's own scaling on the same work.

A sweep cannot scale better than the machine: on a shared 2-vCPU VM two busy
processes do not get twice the work done of one (the neighbours' load, shared
caches, the hypervisor). So every round measures, side by side:

* **ideal** — the sweep's own chunks (same designs, same cut, same
  :func:`cageopt.sweep.run.solve_chunk`) solved by 1, then 2, plain processes that
  pull chunk numbers from a shared queue: the pool's dynamic balancing with no
  sweep machinery at all. Timed after the processes have booted and built
  their program (a barrier starts the clock), the slower process's time;
* **sweep** — ``sweep(..., executor="process", workers=1)`` and ``workers=2``,
  end to end (worker start-up and the design checks included) and in the
  steady state (first finished chunk to last).

and reports, per round and as the median over rounds, the 2/1 ratios and the
sweep's share of the ideal (sweep ratio / ideal ratio; 1.0 = the sweep loses
nothing to its machinery). The order of the four measurements alternates
between rounds, so a drifting load favours none.

Usage: ``python benchmarks/sweep_scaling.py [--size 48] [--rounds 7]``.
Writes ``benchmarks/results/sweep_scaling.json``.
"""

from __future__ import annotations

import argparse
import inspect
import multiprocessing
import os
import statistics
import sys
import time
from typing import Any

from _common import ignore_sigint, run
from sweep_throughput import PROBLEM, grid, timed_sweep

from cageopt.problem import load_problem
from cageopt.sweep.executors import WORKER_ENVIRONMENT
from cageopt.sweep.grid import expand, neighbour_order
from cageopt.sweep.run import check_solvable, chunk_tasks, sweep

#: ``sweep()``'s own defaults, which the ideal's chunks must share.
_DEFAULTS = {name: p.default for name, p in inspect.signature(sweep).parameters.items()}
SETTINGS = {name: _DEFAULTS[name] for name in ("starts", "warm_starts", "seed", "polish",
                                               "solver")}
CHUNK_SIZE, RETRIES = _DEFAULTS["chunk_size"], _DEFAULTS["retries"]


def sweep_tasks(size: int) -> list[dict[str, Any]]:
    """The chunks ``sweep(PROBLEM, grid(size))`` solves, cut as it cuts them."""
    designs = expand(load_problem(PROBLEM), grid(size), SETTINGS, check=check_solvable)
    return chunk_tasks(neighbour_order(designs), SETTINGS, CHUNK_SIZE, RETRIES)


def _ideal_worker(tasks: list[dict[str, Any]], queue: Any, barrier: Any, times: Any) -> None:
    ignore_sigint()
    from cageopt.sweep.run import solve_chunk
    from cageopt.synthesis import synthesize

    synthesize(load_problem(PROBLEM), starts=1)  # import and build before the clock
    barrier.wait()
    started = time.perf_counter()
    while (index := queue.get()) is not None:
        solve_chunk(tasks[index])
    times.put(time.perf_counter() - started)


def ideal(tasks: list[dict[str, Any]], processes: int) -> float:
    """Seconds for ``processes`` plain processes to solve ``tasks`` (after boot)."""
    context = multiprocessing.get_context("spawn")
    queue, times = context.Queue(), context.Queue()
    for index in range(len(tasks)):
        queue.put(index)
    for _ in range(processes):
        queue.put(None)
    barrier = context.Barrier(processes)
    saved = dict(os.environ)
    os.environ.update({k: v for k, v in WORKER_ENVIRONMENT.items() if k not in os.environ})
    try:  # the same environment as the sweep's pool workers
        # daemons: on Ctrl-C the parent exits without waiting for them
        workers = [context.Process(target=_ideal_worker, args=(tasks, queue, barrier, times),
                                   daemon=True) for _ in range(processes)]
        for worker in workers:
            worker.start()
    finally:
        os.environ.clear()
        os.environ.update(saved)
    elapsed = max(times.get() for _ in workers)
    for worker in workers:
        worker.join()
    return elapsed


def one_round(tasks: list[dict[str, Any]], size: int, reverse: bool) -> dict[str, Any]:
    steps = [("ideal", 1), ("ideal", 2), ("sweep", 1), ("sweep", 2)]
    measured: dict[str, Any] = {"load_before": os.getloadavg()[0]}
    for kind, workers in reversed(steps) if reverse else steps:
        if kind == "ideal":
            measured[f"ideal_{workers}_s"] = ideal(tasks, workers)
        else:
            result = timed_sweep("process", workers, size)
            measured[f"sweep_{workers}_s"] = result["wall_s"]
            measured[f"sweep_{workers}_steady_per_s"] = result["steady_designs_per_s"]
    measured["ideal_2_over_1"] = measured["ideal_1_s"] / measured["ideal_2_s"]
    measured["sweep_2_over_1"] = measured["sweep_1_s"] / measured["sweep_2_s"]
    measured["sweep_2_over_1_steady"] = (measured["sweep_2_steady_per_s"]
                                         / measured["sweep_1_steady_per_s"])
    measured["sweep_share_of_ideal"] = measured["sweep_2_over_1"] / measured["ideal_2_over_1"]
    measured["steady_share_of_ideal"] = (measured["sweep_2_over_1_steady"]
                                         / measured["ideal_2_over_1"])
    return measured


RATIOS = ("ideal_2_over_1", "sweep_2_over_1", "sweep_2_over_1_steady", "sweep_share_of_ideal",
          "steady_share_of_ideal")


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    tasks = sweep_tasks(args.size)
    results.update({"grid": {k: [float(v[0]), float(v[-1]), len(v)]
                             for k, v in grid(args.size).items()},
                    "designs": sum(len(t["designs"]) for t in tasks), "chunks": len(tasks)})
    rounds: list[dict[str, Any]] = results.setdefault("rounds", [])
    try:
        for k in range(args.rounds):
            measured = one_round(tasks, args.size, reverse=k % 2 == 1)
            rounds.append(measured)
            print(f"[{k + 1}/{args.rounds}] ideal {measured['ideal_1_s']:.2f} → "
                  f"{measured['ideal_2_s']:.2f} s ({measured['ideal_2_over_1']:.2f}×); sweep "
                  f"{measured['sweep_1_s']:.2f} → {measured['sweep_2_s']:.2f} s "
                  f"({measured['sweep_2_over_1']:.2f}×, steady "
                  f"{measured['sweep_2_over_1_steady']:.2f}×); share of ideal "
                  f"{measured['sweep_share_of_ideal']:.2f} (steady "
                  f"{measured['steady_share_of_ideal']:.2f})", file=sys.stderr, flush=True)
    finally:
        if rounds:
            results["medians"] = {name: statistics.median(r[name] for r in rounds)
                                  for name in RATIOS}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=48, help="grid points per field")
    parser.add_argument("--rounds", type=int, default=7)
    run("sweep_scaling", measure, parser)
