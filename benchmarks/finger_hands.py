"""Hands written finger by finger: the thumb hand of problems/thumb_sphere.toml.

Measured in one run: ``solve`` (the optimiser's candidates first, then the
derivative-free search) and the derivative-free search alone, each followed by
``verify`` of its answer and a MuJoCo shake; the opened hand (the problem's
start) verified as an escape; and a sweep over the index finger's first link
length (``hand.finger.1.link_lengths.0``), plotted.

Usage: ``python benchmarks/finger_hands.py [--sweep 9]``. Writes
``benchmarks/results/finger_hands.json`` and ``finger_hands_sweep.png``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from _common import RESULTS, ROOT, run, stop_if_interrupted

from cageopt.objects import Pose
from cageopt.posture_search import search_cage
from cageopt.problem import load_problem
from cageopt.verify import verify

PROBLEM = ROOT / "problems" / "thumb_sphere.toml"
FIELD = "hand.finger.1.link_lengths.0"


def solved(optimiser: bool) -> dict[str, Any]:
    from cageopt.sim.shake import shake

    problem = load_problem(PROBLEM)
    began = time.perf_counter()
    result = search_cage(problem, optimiser=optimiser)
    seconds = time.perf_counter() - began
    row: dict[str, Any] = {"status": result.status.value, "found_by": result.found_by,
                           "time_s": seconds, "evaluations": result.evaluations,
                           "proven": result.proven}
    if result.caged and result.candidate is not None:
        c = result.candidate
        began = time.perf_counter()
        report = verify(problem, c.theta, c.pose)
        row.update(gap_score=c.score, theta=c.theta.tolist(), verify=report.verdict.value,
                   verify_s=time.perf_counter() - began,
                   capture_m=None if report.capture is None else report.capture.translation)
        outcome = shake(problem, c.theta, c.pose)
        row.update(shake_tests=outcome.tests, shake_escaped=len(outcome.escaped_tests))
    return row


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    from cageopt.sweep import Span, sweep
    from cageopt.viz import plot_sweep, save_figure

    results["problem"] = "problems/thumb_sphere.toml"
    results["solve"] = solved(True)
    stop_if_interrupted()
    results["search_only"] = solved(False)
    stop_if_interrupted()
    problem = load_problem(PROBLEM)
    began = time.perf_counter()
    opened = verify(problem, problem.start_theta, Pose(np.array([0.0, 0.0, 0.06])))
    results["opened"] = {"verdict": opened.verdict.value, "time_s": time.perf_counter() - began}
    stop_if_interrupted()
    frame = sweep(problem, {FIELD: Span(0.03, 0.07, args.sweep)}, executor="serial",
                  progress=False)
    stop_if_interrupted()
    results["sweep"] = {"field": FIELD, "rows": [
        {"value": float(row[FIELD]), "caged": bool(row["caged"]),
         "margin": float(row["margin"]), "time_s": float(row["time_s"])}
        for _, row in frame.sort_values(FIELD).iterrows()]}
    figure = plot_sweep(frame, FIELD, title="thumb hand: gap score of the proven cage")
    save_figure(figure, RESULTS / "finger_hands_sweep.png")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=int, default=9, help="designs of the sweep")
    run("finger_hands", measure, parser, needs=("mujoco",))
