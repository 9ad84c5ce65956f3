"""What does a physics engine say about our cages? The MuJoCo shake test
(``cageopt.sim``) beside our certificate (``check``) and the independent
verifier (``verify``), on the paper's and the optimiser's cages of the three
paper problems, and on hands opened step by step (θ̄ → s·θ̄, s = 1, 0.95, …).

At each step the object keeps its pose when it is still collision-free there,
else it is placed again on the palm axis (``pose`` column). A problem's steps
stop once all three say "not caged" (check not caged, shake escaped, verify not
caged) twice in a row, or at s = 0.3.

Usage: ``python benchmarks/shake_table.py [--seed 0] [--no-verify]``.
Writes ``benchmarks/results/shake_table.{json,md}`` (with the 1-min load).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, write_results

from cageopt import certify, load_problem
from cageopt.objects import Pose
from cageopt.problem import Problem
from cageopt.sim.shake import ShakeSettings, shake
from cageopt.synthesis import synthesize

SCALES = [round(1.0 - 0.05 * k, 2) for k in range(15)]  # 1.0 … 0.3


def _step(problem: Problem, theta: np.ndarray, pose: Pose | None, seed: int, with_verify: bool
          ) -> tuple[dict[str, Any], Pose]:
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


def _sequence(problem: Problem, source: str, theta: Any, pose: Pose | None, seed: int,
              with_verify: bool) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    quiet = 0
    for s in SCALES:
        scaled = np.asarray(theta, float) * s
        row, placed = _step(problem, scaled, pose, seed, with_verify)
        pose = pose or placed  # the cage's pose is kept while it stays collision-free
        row = {"problem": problem.object.shape, "source": source, "s": s,
               "theta": scaled.tolist(), **row}
        rows.append(row)
        print(f"{row['problem']:>6} {source:>9} s={s:.2f} check={row['check']!s:<5} "
              f"shake={row['shake']:<8} verify={row.get('verify', '—')}", flush=True)
        closed = row["check"] or row["shake"] == "stayed" or row.get("verify") == "caged"
        quiet = 0 if closed else quiet + 1
        if quiet >= 2:
            break
    return rows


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


def _markdown(rows: list[dict[str, Any]], summary: list[dict[str, Any]],
              meta: dict[str, Any]) -> str:
    def s(value: Any) -> str:
        return "—" if value is None else f"{value:.2f}"

    lines = ["# Shake test (MuJoCo) beside check and verify", "",
             f"{meta['machine']}; load {meta['load_1min']:.2f} (1 min) at the start; seed "
             f"{meta['seed']}; {meta['tests']} tests per shake; total {meta['wall_s']:.0f} s.",
             "", "## Where each stops saying caged (θ̄ → s·θ̄)", "",
             "| problem | cage | check caged down to s | shake stayed down to s | verify caged "
             "down to s | shake: proven escape from s | verify: escape from s |",
             "|---|---|---|---|---|---|---|"]
    for r in summary:
        lines.append(f"| {r['problem']} | {r['source']} | {s(r['check_caged_down_to'])} | "
                     f"{s(r['shake_stayed_down_to'])} | {s(r['verify_caged_down_to'])} | "
                     f"{s(r['shake_proven_escape_from'])} | {s(r['verify_escape_from'])} |")
    lines += ["", "## Every step", "",
              "| problem | cage | s | pose | check | shake | escaped tests | proven | max "
              "penetration [mm] | shake [s] | sim-s/wall-s | verify |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pen = "—" if r["max_penetration"] is None else f"{1e3 * r['max_penetration']:.2f}"
        sec = "—" if r["shake_s"] is None else f"{r['shake_s']:.2f}"
        rate = "—" if r["sim_per_wall"] is None else f"{r['sim_per_wall']:.0f}"
        esc = "—" if r["escaped_tests"] is None else str(r["escaped_tests"])
        proven = {None: "—", True: "yes", False: "no"}[r["escape_proven"]]
        lines.append(f"| {r['problem']} | {r['source']} | {r['s']:.2f} | {r['pose']} | "
                     f"{'caged' if r['check'] else 'not caged'} | {r['shake']} | {esc} | "
                     f"{proven} | {pen} | {sec} | {rate} | {r.get('verify', '—')} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-verify", action="store_true", help="leave out verify's column")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    started = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for shape, paper_theta in PAPER_THETA.items():
        problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
        rows += _sequence(problem, "paper", paper_theta, None, args.seed, not args.no_verify)
        result = synthesize(problem)
        if result.caged:
            rows += _sequence(problem, "optimiser", result.theta, result.object_pose, args.seed,
                              not args.no_verify)
    meta = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
            "load_1min": load, "seed": args.seed, "tests": ShakeSettings().tests,
            "wall_s": time.perf_counter() - started, "load_1min_end": os.getloadavg()[0]}
    summary = _summary(rows)
    table = _markdown(rows, summary, meta)
    write_results("shake_table", {"meta": meta, "summary": summary, "rows": rows}, table)
    print(table)


if __name__ == "__main__":
    main()
