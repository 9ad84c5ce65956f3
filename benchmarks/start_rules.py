"""Rules for stopping or ordering the multi-starts, against solving all 8 (exhaustive).

Every start of ``synthesize`` is solved on its own, so a rule for which starts
to solve can be judged offline: each design's first 32 starts (the 8 that
``synthesize`` uses, then 24 more of the same seed) are solved to the end
once, and each rule is replayed on those outcomes. A rule *misses* a design
when the best margin of the starts it solves is more than 1e-6 m below the
best of the 8 (the exhaustive strategy's). Certification is left out (it
can only send a missed design back to the remaining starts, as the fast
strategy does when no start gave a certified cage), so a miss here is an
upper bound of the misses of ``synthesize``.

The rules:

* ``agree-2`` (the fast strategy): in order, until two starts reach the best
  positive margin so far (within 1e-8 m) or one reaches the object's size;
* ``agree-3``: three starts instead of two;
* ``agree-2, >= K starts``: ``agree-2``, but never before K starts;
* ``ranked by starting margin``: ``agree-2`` over the 8 starts ordered by
  the smallest in-margin residual of the paper's conditions at the start's
  θ̄ (start 0 first), i.e. better first guesses by the conditions;
* ``screened by K SQP iterations``: every start solved for K iterations
  only, then ``agree-2`` over the starts ordered by the margin reached.

Cost: the solve time of what a rule runs, in single solves of start 0 of
the same design (median over the designs with a positive margin). ``best of
8 below best of 32``: how often the exhaustive strategy itself is beaten by
24 more starts.

Usage: ``python benchmarks/start_rules.py [--designs 90] [--seeds 1 2]``.
Writes ``benchmarks/results/start_rules.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import ROOT, run, stop_if_interrupted
from solver_comparison import SHAPES, random_problems

import cageopt.nlp.program as program_module
from cageopt import load_problem
from cageopt.conditions import Profile, paper_conditions
from cageopt.formulation import formulate
from cageopt.geometry import SAFETY as MARGIN_FLOOR
from cageopt.nlp import cage_program
from cageopt.synthesis import AGREE, initial_guesses

POOL = 32  # starts solved per design
STARTS = 8  # the starts of synthesize
SAME_MARGIN = 1e-6  # [m]
SCREEN_ITERATIONS = (3, 5, 8)

#: One start's outcome: (converged, margin [m], solve time [s]).
Outcome = tuple[bool, float, float]


def agree(outcomes: Sequence[Outcome], size: float, count: int = 2, at_least: int = 0) -> int:
    """How many of ``outcomes``, in order, a rule solves that stops once
    ``count`` converged starts reach the best positive margin (never before
    ``at_least`` starts) or one reaches ``size`` [m]."""
    margins: list[float] = []
    for solved, (converged, margin, _) in enumerate(outcomes, start=1):
        if converged:
            margins.append(margin)
        if not margins:
            continue
        best = max(margins)
        if best >= size - AGREE or (solved >= at_least and best > MARGIN_FLOOR
                                    and sum(m >= best - AGREE for m in margins) >= count):
            return solved
    return len(outcomes)


def best_margin(outcomes: Sequence[Outcome]) -> float | None:
    margins = [m for converged, m, _ in outcomes if converged]
    return max(margins) if margins else None


def measure_design(name: str, problem: Any) -> dict[str, Any]:
    """Every start's full outcome, its starting margin, and its outcome after
    a few SQP iterations."""
    formulation = formulate(problem)
    shape, fingers, links = problem.object.shape, problem.hand.fingers, problem.hand.links
    full = cage_program(shape, fingers, links)
    truncated = {k: _truncated_program(shape, fingers, links, k) for k in SCREEN_ITERATIONS}
    row: dict[str, Any] = {"design": name, "shape": shape, "size": problem.object.size,
                           "full": [], "starting_margin": [],
                           "screen": {str(k): [] for k in SCREEN_ITERATIONS}}
    for index, theta0, place0 in initial_guesses(formulation, POOL, 0, None):
        args = (formulation.parameters, theta0, place0, formulation.theta_bounds,
                formulation.placement_bounds, "sqp")
        outcome = full.solve(*args)
        row["full"].append((outcome.status.converged, outcome.margin, outcome.time_s))
        conditions = paper_conditions(shape, Profile.of(problem.hand, theta0), problem.hand,
                                      problem.object.size)
        row["starting_margin"].append(min(c.residual() for c in conditions if c.in_margin))
        if index < STARTS:
            for k, program in truncated.items():
                short = program.solve(*args)
                row["screen"][str(k)].append((short.margin, short.time_s))
    return row


_TRUNCATED: dict[tuple[str, int, int, int], Any] = {}


def _truncated_program(shape: str, fingers: int, links: int, iterations: int) -> Any:
    """The program whose SQP stops after ``iterations`` (built here once, not
    in the program cache)."""
    key = (shape, fingers, links, iterations)
    if key not in _TRUNCATED:
        options = program_module.SQP_OPTIONS
        program_module.SQP_OPTIONS = {**options, "max_iter": iterations}
        try:
            _TRUNCATED[key] = program_module.CageProgram(shape, fingers, links)
        finally:
            program_module.SQP_OPTIONS = options
    return _TRUNCATED[key]


def _ordered(row: dict[str, Any], keys: Sequence[float], keep_first: bool
             ) -> tuple[list[Outcome], float]:
    """The 8 starts' full outcomes in descending order of ``keys`` (start 0
    first when ``keep_first``), and no extra cost."""
    order = sorted(range(STARTS), key=lambda i: -keys[i])
    if keep_first:
        order = [0] + [i for i in order if i != 0]
    return [row["full"][i] for i in order], 0.0


def rules() -> dict[str, Callable[[dict[str, Any]], tuple[list[Outcome], float]]]:
    """Each rule: row ↦ (the starts' outcomes in the order it solves them, and
    the seconds it spends before; it stops by ``agree`` with its own count)."""
    def in_order(row: dict[str, Any]) -> tuple[list[Outcome], float]:
        return list(row["full"][:STARTS]), 0.0

    table: dict[str, Callable[[dict[str, Any]], tuple[list[Outcome], float]]] = {
        "in order": in_order,
        "ranked by starting margin": lambda row: _ordered(row, row["starting_margin"], True),
    }
    for k in SCREEN_ITERATIONS:
        def screened(row: dict[str, Any], k: int = k) -> tuple[list[Outcome], float]:
            short = row["screen"][str(k)]
            outcomes, _ = _ordered(row, [m for m, _ in short], False)
            return outcomes, sum(t for _, t in short)
        table[f"screened by {k} SQP iterations"] = screened
    return table


STOPS = {"agree-2": {}, "agree-3": {"count": 3}, "agree-2, >= 4 starts": {"at_least": 4},
         "agree-2, >= 6 starts": {"at_least": 6}}


def judge(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Misses and cost of every (order, stop) pair worth printing."""
    orders = rules()
    pairs = [("in order", stop) for stop in STOPS] + [
        (order, "agree-2") for order in orders if order != "in order"]
    table = []
    for order, stop in pairs:
        misses, costs, paper = [], [], {}
        for row in rows:
            outcomes, before = orders[order](row)
            solved = outcomes[:agree(outcomes, row["size"], **STOPS[stop])]
            exhaustive, got = best_margin(row["full"][:STARTS]), best_margin(solved)
            if exhaustive is None or exhaustive <= MARGIN_FLOOR:
                continue
            if got is None or got < exhaustive - SAME_MARGIN:
                misses.append(f"{row['seed']}:{row['design']}")
            cost = (before + sum(t for _, _, t in solved)) / row["full"][0][2]
            costs.append(cost)
            if row["design"].startswith("paper_"):
                paper[row["shape"]] = round(cost, 1)
        table.append({"order": order, "stop": stop, "misses": misses,
                      "median_cost": statistics.median(costs), "paper_cost": paper})
    return table


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = []
    designs: list[dict[str, Any]] = results.setdefault("designs", [])
    for seed in args.seeds:
        named = [(f"paper_{s}", load_problem(ROOT / "problems" / f"paper_{s}.toml"))
                 for s in SHAPES] if seed == args.seeds[0] else []
        named += [(problem.name, problem)
                  for _, _, problem in random_problems(args.designs, seed)]
        for name, problem in named:
            row = {"seed": seed, **measure_design(name, problem)}
            stop_if_interrupted()
            rows.append(row)
            designs.append({"seed": seed, "design": row["design"], "shape": row["shape"],
                            "best_of_8": best_margin(row["full"][:STARTS]),
                            f"best_of_{POOL}": best_margin(row["full"])})
        print(f"seed {seed}: {len(named)} designs measured", file=sys.stderr, flush=True)
    results["table"] = judge(rows)
    positive = [r for r in rows if (best_margin(r["full"][:STARTS]) or 0.0) > MARGIN_FLOOR]
    results["positive"] = len(positive)
    results["beaten_by_more_starts"] = [
        f"{r['seed']}:{r['design']}" for r in positive
        if (best_margin(r["full"]) or 0.0) > (best_margin(r["full"][:STARTS]) or 0.0)
        + SAME_MARGIN]


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=90)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    run("start_rules", measure, parser)
