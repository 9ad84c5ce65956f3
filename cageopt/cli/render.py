"""``cageopt render RESULT_OR_PROBLEM -o cage.png``: pictures of a cage.

The input is a problem file (TOML; the hand at ``--theta`` or the start) or a
result JSON (``cageopt solve --out``, which embeds the problem; or any result
with ``theta`` and ``object_pose``, given ``--problem``). Writes the front,
side and 3-D views (PNG), optionally a GLB scene and a GIF of the approach
path (the result's ``path``, else the straight joint-space line from the open
hand).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from cageopt.cli import _common
from cageopt.errors import ProblemError
from cageopt.problem import Problem, load_problem, problem_from_dict


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "render", help="draw a cage (PNG, GLB, GIF)",
        description="Draw the hand, the object (a mesh with its primitive) and optionally the "
        "C-obstacles and the cage surface, in the paper's front and side views.")
    parser.add_argument("source", metavar="RESULT_OR_PROBLEM",
                        help="result JSON (solve --out) or problem file (TOML)")
    parser.add_argument("--problem", help="problem file, for a result JSON without one")
    parser.add_argument("--theta", help="joint angles a,b,c [rad] (default: the result's, or "
                        "the problem's start)")
    parser.add_argument("-o", "--out", default="cage.png", help="PNG file (default cage.png)")
    parser.add_argument("--glb", help="also export the scene as binary glTF")
    parser.add_argument("--gif", help="also write an animation of the approach path")
    parser.add_argument("--cobstacles", action="store_true",
                        help="draw the links inflated by the object's size (C-obstacles)")
    parser.add_argument("--surface", action="store_true",
                        help="draw the cage surface (N >= 3) or the hand loop (N = 2)")
    parser.add_argument("--dpi", type=int, default=110, help="PNG resolution (default 110)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from cageopt.viz.render import (
        check_output,
        export_glb,
        image_formats,
        render_gif,
        render_png,
        scene_from_payload,
    )

    # Every check before any work: a bad flag must not cost a certificate or a render.
    check_output("--out", args.out, image_formats())
    if args.glb is not None:
        check_output("--glb", args.glb, ("glb",))
    if args.gif is not None:
        check_output("--gif", args.gif, ("gif",))
    if args.dpi < 10:
        raise ProblemError("--dpi", f"must be >= 10, got {args.dpi}")
    source = Path(args.source)
    if not source.is_file():
        raise ProblemError("RESULT_OR_PROBLEM", "file not found", str(source))
    payload: dict[str, Any] = {}
    if source.suffix.lower() == ".toml":
        problem = load_problem(source)
    else:
        payload = _read_json(source)
        problem = _problem_of(payload, args.problem, source)
    theta = _common.theta_from_args(args, problem) if args.theta else None
    try:
        # The result's theta, object_pose and path are validated, then certified again.
        scene = scene_from_payload(payload, problem, theta)
    except ProblemError as error:
        raise error.in_file(str(source)) if payload else error from None
    render_png(scene, args.out, cobstacles=args.cobstacles, surface=args.surface, dpi=args.dpi)
    written = [args.out]
    if args.glb:
        export_glb(scene, args.glb, cobstacles=args.cobstacles, surface=args.surface)
        written.append(args.glb)
    if args.gif:
        render_gif(scene, args.gif)
        written.append(args.gif)
    claims = payload if theta is None else {}  # with --theta the result is not what is drawn
    print(f"{problem.name}: {_verdict(scene, claims)}; wrote {', '.join(written)}")
    return 0


def _verdict(scene: Any, payload: dict[str, Any]) -> str:
    """The re-checked verdict, and a word when the result file claimed otherwise."""
    text = "CAGED (re-certified)" if scene.caged else "not caged (re-certified)"
    claimed = payload.get("caged")
    if isinstance(claimed, bool) and payload.get("theta") is not None and claimed != scene.caged:
        text += f"; the result file claims caged = {str(claimed).lower()}"
    return text


def _read_json(source: Path) -> dict[str, Any]:
    try:
        payload = json.loads(source.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ProblemError("RESULT_OR_PROBLEM", f"cannot read JSON ({error})",
                           str(source)) from None
    if not isinstance(payload, dict):
        raise ProblemError("RESULT_OR_PROBLEM", "expected a JSON object", str(source))
    return payload


def _problem_of(payload: dict[str, Any], problem_file: str | None, source: Path) -> Problem:
    """The problem of a result: ``--problem``, else the one embedded by ``solve --out``."""
    if problem_file is not None:
        return load_problem(problem_file)
    data = payload.get("problem")
    if not isinstance(data, dict):
        raise ProblemError("--problem", "the result has no embedded problem; give --problem",
                           str(source))
    name = str(payload.get("problem_name", source.stem))
    try:
        # A mesh path in the result is absolute; a relative one is taken from the result's folder.
        return problem_from_dict(data, name=name, base=source.parent)
    except ProblemError as error:
        raise error.in_file(str(source)) from None
