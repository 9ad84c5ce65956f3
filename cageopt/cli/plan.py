"""``cageopt plan PROBLEM [--method optimise|rrt]`` (or ``plan RESULT``): a cage
and a collision-free joint-space path to it from ``start.theta``."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING, Any

from cageopt import api, progress
from cageopt.certificate import Certificate
from cageopt.cli import _common, _config, exit_codes
from cageopt.cli.check import certificate_body, hint_lines
from cageopt.errors import CageoptError, ProblemError, UnsupportedProblemError
from cageopt.exit_codes import ExitCode
from cageopt.hand_model import HandModel
from cageopt.objects import Torus
from cageopt.planners import GEOMETRIES, METHOD_ALIASES, METHODS, PlanResult, PlanStatus
from cageopt.problem import Problem
from cageopt.proofs.height_result import gravity_vector
from cageopt.serial_hand import SerialHand
from cageopt.text import verdict_words
from cageopt.trajectory import FORMATS, VELOCITY_LIMIT, trajectory

if TYPE_CHECKING:
    from cageopt.holding import PathHeights

_SHOWN = 12  # path states printed in the readable report


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "plan", help="plan a cage and a path to it",
        description="Plan a cage and a collision-free joint-space path to it from start.theta: "
        "with the optimiser (max-margin cage, then an approach path) or with the paper's RRT. "
        "Exit 0 only for a certified cage reached by a path proven collision-free with the "
        "exact bodies. --position/--quaternion (or a result file's object pose) fix the "
        "object's pose for both methods.", epilog=exit_codes.command_help("plan"))
    _config.add_configuration_arguments(parser, theta=False)
    parser.add_argument("--method", choices=(*METHODS, *METHOD_ALIASES), default="optimise",
                        help="optimise (default; also spelt optimize) or rrt (the paper's "
                        "planner)")
    _common.add_seed_argument(parser, "the random samples")
    parser.add_argument("--max-iterations", type=int, default=20000,
                        help="RRT / RRT-Connect iteration budget (default 20000)")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="RRT / RRT-Connect time budget [s] (default 60)")
    parser.add_argument("--step-size", type=float, default=0.1,
                        help="largest joint-space step of a tree edge [rad] (default 0.1)")
    parser.add_argument("--geometry", choices=GEOMETRIES, default="exact",
                        help="RRT collision model: exact bodies or the paper's polyhedra")
    parser.add_argument("--gravity", metavar="GX,GY,GZ",
                        help="annotate the path's states with the escape height under this "
                        "gravity [m/s^2] in the palm frame, or palm-up / palm-down")
    parser.add_argument("--min-height", metavar="M", default="0",
                        help="a state is held when its proven escape height is above this "
                        "[m] (default 0; needs --gravity)")
    _common.add_progress_argument(parser)
    _common.add_json_argument(parser)
    parser.add_argument("--out", metavar="FILE", help="also write the JSON result, with the "
                        f"problem, here ({_common.OUTPUT_RULE})")
    parser.add_argument("--trajectory", metavar="FILE", help="also write the path as named "
                        "joint positions over time (.csv: time and one column per joint; "
                        ".json), in the joint names of the MJCF scene simulate exports")
    parser.add_argument("--velocity-limit", type=float, default=VELOCITY_LIMIT,
                        help="--trajectory: the largest joint speed [rad/s] (default "
                        f"{VELOCITY_LIMIT:g})")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    _check_budgets(args)
    config = _config.configuration_from_args(args, need_theta=False)
    problem, pose = config.problem, config.pose
    out = _common.output_path("--out", args.out) if args.out else None
    gravity = None if args.gravity is None else gravity_vector(args.gravity, "--gravity")
    min_height = _common.number(args.min_height, "--min-height")
    if min_height < 0.0:
        raise ProblemError("--min-height", f"must be >= 0, got {args.min_height!r}")
    if gravity is None and args.min_height != "0":
        raise ProblemError("--min-height", "needs --gravity")
    if gravity is not None and isinstance(problem.hand, HandModel | SerialHand):
        raise ProblemError("--gravity", "applies to the paper's hand, not to hands written "
                           "finger by finger")
    if gravity is not None and (problem.object.shape == "mesh" or (
            problem.object.shape == "ring" and not isinstance(problem.object, Torus))):
        raise ProblemError("--gravity", "applies to spheres, disks and tori")
    timed = (_common.output_path("--trajectory", args.trajectory, FORMATS)
             if args.trajectory else None)
    if not (math.isfinite(args.velocity_limit) and args.velocity_limit > 0.0):
        raise ProblemError("--velocity-limit", f"must be a positive number, got "
                           f"{args.velocity_limit:g}")

    def tree(iterations: int, nodes: int, elapsed: float) -> None:
        progress.note(f"{iterations} iterations, {nodes} nodes")

    try:
        with _common.reporting(args):
            result = api.plan(problem, args.method, args.seed,
                              max_iterations=args.max_iterations, time_limit=args.time_limit,
                              step_size=args.step_size, geometry=args.geometry,
                              object_pose=pose, progress=tree)
    except (ProblemError, UnsupportedProblemError) as error:
        raise _pose_error(error, args, config) from None
    payload = result.to_json()
    heights = None
    if gravity is not None:
        from cageopt.holding import path_heights

        with _common.reporting(args), progress.step("escape heights"):
            heights = path_heights(problem, result.path, result.object_pose, gravity,
                                   min_height=min_height, progress=progress.note)
        payload["escape_heights"] = heights.to_json()
    if out is not None:
        _common.write_result("--out", out, payload, problem)
    if timed is not None and len(result.path):
        motion = trajectory(problem.hand, result.path, args.velocity_limit)
        text = (motion.to_csv() if timed.suffix.lower() == ".csv"
                else json.dumps(motion.to_json(), indent=1) + "\n")
        _common.write_text("--trajectory", timed, text)
    if args.json:
        _common.print_json(payload)
    else:
        print(render_plan(problem, result)
              + ("" if heights is None else "\n" + _heights_text(heights)))
    if heights is not None and heights.interrupted:
        return ExitCode.INTERRUPTED
    return result.status.exit_code


def _heights_text(heights: PathHeights) -> str:
    """Where along the path the object is first held, and first caged."""
    def state(index: int | None) -> str:
        return "none of the states annotated" if index is None else f"state {index}"

    return (f"  under gravity      held (h > {heights.min_height:g} m) from "
            f"{state(heights.first_held)}, caged from {state(heights.first_caged)} "
            f"({len(heights.indices)} states annotated)")


def _pose_error(error: CageoptError, args: argparse.Namespace,
                config: _config.Configuration) -> CageoptError:
    """An error about ``object.position``/``quaternion`` (e.g. the optimiser's
    "centres on the palm axis") named after where the pose came from: its
    flag, or the result file's ``object_pose``; other errors unchanged."""
    if isinstance(error, ProblemError):
        field, reason = error.field, error.reason
    else:  # UnsupportedProblemError("object.position: …")
        field, _, reason = str(error).partition(": ")
    part = field.removeprefix("object.")
    if part not in ("position", "quaternion") or not reason:
        return error
    if getattr(args, part) is not None:
        return ProblemError(f"--{part}", reason)
    if config.payload:
        return ProblemError(f"object_pose.{part}", reason, config.source)
    return error


