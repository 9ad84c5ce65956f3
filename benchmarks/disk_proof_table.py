"""The centre-flood proof of a disk cage (``cageopt.proofs.centre_flood``) on three
configurations, as ``certify`` runs it: the optimiser's cage of
``problems/paper_disk.toml``, the paper's own θ̄ of that problem, and the disk
counterexample of docs/reference.md (``problems/disk_counterexample.toml``, at
the pose its header gives). Reported: the proof's verdict, the cubes of centres
it reached and the walls around them, the cells it classified, its time.

Usage: ``python benchmarks/disk_proof_table.py``. Writes
``benchmarks/results/disk_proof.json``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

from cageopt import certify, load_problem
from cageopt.objects import Pose
from cageopt.synthesis import synthesize

#: The counterexample's pose (problems/disk_counterexample.toml, its header).
COUNTEREXAMPLE = Pose(np.array([0.060811183182043094, 0.06081118318204309, 0.095]),
                      np.array([0.7071067811865476, -0.5, -0.5, 0.0]))


def configurations() -> list[tuple[str, Any, Any, Pose | None]]:
    """(label, problem, θ̄ [rad], pose or None: placed by certify)."""
    disk = load_problem(ROOT / "problems" / "paper_disk.toml")
    cage = synthesize(disk)
    counter = load_problem(ROOT / "problems" / "disk_counterexample.toml")
    theta = ", ".join(f"{v:.3f}" for v in cage.theta)
    return [(f"optimiser's cage of `paper_disk.toml` (θ̄ = [{theta}])", disk, cage.theta,
             cage.object_pose),
            (f"`paper_disk.toml` at the paper's θ̄ = {PAPER_THETA['disk']}", disk,
             np.array(PAPER_THETA["disk"]), None),
            ("the counterexample (`disk_counterexample.toml`)", counter, counter.start_theta,
             COUNTEREXAMPLE)]


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for label, problem, theta, pose in configurations():
        certificate = certify(problem, theta, pose)
        stop_if_interrupted()
        proof = certificate.disk_proof
        if proof is None:
            raise SystemExit(f"{label}: the disk proof did not run ({certificate.failures})")
        found = proof.details_json()
        rows.append({"configuration": label, "caged": certificate.caged,
                     "status": found["status"], "cubes": found["cubes"],
                     "walls": found["walls"], "cells": found["cells"],
                     "time_s": found["time_s"], "reason": found["reason"]})
        print(f"{label}: {found['status']} in {found['time_s']:.2f} s", file=sys.stderr,
              flush=True)


if __name__ == "__main__":
    run("disk_proof", measure, argparse.ArgumentParser(description=__doc__.splitlines()[0]))
