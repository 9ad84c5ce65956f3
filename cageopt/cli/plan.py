"""``cageopt plan PROBLEM [--method optimise|rrt]``: a cage and a collision-free
joint-space path to it from ``start.theta``."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cageopt.cli import _common
from cageopt.cli.check import render_certificate
from cageopt.errors import ProblemError
from cageopt.planners import GEOMETRIES, METHODS, PlanResult, PlanStatus, plan
from cageopt.problem import Problem

_SHOWN = 12  # path states printed in the readable report


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "plan", help="plan a cage and a path to it",
        description="Plan a cage and a collision-free joint-space path to it from start.theta: "
        "with the optimiser (max-margin cage, then an approach path) or with the paper's RRT. "
        "Exit 0 only for a certified cage reached by a path proven collision-free with the "
        "exact bodies. --position/--quaternion fix the object's pose for both methods.")
    _common.add_problem_argument(parser)
    parser.add_argument("--method", choices=METHODS, default="optimise",
                        help="optimise (default) or rrt (the paper's planner)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--max-iterations", type=int, default=20000,
                        help="RRT / RRT-Connect iteration budget (default 20000)")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="RRT / RRT-Connect time budget [s] (default 60)")
    parser.add_argument("--step-size", type=float, default=0.1,
                        help="largest joint-space step of a tree edge [rad] (default 0.1)")
    parser.add_argument("--geometry", choices=GEOMETRIES, default="exact",
                        help="RRT collision model: exact bodies or the paper's polyhedra")
    _common.add_pose_arguments(parser)
    parser.add_argument("--progress", action="store_true",
                        help="report RRT progress on stderr (default: when stderr is a terminal)")
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    _check_budgets(args)
    problem = _common.problem_from_args(args)
    pose = _common.pose_from_args(args, problem)
    show = args.progress or sys.stderr.isatty()

    def progress(iterations: int, nodes: int, elapsed: float) -> None:
        print(f"\rrrt: {iterations} iterations, {nodes} nodes, {elapsed:.1f} s",
              end="", file=sys.stderr, flush=True)

    result = plan(problem, args.method, args.seed, max_iterations=args.max_iterations,
                  time_limit=args.time_limit, step_size=args.step_size, geometry=args.geometry,
                  object_pose=pose, progress=progress if show else None)
    if show and args.method == "rrt":
        print(file=sys.stderr)
    if args.json:
        _common.print_json(result.to_json())
    else:
        print(render_plan(problem, result))
    return result.status.exit_code


def _check_budgets(args: argparse.Namespace) -> None:
    if args.max_iterations < 0:
        raise ProblemError("--max-iterations", f"must be >= 0, got {args.max_iterations}")
    for flag, value in (("--time-limit", args.time_limit), ("--step-size", args.step_size)):
        if not (math.isfinite(value) and value > 0):
            raise ProblemError(flag, f"must be a positive number, got {value:g}")


def render_plan(problem: Problem, result: PlanResult) -> str:
    """A readable report of a planning run."""
    stats = result.stats
    lines = [f"{problem.name}: {result.status.value.replace('_', ' ').upper()} "
             f"(method {result.method}, {stats.time_s:.3f} s)"]
    if result.certificate is not None:
        lines.append(render_certificate(problem, result.certificate))
    if result.status is PlanStatus.PATH_NOT_CERTIFIED:
        lines.append("  the final configuration is a certified cage, but the path to it is not "
                     "proven collision-free with the exact bodies")
    proof = {True: "proven collision-free", False: "NOT proven collision-free",
             None: "not verified"}[stats.path_certified]
    lines += [
        f"  path               {len(result.path)} states, {stats.path_length:.3f} rad, {proof}"
        + (f" (min clearance {stats.path_min_clearance:.6f} m)"
           if stats.path_certified is not None else ""),
        f"  search             {stats.iterations} iterations, {stats.nodes} nodes, "
        f"{stats.collision_checks} collision checks, {stats.certify_calls} certify calls",
    ]
    shown: list[int] = list(range(len(result.path)))
    if len(result.path) > _SHOWN:  # the first and last few; --json has them all
        shown = [*range(_SHOWN // 2), -1, *range(len(result.path) - _SHOWN // 2, len(result.path))]
    for k in shown:
        lines.append("    …" if k < 0 else
                     "    " + ", ".join(f"{v:.4f}" for v in result.path[k]))
    return "\n".join(lines)
