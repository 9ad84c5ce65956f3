"""``cageopt simulate RESULT_OR_PROBLEM``: the cage in MuJoCo (export, shake test).

The input is read as by every command that takes a configuration
(:mod:`cageopt.cli._config`): a result JSON (``solve --out``, ``plan --out``)
or a problem file with ``--theta``. ``--mjcf`` writes the MJCF scene; the
shake test runs unless ``--no-shake``. Exit codes
(:mod:`cageopt.cli.exit_codes`): 0 the object stayed (or export only), 1 it
escaped, 2 bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from cageopt.cli import _common, _config, exit_codes
from cageopt.errors import ProblemError
from cageopt.text import verdict_words


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "simulate", help="check a cage in MuJoCo (MJCF export, shake test)",
        description="Export the hand and object as an MJCF scene and shake the object in "
        "MuJoCo: no gravity, a 10 m/s^2 push in each of 26 directions, a flipping torque "
        "(disk, ring) and random kicks; an escape is re-checked with our exact geometry.",
        epilog=exit_codes.command_help("simulate"))
    _config.add_configuration_arguments(parser)
    parser.add_argument("--mjcf", help="write the MJCF scene (.xml; "
                        f"{_common.OUTPUT_RULE})")
    parser.add_argument("--no-shake", action="store_true", help="export only")
    _common.add_seed_argument(parser, "the kicks and torque axes")
    parser.add_argument("--tests", default="26", help="number of shake tests (>= 26)")
    parser.add_argument("--gif", help="write a GIF of the worst test (MuJoCo renderer)")
    _common.add_progress_argument(parser)
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def _output(flag: str, name: str | None, suffix: str) -> Path | None:
    return None if name is None else _common.output_path(flag, name, (suffix,))


def run(args: argparse.Namespace) -> int:
    mjcf = _output("--mjcf", args.mjcf, "xml")
    gif = _output("--gif", args.gif, "gif")
    seed = args.seed
    tests = _common.integer(args.tests, "--tests", 26)
    if args.no_shake and mjcf is None:
        raise ProblemError("--no-shake", "needs --mjcf (nothing to do)")
    if args.no_shake and gif is not None:
        raise ProblemError("--gif", "needs the shake test (drop --no-shake)")
    if gif is not None:
        # Headless offscreen rendering; must be chosen before mujoco is imported.
        os.environ.setdefault("MUJOCO_GL", "egl")
    config = _config.configuration_from_args(args)
    problem, theta, pose = config.problem, config.theta, config.pose or config.problem.fixed_pose
    from cageopt.sim import require_mujoco

    require_mujoco()
    from cageopt.sim.inputs import simulated_case

    case = simulated_case(problem, theta, pose)
    if not args.no_shake:
        return _shake(args, problem, case, tests, seed, mjcf, gif)
    assert mjcf is not None
    from cageopt.sim.shake import ShakeSettings, contact_model

    # A shake's contact model (the push's size sets it; --tests and --seed do not).
    _export(case, mjcf, problem.name, contact_model(problem, ShakeSettings()))
    print(f"{problem.name}: wrote {mjcf}", file=sys.stderr if args.json else sys.stdout)
    if args.json:
        _common.print_json({"mjcf": str(mjcf), "certified": case.certified,
                            "through": case.through})
    return 0


def _export(case: Any, mjcf: Path, name: str, contact: Any) -> None:
    """Write the MJCF scene (with joints) with ``contact``, the shake's timestep and solref."""
    from cageopt.sim.scene import scene_xml

    sim = case.problem
    scene = scene_xml(sim.hand, sim.object, case.theta, case.pose, contact, name=name)
    _common.make_parents("--mjcf", mjcf).write_text(scene)


def _shake(args: argparse.Namespace, problem: Any, case: Any, tests: int, seed: int,
           mjcf: Path | None, gif: Path | None) -> int:
    from cageopt.sim.shake import ShakeSettings, build_model, shake

    show = _common.progress_wanted(args)
    bar: Any = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, unit="test", desc="shake", file=sys.stderr, leave=False)
        bar.update(done - bar.n)

    try:
        report = shake(case.problem, case.theta, case.pose, ShakeSettings(tests=tests, seed=seed),
                       progress=progress if show else None)
    finally:
        if bar is not None:
            bar.close()
    written = []
    if mjcf is not None:  # after the shake: a refused start writes nothing
        _export(case, mjcf, problem.name, report.contact)
        written.append(str(mjcf))
    if gif is not None:
        from cageopt.sim.movie import write_gif

        model = build_model(case.problem, case.theta, case.pose, report.contact)
        write_gif(model, report.worst_path, _common.make_parents("--gif", gif))
        written.append(str(gif))
    if args.json:
        payload = report.to_json()
        payload.update({"problem": problem.name, "theta": [float(v) for v in case.theta],
                        "object_pose": case.pose.to_json(), "certified": case.certified,
                        "through": case.through, "written": written})
        _common.print_json(payload)
    else:
        print(render_report(problem.name, case, report, written))
    return report.verdict.exit_code


def render_report(name: str, case: Any, report: Any, written: list[str]) -> str:
    """A readable summary of a shake test."""
    escaped = len(report.escaped_tests)
    verdict = verdict_words(report.verdict)
    if escaped:
        verdict += " (proven: " + ("yes" if report.escape_proven else "no") + ")"
    counted = report.tests - escaped if report.verdict == "stayed" else escaped  # as it says
    lines = [
        f"{name}: {verdict} in {counted} of {report.tests} tests"
        + (f"  [{case.through}]" if case.through else ""),
        f"  our certificate    {'caged' if case.certified else 'not caged'}",
        f"  max penetration    {report.max_penetration:.2e} m",
        f"  timestep           {report.contact.timestep:.2e} s, {report.steps} steps, "
        f"solref ({report.contact.timeconst:.2e}, {report.contact.dampratio:g})",
        f"  time               {report.time_s:.2f} s ({report.sim_seconds_per_wall_second:.1f} "
        "sim-s per wall-s)",
    ]
    if report.proof_test is not None:
        lines.append(f"  proven escape      test {report.proof_test}, smallest clearance "
                     f"{report.proof_clearance:.4f} m")
    if written:
        lines.append(f"  wrote              {', '.join(written)}")
    return "\n".join(lines)
