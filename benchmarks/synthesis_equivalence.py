"""The fast synthesis strategy against the exhaustive one, design by design.

``synthesize(problem, strategy="fast")`` (the default) stops the starts once
two agree on the best margin and polishes with the polish SQP;
``strategy="exhaustive"`` solves every start (unless one reaches the margin's
upper bound) and polishes with the margin SQP. Both run on the
paper problems and on the 90 random designs of
``benchmarks/solver_comparison.py`` (same seed, same draws). Printed and
written: the designs whose status differs, whose margin differs by more than
1e-6 m (and which way), the clearances, and the SQP solves each ran.

The disk certificate's proof costs up to minutes on some random disks and is
a function of (design, θ̄, pose) alone, so it is computed once per such
triple and reused by the other strategy (the verdicts are unchanged; the
times printed are the solver's, from the start records).

Usage: ``python benchmarks/synthesis_equivalence.py [--designs 90] [--seed 1]``.
Writes ``benchmarks/results/synthesis_equivalence.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, disk_proofs_memoised, run, stop_if_interrupted
from solver_comparison import SHAPES, random_problems

from cageopt import load_problem
from cageopt.synthesis import SynthesisResult, synthesize

SAME_MARGIN = 1e-6  # [m]
STRATEGIES = ("exhaustive", "fast")


def summary_of(result: SynthesisResult) -> dict[str, Any]:
    return {"status": result.status.value, "margin": result.margin,
            "clearance": result.clearance,
            "solves": len(result.starts) + (result.polish is not None),
            "solver_s": sum(s.time_s for s in result.starts)
            + (result.polish.time_s if result.polish else 0.0),
            "solvers": sorted({s.solver for s in result.starts})}


def compare(name: str, shape: str, problem: Any) -> dict[str, Any]:
    row: dict[str, Any] = {"design": name, "shape": shape}
    for strategy in STRATEGIES:
        row[strategy] = summary_of(synthesize(problem, strategy=strategy))
        stop_if_interrupted()
    old, new = row["exhaustive"], row["fast"]
    row["same_status"] = old["status"] == new["status"]
    both = np.isfinite(old["margin"]) and np.isfinite(new["margin"])
    gap = new["margin"] - old["margin"] if both else 0.0
    row["margin_gap"] = gap
    row["same_margin"] = (both and abs(gap) <= SAME_MARGIN) or (
        not np.isfinite(old["margin"]) and not np.isfinite(new["margin"]))
    flag = "" if row["same_margin"] and row["same_status"] else "  <-- differs"
    print(f"{name:9s} {shape:6s} exhaustive {old['status']:13s} {old['margin']:.7f} "
          f"{old['solves']:2d} solves | fast {new['status']:13s} {new['margin']:.7f} "
          f"{new['solves']:2d} solves{flag}", file=sys.stderr, flush=True)
    return row


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    named = [(f"paper_{shape}", shape, load_problem(ROOT / "problems" / f"paper_{shape}.toml"))
             for shape in SHAPES]
    try:
        with disk_proofs_memoised({}):
            for name, shape, problem in named:
                rows.append(compare(name, shape, problem))
            for index, shape, problem in random_problems(args.designs, args.seed):
                rows.append(compare(f"design{index}", shape, problem))
    finally:
        if rows:
            results["summary"] = summarise(rows)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    differ = [r for r in rows if not (r["same_status"] and r["same_margin"])]
    caged = [r for r in rows if r["exhaustive"]["status"] == r["fast"]["status"] == "caged"]
    clearance_gaps = [r["fast"]["clearance"] - r["exhaustive"]["clearance"] for r in caged]
    return {
        "designs": len(rows),
        "status_differ": sum(not r["same_status"] for r in rows),
        "margin_differ": sum(not r["same_margin"] for r in rows),
        "fast_better": sum(r["margin_gap"] > SAME_MARGIN for r in rows),
        "fast_worse": sum(r["margin_gap"] < -SAME_MARGIN for r in rows),
        "differ": [{"design": r["design"], "shape": r["shape"],
                    "exhaustive": [r["exhaustive"]["status"], r["exhaustive"]["margin"]],
                    "fast": [r["fast"]["status"], r["fast"]["margin"]]} for r in differ],
        "both_caged": len(caged),
        "clearance_within_1e-6": sum(abs(g) <= 1e-6 for g in clearance_gaps),
        "clearance_gap_range": [min(clearance_gaps, default=0.0),
                                max(clearance_gaps, default=0.0)],
        "solves_total": {s: sum(r[s]["solves"] for r in rows) for s in STRATEGIES},
        "median_solves": {s: statistics.median(r[s]["solves"] for r in rows)
                          for s in STRATEGIES},
        "solver_s_total": {s: sum(r[s]["solver_s"] for r in rows) for s in STRATEGIES},
    }


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seed", type=int, default=1)
    run("synthesis_equivalence", measure, parser)
