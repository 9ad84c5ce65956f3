"""The default solver (SQP, IPOPT as fallback) against IPOPT alone, over random designs.

For each random design (sphere, disk and ring in turn; 2–4 links, 3–5 fingers
for sphere and disk, random link lengths, palm, finger radius, object size and
joint limits) the default, IPOPT alone and SQP alone (the default without
its fallback) run ``synthesize`` with the same 8 starts, one after the
other, so that all see the same machine load. Printed and written: status
agreement, margins where both cage, how often the default fell back to IPOPT,
which cages SQP alone would miss, and the median synthesis time of each.

Usage: ``python benchmarks/solver_comparison.py [--designs 90] [--seed 1]``.
Writes ``benchmarks/results/solver_comparison.json``.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt import load_problem, problem_from_dict
from cageopt.errors import CageoptError
from cageopt.synthesis import synthesize

SHAPES = ("sphere", "disk", "ring")
SAME_MARGIN = 1e-6  # [m]


def random_design(shape: str, rng: np.random.Generator) -> dict[str, Any]:
    data = copy.deepcopy(load_problem(ROOT / "problems" / f"paper_{shape}.toml").to_dict())
    hand = data["hand"]
    links = int(rng.integers(2, 5))
    hand["link_lengths"] = [float(v) for v in rng.uniform(0.05, 0.15, links)]
    hand["joint_limits"] = [[0.0, float(rng.uniform(1.2, 2.0))] for _ in range(links)]
    hand["finger_radius"] = float(rng.uniform(0.005, 0.02))
    for key in ("palm_side", "palm_circumradius", "palm_length"):
        hand.pop(key, None)
    if shape == "ring":
        hand["palm_length"] = float(rng.uniform(0.1, 0.3))
    else:
        hand["fingers"] = int(rng.integers(3, 6))
        hand["palm_circumradius"] = float(rng.uniform(0.05, 0.15))
        data["object"]["radius"] = float(rng.uniform(0.04, 0.16))
    data["start"]["theta"] = [0.0] * links
    return data


def random_problems(count: int, seed: int) -> Iterator[tuple[int, str, Any]]:
    """(index, shape, problem) of the ``count`` random designs of ``seed`` (sphere,
    disk and ring in turn), skipping (and printing) invalid draws, e.g. a crowded palm."""
    rng = np.random.default_rng(seed)
    for index in range(count):
        shape = SHAPES[index % len(SHAPES)]
        try:
            problem = problem_from_dict(random_design(shape, rng), name=f"design{index}")
        except CageoptError as error:
            print(f"{index:3d} {shape}: skipped ({error})", file=sys.stderr)
            continue
        yield index, shape, problem


def compare(problem: Any) -> dict[str, Any]:
    """The default, IPOPT alone and SQP alone on one design, one after the other."""
    row: dict[str, Any] = {}
    for solver in ("auto", "ipopt", "sqp"):
        started = time.perf_counter()
        result = synthesize(problem, solver=solver)
        stop_if_interrupted()
        row[solver] = {"status": result.status.value, "margin": result.margin,
                       "time_s": time.perf_counter() - started,
                       "solvers": sorted({s.solver for s in result.starts})}
    row["fell_back"] = "ipopt" in row["auto"]["solvers"]
    return row


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    try:
        for index, shape, problem in random_problems(args.designs, args.seed):
            row = {"design": index, "shape": shape, **compare(problem)}
            rows.append(row)
            a, b, c = row["auto"], row["ipopt"], row["sqp"]
            print(f"{index:3d} {shape:6s} default {a['status']:13s} {a['margin']:.6f} "
                  f"{1e3 * a['time_s']:6.1f} ms | ipopt {b['status']:13s} {b['margin']:.6f} "
                  f"{1e3 * b['time_s']:6.1f} ms | sqp {c['status']:13s} "
                  f"{1e3 * c['time_s']:6.1f} ms{'  (fell back)' if row['fell_back'] else ''}",
                  file=sys.stderr, flush=True)
    finally:
        if rows:
            results["summary"] = summarise(rows)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    both = [r for r in rows if r["auto"]["status"] == r["ipopt"]["status"] == "caged"]
    gaps = [r["auto"]["margin"] - r["ipopt"]["margin"] for r in both]
    auto_t = [r["auto"]["time_s"] for r in rows]
    ipopt_t = [r["ipopt"]["time_s"] for r in rows]
    sqp_t = [r["sqp"]["time_s"] for r in rows]
    caged = {m: {r["design"] for r in rows if r[m]["status"] == "caged"}
             for m in ("auto", "ipopt", "sqp")}
    return {
        "designs": len(rows),
        "status_agree": sum(r["auto"]["status"] == r["ipopt"]["status"] for r in rows),
        "status_differ": [{"design": r["design"], "shape": r["shape"],
                           "default": [r["auto"]["status"], r["auto"]["margin"]],
                           "ipopt": [r["ipopt"]["status"], r["ipopt"]["margin"]]}
                          for r in rows if r["auto"]["status"] != r["ipopt"]["status"]],
        "both_caged": len(both),
        "same_margin": sum(abs(g) <= SAME_MARGIN for g in gaps),
        "default_better": sum(g > SAME_MARGIN for g in gaps),
        "ipopt_better": sum(g < -SAME_MARGIN for g in gaps),
        "largest_relative_gap": max((abs(r["auto"]["margin"] - r["ipopt"]["margin"])
                                     / r["ipopt"]["margin"] for r in both), default=0.0),
        "fell_back": sum(r["fell_back"] for r in rows),
        # SQP alone, i.e. the default without its IPOPT fallback:
        "sqp_status_agree_with_ipopt": sum(r["sqp"]["status"] == r["ipopt"]["status"]
                                           for r in rows),
        "sqp_misses_cages_of": {m: sorted(caged[m] - caged["sqp"]) for m in ("auto", "ipopt")},
        "median_sqp_ms": 1e3 * statistics.median(sqp_t),
        "median_default_ms": 1e3 * statistics.median(auto_t),
        "median_ipopt_ms": 1e3 * statistics.median(ipopt_t),
        "median_ratio_ipopt_over_default": statistics.median(
            b / a for a, b in zip(auto_t, ipopt_t, strict=True)),
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seed", type=int, default=1)
    run("solver_comparison", measure, parser)
