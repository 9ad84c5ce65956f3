"""``cageopt verify PROBLEM --theta …``: an independent second opinion on a cage.

Exit codes: 0 when the cage is *proven* (``caged``), 1 otherwise (``escapes``
or ``unknown`` — for disk and ring, finding no escape is ``unknown``), 2 for
bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cageopt.cli import _common
from cageopt.errors import ProblemError
from cageopt.problem import Problem
from cageopt.verify import EXIT_CODES, EscapeReport, verify


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "verify", help="verify a cage independently (proof of cage or of escape)",
        description="Verify a configuration without the paper's conditions: a sound voxel "
        "test for a sphere (caged / escapes are proofs), an RRT-Connect escape planner in "
        "SE(3) for disk and ring (an escape found is a proof; none found is 'unknown').")
    _common.add_problem_argument(parser)
    parser.add_argument("--theta", required=True, help="joint angles a,b,c [rad]")
    _common.add_pose_arguments(parser)
    parser.add_argument("--threshold", action="store_true",
                        help="sphere: bracket the true escape radius by bisection")
    parser.add_argument("--resolution", help="finest voxel edge (sphere) or largest point "
                        "motion between collision checks (disk, ring) [m]")
    parser.add_argument("--budget", help="voxels per grid (sphere) or RRT-Connect "
                        "iterations (disk, ring)")
    parser.add_argument("--seed", default="0", help="seed of the planner's sampler")
    parser.add_argument("--progress", action="store_true",
                        help="progress on stderr (default: only when stderr is a terminal)")
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def _positive_float(text: str | None, field: str) -> float | None:
    if text is None:
        return None
    value = _common.number(text, field)
    if value <= 0.0:
        raise ProblemError(field, f"must be a positive number, got {text!r}")
    return value


def _integer(text: str | None, field: str, minimum: int) -> int | None:
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise ProblemError(field, f"expected an integer, got {text!r}") from None
    if value < minimum:
        raise ProblemError(field, f"must be >= {minimum}, got {value}")
    return value


def run(args: argparse.Namespace) -> int:
    problem = _common.problem_from_args(args)
    theta = _common.theta_from_args(args, problem)
    pose = _common.pose_from_args(args, problem)
    resolution = _positive_float(args.resolution, "--resolution")
    budget = _integer(args.budget, "--budget", 1)
    seed = _integer(args.seed, "--seed", 0)
    show = args.progress or sys.stderr.isatty()

    def progress(line: str) -> None:
        print(f"cageopt verify: {line}", file=sys.stderr, flush=True)

    report = verify(problem, theta, pose, resolution=resolution, budget=budget, seed=seed or 0,
                    threshold=args.threshold, progress=progress if show else None)
    if args.json:
        payload = report.to_json()
        payload["problem"] = problem.name
        payload["theta"] = [float(v) for v in theta]
        _common.print_json(payload)
    else:
        print(render_report(problem, report))
    return EXIT_CODES[report.verdict]


def render_report(problem: Problem, report: EscapeReport) -> str:
    """A readable summary of a verification."""
    f = _common.fmt
    position = ", ".join(f"{v:.4f}" for v in report.object_pose.position)
    lines = [
        f"{problem.name}: {report.verdict.value.upper()}  ({report.method.value})",
        f"  object             {problem.object.shape} at ({position})",
        f"  resolution [m]     {f(report.resolution)}",
        f"  time [s]           {report.time_s:.3f}",
    ]
    if report.certified_radius is not None:
        label = "certified r* [m]" if problem.object.shape != "ring" else "certified d/2 [m]"
        lines.append(f"  {label:<18} {f(report.certified_radius)}")
    if report.escape_radius is not None:
        lo, hi = report.escape_radius
        text = lambda v: "—" if v is None else f"{v:.6f}"  # noqa: E731
        lines.append(f"  escape radius [m]  [{text(lo)}, {text(hi)}]  (escapes ≤ lo, caged ≥ hi)")
    if report.linking_number is not None:
        lines.append(f"  linking number     {report.linking_number}")
    if report.escape_path:
        lines.append(f"  escape path        {len(report.escape_path)} poses, smallest "
                     f"clearance {f(report.stats.get('path_clearance') or math.nan)} m")
    start = report.stats.get("start_clearance")
    if start is not None and start <= 0.0:
        lines.append(f"  start clearance    {f(start)} m: the start pose collides, nothing to "
                     "verify")
    elif report.verdict.value == "unknown" and report.method.value == "se3-rrt-connect":
        lines.append(f"  no escape found in {report.stats.get('iterations')} iterations "
                     "(not a proof of a cage)")
    return "\n".join(lines)
