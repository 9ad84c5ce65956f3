"""How conservative are the paper's sufficient conditions? The independent
verifier (``cageopt.verify``) on the paper's configurations and on the
optimiser's cages, side by side in one run:

* sphere — the certified r* (= r − margin of eqs. 11, 12, 14) beside the true
  escape radius bracketed by the sound voxel test, ``[lo, hi]`` (lo proven to
  escape, hi proven caged), their ratio, and the times of the cage proof and
  of the bisection;
* disk, ring — the SE(3) planner's verdict (``unknown`` when no escape is
  found within the budget: no proof either way), the ring's linking number,
  the certified size (disk r*, ring tube radius d_ring/2 − margin) and the time.

Usage: ``python benchmarks/verify_table.py [--budget 2000] [--seed 0] [--no-optimiser]``.
Writes ``benchmarks/results/verify_table.{json,md}``; Ctrl-C writes the rows
measured so far.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, write_results

from cageopt import load_problem
from cageopt.problem import Problem
from cageopt.verify import verify


def _row(problem: Problem, source: str, theta: Any, pose: Any, budget: int, seed: int
         ) -> dict[str, Any]:
    shape = problem.object.shape
    started = time.perf_counter()
    report = verify(problem, theta, pose, budget=None if shape == "sphere" else budget,
                    seed=seed)
    row: dict[str, Any] = {
        "problem": problem.name, "shape": shape, "source": source,
        "theta": [float(v) for v in np.asarray(theta)],
        "object_pose": report.object_pose.to_json(),
        "size": problem.object.size, "certified": report.certified_radius,
        "verdict": report.verdict.value, "method": report.to_json()["method"],
        "resolution": report.resolution, "linking_number": report.linking_number,
        "time_s": report.time_s, "wall_s": time.perf_counter() - started,
        "start_clearance": report.to_json()["stats"].get("start_clearance"),
        "iterations": report.to_json()["stats"].get("iterations"),
    }
    if shape == "sphere":
        bracketed = verify(problem, theta, pose, threshold=True)
        lo, hi = bracketed.escape_radius or (None, None)
        row.update({"escape_lo": lo, "escape_hi": hi, "threshold_time_s": bracketed.time_s,
                    "threshold_tests": len(bracketed.to_json()["stats"].get("threshold_tests", [])),
                    "final_voxel": bracketed.resolution})
    return row


def _markdown(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    def num(value: Any, digits: int = 4) -> str:
        return "—" if value is None else f"{value:.{digits}f}"

    lines = [
        "# Independent verification: certified size vs true escape",
        "",
        f"{meta['machine']}; SE(3) budget {meta['budget']} RRT-Connect iterations, seed "
        f"{meta['seed']}. `caged`/`escapes` are proofs; `unknown` = no escape found "
        "(SE(3)) or undecided at the finest voxels.",
        "",
        "## Spheres: r* of eqs. (11), (12), (14) vs the bracketed escape radius",
        "",
        "| configuration | θ̄ [rad] | r [m] | verdict | r* [m] | escape radius [lo, hi] [m] "
        "| r* / hi | r* / lo | proof [s] | bracket [s] (tests) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["shape"] != "sphere":
            continue
        theta = ", ".join(f"{v:.3f}" for v in r["theta"])
        ratio_hi = r["certified"] / r["escape_hi"] if r.get("escape_hi") else None
        ratio_lo = r["certified"] / r["escape_lo"] if r.get("escape_lo") else None
        lines.append(
            f"| {r['source']} | {theta} | {r['size']:.3f} | {r['verdict']} | "
            f"{num(r['certified'])} | [{num(r.get('escape_lo'))}, {num(r.get('escape_hi'))}] | "
            f"{num(ratio_hi, 3)} | {num(ratio_lo, 3)} | {r['time_s']:.2f} | "
            f"{r['threshold_time_s']:.1f} ({r['threshold_tests']}) |")
    lines += [
        "",
        "## Disk and ring: SE(3) escape planner",
        "",
        "| configuration | shape | θ̄ [rad] | certified size [m] | verdict | linking number "
        "| start clearance [m] | iterations | time [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["shape"] == "sphere":
            continue
        theta = ", ".join(f"{v:.3f}" for v in r["theta"])
        link = "—" if r["linking_number"] is None else str(r["linking_number"])
        lines.append(
            f"| {r['source']} | {r['shape']} | {theta} | {num(r['certified'])} | "
            f"{r['verdict']} | {link} | {num(r['start_clearance'], 5)} | {r['iterations']} | "
            f"{r['time_s']:.2f} |")
    lines += ["", "Certified size: r* for sphere and disk, the tube radius d_ring/2 − margin "
              "for the ring (eq. 18).", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=2000, help="RRT-Connect iterations")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-optimiser", action="store_true",
                        help="only the paper's configurations")
    args = parser.parse_args(argv)
    meta = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                       f"Python {platform.python_version()}",
            "budget": args.budget, "seed": args.seed}
    rows: list[dict[str, Any]] = []
    try:
        for shape, theta in PAPER_THETA.items():
            problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
            jobs = [("paper", theta, None)]
            if not args.no_optimiser:
                try:
                    from cageopt.synthesis import Status, synthesize
                except ImportError:
                    pass
                else:
                    result = synthesize(problem, starts=8, seed=args.seed)
                    if result.status is Status.CAGED:
                        jobs.append(("optimiser", result.theta, result.object_pose))
            for source, th, pose in jobs:
                row = _row(problem, source, th, pose, args.budget, args.seed)
                rows.append(row)
                extra = (f" escape radius [{row.get('escape_lo')}, {row.get('escape_hi')}]"
                         if shape == "sphere" else f" linking {row['linking_number']}")
                print(f"{shape:6s} {source:9s} {row['verdict']:8s} certified "
                      f"{row['certified']:.4f}{extra} ({row['time_s']:.2f} s)", file=sys.stderr)
    except KeyboardInterrupt:
        print("interrupted: writing the rows measured so far", file=sys.stderr)
    table = _markdown(rows, meta)
    write_results("verify_table", {"meta": meta, "rows": rows}, table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
