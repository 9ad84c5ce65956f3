"""``cageopt solve PROBLEM``: the certified max-margin cage."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

import numpy as np

from cageopt import api, progress
from cageopt.candidates import DISK_PROOF_ATTEMPTS
from cageopt.capture import MARGIN_TOLERANCE, CaptureChoice, ChosenBy, Prefer
from cageopt.cli import _common, exit_codes
from cageopt.cli.check import certificate_body, hint_lines
from cageopt.cli.verify import height_line
from cageopt.errors import ProblemError
from cageopt.exit_codes import ExitCode
from cageopt.hand_model import HandModel
from cageopt.objects import Torus
from cageopt.problem import Problem
from cageopt.proofs.budget import PROOF_SECONDS
from cageopt.proofs.height_result import check_mass, gravity_vector
from cageopt.serial_hand import SerialHand
from cageopt.synthesis import SynthesisResult
from cageopt.synthesis_result import Status
from cageopt.text import verdict_words

if TYPE_CHECKING:
    from cageopt.holding import HeldPosture


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "solve", help="synthesise the max-margin cage",
        description="Maximise the caging margin from several starts (SQP, with IPOPT as "
        "fallback); report the best configuration that the independent certificate accepts.",
        epilog=exit_codes.command_help("solve"))
    _common.add_problem_argument(parser)
    parser.add_argument("--starts", type=int, default=8, help="multi-starts (default 8)")
    _common.add_seed_argument(parser, "the random starts")
    _common.add_solver_argument(parser)
    parser.add_argument("--no-polish", action="store_true",
                        help="skip maximising the clearance at the optimal margin")
    parser.add_argument("--exhaustive", action="store_true",
                        help="solve every start (default: stop once two agree on the best "
                        "margin)")
    parser.add_argument("--proof-attempts", metavar="N|all",
                        help="disks: stop proving candidates after N candidates whose disk "
                        f"proof ran out of cells (default {DISK_PROOF_ATTEMPTS}; 'all': no "
                        "limit)")
    parser.add_argument("--proof-time-limit", metavar="SECONDS",
                        help="disks: the deadline of each candidate's disk proof, the centre "
                        "flood and then the cells after an undecided one (default "
                        f"{PROOF_SECONDS:g}; a proof still running then is out_of_time)")
    parser.add_argument("--margin-tolerance", metavar="FRACTION|off",
                        help="among cages whose margin is within this fraction of the best, "
                        "keep the one with the largest proven capture region (default "
                        f"{MARGIN_TOLERANCE:g}; 0: exact ties; off: the max-margin cage alone)")
    parser.add_argument("--prefer", choices=tuple(Prefer), default=None,
                        help="which cage within the margin tolerance: opening (default: the "
                        "smallest proven opening threshold s of s*theta) or capture (the "
                        "largest proven capture region)")
    parser.add_argument("--gravity", metavar="GX,GY,GZ",
                        help="when no cage is found, search the posture of largest proven "
                        "escape height under this gravity [m/s^2] in the palm frame, or "
                        "palm-up / palm-down (status held; spheres, disks, tori)")
    parser.add_argument("--mass", metavar="KG", help="the object's mass [kg]: the escape "
                        "energy m |g| h [J] (needs --gravity)")
    parser.add_argument("--height-resolution", metavar="M",
                        help="finest cell edge [m] of the held posture's escape-height "
                        "bracket (needs --gravity; default the prover's, which is tight "
                        "and slower)")
    _common.add_json_argument(parser)
    _common.add_progress_argument(parser)
    parser.add_argument("--out", metavar="FILE", help="also write the JSON result, with the "
                        f"problem, here ({_common.OUTPUT_RULE}); check, verify, plan and "
                        "render take it in place of PROBLEM --theta …")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    problem = _common.problem_from_args(args)
    if args.starts < 1:
        raise ProblemError("--starts", f"must be >= 1, got {args.starts}")
    attempts = (DISK_PROOF_ATTEMPTS if args.proof_attempts is None
                else None if args.proof_attempts == "all"
                else _common.integer(args.proof_attempts, "--proof-attempts", 0))
    proof_time_limit = _common.positive_number(args.proof_time_limit, "--proof-time-limit")
    out = _common.output_path("--out", args.out) if args.out else None
    gravity = None if args.gravity is None else gravity_vector(args.gravity, "--gravity")
    mass = None if args.mass is None else check_mass(_common.number(args.mass, "--mass"),
                                                     "--mass")
    if mass is not None and gravity is None:
        raise ProblemError("--mass", "needs --gravity (the energy is m |g| h)")
    height_resolution = _common.positive_number(args.height_resolution,
                                                "--height-resolution")
    if height_resolution is not None and gravity is None:
        raise ProblemError("--height-resolution", "needs --gravity")
    if gravity is not None and problem.object.shape not in ("sphere", "disk", "ring"):
        raise ProblemError("--gravity", "applies to spheres, disks and tori")
    options: dict[str, Any] = {"starts": args.starts, "seed": args.seed,
                               "polish": not args.no_polish, "solver": args.solver}
    if problem.object.shape == "mesh":  # through a primitive it contains (cageopt.mesh.composite)
        for flag, given in (("--proof-attempts", args.proof_attempts is not None),
                            ("--proof-time-limit", proof_time_limit is not None),
                            ("--exhaustive", args.exhaustive),
                            ("--margin-tolerance", args.margin_tolerance is not None),
                            ("--prefer", args.prefer is not None)):
            if given:
                raise ProblemError(flag, "applies to spheres, disks and rings, not to meshes")
    else:
        options.update(strategy="exhaustive" if args.exhaustive else "fast",
                       disk_proof_attempts=attempts, margin_tolerance=_tolerance(args))
        if args.prefer is not None:
            options["prefer"] = args.prefer
        if proof_time_limit is not None:
            options["proof_time_limit"] = proof_time_limit
    if isinstance(problem.hand, HandModel | SerialHand):
        if gravity is not None:
            raise ProblemError("--gravity", "applies to the paper's hand, not to hands "
                               "written finger by finger")
        return _run_search(args, problem, out)
    with _common.reporting(args):
        result = api.synthesize(problem, **options)
    if isinstance(result, SynthesisResult):
        text = render_result(problem, result)
    else:
        from cageopt.mesh.report import render_composite

        text = render_composite(problem, result)
    payload = result.to_json()
    held = None
    if gravity is not None and isinstance(result, SynthesisResult) and not result.caged \
            and not result.interrupted:
        held = _held(problem, result, args, gravity=gravity, mass=mass,
                     resolution=height_resolution)
        payload["held"] = held.to_json()
        if held.held:
            payload["status"] = Status.HELD.value
        text += "\n" + _held_text(held)
    _report(args, problem, out, payload, text)
    if result.interrupted or (held is not None and held.interrupted):
        print("cageopt: interrupted; the result is from the work that finished",
              file=sys.stderr)
        return ExitCode.INTERRUPTED
    if held is not None and held.held:
        return Status.HELD.exit_code
    return result.status.exit_code


def _tolerance(args: argparse.Namespace) -> float | None:
    """``--margin-tolerance``: a fraction in [0, 1), or None for ``off``."""
    if args.margin_tolerance is None:
        return MARGIN_TOLERANCE
    if args.margin_tolerance == "off":
        return None
    value = _common.number(args.margin_tolerance, "--margin-tolerance")
    if not 0.0 <= value < 1.0:
        raise ProblemError("--margin-tolerance", f"must be in [0, 1) or off, got {value:g}")
    return value


def _report(args: argparse.Namespace, problem: Problem, out: Any, payload: dict[str, Any],
            text: str) -> None:
    """The result: to ``--out`` (with the problem), and as JSON or text on stdout."""
    if out is not None:
        _common.write_result("--out", out, payload, problem)
    if args.json:
        _common.print_json(payload)
    else:
        print(text)


def _held(problem: Problem, result: SynthesisResult, args: argparse.Namespace, *,
          gravity: Any, mass: float | None, resolution: float | None) -> HeldPosture:
    """The best held posture under ``gravity`` (3,) [m/s²], seeded by the
    optimiser's best candidate, the midpoint of the joint limits and the open
    hand; ``mass`` [kg] and the bracket's finest cell edge ``resolution`` [m]
    (None: the defaults)."""
    from cageopt.holding import held_posture

    limits = np.asarray(problem.hand.joint_limits, dtype=float)
    seeds = [s for s in (result.theta, limits.mean(axis=1), problem.start_theta)
             if s is not None]
    if problem.object.shape == "ring" and not isinstance(problem.object, Torus):
        raise ProblemError("--gravity", "applies to spheres, disks and tori")
    with _common.reporting(args), progress.step("held posture"):
        return held_posture(problem, gravity, seeds, mass=mass, progress=progress.note,
                            resolution=resolution)


def _held_text(held: HeldPosture) -> str:
    theta = ", ".join(f"{v:.4f}" for v in held.theta)
    status = "HELD" if held.held else "not held"
    return (f"under gravity: {status} at theta = [{theta}] ({held.evaluations} postures)\n"
            + height_line(held.height))


def _run_search(args: argparse.Namespace, problem: Problem, out: Any) -> int:
    """A hand written finger by finger: the posture search, the prover as judge."""
    from cageopt.posture_search import search_cage

    with _common.reporting(args):
        result = search_cage(problem, seed=args.seed)
    _report(args, problem, out, result.to_json(), render_search(problem, result))
    if result.interrupted:
        print("cageopt: interrupted; the result is the best candidate so far", file=sys.stderr)
    return result.status.exit_code


def render_search(problem: Problem, result: Any) -> str:
    """A readable report of a posture search (:mod:`cageopt.posture_search`)."""
    words = {"caged": "CAGED", "not-proven": "NOT PROVEN", "interrupted": "INTERRUPTED"}
    by = {"optimiser": "the optimiser", "search": "the derivative-free search",
          None: "the posture search"}[result.found_by]
    lines = [f"{problem.name}: {words[result.status.value]}  (found by {by}, "
             f"{result.evaluations} gap scores, {result.proven} candidates proven, "
             f"{result.time_s:.1f} s)"]
    c = result.candidate
    if c is not None:
        lines += [f"  theta [rad]        {', '.join(f'{t:.4f}' for t in c.theta)}",
                  f"  object             {problem.object.shape} at ("
                  + ", ".join(f"{x:.4f}" for x in c.pose.position) + ")",
                  f"  gap score [m]      {_common.fmt(c.score)}",
                  f"  clearance [m]      {_common.fmt(c.clearance)}"]
    if result.report is not None:
        lines.append(f"  proof              {result.report.verdict.value} "
                     f"({result.report.to_json()['method']})")
    elif c is not None:
        lines.append("  proof              none of the candidates was proven caged")
    return "\n".join(lines)


def capture_line(choice: CaptureChoice) -> str:
    """One or two lines: the chosen cage's proven capture region (and opening
    threshold) and why it was chosen."""
    capture = choice.capture
    region = ("not proven" if capture is None else f"translation {capture.translation * 1e3:.1f} mm"
              + ("" if capture.rotation is None
                 else f", rotation {np.degrees(capture.rotation):.1f} deg"))
    among = (f"of {len(choice.candidates)} cages within {choice.tolerance:.3g} of the best "
             "margin")
    why = {ChosenBy.CAPTURE: f"the largest {among}",
           ChosenBy.OPENING: f"chosen by the opening threshold, {among}"}.get(
               choice.chosen_by, "the only cage within the tolerance")
    lines = [f"  capture region: {region} ({why})"]
    opening = choice.candidates[choice.chosen].opening
    if opening is not None and opening.hi is not None:
        escapes = "" if opening.lo is None else f"; escapes at {opening.lo:.3f}"
        lines.append(f"  opening threshold: caged down to {opening.hi:.3f} x theta{escapes}")
    return "\n".join(lines)


def render_result(problem: Problem, result: SynthesisResult) -> str:
    """A readable report of a synthesis: one header (the status), then the certificate."""
    converged = sum(s.status.converged for s in result.starts)
    head = [f"{problem.name}: {verdict_words(result.status)}  "
            f"({converged}/{len(result.starts)} starts converged, {result.time_s * 1e3:.1f} ms)"]
    if result.blocking:
        head.append(f"  blocked by: {result.blocking}")
    head += hint_lines(result.hints, result.certificate.hints if result.certificate else ())
    if result.binding:
        head.append(f"  binding: {', '.join(result.binding)}")
    if result.capture_choice is not None:
        head.append(capture_line(result.capture_choice))
    if result.proofs_skipped:
        head.append(f"  disk proof: {result.proofs_skipped} candidate points not proven (each "
                    "repeats a point whose proof failed, or came after --proof-attempts "
                    "candidates whose proof ran out of cells)")
    return "\n".join([*head, *certificate_body(problem, result.certificate)])
