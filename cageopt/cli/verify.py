"""``cageopt verify PROBLEM --theta …`` (or ``verify RESULT``): an independent
second opinion on a cage.

Exit codes: 0 when the cage is *proven* (``caged``), 1 otherwise (``escapes``
or ``unknown``: the budget or the resolution ran out before a proof), 2 for
bad input, 130 on Ctrl-C (the verdict ``interrupted``, with what was decided).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cageopt import progress
from cageopt.api import verify
from cageopt.cli import _common, _config, exit_codes
from cageopt.errors import ProblemError
from cageopt.exit_codes import ExitCode
from cageopt.problem import Problem
from cageopt.proofs import Method, Verdict
from cageopt.proofs.centre_flood import FloodDetails
from cageopt.proofs.height_result import EscapeHeight, gravity_vector
from cageopt.verify import VerifyReport


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "verify", help="verify a cage independently (proof of cage or of escape)",
        description="Verify a configuration without the paper's conditions: a sound "
        "cell decomposition of position x orientation for sphere, disk and torus ring "
        "(caged and escapes are proofs; a cage comes with its capture region), an "
        "RRT-Connect escape planner in SE(3) for other rings (none found is 'unknown'); "
        "a mesh through the primitive it contains, else cells of position x SO(3), its "
        "escapes re-checked with exact mesh distances.",
        epilog=exit_codes.command_help("verify"))
    _config.add_configuration_arguments(parser)
    parser.add_argument("--threshold", action="store_true",
                        help="bracket the true escape size by bisection (sphere and disk "
                        "radius, ring tube radius, a mesh's scale factor)")
    parser.add_argument("--gravity", metavar="GX,GY,GZ",
                        help="bracket the escape height under this gravity [m/s^2] in the "
                        "palm frame, or palm-up / palm-down (sphere, disk, torus)")
    parser.add_argument("--mass", metavar="KG", help="the object's mass [kg]: the escape "
                        "energy m |g| h [J] beside the height (needs --gravity)")
    parser.add_argument("--resolution", help="finest cell edge [m] (sphere, disk, torus), or "
                        "largest point motion between collision checks (other rings)")
    parser.add_argument("--budget", help="cells visited by the prover (also voxels per grid "
                        "of a sphere's voxel test), or RRT-Connect iterations (other rings)")
    parser.add_argument("--time-limit", metavar="SECONDS",
                        help="stop every prover after this many seconds (verdict 'unknown', "
                        "reason 'time', with the cells and levels done)")
    _common.add_seed_argument(parser, "the planner's sampler")
    _common.add_progress_argument(parser)
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = _config.configuration_from_args(args)
    problem, theta, pose = config.problem, config.theta, config.pose
    assert theta is not None  # configuration_from_args needs one
    resolution = _common.positive_number(args.resolution, "--resolution")
    budget = None if args.budget is None else _common.integer(args.budget, "--budget", 1)
    time_limit = _common.positive_number(args.time_limit, "--time-limit")
    gravity = None if args.gravity is None else gravity_vector(args.gravity, "--gravity")
    mass = _common.positive_number(args.mass, "--mass")
    if mass is not None and gravity is None:
        raise ProblemError("--mass", "needs --gravity (the energy is m |g| h)")
    try:
        with _common.reporting(args), progress.step("verifying"):
            report = verify(problem, theta, pose, resolution=resolution, budget=budget,
                            seed=args.seed, threshold=args.threshold, gravity=gravity,
                            mass=mass, progress=progress.note, time_limit=time_limit)
    except KeyboardInterrupt:  # before any proof ran (the object's placement)
        if args.json:
            _common.print_json({"verdict": Verdict.INTERRUPTED.value, "decided": None,
                                "interrupted_in": "set-up", "problem": problem.name,
                                "theta": [float(v) for v in theta]})
        print("cageopt verify: interrupted (Ctrl-C) before any proof", file=sys.stderr)
        return ExitCode.INTERRUPTED
    if args.json:
        payload = report.to_json()
        payload["problem"] = problem.name
        payload["theta"] = [float(v) for v in theta]
        _common.print_json(payload)
    else:
        print(render_report(problem, report))
    if report.verdict is Verdict.INTERRUPTED:
        print(f"cageopt verify: {interruption(report)}", file=sys.stderr)
    return report.verdict.exit_code


def interruption(report: VerifyReport) -> str:
    """One line: where Ctrl-C stopped the verification, and what it had decided."""
    decided = report.decided
    text = f"interrupted (Ctrl-C) in the {report.interrupted_in}"
    if decided.decided:
        text += f"; {decided.value} was proven ({report.method})"
    if report.bracket is not None:
        lo, hi = report.bracket.lo, report.bracket.hi
        text += f"; escape size so far [{_size(lo)}, {_size(hi)}] m"
    return text


def _size(value: float | None) -> str:
    return "—" if value is None else f"{value:.6f}"


def render_report(problem: Problem, report: VerifyReport) -> str:
    """A readable summary of a verification."""
    f = _common.fmt
    position = ", ".join(f"{v:.4f}" for v in report.object_pose.position)
    method = "—" if report.method is None else report.method.value
    lines = [
        f"{problem.name}: {report.verdict.value.upper()}  ({method})",
        f"  object             {problem.object.shape} at ({position})",
        f"  resolution [m]     {f(report.resolution)}",
        f"  time [s]           {report.time_s:.3f}",
    ]
    if report.verdict is Verdict.INTERRUPTED:
        lines.append(f"  interrupted        in the {report.interrupted_in}; decided so far: "
                     f"{report.decided.value}")
    if report.certified_radius is not None:
        label = "certified r* [m]" if problem.object.shape != "ring" else "certified d/2 [m]"
        lines.append(f"  {label:<18} {f(report.certified_radius)}")
    if report.bracket is not None and problem.object.shape == "mesh":
        lines.append(f"  escape scale       [{_size(report.bracket.lo)}, "
                     f"{_size(report.bracket.hi)}]  (escapes ≤ lo, caged ≥ hi)")
    elif report.bracket is not None:
        lines.append(f"  escape radius [m]  [{_size(report.bracket.lo)}, "
                     f"{_size(report.bracket.hi)}]  (escapes ≤ lo, caged ≥ hi)")
    if report.linking_number is not None:
        lines.append(f"  linking number     {report.linking_number}")
    if report.escape_height is not None:
        lines.append(height_line(report.escape_height))
    lines += _attempt_lines(report)
    return "\n".join(lines)


def height_line(height: EscapeHeight) -> str:
    """One line: the escape height bracket, its energy, what it proves."""
    if math.isinf(height.lower):
        return "  escape height      infinite (caged)"
    upper = "—" if math.isinf(height.upper) else f"{height.upper:.4f}"
    text = f"  escape height [m]  [{height.lower:.4f}, {upper}]  ({height.hold.value}"
    if height.energy_lower is not None:
        energy = height.energy_upper
        text += (f"; energy [{height.energy_lower:.4g}, "
                 f"{'—' if energy is None or math.isinf(energy) else f'{energy:.4g}'}] J")
    return text + ")"


def _attempt_lines(report: VerifyReport) -> list[str]:
    """The cells, the second proofs, the capture and the path, one line each."""
    f = _common.fmt
    lines = []
    if report.cells is not None:
        lines.append(f"  cells              {report.cells.summary}")
    flood = report.attempt(Method.CENTRE_FLOOD)
    if flood is not None and isinstance(flood.details, FloodDetails):
        lines.append(f"  centre flood       {flood.summary} ({flood.details.cells} cells)")
    linked = report.attempt(Method.LINKING)
    if linked is not None:
        lines.append(f"  linking argument   {linked.summary}")
    contained = report.attempt(Method.CONTAINED_PRIMITIVE)
    if contained is not None:
        lines.append(f"  primitive          {contained.summary}")
    capture = report.capture
    if capture is not None:
        lines.append(f"  capture            {f(capture.translation or 0.0)} m"
                     + ("" if capture.rotation is None else f", {f(capture.rotation)} rad of tilt")
                     + ("" if capture.position_volume is None
                        else f", volume {capture.position_volume:.3g} m^3"))
    proof = report.proof
    if report.escape_path and proof is not None:
        lines.append(f"  escape path        {len(report.escape_path)} poses, smallest "
                     f"clearance {f(proof.path_clearance or math.nan)} m")
    start = None if proof is None else getattr(proof.details, "start_clearance", None)
    if start is not None and start <= 0.0:
        lines.append(f"  start clearance    {f(start)} m: the start pose collides, nothing to "
                     "verify")
    elif (proof is not None and proof.method is Method.SE3_RRT_CONNECT
          and report.verdict is Verdict.UNKNOWN):
        lines.append(f"  {proof.summary} (not a proof of a cage)")
    return lines
