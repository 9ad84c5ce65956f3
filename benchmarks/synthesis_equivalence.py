"""The fast synthesis strategy against the exhaustive one (the default before), design by design.

``synthesize(problem, strategy="fast")`` (the default) stops the starts once
two agree on the best margin and polishes with the polish SQP;
``strategy="exhaustive"`` solves every start (unless one reaches the margin's
upper bound) and polishes with the margin SQP, as before. Both run on the
paper problems and on the 90 random designs of
``benchmarks/solver_comparison.py`` (same seed, same draws). Printed and
written: the designs whose status differs, whose margin differs by more than
1e-6 m (and which way), the clearances, and the SQP solves each ran.

The disk certificate's proof costs up to minutes on some random disks and is
a function of (design, θ̄, pose) alone, so it is computed once per such
triple and reused by the other strategy (the verdicts are unchanged; the
times printed are the solver's, from the start records).

Usage: ``python benchmarks/synthesis_equivalence.py [--designs 90] [--seed 1]``.
Writes ``benchmarks/results/synthesis_equivalence.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, disk_proofs_memoised, machine, write_results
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
          f"{new['solves']:2d} solves{flag}", flush=True)
    return row


def designs(count: int, seed: int) -> list[dict[str, Any]]:
    """The comparison rows of the paper problems and ``count`` random designs."""
    rows = [compare(f"paper_{shape}", shape,
                    load_problem(ROOT / "problems" / f"paper_{shape}.toml"))
            for shape in SHAPES]
    for index, shape, problem in random_problems(count, seed):
        rows.append(compare(f"design{index}", shape, problem))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    with disk_proofs_memoised({}):
        rows = designs(args.designs, args.seed)
    differ = [r for r in rows if not (r["same_status"] and r["same_margin"])]
    caged = [r for r in rows if r["exhaustive"]["status"] == r["fast"]["status"] == "caged"]
    clearance_gaps = [r["fast"]["clearance"] - r["exhaustive"]["clearance"] for r in caged]
    summary = {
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
        "machine": machine(),
    }
    print(json.dumps(summary, indent=2))
    s = summary
    lines = ["# Synthesis: fast strategy (default) vs exhaustive (the default before)", "",
             f"{s['designs']} designs: the 3 paper problems and the random designs of "
             f"solver_comparison.py (seed {args.seed}); machine: {s['machine']}.", "",
             "| measure | value |", "|---|---|",
             f"| status differs | {s['status_differ']} / {s['designs']} |",
             f"| margin differs by > 1e-6 m | {s['margin_differ']} / {s['designs']} "
             f"(fast better {s['fast_better']}, worse {s['fast_worse']}) |",
             f"| both caged; clearance within 1e-6 m | {s['clearance_within_1e-6']} / "
             f"{s['both_caged']} (range of fast − exhaustive: "
             f"{s['clearance_gap_range'][0]:.2g} … {s['clearance_gap_range'][1]:.2g} m) |",
             f"| SQP/IPOPT solves run, total: exhaustive, fast | "
             f"{s['solves_total']['exhaustive']}, {s['solves_total']['fast']} |",
             f"| median solves per design: exhaustive, fast | "
             f"{s['median_solves']['exhaustive']}, {s['median_solves']['fast']} |",
             f"| solver time, total: exhaustive, fast | {s['solver_s_total']['exhaustive']:.2f} s, "
             f"{s['solver_s_total']['fast']:.2f} s |", "", "Designs that differ:", ""]
    lines += [f"- {d['design']} ({d['shape']}): exhaustive {d['exhaustive'][0]} "
              f"({d['exhaustive'][1]:.7g} m), fast {d['fast'][0]} ({d['fast'][1]:.7g} m)"
              for d in s["differ"]] or ["- none"]
    write_results("synthesis_equivalence", {"summary": summary, "rows": rows},
                  "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
