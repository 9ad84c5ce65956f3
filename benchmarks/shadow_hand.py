"""The Shadow hand (gymnasium-robotics' MJCF, problems/shadow_sphere.toml).

Measured in one run: ``solve`` (the derivative-free search, every candidate
judged by ``verify``), beside the same search scored from scratch (every
capsule and the palm measured at every score, the widest way out by one-step
updates: the reference the score's kept distances and line sweeps must match
bit for bit, same cage), then ``verify`` of its answer with its capture region,
the MuJoCo shake in the hand's own geoms,
the opened hand (every coordinate 0) verified as an escape, and ``plan`` by
both methods (the search's cage approached from the open hand: the straight
segment or RRT-Connect, every edge proven against the real bodies), wall and
CPU time each; then the ring (problems/shadow_ring.toml): ``solve`` by the
ring search, ``verify`` of its answer and the MuJoCo shake.

Usage: ``python benchmarks/shadow_hand.py``. Writes
``benchmarks/results/shadow_hand.json``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any
from unittest import mock

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt._validate import FloatArray
from cageopt.geometry import HandShape
from cageopt.posture_search import search_cage, serial
from cageopt.problem import load_problem
from cageopt.verify import verify

PROBLEM = ROOT / "problems" / "shadow_sphere.toml"
RING = ROOT / "problems" / "shadow_ring.toml"


class _FromScratch(serial.SerialScorer):
    """The score with every capsule and the palm measured at every call."""

    def distance(self, theta: FloatArray) -> FloatArray:
        return HandShape.of(self.hand, theta).sphere_clearance(self.points, 0.0)


def _one_step_way_out(distance: FloatArray) -> FloatArray:
    """The widest way out's fixed point by one-step updates from every neighbour."""
    best = np.full(distance.shape, -np.inf)  # the boundary's own distance, −∞ inside
    edge = (slice(None), slice(None))
    for axis in range(3):
        for end in (0, -1):
            index = (*edge[:axis], end)
            best[index] = distance[index]
    padded = np.full(np.add(distance.shape, 2), -np.inf)
    while True:
        padded[1:-1, 1:-1, 1:-1] = best
        around = np.max([np.roll(padded, shift, axis)[1:-1, 1:-1, 1:-1]
                         for axis in range(3) for shift in (1, -1)], axis=0)
        grown = np.maximum(best, np.minimum(distance, around))
        if np.array_equal(grown, best):
            return best
        best = grown


def _reference_solve(problem: Any, solve: dict[str, Any]) -> None:
    """The search scored from scratch, timed beside the kept score's."""
    began = time.perf_counter()
    with mock.patch.object(serial, "SerialScorer", _FromScratch), \
            mock.patch.object(serial, "widest_way_out", _one_step_way_out):
        reference = search_cage(problem)
    solve["from_scratch"] = {
        "status": reference.status.value, "time_s": time.perf_counter() - began,
        "evaluations": reference.evaluations,
        "same_theta": reference.theta is not None and solve.get("theta") is not None
        and bool(np.array_equal(reference.theta, solve["theta"]))}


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
        stop_if_interrupted()
    _plans(problem, results)
    _ring(results)
    _reference_solve(problem, solve)


def _ring(results: dict[str, Any]) -> None:
    """The ring: solve (the ring search), verify, shake; wall and CPU time."""
    from cageopt.sim.shake import shake

    problem = load_problem(RING)
    began, cpu = time.perf_counter(), time.process_time()
    found = search_cage(problem)
    ring: dict[str, Any] = {"status": found.status.value, "time_s": time.perf_counter() - began,
                            "cpu_s": time.process_time() - cpu, "evaluations": found.evaluations,
                            "proven": found.proven}
    results["ring"] = ring
    candidate = found.candidate
    if found.caged and candidate is not None:
        began = time.perf_counter()
        report = verify(problem, candidate.theta, candidate.pose)
        method = report.method
        ring.update(clearance=candidate.clearance, verify=report.verdict.value,
                    method=None if method is None else method.value,
                    verify_s=time.perf_counter() - began)
        began = time.perf_counter()
        outcome = shake(problem, candidate.theta, candidate.pose)
        ring.update(shake_tests=outcome.tests, shake_escaped=len(outcome.escaped_tests),
                    shake_s=time.perf_counter() - began)
    stop_if_interrupted()


def _plans(problem: Any, results: dict[str, Any]) -> None:
    """``plan`` by both methods: status, approach, path, checks, wall and CPU time."""
    from cageopt import plan

    results["plan"] = {}
    for method in ("optimise", "rrt"):
        began, cpu = time.perf_counter(), time.process_time()
        found = plan(problem, method, 0)
        stats = found.stats
        results["plan"][method] = {
            "status": found.status.value, "time_s": time.perf_counter() - began,
            "cpu_s": time.process_time() - cpu, "states": len(found.path),
            "approach": stats.extra.get("approach"), "approach_s": stats.extra.get(
                "approach_time_s"), "collision_checks": stats.collision_checks,
            "path_certified": stats.path_certified, "min_clearance": stats.path_min_clearance}
        stop_if_interrupted()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    run("shadow_hand", measure, parser, needs=("mujoco", "gymnasium_robotics"))
