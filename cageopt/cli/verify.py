"""``cageopt verify PROBLEM --theta …`` (or ``verify RESULT``): an independent
second opinion on a cage.

Exit codes: 0 when the cage is *proven* (``caged``), 1 otherwise (``escapes``
or ``unknown``: the budget or the resolution ran out before a proof), 2 for
bad input.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cageopt.cli import _common, _config, exit_codes
from cageopt.errors import ProblemError
from cageopt.problem import Problem
from cageopt.verify import EXIT_CODES, EscapeReport, verify


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "verify", help="verify a cage independently (proof of cage or of escape)",
        description="Verify a configuration without the paper's conditions: a sound "
        "cell decomposition of position x orientation for sphere, disk and torus ring "
        "(caged and escapes are proofs; a cage comes with its capture region), an "
        "RRT-Connect escape planner in SE(3) for other rings (none found is 'unknown').",
        epilog=exit_codes.command_help("verify"))
    _config.add_configuration_arguments(parser)
    parser.add_argument("--threshold", action="store_true",
                        help="bracket the true escape size by bisection (sphere and disk "
                        "radius, ring tube radius)")
    parser.add_argument("--resolution", help="finest cell edge [m] (sphere, disk, torus), or "
                        "largest point motion between collision checks (other rings)")
    parser.add_argument("--budget", help="cells visited by the prover (also voxels per grid "
                        "of a sphere's voxel test), or RRT-Connect iterations (other rings)")
    _common.add_seed_argument(parser, "the planner's sampler")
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



def run(args: argparse.Namespace) -> int:
    config = _config.configuration_from_args(args)
    problem, theta, pose = config.problem, config.theta, config.pose
    assert theta is not None  # configuration_from_args needs one
    resolution = _positive_float(args.resolution, "--resolution")
    budget = None if args.budget is None else _common.integer(args.budget, "--budget", 1)
    show = args.progress or sys.stderr.isatty()

    def progress(line: str) -> None:
        print(f"cageopt verify: {line}", file=sys.stderr, flush=True)

    report = verify(problem, theta, pose, resolution=resolution, budget=budget, seed=args.seed,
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
    if report.cells is not None:
        cells = report.cells
        lines.append(f"  cells              {cells['visited']} visited ({cells['blocked']} "
                     f"blocked, {cells['mixed']} mixed, {cells['free']} free)"
                     + (f", stopped by the {cells['reason']}" if cells.get("reason") else ""))
    flood = report.stats.get("centre_flood")
    if flood is not None:
        lines.append(f"  centre flood       {flood['reason']} ({flood['cells']} cells)")
    linked = report.stats.get("linking")
    if linked is not None:
        lines.append("  linking argument   " + (
            linked["reason"] if "reason" in linked else
            f"holds: linking number {linked['linking_number']}, tip gap "
            f"{f(linked['tip_gap'])} m <= {f(linked['tip_gap_limit'])} m, core "
            f"{f(linked['loop_distance'])} m from the hand loop"))
    if report.capture is not None:
        capture = report.capture
        rotation = capture.get("rotation")
        volume = capture.get("position_volume")
        lines.append(f"  capture            {f(capture['translation'] or 0.0)} m"
                     + ("" if rotation is None else f", {f(rotation)} rad of tilt")
                     + ("" if volume is None else f", volume {volume:.3g} m^3"))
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
