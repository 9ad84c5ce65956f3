"""``plan`` and ``sweep`` of mesh objects, side by side in one run: the optimiser's
plan and the paper's RRT (``--rrt-time`` seconds) of each shipped mesh problem
(cuboid, ellipsoid, mug), and a small sweep of the cuboid's scale.

For each plan: its status, the goal's proof (the mesh's verify cascade: verdict,
method, time), the path (states, proven minimum clearance) and the times of the
synthesis, the proof, the approach path and the whole run. For the sweep: each
design's status, the cascade's verdict and the times.

Usage: ``python benchmarks/mesh_plan.py [--rrt-time 120] [--scales 0.9,1.0,1.2,2.0]``.
Writes ``benchmarks/results/mesh_plan.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from _common import ROOT, run, stop_if_interrupted

from cageopt import load_problem, plan
from cageopt.sweep import sweep

#: The shipped mesh problems.
PROBLEMS = ("cuboid", "ellipsoid", "mug")


def plan_row(name: str, method: str, result: Any, wall: float) -> dict[str, Any]:
    stats = result.stats
    goal = result.certificate
    proof = None if goal is None else getattr(goal, "proof", None)
    return {"problem": name, "method": method, "status": result.status.value,
            "goal_verdict": None if proof is None else proof.verdict.value,
            "goal_method": None if proof is None or proof.method is None
            else proof.method.value,
            "goal_time_s": stats.extra.get("goal_time_s"),
            "synthesis_time_s": stats.extra.get("synthesis_time_s"),
            "approach_time_s": stats.extra.get("approach_time_s"),
            "approach": stats.extra.get("approach"),
            "iterations": stats.iterations, "collision_checks": stats.collision_checks,
            "states": len(result.path), "path_certified": stats.path_certified,
            "path_min_clearance": stats.path_min_clearance, "time_s": wall}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("plans", [])
    for name in PROBLEMS:
        problem = load_problem(ROOT / "problems" / f"{name}.toml")
        print(f"  plan {name} (optimise)", file=sys.stderr, flush=True)
        began = time.perf_counter()
        result = plan(problem)
        rows.append(plan_row(name, "optimise", result, time.perf_counter() - began))
        stop_if_interrupted()
    for name in PROBLEMS:
        problem = load_problem(ROOT / "problems" / f"{name}.toml")
        print(f"  plan {name} (rrt)", file=sys.stderr, flush=True)
        began = time.perf_counter()
        result = plan(problem, "rrt", time_limit=args.rrt_time)
        rows.append(plan_row(name, "rrt", result, time.perf_counter() - began))
        stop_if_interrupted()
    cuboid = load_problem(ROOT / "problems" / "cuboid.toml")
    scales = [float(v) for v in args.scales.split(",")]
    print(f"  sweep cuboid object.scale={args.scales}", file=sys.stderr, flush=True)
    began = time.perf_counter()
    frame = sweep(cuboid, {"object.scale": scales}, executor="serial", progress=False)
    results["sweep"] = {"problem": "cuboid", "field": "object.scale",
                        "time_s": time.perf_counter() - began, "designs": [
                            {"scale": float(r["object.scale"]), "status": r["status"],
                             "caged": bool(r["caged"]),
                             "verdict": r["verdict"] if isinstance(r["verdict"], str) else None,
                             "margin": float(r["margin"]), "time_s": float(r["time_s"]),
                             "verify_time_s": float(r["verify_time_s"])}
                            for r in frame.to_dict("records")]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rrt-time", type=float, default=120.0,
                        help="the RRT's time budget [s]")
    parser.add_argument("--scales", default="0.9,1.0,1.2,2.0",
                        help="the cuboid sweep's scales")
    run("mesh_plan", measure, parser)


if __name__ == "__main__":
    main()
