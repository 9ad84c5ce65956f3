"""How many disk candidates whose proof runs out of cells a synthesis should try.

``synthesize`` certifies its candidates best first; for a disk each
certificate runs the centre-flood proof (:mod:`cageopt.proofs.centre_flood`), which on
some designs runs out of its 600 k cells after 1–6 s without a verdict, and
then the cells of ``verify``'s disk cascade (:mod:`cageopt.certificate`). A
point whose proof failed is not proven again (starts that reach one optimum
mostly polish to one point; ``cageopt.candidates``). Here every disk
design of the random comparison (``solver_comparison.py``) is synthesised
with no limit on the proofs (``disk_proof_attempts=None``), in two
processes, and each proof's outcome and time are recorded in order (and how
many of them each candidate had): the flood's status, the proof's verdict (``caged``
by the flood or the cells, ``escape_proven`` by the flood's slide or the cells,
or ``unresolved``), the argument that decided it (``proof``), the cells' time,
θ̄ and the pose
(``unresolved_disk_steps.py`` proves the unresolved ones again by ``verify``'s
cascade). Since the candidates are tried
in the same order under any limit, the outcome under a limit of K candidates
with a proof that ran out is read off that sequence: caged exactly when a
proof succeeds before or in the K-th such candidate; the proof time spent is
the sequence's up to there. The cells' time is what they add to the
syntheses (their own cages end a synthesis sooner, so the sequences are
those of this code).

Usage: ``python benchmarks/disk_proof_attempts.py [--designs 90] [--seeds 1 2]``.
Writes ``benchmarks/results/disk_proof_attempts.json``.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ignore_sigint, run
from solver_comparison import random_problems

BUDGETS = (1, 2, 3, 5)
#: A proof's verdict: the cage proven, an escape proven, or neither.
CAGED, ESCAPE_PROVEN, UNRESOLVED = "caged", "escape_proven", "unresolved"


def run_design(seed: int, index: int, designs: int, cells: bool = True) -> dict[str, Any]:
    """One design's synthesis with every disk proof, and the proofs in order,
    grouped by candidate (its polished point, then its own); ``cells`` False:
    the flood alone (no cells after an undecided one, as ``certify`` without
    its escalation)."""
    import cageopt.candidates as certifier
    from cageopt import synthesis
    from cageopt.candidates import CandidateCertifier

    problem = next(p for i, _, p in random_problems(designs, seed) if i == index)
    candidates: list[list[dict[str, Any]]] = []
    certify, candidate = certifier.certify, CandidateCertifier.certify_candidate

    def recorded(*args: Any, **kwargs: Any) -> Any:
        out = certify(*args, **kwargs)
        if out.disk_proof is not None and candidates:
            candidates[-1].append(proof_row(out))
        return out

    def opened(self: Any, points: Any) -> Any:
        candidates.append([])
        return candidate(self, points)

    escalations = certifier.ESCALATIONS
    certifier.certify = recorded
    CandidateCertifier.certify_candidate = opened  # type: ignore[method-assign]
    certifier.ESCALATIONS = escalations if cells else 0
    try:
        started = time.perf_counter()
        result = synthesis.synthesize(problem, disk_proof_attempts=None)
        elapsed = time.perf_counter() - started
    finally:
        certifier.certify = certify
        CandidateCertifier.certify_candidate = candidate  # type: ignore[method-assign]
        certifier.ESCALATIONS = escalations
    return {"seed": seed, "design": index, "status": result.status.value,
            "margin": result.margin, "time_s": elapsed,
            "proofs": [p for group in candidates for p in group],
            "candidates": [len(group) for group in candidates if group]}


def groups(row: dict[str, Any]) -> list[list[dict[str, Any]]]:
    """A row's proofs grouped by candidate (``row["candidates"]``: the proofs of each)."""
    bounds = [0, *itertools.accumulate(row["candidates"])]
    return [row["proofs"][a:b] for a, b in itertools.pairwise(bounds)]


