"""The configuration-space prover (``cageopt.verify``, issue 14) on the paper's
three cages, at the paper's θ̄ and at the optimiser's: verdict, the method that
proved it (``cspace-cells``, or the second proofs ``centre_flood`` for a disk
and ``linking`` for a ring), time, cells visited, memory, the capture region,
and the true escape size bracketed by bisection (``--threshold``) beside the
size the paper's conditions certify.

Sizes: sphere and disk radius, ring tube radius d_ring/2 (as the certified
size, r − margin). The bracket is only run for configurations the prover
decides (``caged`` or ``escapes``): on an ``unknown`` one it would spend the
budget a dozen times over.

Usage: ``python benchmarks/prover_table.py [--budget N] [--no-optimiser]``.
Writes ``benchmarks/results/prover_table.{json,md}``; Ctrl-C writes the rows
measured so far. Not a test: the numbers depend on the machine and its load.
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
from cageopt.proofs.budget import CELLS as DEFAULT_CELL_BUDGET
from cageopt.verify import verify


def _row(problem: Problem, source: str, theta: Any, pose: Any, budget: int,
         bracket_budget: int) -> dict[str, Any]:
    started = time.perf_counter()
    report = verify(problem, theta, pose, budget=budget)
    payload = report.to_json()
    cells = payload["cells"] or {}
    row: dict[str, Any] = {
        "problem": problem.name, "shape": problem.object.shape, "source": source,
        "theta": [float(v) for v in np.asarray(theta)],
        "object_pose": report.object_pose.to_json(), "size": problem.object.size,
        "certified": report.certified_radius, "verdict": report.verdict.value,
        "method": payload["method"], "reason": cells.get("reason"),
        "time_s": report.time_s, "wall_s": time.perf_counter() - started,
        "cells_visited": cells.get("visited"), "cells_blocked": cells.get("blocked"),
        "cells_mixed": cells.get("mixed"), "cells_free": cells.get("free"),
        "cell_size": cells.get("cell_size"), "cell_angle": cells.get("cell_angle"),
        "memory_bytes": cells.get("memory_bytes"), "capture": payload["capture"],
        "linking_number": report.linking_number,
        "path_clearance": payload["stats"].get("path_clearance"),
        "centre_flood": payload["stats"].get("centre_flood"),
        "linking": payload["stats"].get("linking"),
    }
    if report.verdict.value != "unknown":
        bracketed = verify(problem, theta, report.object_pose, budget=bracket_budget,
                           threshold=True)
        lo, hi = bracketed.escape_radius or (None, None)
        row.update({"escape_lo": lo, "escape_hi": hi, "threshold_time_s": bracketed.time_s,
                    "threshold_tests": bracketed.to_json()["stats"].get("threshold_tests", [])})
    return row


def _markdown(rows: list[dict[str, Any]], meta: dict[str, Any]) -> str:
    def num(value: Any, digits: int = 4) -> str:
        return "—" if value is None else f"{value:.{digits}f}"

    lines = [
        "# The configuration-space prover on the paper's cages",
        "",
        f"{meta['machine']}; 1-min load {meta['load']}; cell budget {meta['budget']:,} "
        f"(bracket: {meta['bracket_budget']:,} per test). `caged` and `escapes` are proofs.",
        "",
        "| cage | verdict | method | time [s] | cells visited | finest cell | memory [MB] | "
        "capture: shift [mm], tilt [deg] | certified size [m] | true escape size [lo, hi] [m] "
        "| bracket [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        capture = r.get("capture")
        if capture:
            tilt = capture.get("rotation")
            shift = (f"{1e3 * capture['translation']:.1f}, "
                     + ("—" if tilt is None else f"{np.degrees(tilt):.1f}"))
        else:
            shift = "—"
        cell = ("—" if not r.get("cell_size") else
                f"{1e3 * r['cell_size']:.1f} mm × {np.degrees(r['cell_angle'] or 0):.1f}°")
        verdict = r["verdict"] + (f" ({r['reason']})" if r["verdict"] == "unknown"
                                  and r.get("reason") else "")
        memory = "—" if r.get("memory_bytes") is None else f"{r['memory_bytes'] / 1e6:.1f}"
        bracket = (f"[{num(r.get('escape_lo'))}, {num(r.get('escape_hi'))}]"
                   if "escape_lo" in r else "—")
        seconds = f"{r['threshold_time_s']:.0f}" if "threshold_time_s" in r else "—"
        visited = "—" if r.get("cells_visited") is None else f"{r['cells_visited']:,}"
        lines.append(
            f"| {r['shape']}, {r['source']}'s θ̄ | {verdict} | {r['method']} | {r['time_s']:.2f} | "
            f"{visited} | {cell} | {memory} | {shift} | "
            f"{num(r['certified'])} | {bracket} | {seconds} |")
    lines += ["", "Sizes: sphere and disk radius, ring tube radius d_ring/2. Capture: the "
              "largest shift of the object's centre (at its orientation) and tilt of its "
              "axis (at its position) that stay inside the proven component (inner bounds). "
              "Cells visited: by the cell decomposition, before a second proof took over "
              "(— : the linking argument needed none). A centre_flood capture allows any "
              "tilt (90°); a linking capture is D and 2 asin(D / 2R), D the core's distance "
              "from the hand loop.",
              ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, default=DEFAULT_CELL_BUDGET,
                        help="cells visited per proof")
    parser.add_argument("--bracket-budget", type=int, default=DEFAULT_CELL_BUDGET,
                        help="cells visited per bisection test")
    parser.add_argument("--no-optimiser", action="store_true",
                        help="only the paper's configurations")
    args = parser.parse_args(argv)
    meta = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                       f"Python {platform.python_version()}",
            "load": f"{os.getloadavg()[0]:.2f}", "budget": args.budget,
            "bracket_budget": args.bracket_budget}
    rows: list[dict[str, Any]] = []
    try:
        for shape, theta in PAPER_THETA.items():
            problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
            jobs = [("paper", theta, None)]
            if not args.no_optimiser:
                from cageopt.synthesis import Status, synthesize
                result = synthesize(problem, starts=8, seed=0)
                if result.status is Status.CAGED:
                    jobs.append(("optimiser", result.theta, result.object_pose))
            for source, th, pose in jobs:
                row = _row(problem, source, th, pose, args.budget, args.bracket_budget)
                rows.append(row)
                print(f"{shape:6s} {source:9s} {row['verdict']:8s} {row['time_s']:.2f} s, "
                      f"{row['cells_visited']} cells, bracket "
                      f"[{row.get('escape_lo')}, {row.get('escape_hi')}]", file=sys.stderr)
    except KeyboardInterrupt:
        print("interrupted: writing the rows measured so far", file=sys.stderr)
    meta["load_after"] = f"{os.getloadavg()[0]:.2f}"
    table = _markdown(rows, meta)
    write_results("prover_table", {"meta": meta, "rows": rows}, table)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
