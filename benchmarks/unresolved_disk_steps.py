"""Which step of ``verify``'s disk cascade decides the candidates ``certify`` leaves unresolved.

``benchmarks/disk_proof_attempts.py`` records every disk proof of the random
disk designs' syntheses with its θ̄ and pose, also of the syntheses with the
flood alone (``flood_alone``). Here each candidate whose centre flood ran out
of cells in those (status ``unresolved``), at most
``--candidates`` per design, is proven again by each step of the disk
cascade alone (:data:`cageopt.proofs.cascade.CASCADES`, the same provers on
the task ``verify`` builds: its resolution, default budget, seed 0, the fcl
collision test): the first cells, the escape try, the centre flood, the
longer escape search, and, for the first ``--last-cells`` candidates of each
design, the last cells. The cascade's own verdict follows from these: its
steps are deterministic and each runs when its condition holds of the
attempts before it, so the first step that decides, in the cascade's order
and under its conditions, is the one that decides ``verify``. ``--check K``
runs ``verify`` itself on the first K candidates that do not get the last
cells alone, to confirm that (its cascade runs them: a verdict of the last
cells on one more candidate).

Usage: ``python benchmarks/unresolved_disk_steps.py [--candidates 6] [--last-cells 1]
[--check 1]``. Writes ``benchmarks/results/unresolved_disk_steps.json``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS, ignore_sigint, run, stop_if_interrupted
from solver_comparison import random_problems
from tables import CASCADE_STEPS

#: The disk cascade's steps, in its order (their provers: ``CASCADES["disk"]``).
STEPS = tuple(CASCADE_STEPS)
#: The last step, run only on the first ``--last-cells`` candidates of a design.
LAST = STEPS[-1]


def unresolved_candidates(per_design: int) -> list[dict[str, Any]]:
    """The candidates whose flood ran out of cells in ``disk_proof_attempts.json``'s
    syntheses with the flood alone: ``per_design`` at most of each design, in
    the synthesis' order."""
    data = json.loads((RESULTS / "disk_proof_attempts.json").read_text())
    found = []
    for row in data["flood_alone"]["rows"]:
        mine = [p for p in row["proofs"] if p["status"] == "unresolved"][:per_design]
        found += [{"seed": row["seed"], "design": row["design"], "index": k,
                   "theta": p["theta"], "object_pose": p["object_pose"]}
                  for k, p in enumerate(mine)]
    return found


def measure_candidate(job: tuple[dict[str, Any], bool, bool]) -> dict[str, Any]:
    """Each step alone on one candidate, the cascade's verdict read off them,
    and (``check``) ``verify``'s own."""
    import numpy as np

    from cageopt.collision import fcl_collision
    from cageopt.objects import Pose
    from cageopt.proofs.cascade import CASCADES, Task
    from cageopt.verify import default_resolution, verify

    candidate, last, check = job
    problem = next(p for i, _, p in random_problems(candidate["design"] + 1, candidate["seed"])
                   if i == candidate["design"])
    pose = Pose(np.array(candidate["object_pose"]["position"]),
                np.array(candidate["object_pose"]["quaternion"]))
    task = Task(problem, np.array(candidate["theta"]), pose, default_resolution(problem),
                collision=fcl_collision)
    steps: dict[str, Any] = {}
    proofs = {}
    for name, step in zip(STEPS, CASCADES["disk"], strict=True):
        if name == LAST and not last:
            continue
        proof = step.prover.decide(task)
        proofs[name] = proof
        steps[name] = {"verdict": proof.verdict.value,
                       "reason": None if proof.reason is None else proof.reason.value,
                       "time_s": proof.time_s}
    row = {**{k: candidate[k] for k in ("seed", "design", "index")}, "steps": steps,
           **cascade_verdict(task, proofs)}
    if check:
        started = time.perf_counter()
        report = verify(problem, candidate["theta"], pose)
        decided = report.outcome.proof
        row["verify"] = {"verdict": report.verdict.value,
                         "method": None if decided is None else decided.method.value,
                         "time_s": time.perf_counter() - started}
    return row


def cascade_verdict(task: Any, proofs: dict[str, Any]) -> dict[str, Any]:
    """The disk cascade's verdict from its steps' proofs: the steps run under
    their conditions, in order, until one decides (``decided_by``; None when
    none does, ``not run`` when the last cells would run but were not)."""
    from cageopt.proofs.cascade import CASCADES

    attempts: list[Any] = []
    spent = 0.0
    for name, step in zip(STEPS, CASCADES["disk"], strict=True):
        if not step.when(task, attempts):
            continue
        if name not in proofs:
            return {"cascade": "unknown", "decided_by": "not run", "cascade_s": spent}
        proof = proofs[name]
        attempts.append(proof)
        spent += proof.time_s
        if proof.verdict.decided:
            return {"cascade": proof.verdict.value, "decided_by": name, "cascade_s": spent}
    return {"cascade": "unknown", "decided_by": None, "cascade_s": spent}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    candidates = unresolved_candidates(args.candidates)
    last = [c["index"] < args.last_cells for c in candidates]
    # verify runs the last cells too: it checks candidates that do not get them alone.
    others = [k for k, alone in enumerate(last) if not alone][:args.check]
    jobs = [(c, alone, k in others) for k, (c, alone) in enumerate(zip(candidates, last,
                                                                      strict=True))]
    jobs.sort(key=lambda job: job[1] or job[2])  # the last cells (minutes each) after the rest
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    pool = multiprocessing.get_context("spawn").Pool(2, initializer=ignore_sigint)
    try:
        for row in pool.imap(measure_candidate, jobs):
            stop_if_interrupted()
            rows.append(row)
            print(f"seed {row['seed']} design {row['design']:2d} #{row['index']}: "
                  f"{row['cascade']} by {row['decided_by']} "
                  + " ".join(f"{k}={v['verdict'][:3]}/{v['time_s']:.1f}s"
                             for k, v in row["steps"].items()),
                  file=sys.stderr, flush=True)
        pool.close()
    finally:
        pool.terminate()  # Ctrl-C: the candidates in progress are dropped, not waited for
        pool.join()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", type=int, default=6,
                        help="unresolved candidates per design (default 6)")
    parser.add_argument("--last-cells", type=int, default=1,
                        help="candidates per design that get the last cells (default 1)")
    parser.add_argument("--check", type=int, default=1,
                        help="candidates (without the last cells alone) whose verdict verify "
                        "itself confirms (default 1)")
    run("unresolved_disk_steps", measure, parser)