def _check_budgets(args: argparse.Namespace) -> None:
    if args.max_iterations < 0:
        raise ProblemError("--max-iterations", f"must be >= 0, got {args.max_iterations}")
    for flag, value in (("--time-limit", args.time_limit), ("--step-size", args.step_size)):
        if not (math.isfinite(value) and value > 0):
            raise ProblemError(flag, f"must be a positive number, got {value:g}")


def _goal_lines(problem: Problem, result: PlanResult) -> list[str]:
    """The final configuration's certificate (a mesh's: the composite certificate's
    argument and the verify cascade's verdict)."""
    goal = result.certificate
    if goal is None or isinstance(goal, Certificate):
        return certificate_body(problem, goal)
    from cageopt.planners.hands import ProvenGoal

    if isinstance(goal, ProvenGoal):
        report, by = goal.report, goal.found_by or "the posture search"
        method = "" if report.method is None else f" ({report.method.value})"
        position = ", ".join(f"{v:.4f}" for v in report.object_pose.position)
        return [f"  goal               proposed by the {by}, proven {report.verdict.value}"
                f"{method}", f"  object             {problem.object.shape} at ({position})"]
    from cageopt.mesh.design import MeshGoal
    from cageopt.mesh.report import certificate_lines

    assert isinstance(goal, MeshGoal)
    proof = goal.proof
    if proof is None:
        return certificate_lines(goal.certificate)
    method = "" if proof.method is None else f" ({proof.method.value})"
    return [*certificate_lines(goal.certificate),
            f"  verify             {proof.verdict.value}{method}, {proof.time_s:.2f} s"]


def render_plan(problem: Problem, result: PlanResult) -> str:
    """A readable report of a planning run."""
    stats = result.stats
    lines = [f"{problem.name}: {verdict_words(result.status)} "
             f"(method {result.method}, {stats.time_s:.3f} s)"]
    if result.certificate is not None:
        lines += hint_lines(result.certificate.hints)
    lines += _goal_lines(problem, result)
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
        f"{stats.collision_checks} collision checks, {stats.certify_calls} certify calls"
        + (f" ({stats.proofs} proofs run, {stats.proofs_skipped} skipped)"
           if stats.proofs or stats.proofs_skipped else ""),
    ]
    shown: list[int] = list(range(len(result.path)))
    if len(result.path) > _SHOWN:  # the first and last few; --json has them all
        shown = [*range(_SHOWN // 2), -1, *range(len(result.path) - _SHOWN // 2, len(result.path))]
    for k in shown:
        lines.append("    …" if k < 0 else
                     "    " + ", ".join(f"{v:.4f}" for v in result.path[k]))
    return "\n".join(lines)
