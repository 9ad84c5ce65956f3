"""``cageopt pareto PROBLEM``: the front of margin against proven capture region."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from cageopt import progress
from cageopt.cli import _common, exit_codes
from cageopt.errors import ProblemError


def add_parser(commands: Any) -> None:
    from cageopt.front import EVALUATIONS, LEVELS

    parser = commands.add_parser(
        "pareto", help="trace the front of margin against proven capture region",
        description="For a ladder of margin levels, search the posture of largest proven "
        "capture region (translation, then rotation) whose margin meets the level; print "
        "the non-dominated proven cages: margin, capture, proof time.",
        epilog=exit_codes.command_help("pareto"))
    _common.add_problem_argument(parser)
    parser.add_argument("--levels", metavar="F1,F2,…",
                        help="margin levels as fractions of the best margin, in (0, 1] "
                        f"(default {','.join(f'{v:g}' for v in LEVELS)})")
    parser.add_argument("--evaluations", metavar="N",
                        help=f"postures scored per level at most (default {EVALUATIONS})")
    parser.add_argument("--starts", type=int, default=8,
                        help="multi-starts of the max-margin synthesis (default 8)")
    _common.add_seed_argument(parser, "the synthesis' random starts")
    _common.add_json_argument(parser)
    _common.add_progress_argument(parser)
    parser.add_argument("-o", "--output", metavar="FILE",
                        help=f"also draw the front (.png, .pdf, .svg; {_common.OUTPUT_RULE})")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from cageopt.front import EVALUATIONS, LEVELS, check_levels, pareto

    problem = _common.problem_from_args(args)
    levels = LEVELS if args.levels is None else check_levels(
        [_common.number(v, "--levels") for v in args.levels.split(",")], "--levels")
    evaluations = (EVALUATIONS if args.evaluations is None
                   else _common.integer(args.evaluations, "--evaluations", 1))
    if args.starts < 1:
        raise ProblemError("--starts", f"must be >= 1, got {args.starts}")
    output = None
    if args.output is not None:
        try:
            from cageopt.viz.render import image_formats
        except ModuleNotFoundError as error:
            raise ProblemError("-o", f"needs matplotlib ({error})") from None
        output = _common.output_path("-o", args.output, image_formats())
    with _common.reporting(args):
        front = pareto(problem, levels=levels, evaluations=evaluations, starts=args.starts,
                       seed=args.seed, progress=progress.note)
    if output is not None:
        from cageopt.viz import plot_front, save_figure

        save_figure(plot_front(front, title=problem.name), _common.make_parents("-o", output))
    if args.json:
        _common.print_json(front.to_json())
    else:
        print(render_front(problem.name, front))
    if front.interrupted:
        print("cageopt: interrupted; the front is of the points proven so far", file=sys.stderr)
    return front.exit_code


def render_front(name: str, front: Any) -> str:
    """The front as a table: one row per point."""
    head = (f"{name}: {len(front.points)} points on the front ({front.proven} proven cages "
            f"of {front.evaluations} postures, {front.time_s:.1f} s)")
    if not front.points:
        return head + "\n  no proven cage"
    rows = ["  margin [m]   translation [mm]   rotation [deg]   proof [s]   theta [rad]"]
    for p in front.points:
        rotation = "—" if p.capture.rotation is None else f"{math.degrees(p.rotation):.1f}"
        theta = ", ".join(f"{v:.4f}" for v in p.theta)
        rows.append(f"  {p.margin:<12.6f} {p.translation * 1e3:<18.1f} {rotation:<16} "
                    f"{p.proof_s:<11.3f} [{theta}]")
    return "\n".join([head, *rows])