def proof_row(certificate: Any) -> dict[str, Any]:
    """One disk proof of a certificate: the flood's status, the verdict, the
    times [s], θ̄ [rad] and the pose."""
    from cageopt.proofs import Verdict

    flood, cells = certificate.disk_proof, certificate.disk_cells
    verdict = certificate.disk_verdict
    cells_s = 0.0 if cells is None else cells.time_s
    details = flood.details_json()
    return {"status": details["status"], "per_cube": details.get("per_cube"),
            "verdict": (CAGED if verdict is Verdict.CAGED else ESCAPE_PROVEN
                        if verdict is Verdict.ESCAPES else UNRESOLVED),
            "proof": certificate.proof, "ran_out": certificate.disk_ran_out,
            "cells": None if cells is None else cells.verdict.value,
            "time_s": flood.time_s + cells_s, "cells_s": cells_s,
            "theta": [float(v) for v in certificate.theta],
            "object_pose": certificate.object_pose.to_json()}


def design_outcome(row: dict[str, Any]) -> str:
    """``caged``; else ``unresolved`` when a proof is; else ``escape_proven``
    when every proof is; ``no_proof`` when none ran."""
    verdicts = {p["verdict"] for p in row["proofs"]}
    if row["status"] == "caged":
        return CAGED
    if not verdicts:
        return "no_proof"
    return UNRESOLVED if UNRESOLVED in verdicts else ESCAPE_PROVEN


def under_budget(row: dict[str, Any], budget: int) -> tuple[bool, float]:
    """(caged, proof seconds spent) had the synthesis stopped proving after
    ``budget`` candidates with a proof that ran out of cells."""
    spent, spent_attempts = 0.0, 0
    for group in groups(row):
        spent += sum(p["time_s"] for p in group)
        if any(p["verdict"] == CAGED for p in group):
            return True, spent
        spent_attempts += any(p["ran_out"] for p in group)
        if spent_attempts == budget:
            break
    return False, spent


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    # Each design twice, side by side: with the cells after an undecided flood,
    # and the flood alone.
    jobs = [(seed, index, args.designs, cells) for seed in args.seeds
            for index, shape, _ in random_problems(args.designs, seed) if shape == "disk"
            for cells in (True, False)]
    alone: list[dict[str, Any]] = []
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    pool = multiprocessing.get_context("spawn").Pool(2, initializer=ignore_sigint)
    try:
        for row, (*_, cells) in zip(pool.imap(run_job, jobs), jobs, strict=True):
            if not cells:
                alone.append(row)
                continue
            rows.append(row)
            print(f"seed {row['seed']} design {row['design']:2d}: {row['status']:13s} "
                  f"{row['time_s']:6.1f} s, proofs "
                  f"{' '.join(p['verdict'][:3] for p in row['proofs']) or '-'}",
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
         "ran_out_before": sum(any(p["ran_out"] for p in g) for g in groups(r)[:k])}
        for r in proving for k, group in enumerate(groups(r))
        if any(p["verdict"] == CAGED for p in group)]
    proofs = [p for r in rows for p in r["proofs"]]
    results["verdicts"] = {v: sum(p["verdict"] == v for p in proofs)
                           for v in (CAGED, ESCAPE_PROVEN, UNRESOLVED)}
    results["designs_by_outcome"] = by_outcome(rows)
    results["cells_s"] = sum(p["cells_s"] for p in proofs)
    results["cells_runs"] = sum(p["cells"] is not None for p in proofs)
    results["caged_by_cells"] = sum(any(p["verdict"] == CAGED and p["proof"] == "cells"
                                        for p in r["proofs"]) for r in rows
                                    if r["status"] == "caged")
    results["synthesis_s"] = sum(r["time_s"] for r in rows)
    results["flood_alone"] = {
        "rows": alone, "synthesis_s": sum(r["time_s"] for r in alone),
        "designs_by_outcome": by_outcome(alone)}


def by_outcome(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many designs of ``rows`` end in each outcome (:func:`design_outcome`)."""
    return {o: sum(design_outcome(r) == o for r in rows)
            for o in (CAGED, ESCAPE_PROVEN, UNRESOLVED, "no_proof")}


def run_job(job: tuple[int, int, int, bool]) -> dict[str, Any]:
    return run_design(*job)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    run("disk_proof_attempts", measure, parser)
