"""The front of margin against proven capture region (``cageopt pareto``)
for the paper's three problems: each point's margin, capture translation and
rotation, and the time of its capture proof; one picture per problem.

Usage: ``python benchmarks/pareto_front.py [--evaluations 24] [--disk-evaluations 12]``.
Writes ``benchmarks/results/pareto_front.json`` and
``benchmarks/results/pareto_front_{sphere,disk,ring}.png``. The disk's
capture proofs take seconds each (the cells, then the centre flood), so it
scores fewer postures per level.
"""

from __future__ import annotations

import argparse
from typing import Any

from _common import RESULTS, ROOT, run, stop_if_interrupted

from cageopt import load_problem
from cageopt.front import LEVELS, pareto


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    from cageopt.viz import plot_front, save_figure

    results["levels"] = list(LEVELS)
    fronts: list[dict[str, Any]] = results.setdefault("fronts", [])
    for shape in ("sphere", "ring", "disk"):
        evaluations = args.disk_evaluations if shape == "disk" else args.evaluations
        front = pareto(load_problem(ROOT / "problems" / f"paper_{shape}.toml"),
                       evaluations=evaluations)
        stop_if_interrupted()
        save_figure(plot_front(front, title=f"paper {shape}"),
                    RESULTS / f"pareto_front_{shape}.png")
        fronts.append({"problem": shape, "evaluations_per_level": evaluations,
                       "postures": front.evaluations, "proven": front.proven,
                       "best_margin": front.best_margin, "time_s": front.time_s,
                       "points": [{"theta": [float(v) for v in p.theta], "margin": p.margin,
                                   "translation": p.translation,
                                   "rotation": p.capture.rotation, "proof_s": p.proof_s,
                                   "level": p.level} for p in front.points]})
        print(f"{shape}: {len(front.points)} points, {front.proven} proven of "
              f"{front.evaluations} postures, {front.time_s:.1f} s", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=24,
                        help="postures scored per level (sphere, ring)")
    parser.add_argument("--disk-evaluations", type=int, default=12,
                        help="postures scored per level (disk)")
    run("pareto_front", measure, parser)
