"""The escape height under gravity (``verify --gravity``) against ``verify``
of the same configuration without gravity, side by side in one run.

Cases (the paper's sphere problem, the sphere where the optimiser's cage
put it): the optimiser's cage (h = ∞), its hand opened to 0.83 of θ̄ with
the palm up and down, a cup of straighter fingers (θ̄ = [1.35, 0.2, 0],
whose pass over two adjacent fingertips is known from the geometry, printed
beside the bracket), and the open flat hand with the palm up. Each is timed
as the fastest of ``--repeats`` calls of each kind, alternating which runs
first; the ratio is the bracket's time over the plain verify's (the bracket
includes that verify), in wall time and in CPU time (``time.process_time``:
the machine is shared).

Usage: ``python benchmarks/escape_height.py [--repeats 3]``. Writes
``benchmarks/results/escape_height.json``. Not a test: the times depend on
the machine and its load.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np
from _common import ROOT, run, stop_if_interrupted

from cageopt import Pose, load_problem
from cageopt.problem import Problem
from cageopt.verify import verify

#: The optimiser's sphere cage (`cageopt solve problems/paper_sphere.toml --json`).
OPTIMISER = [1.4689537284339576, 0.10184259836093813, 0.9305030217812651]
START = [0.0, 0.0, 0.12026432579050171]
CASES = [
    ("optimiser's cage", OPTIMISER, START, "palm-up"),
    ("opened to 0.83", list(0.83 * np.array(OPTIMISER)), START, "palm-up"),
    ("opened to 0.83", list(0.83 * np.array(OPTIMISER)), START, "palm-down"),
    ("cup [1.35, 0.2, 0]", [1.35, 0.2, 0.0], START, "palm-up"),
    ("open flat hand", [0.0, 0.0, 0.0], [0.0, 0.0, 0.115], "palm-up"),
]


def tip_pass(problem: Problem, theta: list[float], start_height: float) -> float | None:
    """The rise [m] over the pass between two adjacent fingertips: the top of the
    circle where their spheres of radius r + r_f meet (None when they do not)."""
    tips = problem.hand.joint_positions(np.array(theta))[:, -1, :]
    half = 0.5 * float(np.linalg.norm(tips[0] - tips[1]))
    grown = problem.object.size + problem.hand.finger_radius
    if half >= grown:
        return None
    return float(tips[0, 2]) + math.sqrt(grown ** 2 - half ** 2) - start_height


def _timed(call: Any) -> tuple[float, float, Any]:
    """Wall time [s], CPU time of this process [s] (the honest measure under
    load), and the call's result."""
    began, cpu = time.perf_counter(), time.process_time()
    result = call()
    return time.perf_counter() - began, time.process_time() - cpu, result


def _row(problem: Problem, name: str, theta: list[float], start: list[float], gravity: str,
         repeats: int) -> dict[str, Any]:
    pose = Pose(np.array(start))
    plain_times, height_times, plain_cpu, height_cpu = [], [], [], []
    report = None
    for k in range(repeats):
        calls = [("plain", lambda: verify(problem, theta, pose)),
                 ("height", lambda: verify(problem, theta, pose, gravity=gravity))]
        for which, call in calls if k % 2 == 0 else calls[::-1]:
            seconds, cpu, result = _timed(call)
            stop_if_interrupted()
            (plain_times if which == "plain" else height_times).append(seconds)
            (plain_cpu if which == "plain" else height_cpu).append(cpu)
            if which == "height":
                report = result
    assert report is not None and report.escape_height is not None
    height = report.escape_height.to_json()
    plain, bracketed = min(plain_times), min(height_times)
    return {"case": name, "theta": [float(v) for v in theta], "gravity": gravity,
            "verdict": report.verdict.value, "hold": height["hold"],
            "lower": height["lower"], "upper": height["upper"],
            "known_rise": (tip_pass(problem, theta, start[2])
                           if gravity == "palm-up" and name.startswith(("cup", "opened"))
                           else None),
            "cells": height["cells"], "cell_size": height["cell_size"],
            "path_poses": len(height["path"]), "verify_s": plain, "height_s": bracketed,
            "ratio": bracketed / plain, "verify_cpu_s": min(plain_cpu),
            "height_cpu_s": min(height_cpu), "cpu_ratio": min(height_cpu) / min(plain_cpu),
            "verify_times_s": plain_times, "height_times_s": height_times}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    problem = load_problem(ROOT / "problems" / "paper_sphere.toml")
    rows: list[dict[str, Any]] = []
    results["rows"] = rows
    results["repeats"] = args.repeats
    for name, theta, start, gravity in CASES:
        rows.append(_row(problem, name, theta, start, gravity, args.repeats))
        print(f"{name}, {gravity}: {rows[-1]['hold']} [{rows[-1]['lower']}, "
              f"{rows[-1]['upper']}] in {rows[-1]['height_s']:.3f} s "
              f"({rows[-1]['ratio']:.1f}x verify)", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="calls of each kind per case")
    run("escape_height", measure, parser)


if __name__ == "__main__":
    main()
