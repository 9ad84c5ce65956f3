"""How many disk candidates whose proof runs out of cells a synthesis should try.

``synthesize`` certifies its candidates best first; for a disk each
certificate runs the centre-flood proof (:mod:`cageopt.proofs.centre_flood`), which on
some designs runs out of its 600 k cells after 5–15 s without a verdict. A
point whose proof failed is not proven again (starts that reach one optimum
mostly polish to one point; ``cageopt.candidates``). Here every disk
design of the random comparison (``solver_comparison.py``) is synthesised
with no limit on the proofs (``disk_proof_attempts=None``), in two
processes, and each proof's outcome and time are recorded in order, grouped
by candidate. Since the candidates are tried in the same order under any
limit, the outcome under a limit of K candidates with a proof that ran out
is read off that sequence: caged exactly when a proof succeeds before or in
the K-th such candidate; the proof time spent is the sequence's up to there.

Usage: ``python benchmarks/disk_proof_attempts.py [--designs 90] [--seeds 1 2]``.
Writes ``benchmarks/results/disk_proof_attempts.json``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ignore_sigint, run
from solver_comparison import random_problems

BUDGETS = (1, 2, 3, 5)


def run_design(seed: int, index: int, designs: int) -> dict[str, Any]:
    """One design's synthesis with every disk proof, and the proofs in order,
    grouped by candidate (its polished point, then its own)."""
    import cageopt.certificate as certificate
    from cageopt import synthesis
    from cageopt.candidates import CandidateCertifier

    problem = next(p for i, _, p in random_problems(designs, seed) if i == index)
    candidates: list[list[dict[str, Any]]] = []
    verdict, candidate = certificate._disk_verdict, CandidateCertifier.certify_candidate

    def recorded(*args: Any) -> Any:
        out = verdict(*args)
        if out[1] is not None and candidates:
            candidates[-1].append({"status": out[1].details_json()["status"],
                                   "time_s": out[1].time_s})
        return out

    def opened(self: Any, points: Any) -> Any:
        candidates.append([])
        return candidate(self, points)

    certificate._disk_verdict = recorded  # type: ignore[assignment]
    CandidateCertifier.certify_candidate = opened  # type: ignore[method-assign]
    try:
        started = time.perf_counter()
        result = synthesis.synthesize(problem, disk_proof_attempts=None)
        elapsed = time.perf_counter() - started
    finally:
        certificate._disk_verdict = verdict
        CandidateCertifier.certify_candidate = candidate  # type: ignore[method-assign]
    return {"seed": seed, "design": index, "status": result.status.value,
            "margin": result.margin, "time_s": elapsed,
            "proofs": [p for group in candidates for p in group],
            "candidates": [group for group in candidates if group]}


def under_budget(row: dict[str, Any], budget: int) -> tuple[bool, float]:
    """(caged, proof seconds spent) had the synthesis stopped proving after
    ``budget`` candidates with a proof that ran out of cells."""
    spent, ran_out = 0.0, 0
    for group in row["candidates"]:
        spent += sum(p["time_s"] for p in group)
        if any(p["status"] == "proven" for p in group):
            return True, spent
        ran_out += any(p["status"] == "unresolved" for p in group)
        if ran_out == budget:
            break
    return False, spent


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    jobs = [(seed, index, args.designs) for seed in args.seeds
            for index, shape, _ in random_problems(args.designs, seed) if shape == "disk"]
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    pool = multiprocessing.get_context("spawn").Pool(2, initializer=ignore_sigint)
    try:
        for row in pool.imap(run_job, jobs):
            rows.append(row)
            print(f"seed {row['seed']} design {row['design']:2d}: {row['status']:13s} "
                  f"{row['time_s']:6.1f} s, proofs "
                  f"{' '.join(p['status'][:3] for p in row['proofs']) or '-'}",
                  file=sys.stderr, flush=True)
        pool.close()
    finally:
        pool.terminate()  # Ctrl-C: the designs in progress are dropped, not waited for
        pool.join()
    proving = [r for r in rows if r["proofs"]]
    caged = {r["seed"] * 1000 + r["design"] for r in rows if r["status"] == "caged"}
    table: list[dict[str, Any]] = results.setdefault("table", [])
    for budget in BUDGETS:
        outcomes = {r["seed"] * 1000 + r["design"]: under_budget(r, budget) for r in proving}
        lost = sorted(k for k in caged if not outcomes[k][0])
        table.append({"budget": budget, "cages_lost": lost,
                      "proof_s": sum(s for _, s in outcomes.values())})
    results["proven_after"] = [
        {"seed": r["seed"], "design": r["design"],
         "ran_out_before": sum(any(p["status"] == "unresolved" for p in g)
                               for g in r["candidates"][:k])}
        for r in proving for k, group in enumerate(r["candidates"])
        if any(p["status"] == "proven" for p in group)]


def run_job(job: tuple[int, int, int]) -> dict[str, Any]:
    return run_design(*job)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    run("disk_proof_attempts", measure, parser)
