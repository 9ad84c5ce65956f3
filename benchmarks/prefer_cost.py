"""What each second objective costs: ``synthesize`` of the paper's three
problems with ``prefer="capture"`` and ``prefer="opening"`` (the default),
side by side in one run, and the cage each keeps.

The opening threshold costs a bisection of proofs per compared cage (six
proofs from [0, 1] at a width of 1/64, each within 2 s); a problem with one
cage within the margin tolerance (the disk) runs none, nor does a torus (the
ring: compared by the capture either way). Each time is the fastest of
``--repeats`` calls, the two preferences alternating.

Usage: ``python benchmarks/prefer_cost.py [--repeats 2]``. Writes
``benchmarks/results/prefer_cost.json``.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from _common import ROOT, run, stop_if_interrupted

from cageopt import load_problem
from cageopt.synthesis import synthesize

PROBLEMS = ("paper_sphere", "paper_disk", "paper_ring")
PREFERENCES = ("capture", "opening")


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for name in PROBLEMS:
        problem = load_problem(ROOT / "problems" / f"{name}.toml")
        times: dict[str, list[float]] = {prefer: [] for prefer in PREFERENCES}
        found: dict[str, Any] = {}
        for _ in range(args.repeats):  # the preferences alternate: no order effect
            for prefer in PREFERENCES:
                began = time.perf_counter()
                found[prefer] = synthesize(problem, prefer=prefer)
                times[prefer].append(time.perf_counter() - began)
                stop_if_interrupted()
        row: dict[str, Any] = {"problem": name}
        for prefer, result in found.items():
            choice = result.capture_choice
            assert result.theta is not None and choice is not None
            row[prefer] = {"time_s": min(times[prefer]),
                           "theta": [float(v) for v in result.theta],
                           "chosen_by": choice.chosen_by.value,
                           "candidates": len(choice.candidates)}
            print(f"{name} {prefer}: {min(times[prefer]):.2f} s, theta {row[prefer]['theta']}",
                  flush=True)
        rows.append(row)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2, help="calls per measurement")
    run("prefer_cost", measure, parser)
