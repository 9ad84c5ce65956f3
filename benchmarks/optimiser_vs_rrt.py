"""The optimiser against the paper's RRT (ours and OMPL's) on the paper's problems.

For each of the three paper problems and each seed, in one run and side by side:

* ``rrt`` — our implementation of the paper's RRT (Sec. V), exact bodies;
* ``rrt_paper_geom`` — the same with the paper's polyhedra and cylinder fingers;
* ``rrt_optimiser_pose`` — our RRT with the object where the optimiser placed
  it (same seed), so that its path compares with the approach path;
* ``rrt_margin50`` / ``rrt_margin80`` — the same, but the goal also asks for
  a margin of at least 50 % / 80 % of the optimiser's: how long the baseline
  takes to a cage of comparable quality. (Its edge checks inflate the fingers
  by r_f/4, so the best it could ever reach is the optimum at 2.5 mm
  clearance, ≈ 91–92 % of the optimiser's margin for sphere and disk.)
* ``ompl_rrt`` — OMPL's ``geometric::RRT`` on the same problem: the same
  joint-space bounds, step (``range``), start, object pose, the *same* edge
  check (a Python ``MotionValidator`` calling our inflated fcl check at our
  resolution) and the *same* goal test (a ``GoalSampleableRegion`` whose
  ``distanceGoal`` is 0 exactly when our caging test accepts; OMPL 2's
  planners call ``distanceGoal`` through ``GoalRegion::isSatisfied``, never a
  Python ``isSatisfied`` override). No goal bias for either (the paper has no
  goal configuration);
* ``optimise`` — ``plan(method="optimise")``: max-margin synthesis plus the
  approach path from the open hand;
* ``optimise_max_margin`` — the same run less the time synthesis spent
  choosing among the cages within 1 % of the best margin (the second
  objective, ``capture_choice.time_s``): the max-margin cage alone, as the
  RRT, which takes the first cage it proves, never chooses.

Reported per problem and method: success rate, median and IQR of the wall time
to a *certified* cage (certify accepted it), margin of the cage [m], joint-space
path length [rad]; the paper's own RRT times (3.2 GHz Pentium 4) next to them.

A run is a success only when its final configuration is a certified cage *and*
its path is proven collision-free with the exact bodies
(``motion.certified_path``; record field ``path_certified``). Our RRT with the
paper's polyhedra repairs a path that fails that proof (``planners.repair``),
and its time includes proof and repair. OMPL's path is put through the same
proof after the run (not timed). Runs whose cage is certified but whose path
is not proven are counted separately ("cage, path unproven").

Usage: ``python benchmarks/optimiser_vs_rrt.py [--quick] [--seeds 20] [--progress]``;
``--from-json`` re-summarises the saved JSON and redraws the .png (no runs).
Writes ``benchmarks/results/optimiser_vs_rrt.{json,png}``. Needs OMPL, the
``bench`` extra (``pip install -e '.[bench]' -c requirements/lock.txt``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, ROOT, run, stop_if_interrupted
from tables import RRT_LABELS, RRT_METHODS

from cageopt import load_problem
from cageopt.objects import Pose
from cageopt.planners import RRTOptions, default_pose, plan, rrt
from cageopt.planners.goal import GoalCounters, caging_goal
from cageopt.planners.motion import (
    EXACT,
    certified_path,
    collider_for,
    edge_states,
    joints_batch,
    motion_weights,
    path_length,
)
from cageopt.problem import Problem

NAME = "optimiser_vs_rrt"
PROBLEMS = ("sphere", "disk", "ring")
#: The paper's average planning times [s] (Sec. VI, Linux PC, Pentium 4 at 3.2 GHz).
PAPER_TIME = {"sphere": 10.9, "disk": 13.3, "ring": 1.3}
METHODS = RRT_METHODS
#: Margin targets of the rrt_margin* runs, as fractions of the optimiser's margin.
TARGETS = {"rrt_margin50": 0.5, "rrt_margin80": 0.8}
MAX_ITERATIONS, TIME_LIMIT, STEP = 20000, 60.0, 0.1


# ----------------------------------------------------------------------------- one run each

def run_ours(problem: Problem, seed: int, geometry: str, pose: Pose | None = None,
             min_margin: float = 0.0) -> dict[str, Any]:
    result = rrt(problem, seed=seed, object_pose=pose, options=RRTOptions(
        max_iterations=MAX_ITERATIONS, time_limit=TIME_LIMIT, step_size=STEP, geometry=geometry,
        min_margin=min_margin))
    record = _plan_record(result)
    record["path_repaired"] = result.stats.extra.get("path_repaired")
    return record


def run_optimise(problem: Problem, seed: int) -> dict[str, Any]:
    result = plan(problem, "optimise", seed=seed, max_iterations=MAX_ITERATIONS,
                  time_limit=TIME_LIMIT, step_size=STEP)
    record = _plan_record(result)
    record["approach"] = result.stats.extra.get("approach")
    record["synthesis_time_s"] = result.stats.extra.get("synthesis_time_s")
    record["capture_choice_time_s"] = result.stats.extra.get("capture_choice_time_s", 0.0)
    record["object_pose"] = result.object_pose.to_json()
    return record


def _plan_record(result: Any) -> dict[str, Any]:
    """The record of a ``PlanResult`` (our RRT, or the optimiser with its path)."""
    stats = result.stats
    record = _record(result.goal_certified, stats.time_s,
                     result.certificate.margin if result.certificate else None,
                     stats.path_length, stats.iterations, stats.nodes, stats.collision_checks,
                     stats.path_certified)
    record["status"] = result.status.value
    return record


def run_ompl(problem: Problem, seed: int) -> dict[str, Any]:
    """OMPL's RRT with our edge check and goal test (see the module docstring).
    OMPL seeds its random numbers once per process (``main``), so ``seed``
    only labels the run; the sequence of runs is reproducible."""
    from ompl import base as ob
    from ompl import geometric as og

    started = time.perf_counter()
    hand = problem.hand
    options = RRTOptions(step_size=STEP)
    pose = default_pose(problem)
    resolution = options.edge_resolution(hand.finger_radius)
    collider = collider_for(problem, pose, EXACT, options.edge_inflation(hand.finger_radius))
    weights = motion_weights(hand)
    counters = GoalCounters()
    goal = caging_goal(problem, pose, counters)
    links = hand.links

    def theta_of(state: Any) -> np.ndarray:
        return np.array([state[k] for k in range(links)])

    space = ob.RealVectorStateSpace(links)
    bounds = ob.RealVectorBounds(links)
    for k, (low, high) in enumerate(hand.joint_limits):
        bounds.setLow(k, float(low))
        bounds.setHigh(k, float(high))
    space.setBounds(bounds)
    info = ob.SpaceInformation(space)
    info.setStateValidityChecker(
        lambda state: not collider.collides(joints_batch(hand, theta_of(state)[None])[0]))
    motions = [0]

    class EdgeCheck(ob.MotionValidator):
        def checkMotion(self, a: Any, b: Any, *rest: Any) -> bool:
            motions[0] += 1
            states = edge_states(theta_of(a), theta_of(b), weights, resolution)
            return bool(collider.first_collision(joints_batch(hand, states)) < 0)

    validator = EdgeCheck(info)
    info.setMotionValidator(validator)
    info.setup()
    found: dict[str, Any] = {}
    calls = {"isSatisfied": 0, "distanceGoal": 0}

    class CageGoal(ob.GoalSampleableRegion):
        def __init__(self, si: Any) -> None:
            super().__init__(si)
            self.setThreshold(0.5)  # distanceGoal is 0 (cage) or 1 (not)

        def isSatisfied(self, state: Any, *rest: Any) -> bool:
            # Never called by OMPL 2's planners (they call the C++ two-argument
            # GoalRegion::isSatisfied, which calls distanceGoal); counted to show it.
            calls["isSatisfied"] += 1
            return self.distanceGoal(state) < 0.5

        def distanceGoal(self, state: Any) -> float:
            calls["distanceGoal"] += 1
            theta = theta_of(state)
            certificate = goal(theta)
            if certificate is None:
                return 1.0
            found["theta"], found["certificate"] = theta, certificate
            return 0.0

        def sampleGoal(self, state: Any) -> None:
            raise RuntimeError("no goal samples")

        def maxSampleCount(self) -> int:
            return 0

    definition = ob.ProblemDefinition(info)
    start = space.allocState()
    for k in range(links):
        start[k] = float(problem.start_theta[k])
    definition.addStartState(start)
    cage_goal = CageGoal(info)
    definition.setGoal(cage_goal)
    planner = og.RRT(info)
    planner.setRange(STEP)
    planner.setGoalBias(0.0)
    planner.setProblemDefinition(definition)
    planner.setup()
    stop = ob.PlannerTerminationCondition(
        lambda: motions[0] >= MAX_ITERATIONS or time.perf_counter() - started > TIME_LIMIT)
    planner.solve(stop)
    elapsed = time.perf_counter() - started
    caged = bool(definition.hasExactSolution()) and "certificate" in found
    path = None
    if caged:
        solution = definition.getSolutionPath()
        path = np.array([theta_of(solution.getState(k)) for k in range(solution.getStateCount())])
        assert np.allclose(path[-1], found["theta"]), "OMPL's path ends elsewhere"
    certified = (certified_path(collider_for(problem, pose, EXACT), hand, path).free
                 if path is not None else None)  # the same exact-body proof, not timed
    record = _record(caged, elapsed, found["certificate"].margin if caged else None,
                     path_length(path) if path is not None else None, motions[0],
                     planner_nodes(planner), collider.states, certified)
    record["goal_calls"] = dict(calls)
    return record


def planner_nodes(planner: Any) -> int | None:
    """Vertices of OMPL's tree (from its PlannerData), or None if unavailable."""
    from ompl import base as ob

    try:
        data = ob.PlannerData(planner.getSpaceInformation())
        planner.getPlannerData(data)
        return int(data.numVertices())
    except (AttributeError, TypeError):
        return None


