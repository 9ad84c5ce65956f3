"""The paper sphere's equal-margin cages in MuJoCo: which of them each second
objective (the smallest proven opening threshold, the default; the largest
proven capture region) keeps, and how far each can be opened (θ̄ → s·θ̄)
before the shake test lets the sphere out.

Each distinct cage that ``synthesize`` compares is shaken at s = 1, 0.95, …,
0.8 with its own pose (``cageopt.sim.shake``, seed 0), beside its whole proven
opening bracket (the smallest scale proven caged, the largest proven to escape;
the synthesis stops a cage's bisection once it cannot win, so each is
bisected again here).

Usage: ``python benchmarks/capture_shake.py``. Writes
``benchmarks/results/capture_shake.json``; needs the ``sim`` extra (MuJoCo).
"""

from __future__ import annotations

import argparse
from typing import Any

from _common import ROOT, run, stop_if_interrupted

from cageopt import load_problem
from cageopt.capture import with_opening
from cageopt.synthesis import synthesize

SCALES = (1.0, 0.95, 0.9, 0.85, 0.8)


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    from cageopt.sim.shake import ShakeSettings, shake

    problem = load_problem(ROOT / "problems" / "paper_sphere.toml")
    choice = synthesize(problem).capture_choice
    by_capture = synthesize(problem, prefer="capture").capture_choice
    assert choice is not None and by_capture is not None
    capture_pick = by_capture.candidates[by_capture.chosen].theta
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for k, cage in enumerate(choice.candidates):
        stayed = {}
        for s in SCALES:
            report = shake(problem, s * cage.theta, cage.object_pose, ShakeSettings(seed=0))
            stop_if_interrupted()
            stayed[str(s)] = report.verdict.value
        opening = with_opening(problem, cage).opening
        stop_if_interrupted()
        capture = cage.proven.capture
        rows.append({"theta": [float(v) for v in cage.theta], "margin": cage.margin,
                     "position": [float(v) for v in cage.object_pose.position],
                     "translation": None if capture is None else capture.translation,
                     "opening_lo": None if opening is None else opening.lo,
                     "opening_hi": None if opening is None else opening.hi,
                     "chosen": k == choice.chosen,
                     "chosen_by_capture": bool(abs(cage.theta - capture_pick).max() < 1e-9),
                     "shake": stayed})
        print(f"theta3 {cage.theta[2]:.3f}: {stayed}", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    run("capture_shake", measure, parser, needs=("mujoco",))
