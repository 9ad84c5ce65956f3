"""Why a Dask worker spends more time per design than a pool worker.

One worker each, already running (start-up excluded), the same sweep of the
paper's sphere on each, interleaved over the repeats:

* ``pool`` — a warm :class:`cageopt.sweep.WorkerPool`;
* ``pool + MALLOC_TRIM_THRESHOLD_=65536`` — the same, its worker given the
  variable Dask's nanny sets in every worker;
* ``dask (Dask's defaults)`` — a local cluster, one process, one thread;
* ``dask, profiler off`` — the same without Dask's 10 ms sampling profiler;
* ``dask, cageopt's settings`` — with :data:`DASK_WORKER_CONFIG`, as a sweep
  with ``executor="dask"`` starts its own cluster.

Reported (medians over the repeats): the sum of the designs' own times
(``time_s``, measured inside the worker), and the CPU time (user, of which
system) of the worker process. CPU time hardly depends on the machine's
load; the design times do. The clusters with cageopt's settings start first:
a nanny writes its variables into this process's environment, which later
workers would inherit.

Usage: ``python benchmarks/dask_overhead.py [--size 20] [--repeats 5]``.
Writes ``benchmarks/results/dask_overhead.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
from typing import Any

import numpy as np
import psutil
from _common import ROOT, run, stop_if_interrupted

PROBLEM = ROOT / "problems" / "paper_sphere.toml"


def grid(size: int) -> dict[str, Any]:
    return {"hand.palm_side": np.linspace(0.10, 0.18, size),
            "object.radius": np.linspace(0.08, 0.14, size)}


def _children() -> dict[int, psutil.Process]:
    return {p.pid: p for p in psutil.Process().children(recursive=True)}


def _cpu(processes: list[psutil.Process]) -> tuple[float, float]:
    times = [p.cpu_times() for p in processes]
    return sum(t.user + t.system for t in times), sum(t.system for t in times)


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:

    import dask
    from distributed import Client, LocalCluster

    from cageopt.sweep import WorkerPool, sweep
    from cageopt.sweep.cluster import DASK_WORKER_CONFIG

    executors: dict[str, tuple[Any, list[psutil.Process]]] = {}
    closers: list[Any] = []

    def started(name: str, make: Any) -> None:
        before = set(_children())
        executor = make()
        sweep(PROBLEM, grid(3), executor=executor, progress=False)  # boots, builds its program
        executors[name] = (executor, [p for pid, p in _children().items() if pid not in before])

    def cluster(config: dict[str, Any]) -> Any:
        with dask.config.set(config):
            local = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                 dashboard_address=None)
        client = Client(local)
        closers.extend([client, local])
        return client

    def pool(environment: dict[str, str]) -> WorkerPool:
        saved = {k: os.environ.get(k) for k in environment}
        os.environ.update(environment)
        try:
            workers = WorkerPool(workers=1)
            sweep(PROBLEM, grid(2), executor=workers, progress=False)
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
        closers.append(workers)
        return workers

    try:
        started("dask, cageopt's settings", lambda: cluster(DASK_WORKER_CONFIG))
        started("pool", lambda: pool({}))
        started("pool + MALLOC_TRIM_THRESHOLD_=65536",
                lambda: pool({"MALLOC_TRIM_THRESHOLD_": "65536"}))
        started("dask (Dask's defaults)", lambda: cluster({}))
        started("dask, profiler off",
                lambda: cluster({"distributed.worker.profile.enabled": False}))
        results["repeats"] = args.repeats
        runs: dict[str, list[dict[str, float]]] = results.setdefault(
            "runs", {name: [] for name in executors})
        for _ in range(args.repeats):
            for name, (executor, processes) in executors.items():
                cpu0, sys0 = _cpu(processes)
                frame = sweep(PROBLEM, grid(args.size), executor=executor, progress=False)
                cpu1, sys1 = _cpu(processes)
                stop_if_interrupted()
                runs[name].append({"designs": len(frame), "caged": int(frame["caged"].sum()),
                                   "design_time_s_sum": float(frame["time_s"].sum()),
                                   "worker_cpu_s": cpu1 - cpu0, "worker_sys_s": sys1 - sys0})
    finally:
        for item in reversed(closers):
            item.close()
    base = statistics.median(r["design_time_s_sum"] for r in runs["pool"])
    base_cpu = statistics.median(r["worker_cpu_s"] for r in runs["pool"])
    rows = results.setdefault("rows", [])
    for name, done in runs.items():
        design, cpu, system = (statistics.median(r[k] for r in done)
                               for k in ("design_time_s_sum", "worker_cpu_s", "worker_sys_s"))
        rows.append({"executor": name, "designs": done[0]["designs"], "design_time_s_sum": design,
                     "design_time_over_pool": design / base, "worker_cpu_s": cpu,
                     "worker_cpu_over_pool": cpu / base_cpu, "worker_sys_s": system})


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=5)
    run("dask_overhead", measure, parser)