def _record(caged: bool, time_s: float, margin: float | None, length: float | None,
            iterations: int, nodes: int | None, checks: int, certified: bool | None
            ) -> dict[str, Any]:
    """One run. ``caged``: the final configuration is a certified cage (the
    path aside); ``path_certified``: the path is proven free, exact bodies."""
    return {"caged": caged, "time_s": time_s, "margin": margin if caged else None,
            "path_length": length if caged else None, "iterations": iterations,
            "nodes": nodes, "collision_checks": checks, "path_certified": certified}


# --------------------------------------------------------------------------------- summary

def succeeded(run: dict[str, Any]) -> bool:
    """A certified cage reached along a path proven free with the exact bodies."""
    return bool(run["caged"]) and run.get("path_certified") is True


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    wins = [r for r in runs if succeeded(r)]
    times = np.array([r["time_s"] for r in wins])
    margins = np.array([r["margin"] for r in wins])
    lengths = np.array([r["path_length"] for r in wins])

    def q(values: np.ndarray, p: float) -> float | None:
        return float(np.percentile(values, p)) if len(values) else None

    return {"runs": len(runs), "successes": len(wins),
            "cage_path_unproven": sum(bool(r["caged"]) and not succeeded(r) for r in runs),
            "path_repaired": sum(bool(r.get("path_repaired")) for r in wins),
            "success_rate": len(wins) / len(runs) if runs else None,
            "time_median_s": q(times, 50), "time_q25_s": q(times, 25), "time_q75_s": q(times, 75),
            "margin_median": q(margins, 50), "margin_min": q(margins, 0),
            "margin_max": q(margins, 100), "path_length_median": q(lengths, 50),
            "iterations_median": q(np.array([r["iterations"] for r in wins]), 50)}


