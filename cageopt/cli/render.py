"""``cageopt render PROBLEM_OR_RESULT -o cage.png``: pictures of a cage.

The input is a problem file (TOML; the hand at ``--theta`` or the start) or a
result JSON (``cageopt solve --out`` or ``plan --out``, which embed the
problem; or any result with ``theta`` and ``object_pose``, given
``--problem``); see :mod:`cageopt.cli._config`. Writes the front,
side and 3-D views (PNG), optionally a GLB scene and a GIF of the approach
path (the result's ``path``, else the straight joint-space line from the open
hand).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from cageopt import progress
from cageopt.cli import _common, _config, exit_codes
from cageopt.errors import ProblemError


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "render", help="draw a cage (PNG, GLB, GIF)",
        description="Draw the hand, the object (a mesh with its primitive) and optionally the "
        "C-obstacles and the cage surface, in the paper's front and side views. The "
        "configuration is certified again; the picture and the exit code show that verdict.",
        epilog=exit_codes.command_help("render"))
    _config.add_configuration_arguments(parser)
    parser.add_argument("-o", "--out", default="cage.png", metavar="FILE",
                        help=f"picture (PNG, PDF, SVG…; default cage.png; {_common.OUTPUT_RULE})")
    parser.add_argument("--glb", metavar="FILE", help="also export the scene as binary glTF")
    parser.add_argument("--gif", metavar="FILE",
                        help="also write an animation of the approach path")
    parser.add_argument("--cobstacles", action="store_true",
                        help="draw the links inflated by the object's size (C-obstacles)")
    parser.add_argument("--surface", action="store_true",
                        help="draw the cage surface (N >= 3) or the hand loop (N = 2)")
    parser.add_argument("--dpi", type=int, default=110, help="PNG resolution (default 110)")
    _common.add_progress_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from cageopt.viz.render import export_glb, image_formats, render_gif, render_png
    from cageopt.viz.scene import scene_from_problem

    # Every check before any work: a bad flag must not cost a certificate or a render.
    out = _common.output_path("--out", args.out, image_formats())
    glb = None if args.glb is None else _common.output_path("--glb", args.glb, ("glb",))
    gif = None if args.gif is None else _common.output_path("--gif", args.gif, ("gif",))
    if args.dpi < 10:
        raise ProblemError("--dpi", f"must be >= 10, got {args.dpi}")
    # Without --theta a problem file is drawn at its start configuration.
    config = _config.configuration_from_args(args, need_theta=False)
    with _common.reporting(args):
        with progress.step("certifying the configuration"):
            scene = scene_from_problem(config.problem, config.theta, config.pose)
        if config.path is not None:
            scene = dataclasses.replace(scene, path=config.path)
        written = []
        for flag, path, write in (
                ("--out", out, lambda p: render_png(scene, p, cobstacles=args.cobstacles,
                                                    surface=args.surface, dpi=args.dpi)),
                ("--glb", glb, lambda p: export_glb(scene, p, cobstacles=args.cobstacles,
                                                    surface=args.surface)),
                ("--gif", gif, lambda p: render_gif(
                    scene, p, progress=lambda done, total: progress.count(done, total,
                                                                          "frames")))):
            if path is not None:
                with progress.step(f"writing {path}"):
                    write(_common.make_parents(flag, path))
                written.append(str(path))
    # With --theta the result is not what is drawn: its claims are not compared.
    claims = config.payload if args.theta is None else {}
    print(f"{config.problem.name}: {_verdict(scene, claims)}; wrote {', '.join(written)}")
    return exit_codes.EXIT_OK if scene.caged else exit_codes.EXIT_NO


def _verdict(scene: Any, payload: dict[str, Any]) -> str:
    """The re-checked verdict, and a word when the result file claimed otherwise."""
    text = "CAGED (re-certified)" if scene.caged else "not caged (re-certified)"
    claimed = payload.get("caged")
    if isinstance(claimed, bool) and payload.get("theta") is not None and claimed != scene.caged:
        text += f"; the result file claims caged = {str(claimed).lower()}"
    return text

