"""What does a physics engine say about our cages? The MuJoCo shake test
(``cageopt.sim``) beside our certificate (``check``) and the independent
verifier (``verify``), on the paper's and the optimiser's cages of the three
paper problems, and on hands opened step by step (θ̄ → s·θ̄, s = 1, 0.95, …).

At each step the object keeps its pose when it is still collision-free there,
else it is placed again on the palm axis (``pose`` column). A problem's steps
stop once all three say "not caged" (check not caged, shake escaped, verify not
caged) twice in a row, or at s = 0.3.

Usage: ``python benchmarks/shake_table.py [--seed 0] [--no-verify] [--problem disk]``.
Writes ``benchmarks/results/shake_table.json``; needs the ``sim`` extra (MuJoCo).
``--problem`` measures one paper problem's two sequences and keeps the other
problems' rows of the results file as they were (its ``meta.kept`` says
from which run).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import PAPER_THETA, RESULTS, ROOT, run, stop_if_interrupted

from cageopt import certify, load_problem
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.synthesis import synthesize

SCALES = [round(1.0 - 0.05 * k, 2) for k in range(15)]  # 1.0 … 0.3


def _step(problem: Problem, theta: np.ndarray, pose: Pose | None, seed: int, with_verify: bool
          ) -> tuple[dict[str, Any], Pose]:
    from cageopt.sim.shake import ShakeSettings, shake  # the sim extra: checked by run()

    given = certify(problem, theta, pose) if pose is not None else None
    kept = given is not None and given.clearance > 0.0
    cert = given if given is not None and kept else certify(problem, theta, None)
    row: dict[str, Any] = {"pose": "kept" if kept else "placed", "check": cert.caged,
                           "margin": cert.margin, "clearance": cert.clearance,
                           "object_pose": cert.object_pose.to_json()}
    if cert.clearance > 0.0:
        report = shake(problem, theta, cert.object_pose, ShakeSettings(seed=seed))
        row.update({"shake": report.verdict.value, "escaped_tests": len(report.escaped_tests),
                    "escape_proven": report.escape_proven,
                    "max_penetration": report.max_penetration, "shake_s": report.time_s,
                    "sim_per_wall": report.sim_seconds_per_wall_second})
    else:
        row.update({"shake": "collides", "escaped_tests": None, "escape_proven": None,
                    "max_penetration": None, "shake_s": None, "sim_per_wall": None})
    if with_verify:
        from cageopt.verify import verify

        found = verify(problem, theta, cert.object_pose, seed=seed)
        row.update({"verify": found.verdict.value, "verify_s": found.time_s})
    return row, cert.object_pose


def _sequence(rows: list[dict[str, Any]], problem: Problem, source: str, theta: Any,
              pose: Pose | None, seed: int, with_verify: bool) -> None:
    """Append the steps s = 1, 0.95, … of one cage to ``rows``."""
    quiet = 0
    for s in SCALES:
        scaled = np.asarray(theta, float) * s
        row, placed = _step(problem, scaled, pose, seed, with_verify)
        stop_if_interrupted()
        pose = pose or placed  # the cage's pose is kept while it stays collision-free
        row = {"problem": problem.object.shape, "source": source, "s": s,
               "theta": scaled.tolist(), **row}
        rows.append(row)
        print(f"{row['problem']:>6} {source:>9} s={s:.2f} check={row['check']!s:<5} "
              f"shake={row['shake']:<8} verify={row.get('verify', '—')}", file=sys.stderr,
              flush=True)
        closed = row["check"] or row["shake"] == "stayed" or row.get("verify") == "caged"
        quiet = 0 if closed else quiet + 1
        if quiet >= 2:
            break


def _summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per cage: the smallest s down to which each method still says caged
    without a break (check caged, shake stayed, verify caged) and the largest s
    at which verify or the shake proves an escape."""
    out = []
    for key in dict.fromkeys((r["problem"], r["source"]) for r in rows):
        seq = [r for r in rows if (r["problem"], r["source"]) == key]

        def last(ok: Any, seq: list[dict[str, Any]] = seq) -> float | None:
            found = None
            for r in seq:
                if not ok(r):
                    break
                found = r["s"]
            return found

        def first(ok: Any, seq: list[dict[str, Any]] = seq) -> float | None:
            return next((r["s"] for r in seq if ok(r)), None)

        out.append({"problem": key[0], "source": key[1],
                    "check_caged_down_to": last(lambda r: r["check"]),
                    "shake_stayed_down_to": last(lambda r: r["shake"] == "stayed"),
                    "verify_caged_down_to": last(lambda r: r.get("verify") == "caged"),
                    "shake_proven_escape_from": first(lambda r: bool(r["escape_proven"])),
                    "verify_escape_from": first(lambda r: r.get("verify") == "escapes")})
    return out


def kept_rows(path: Path, measured: str) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The rows of the results file ``path`` of every problem but ``measured``
    (none when it is missing), and which run they come from."""
    if not path.exists():
        return [], {}
    previous = json.loads(path.read_text())
    rows = [row for row in previous.get("rows", []) if row["problem"] != measured]
    return rows, {"problems": sorted({row["problem"] for row in rows}),
                  "date": previous.get("date"), "command": previous.get("command")}


def merged(measured: list[dict[str, Any]], kept: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of both, by problem in the order of the paper problems; each
    problem's steps in their own order."""
    order = list(PAPER_THETA)
    return sorted(measured + kept, key=lambda row: order.index(row["problem"]))


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    from cageopt.sim.shake import ShakeSettings

    results["meta"] = {"seed": args.seed, "tests": ShakeSettings().tests}
    kept: list[dict[str, Any]] = []
    if args.problem:
        kept, results["meta"]["kept"] = kept_rows(RESULTS / "shake_table.json", args.problem)
    started = time.perf_counter()
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    try:
        for shape, paper_theta in PAPER_THETA.items():
            if args.problem and shape != args.problem:
                continue
            problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
            _sequence(rows, problem, "paper", paper_theta, None, args.seed, not args.no_verify)
            result = synthesize(problem)
            stop_if_interrupted()
            if result.caged:
                _sequence(rows, problem, "optimiser", result.theta, result.object_pose,
                          args.seed, not args.no_verify)
    finally:
        results["meta"]["wall_s"] = time.perf_counter() - started
        rows[:] = merged(rows, kept)
        results["summary"] = _summary(rows)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-verify", action="store_true", help="leave out verify's column")
    parser.add_argument("--problem", choices=sorted(PAPER_THETA),
                        help="measure this paper problem only, keep the others' rows")
    run("shake_table", measure, parser, needs=("mujoco",))
