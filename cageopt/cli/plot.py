"""``cageopt plot SWEEP --x FIELD [--y FIELD] [--z COLUMN] -o FILE``: picture a sweep.

Two fields: a heatmap of ``--z`` (default the margin) over the grid with the
no-cage region hatched (a scatter for sampled designs); one field: a line.
"""

from __future__ import annotations

import argparse
from typing import Any

from cageopt.cli import _common, exit_codes
from cageopt.errors import ProblemError


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "plot", help="plot a sweep (heatmap over two fields, line over one)",
        description="Plot a column of a sweep's results over its varied fields.",
        epilog=exit_codes.command_help("plot"))
    parser.add_argument("sweep", help="sweep output directory (or one Parquet file)")
    parser.add_argument("--x", required=True, help="varied field on the x axis")
    parser.add_argument("--y", help="second varied field (heatmap); omitted: a line plot")
    parser.add_argument("--z", default="margin",
                        help="column shown: margin (default), clearance, theta_1, time_s …")
    parser.add_argument("--group", action="append", default=[],
                        help="line plot: one line per value of this column (repeatable)")
    parser.add_argument("--boundary", action="store_true",
                        help="heatmap: draw the smallest caged --y at each --x")
    parser.add_argument("--title", help="figure title")
    parser.add_argument("-o", "--output", required=True, metavar="FILE",
                        help=f"image file (.png, .pdf, .svg…; {_common.OUTPUT_RULE})")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from cageopt.sweep.store import read_sweep

    if args.y is not None and args.y == args.x:
        raise ProblemError("--y", "must differ from --x")
    try:
        from cageopt.viz import plot_sweep, save_figure
        from cageopt.viz.render import image_formats
    except ModuleNotFoundError as error:  # matplotlib is optional for everything else
        raise ProblemError("plot", f"needs matplotlib ({error})") from None
    output = _common.output_path("-o", args.output, image_formats())
    frame = read_sweep(args.sweep)
    figure = plot_sweep(frame, args.x, args.y, args.z, boundary=args.boundary,
                        title=args.title, group=args.group)
    print(save_figure(figure, _common.make_parents("-o", output)))
    return 0
