"""The Shadow hand (gymnasium-robotics' MJCF, problems/shadow_sphere.toml).

Measured in one run: ``solve`` (the derivative-free search, every candidate
judged by ``verify``), then ``verify`` of its answer with its capture region,
the MuJoCo shake in the hand's own geoms, and
the opened hand (every coordinate 0) verified as an escape.

Usage: ``python benchmarks/shadow_hand.py``. Writes
``benchmarks/results/shadow_hand.json``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt.posture_search import search_cage
from cageopt.problem import load_problem
from cageopt.verify import verify

PROBLEM = ROOT / "problems" / "shadow_sphere.toml"


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    from cageopt.sim.shake import shake

    results["problem"] = "problems/shadow_sphere.toml"
    began = time.perf_counter()
    problem = load_problem(PROBLEM)
    results["load_s"] = time.perf_counter() - began
    began = time.perf_counter()
    result = search_cage(problem)
    solve: dict[str, Any] = {"status": result.status.value, "found_by": result.found_by,
                             "time_s": time.perf_counter() - began,
                             "evaluations": result.evaluations, "proven": result.proven}
    results["solve"] = solve
    stop_if_interrupted()
    candidate = result.candidate
    if result.caged and candidate is not None:
        began = time.perf_counter()
        report = verify(problem, candidate.theta, candidate.pose)
        solve.update(theta=candidate.theta.tolist(), position=candidate.pose.position.tolist(),
                     gap_score=candidate.score, clearance=candidate.clearance,
                     verify=report.verdict.value, verify_s=time.perf_counter() - began,
                     capture_m=None if report.capture is None else report.capture.translation)
        stop_if_interrupted()
        began = time.perf_counter()
        outcome = shake(problem, candidate.theta, candidate.pose)
        solve.update(shake_tests=outcome.tests, shake_escaped=len(outcome.escaped_tests),
                     shake_s=time.perf_counter() - began)
        stop_if_interrupted()
        began = time.perf_counter()
        opened = verify(problem, np.zeros(problem.hand.coordinates), candidate.pose)
        results["opened"] = {"verdict": opened.verdict.value,
                             "time_s": time.perf_counter() - began}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    run("shadow_hand", measure, parser, needs=("mujoco", "gymnasium_robotics"))
