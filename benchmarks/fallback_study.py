"""When should ``synthesize(solver="auto")`` fall back to IPOPT? Both rules, by evidence.

The rules (``cageopt.synthesis.FALLBACKS``):

* ``uncertified`` — IPOPT from the same starts whenever SQP yields no
  certified cage;
* ``promising`` — the same, except when every converged SQP optimum has a
  margin ≤ 0 (then SQP's "no cage" stands and IPOPT is skipped).

Random designs (seeded, design k from ``default_rng([seed, k])`` so that a
resumed run draws the same ones): the three shapes in turn, 1–4 links of
random lengths, 3–6 fingers (sphere, disk) or 2 (ring), random palm, finger
radius, object size and joint limits. Each design is synthesised with both
rules, one after the other. A rule *misses* a cage when the other certifies
one and it does not.

Every design's row is appended to ``benchmarks/results/fallback_study.jsonl``
as soon as it is done, and a rerun continues where that file ends, so an
interruption loses at most one design. ``--report`` only rewrites the
summary (``fallback_study.json``) from the rows.

Usage: ``python benchmarks/fallback_study.py [--designs 2100] [--seed 7] [--report]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Any

import numpy as np
from _common import RESULTS, run, stop_if_interrupted

from cageopt import problem_from_dict
from cageopt.errors import CageoptError
from cageopt.synthesis import FALLBACKS, synthesize

ROWS = RESULTS / "fallback_study.jsonl"
SHAPES = ("sphere", "disk", "ring")


def random_design(shape: str, rng: np.random.Generator) -> dict[str, Any]:
    """One random problem of ``shape`` as a problem dictionary (may be invalid)."""
    links = int(rng.integers(1, 5))
    lower = rng.uniform(-0.3, 0.2, links)
    upper = rng.uniform(0.8, 2.2, links)
    hand: dict[str, Any] = {
        "link_lengths": [float(v) for v in rng.uniform(0.03, 0.15, links)],
        "joint_limits": [[float(a), float(b)] for a, b in zip(lower, upper, strict=True)],
        "finger_radius": float(rng.uniform(0.004, 0.02)),
    }
    if shape == "ring":
        hand["fingers"] = 2
        hand["palm_length"] = float(rng.uniform(0.08, 0.3))
        core = float(rng.uniform(0.04, 0.2))
        tube = float(rng.uniform(0.02, min(0.16, 1.6 * core)))
        obj: dict[str, Any] = {"shape": "ring", "outer_diameter": 2 * core + tube,
                               "inner_diameter": 2 * core - tube,
                               "quaternion": [0.7071068, 0.0, 0.7071068, 0.0]}
    else:
        hand["fingers"] = int(rng.integers(3, 7))
        hand["palm_circumradius"] = float(rng.uniform(0.04, 0.15))
        obj = {"shape": shape, "radius": float(rng.uniform(0.03, 0.18))}
    return {"hand": hand, "object": obj, "start": {"theta": [float(v) for v in lower]}}


def run_design(index: int, seed: int) -> dict[str, Any]:
    """Both rules on design ``index``: the row written to the JSONL file."""
    shape = SHAPES[index % len(SHAPES)]
    data = random_design(shape, np.random.default_rng([seed, index]))
    row: dict[str, Any] = {"design": index, "shape": shape,
                           "links": len(data["hand"]["link_lengths"]),
                           "fingers": data["hand"]["fingers"]}
    try:
        problem = problem_from_dict(data, name=f"design{index}")
    except CageoptError as error:  # an invalid draw (e.g. fingers crowding the palm)
        row["skipped"] = str(error)
        return row
    for rule in FALLBACKS:
        started = time.perf_counter()
        result = synthesize(problem, fallback=rule)
        sqp = [s for s in result.starts if s.solver == "sqp"]
        row[rule] = {
            "status": result.status.value,
            "margin": None if np.isnan(result.margin) else result.margin,
            "time_s": time.perf_counter() - started,
            "ipopt": any(s.solver == "ipopt" for s in result.starts),
            "sqp_best": max((s.margin for s in sqp if s.status.converged), default=None),
        }
    return row


def summarise(rows: list[dict[str, Any]], seed: int) -> dict[str, Any]:
    done = [r for r in rows if "skipped" not in r]
    a, b = FALLBACKS

    def caged(row: dict[str, Any], rule: str) -> bool:
        return bool(row[rule]["status"] == "caged")

    missed = [r for r in done if caged(r, a) and not caged(r, b)]
    extra = [r for r in done if caged(r, b) and not caged(r, a)]
    by_shape = {}
    for shape in SHAPES:
        mine = [r for r in done if r["shape"] == shape]
        by_shape[shape] = {
            "designs": len(mine),
            "caged": sum(caged(r, a) for r in mine),
            "ipopt_runs": {rule: sum(r[rule]["ipopt"] for r in mine) for rule in FALLBACKS},
            "missed_by_promising": sum(caged(r, a) and not caged(r, b) for r in mine),
            "total_s": {rule: sum(r[rule]["time_s"] for r in mine) for rule in FALLBACKS},
        }
    return {
        "seed": seed,
        "designs": len(done),
        "skipped_invalid": len(rows) - len(done),
        "same_status": sum(r[a]["status"] == r[b]["status"] for r in done),
        "caged": {rule: sum(caged(r, rule) for r in done) for rule in FALLBACKS},
        "missed_by_promising": [{"design": r["design"], "shape": r["shape"],
                                 a: [r[a]["status"], r[a]["margin"]],
                                 b: [r[b]["status"], r[b]["margin"]],
                                 "sqp_best": r[b]["sqp_best"]} for r in missed],
        "missed_by_uncertified": [r["design"] for r in extra],
        "same_margin_both_caged": sum(
            abs(r[a]["margin"] - r[b]["margin"]) <= 1e-9 for r in done
            if caged(r, a) and caged(r, b)),
        "ipopt_runs": {rule: sum(r[rule]["ipopt"] for r in done) for rule in FALLBACKS},
        "total_s": {rule: sum(r[rule]["time_s"] for r in done) for rule in FALLBACKS},
        "median_ms": {rule: 1e3 * statistics.median(r[rule]["time_s"] for r in done)
                      for rule in FALLBACKS} if done else {},
        "by_shape": by_shape,
    }


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    rows = [json.loads(line) for line in ROWS.read_text().splitlines()
            if line.strip()] if ROWS.exists() else []
    rows = [r for r in rows if r.get("seed", args.seed) == args.seed]
    try:
        if not args.report:
            run_designs(args, rows)
    finally:
        results.update(summarise(rows, args.seed))


def run_designs(args: argparse.Namespace, rows: list[dict[str, Any]]) -> None:
    """Append every design not yet in ``rows`` (and in the JSONL file) to both."""
    done = {r["design"] for r in rows}
    with ROWS.open("a") as out:
        for index in range(args.designs):
            if index in done:
                continue
            row = {"seed": args.seed, **run_design(index, args.seed)}
            stop_if_interrupted()
            out.write(json.dumps(row) + "\n")
            out.flush()
            rows.append(row)
            if "skipped" not in row:
                x, y = (row[rule] for rule in FALLBACKS)
                print(f"{index:5d} {row['shape']:6s} {x['status']:13s} "
                      f"{1e3 * x['time_s']:6.1f} ms | {y['status']:13s} "
                      f"{1e3 * y['time_s']:6.1f} ms", file=sys.stderr, flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=2100)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--report", action="store_true", help="only summarise the rows")
    run("fallback_study", measure, parser)