def ratios(summary: dict[str, dict[str, Any]]) -> dict[str, float | None]:
    def ratio(a: float | None, b: float | None) -> float | None:
        return a / b if a is not None and b else None

    opt = summary["optimise"]
    return {
        "rrt_time_over_optimise_time": ratio(summary["rrt"]["time_median_s"],
                                             opt["time_median_s"]),
        "rrt_time_over_max_margin_time": ratio(summary["rrt"]["time_median_s"],
                                               summary["optimise_max_margin"]["time_median_s"]),
        "rrt80_time_over_optimise_time": ratio(summary["rrt_margin80"]["time_median_s"],
                                               opt["time_median_s"]),
        "ompl_time_over_our_rrt_time": ratio(summary["ompl_rrt"]["time_median_s"],
                                             summary["rrt"]["time_median_s"]),
        "optimise_margin_over_rrt_margin": ratio(opt["margin_median"],
                                                 summary["rrt"]["margin_median"]),
        "optimise_margin_over_ompl_margin": ratio(opt["margin_median"],
                                                  summary["ompl_rrt"]["margin_median"]),
    }


def plot(report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(14, 5.5))
    width = 0.8 / len(METHODS)
    colours = ("tab:blue", "tab:cyan", "tab:purple", "tab:pink", "tab:red", "tab:orange",
               "tab:green", "tab:olive")
    for p, (name, block) in enumerate(report["problems"].items()):
        for m, method in enumerate(METHODS):
            wins = [r for r in block["runs"][method] if succeeded(r)]
            x = p + (m - (len(METHODS) - 1) / 2) * width
            for ax, key, scale in ((axes[0], "time_s", 1.0), (axes[1], "margin", 1e3)):
                values = [r[key] * scale for r in wins]
                if values:
                    ax.boxplot(values, positions=[x], widths=width * 0.8, showfliers=True,
                               patch_artist=True,
                               boxprops={"facecolor": colours[m], "alpha": 0.6},
                               medianprops={"color": "black"})
        axes[0].plot([p - 0.45, p + 0.45], [PAPER_TIME[name]] * 2, "r--", lw=1)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("time to a certified cage [s]")
    axes[0].set_title("time (red dashes: the paper's RRT, Pentium 4)")
    axes[1].set_ylabel("caging margin [mm]")
    axes[1].set_title("margin of the cage found")
    for ax in axes:
        ax.set_xticks(range(len(report["problems"])), list(report["problems"]))
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, alpha=0.6) for c in colours]
    fig.legend(handles, [RRT_LABELS[m] for m in METHODS], loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ------------------------------------------------------------------------------------ main

def measure(args: argparse.Namespace, report: dict[str, Any]) -> None:
    if args.from_json:  # the saved run's own provenance, not this one's
        report.clear()
        report.update(json.loads((RESULTS / f"{NAME}.json").read_text()))
        summarise_all(report)
        plot(report, RESULTS / f"{NAME}.png")
        return
    seeds = 3 if args.quick else args.seeds
    show = args.progress or sys.stderr.isatty()

    from ompl import util as ou

    ou.setLogLevel(ou.LogLevel.LOG_WARN)
    ou.RNG.setSeed(args.ompl_seed)  # once, before any OMPL random number
    report.update({
        "seeds": seeds, "quick": args.quick, "ompl_seed": args.ompl_seed,
        "budget": {"max_iterations": MAX_ITERATIONS, "time_limit_s": TIME_LIMIT,
                   "step_size_rad": STEP},
        "paper_time_s": PAPER_TIME, "problems": {},
        "success_rule": "caged and path_certified (exact bodies)"})
    try:
        for name in PROBLEMS:
            problem = load_problem(ROOT / "problems" / f"paper_{name}.toml")
            block: dict[str, Any] = {"runs": {m: [] for m in METHODS}}
            report["problems"][name] = block

            def progress(seed: int, name: str = name) -> None:
                if show:
                    print(f"\r{name}: seed {seed + 1}/{seeds}", end="", file=sys.stderr,
                          flush=True)

            run_seeds(problem, block, seeds, progress)
            if show:
                print(file=sys.stderr)
    finally:
        summarise_all(report)
    plot(report, RESULTS / f"{NAME}.png")


def run_seeds(problem: Problem, block: dict[str, Any], seeds: int,
              progress: Callable[[int], None]) -> None:
    """Every method on ``problem`` for each seed, interleaved so that machine
    load hits all alike; a run cut short by Ctrl-C is not kept."""
    optimum: dict[str, Any] = {}

    def at_optimum(problem: Problem, seed: int, fraction: float = 0.0) -> dict[str, Any]:
        if not optimum.get("caged"):
            return _record(False, float("nan"), None, None, 0, None, 0, None)
        target = fraction * optimum["margin"]
        record = run_ours(problem, seed, "exact", Pose(**optimum["object_pose"]), target)
        record["target_margin"] = target
        return record

    def optimise(problem: Problem, seed: int) -> dict[str, Any]:
        optimum.clear()
        optimum.update(run_optimise(problem, seed))
        return optimum.copy()

    def max_margin_alone(problem: Problem, seed: int) -> dict[str, Any]:
        return {**optimum, "time_s": optimum["time_s"] - optimum["capture_choice_time_s"]}

    runners = {"rrt": lambda p, s: run_ours(p, s, "exact"),
               "rrt_paper_geom": lambda p, s: run_ours(p, s, "paper"),
               "ompl_rrt": run_ompl, "optimise": optimise,
               "optimise_max_margin": max_margin_alone,
               "rrt_optimiser_pose": at_optimum,
               **{m: (lambda p, s, f=f: at_optimum(p, s, f)) for m, f in TARGETS.items()}}
    order = ("optimise", "optimise_max_margin", "rrt", "rrt_paper_geom", "rrt_optimiser_pose",
             *TARGETS, "ompl_rrt")
    for seed in range(seeds):
        for method in order:
            record = runners[method](problem, seed)
            stop_if_interrupted()
            block["runs"][method].append({"seed": seed, **record})
        progress(seed)


def summarise_all(report: dict[str, Any]) -> None:
    """Summaries and ratios from the runs, in place."""
    for block in report.get("problems", {}).values():
        block["summary"] = {m: summarise(block["runs"][m]) for m in METHODS}
        block["ratios"] = ratios(block["summary"]) if all(
            block["summary"][m]["runs"] for m in METHODS) else {}


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 seeds")
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--ompl-seed", type=int, default=1, help="OMPL's process-wide seed")
    parser.add_argument("--progress", action="store_true")
    parser.add_argument("--from-json", action="store_true",
                        help="no runs: re-summarise the saved JSON and redraw the .png")
    run(NAME, measure, parser, needs=() if "--from-json" in sys.argv else ("ompl",))
