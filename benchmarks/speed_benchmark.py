"""Speed to answer: synthesis in single solves, certify, sweeps.

Measured in one run, side by side:

* synthesis on each paper problem against one SQP solve from a good start
  (the joint-limit midpoint, start 0): the median time of each, their ratio
  ("synthesis costs N single solves"), the solves it ran and its margin, for
  the default strategy ("fast") and every start solved ("exhaustive") side
  by side. The disk's certificate includes the centre-flood proof, timed
  separately: its synthesis is also timed with the proof's verdict for that
  configuration computed once beforehand and looked up (the same verdict; the
  rest of the synthesis unchanged);
* ``certify`` with the pose given (the synthesised cage) on each paper
  problem, and for the ring with the pose free (placement scan);
* a sphere sweep of 200 designs on a warm 2-worker ``WorkerPool`` (the
  default, and with ``polish=False``) against the same designs as one-design
  calls, one after the other in this process: ``synthesize`` of each design
  (what a loop without sweeps does; default strategy and "exhaustive"), and
  ``sweep`` of a one-design grid through the same warm pool; with the number
  of designs whose sweep status or margin differs from the one-design call.
  These run in rounds, in turn, the best round of each kept.

Timings are medians of interleaved repeats; the 1-min load and the CPU model
are printed with them. On a shared machine wall time punishes the longer
operation (it is preempted more often), so the in-process measures are CPU
time of this process (``time.process_time``; every one is single-threaded),
with wall time beside them; the sweep measures are wall time (its work runs in
worker processes). Usage: ``python benchmarks/speed_benchmark.py
[--repeats 20] [--designs 200]``. Writes ``benchmarks/results/speed.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from _common import ROOT, disk_proofs_memoised, run, stop_if_interrupted

from cageopt import certify, load_problem
from cageopt.formulation import formulate
from cageopt.nlp import cage_program
from cageopt.problem import problem_from_dict
from cageopt.synthesis import synthesize

STRATEGIES = ("fast", "exhaustive")
#: Rounds of the sweep measures (the best of each is kept).
ROUNDS = 3


def median_ms(times: list[float]) -> float:
    return 1e3 * statistics.median(times)


def synthesis_rows(repeats: int) -> list[dict[str, Any]]:
    rows = []
    for shape in ("sphere", "disk", "ring"):
        problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
        formulation = formulate(problem)
        program = cage_program(problem.object.shape, problem.hand.fingers, problem.hand.links)
        lower, upper = formulation.theta_bounds
        for strategy in STRATEGIES:
            synthesize(problem, strategy=strategy)  # build and warm the program once
        single, certs, unproven, free = [], [], [], []
        synth: dict[str, list[float]] = {s: [] for s in STRATEGIES}
        synth_wall: dict[str, list[float]] = {s: [] for s in STRATEGIES}
        no_proof: dict[str, list[float]] = {s: [] for s in STRATEGIES}
        proofs: dict[tuple[Any, ...], Any] = {}
        with disk_proofs_memoised(proofs):
            for strategy in STRATEGIES:
                synthesize(problem, strategy=strategy)  # proves once, outside the timing
        results: dict[str, Any] = {}
        clock = time.process_time
        for _ in range(repeats):  # interleaved: every measure sees the same load
            started = clock()
            program.solve(formulation.parameters, 0.5 * (lower + upper),
                          formulation.placement_guess, formulation.theta_bounds,
                          formulation.placement_bounds, "sqp")
            single.append(clock() - started)
            for strategy in STRATEGIES:
                started, wall = clock(), time.perf_counter()
                results[strategy] = synthesize(problem, strategy=strategy)
                stop_if_interrupted()
                synth[strategy].append(clock() - started)
                synth_wall[strategy].append(time.perf_counter() - wall)
                if shape == "disk":
                    with disk_proofs_memoised(proofs):
                        started = clock()
                        synthesize(problem, strategy=strategy)
                        no_proof[strategy].append(clock() - started)
                else:
                    no_proof[strategy].append(synth[strategy][-1])
            result = results["fast"]
            for repeat in range(10):  # the disk's proof (0.5 s) once per repeat
                if shape != "disk" or repeat == 0:
                    started = clock()
                    certify(problem, result.theta, result.object_pose)
                    certs.append(clock() - started)
                started = clock()
                certify(problem, result.theta, result.object_pose, prove=False)
                unproven.append(clock() - started)
            if shape == "ring":
                started = clock()
                certify(problem, result.theta)
                free.append(clock() - started)
        one = statistics.median(single)
        proof = statistics.median(certs) - statistics.median(unproven)
        row: dict[str, Any] = {"problem": shape, "single_solve_ms": 1e3 * one,
                               "certify_ms": median_ms(certs),
                               "certify_unproven_ms": median_ms(unproven),
                               "disk_proof_ms": 1e3 * proof if shape == "disk" else 0.0}
        for strategy in STRATEGIES:
            r = results[strategy]
            row[strategy] = {
                "status": r.status.value, "margin": r.margin, "clearance": r.clearance,
                "solves": len(r.starts) + (r.polish is not None),
                "polish_iterations": r.polish.iterations if r.polish else 0,
                "synthesis_ms": median_ms(synth[strategy]),
                "synthesis_wall_ms": median_ms(synth_wall[strategy]),
                "synthesis_over_single": statistics.median(synth[strategy]) / one,
                "without_proof_over_single": statistics.median(no_proof[strategy]) / one}
        if free:
            row["certify_pose_free_ms"] = median_ms(free)
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    return rows


def _same(a: Any, b: Any) -> tuple[bool, float]:
    """(same status, margin of ``a`` minus that of ``b`` [m], 0 without one)."""
    gap = a.margin - b.margin if np.isfinite(a.margin) and np.isfinite(b.margin) else 0.0
    return a.status.value == b.status.value, float(gap)


def sweep_row(designs: int) -> dict[str, Any]:
    from cageopt.sweep import WorkerPool, sweep

    base = load_problem(ROOT / "problems" / "paper_sphere.toml")
    sides = np.linspace(0.10, 0.18, 20)
    radii = np.linspace(0.08, 0.14, max(designs // 20, 1))
    grid = {"hand.palm_side": sides, "object.radius": radii}
    count = len(sides) * len(radii)
    data = base.to_dict()
    problems = []
    for side in sides:
        for radius in radii:
            data["hand"].pop("palm_circumradius", None)
            data["hand"]["palm_side"] = float(side)
            data["object"]["radius"] = float(radius)
            problems.append(problem_from_dict(data))
    per_side = len(radii)  # the chain runs along radii, back and forth (neighbours)
    snake = [problems[i * per_side:(i + 1) * per_side][::1 if i % 2 == 0 else -1]
             for i in range(len(sides))]
    row_breakdown = warm_breakdown([p for line in snake for p in line])
    # Rounds of every measure in turn, the best round of each kept: the other
    # jobs' load comes and goes, and a sweep's two workers suffer it most.
    times: dict[str, list[float]] = {}
    rounds: dict[str, list[Any]] = {}
    alone: dict[str, list[Any]] = {}

    def timed(name: str, job: Callable[[], Any]) -> Any:
        started = time.perf_counter()
        out = job()
        times.setdefault(name, []).append(time.perf_counter() - started)
        return out

    with WorkerPool(workers=2) as pool:
        sweep(base, {"hand.palm_side": sides[:4], "object.radius": radii[:2]},
              executor=pool, progress=False)  # boots the workers, builds their programs
        for _ in range(ROUNDS):
            for name, polish in (("warm_pool", True), ("warm_pool_no_polish", False)):
                rounds.setdefault(name, []).append(timed(name, lambda polish=polish: sweep(
                    base, grid, executor=pool, progress=False, polish=polish)))
            for strategy in STRATEGIES:
                alone[strategy] = timed(f"synthesize_{strategy}", lambda strategy=strategy: [
                    synthesize(p, strategy=strategy) for p in problems])
        timed("one_design_sweeps", lambda: [
            sweep(base, {"hand.palm_side": [side], "object.radius": [radius]},
                  executor=pool, progress=False) for side in sides for radius in radii])
    timings = {name: min(values) for name, values in times.items()}
    frames = {name: rounds[name][int(np.argmin(times[name]))] for name in rounds}  # the best
    rates = {f"{k}_designs_per_s": count / v for k, v in timings.items()}
    row: dict[str, Any] = {"designs": count, **rates, "warm_design_ms": row_breakdown}
    for name, frame in frames.items():
        rows = frame.sort_values("design").reset_index(drop=True)
        status_differ = worse = better = 0
        for r, one in zip(rows.itertuples(), alone["fast"], strict=True):
            status_differ += r.status != one.status.value
            if r.status == one.status.value == "caged":
                worse += r.margin < one.margin - 1e-6
                better += r.margin > one.margin + 1e-6
        row[name] = {"caged": int((rows["status"] == "caged").sum()),
                     "status_differ_from_synthesize": status_differ,
                     "margin_worse_than_synthesize": worse,
                     "margin_better_than_synthesize": better,
                     "median_clearance": float(rows["clearance"].median()),
                     # wall time of the designs inside the workers, and how many
                     # were solved cold (a chunk's first, or no cage when warm)
                     "design_time_s_sum": float(rows["time_s"].sum()),
                     "sweep_s": timings[name], "sweep_s_rounds": times[name],
                     "cold_designs": int((~rows["warm"].astype(bool)).sum()),
                     "solves": int(rows["solves"].sum())}
    for strategy in STRATEGIES:
        row[f"caged_by_synthesize_{strategy}"] = sum(r.caged for r in alone[strategy])
        for name in frames:
            row[f"{name}_over_synthesize_{strategy}"] = (
                rates[f"{name}_designs_per_s"] / rates[f"synthesize_{strategy}_designs_per_s"])
    row["warm_pool_over_one_design_sweeps"] = (rates["warm_pool_designs_per_s"]
                                               / rates["one_design_sweeps_designs_per_s"])
    stop_if_interrupted()
    print(json.dumps(row), file=sys.stderr, flush=True)
    return row


def warm_breakdown(problems: list[Any]) -> dict[str, float]:
    """Mean CPU time per design [ms] of a sweep chunk's work, in this process:
    each design warm-started from the last cage (cold with every start when
    that gives none), as :func:`cageopt.sweep.run.solve_chunk` does; split into
    the margin solves, the polish, the certificates and the rest."""
    from cageopt.synthesis import Status

    clock = time.process_time
    parts = {"total": 0.0, "solves": 0.0, "polish": 0.0, "certificate": 0.0}
    warm = None
    for problem in problems:
        started = clock()
        results = [synthesize(problem, starts=0, warm_start=warm)] if warm is not None else []
        if not results or results[-1].status is not Status.CAGED:
            results.append(synthesize(problem))
        parts["total"] += clock() - started
        for r in results:
            parts["solves"] += sum(s.time_s for s in r.starts)
            parts["polish"] += r.polish.time_s if r.polish else 0.0
            parts["certificate"] += r.certificate.time_s if r.certificate else 0.0
        if results[-1].status is Status.CAGED:
            warm = (results[-1].theta, results[-1].object_pose)
    out = {k: 1e3 * v / len(problems) for k, v in parts.items()}
    out["rest"] = out["total"] - out["solves"] - out["polish"] - out["certificate"]
    return out


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results["synthesis"] = synthesis_rows(args.repeats)
    results["sweep"] = sweep_row(args.designs)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--designs", type=int, default=200)
    run("speed", measure, parser)
