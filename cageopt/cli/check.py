"""``cageopt check PROBLEM --theta …`` (or ``check RESULT``): certify one configuration."""

from __future__ import annotations

import argparse
from typing import Any

from cageopt import api
from cageopt.certificate import Certificate
from cageopt.cli import _common, _config, exit_codes
from cageopt.hand_model import HandModel
from cageopt.problem import Problem
from cageopt.serial_hand import SerialHand


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "check", help="certify a configuration", description="Certify one configuration: "
        "the paper's conditions, collision, enclosure, self-collision, joint limits (a hand "
        "written finger by finger or read from MJCF: its joint limits, its real bodies' "
        "clearance and the prover's verdict).",
        epilog=exit_codes.command_help("check"))
    _config.add_configuration_arguments(parser)
    _common.add_progress_argument(parser)
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    config = _config.configuration_from_args(args)
    assert config.theta is not None  # configuration_from_args needs one
    if isinstance(config.problem.hand, HandModel | SerialHand):
        return _run_hand(args, config)
    certificate = api.certify(config.problem, config.theta, config.pose)
    if args.json:
        _common.print_json(certificate.to_json())
    elif isinstance(certificate, Certificate):
        print(render_certificate(config.problem, certificate))
    else:  # a mesh, through a primitive it contains (cageopt.mesh.composite)
        from cageopt.mesh.report import render_composite_certificate

        print(render_composite_certificate(certificate, config.problem.name))
    return exit_codes.EXIT_OK if certificate.caged else exit_codes.EXIT_NO


def _run_hand(args: argparse.Namespace, config: _config.Configuration) -> int:
    """A hand written finger by finger or read from MJCF: its fields checked
    and the prover's verdict (:mod:`cageopt.posture_search.check`)."""
    from cageopt.posture_search import PROOF_TIME
    from cageopt.posture_search.check import check_hand

    problem = config.problem
    with _common.reporting(args):
        checked = check_hand(problem, config.theta, config.pose, time_limit=PROOF_TIME
                             if isinstance(problem.hand, SerialHand) else None)
    if args.json:
        _common.print_json(checked.to_json())
    else:
        verdict = ("CAGED" if checked.caged
                   else "NOT CAGED (fails: " + ", ".join(checked.failures) + ")")
        position = ", ".join(f"{v:.4f}" for v in checked.object_pose.position)
        lines = [f"{problem.name}: {verdict}",
                 f"  object             {problem.object.shape} at ({position})"]
        lines += [f"  {f.name:<18} {'ok' if f.holds else 'FAILS'}  {f.detail}"
                  for f in checked.fields]
        print("\n".join(lines))
    return exit_codes.EXIT_OK if checked.caged else exit_codes.EXIT_NO


def render_certificate(problem: Problem, cert: Certificate) -> str:
    """A readable report of a certificate: the verdict, the hints, the numbers."""
    verdict = ("CAGED" if cert.caged else "UNPROVEN (disk proof skipped)" if not cert.failures
               else "NOT CAGED (fails: " + ", ".join(cert.failures) + ")")
    return "\n".join([f"{problem.name}: {verdict}", *hint_lines(cert.hints),
                      *_numbers(problem, cert)])


def hint_lines(*hints: tuple[str, ...]) -> list[str]:
    """One line per hint of these groups, each once."""
    return [f"  hint: {hint}" for hint in dict.fromkeys(h for group in hints for h in group)]


def _numbers(problem: Problem, cert: Certificate) -> list[str]:
    f = _common.fmt
    position = ", ".join(f"{v:.4f}" for v in cert.object_pose.position)
    placed = "  [placed on the palm axis by check]" if cert.pose_chosen else ""
    kind = "linking" if problem.object.shape == "ring" else "winding"
    lines = [
        f"  theta [rad]        {', '.join(f'{v:.4f}' for v in cert.theta)}",
        f"  object             {problem.object.shape} at ({position}){placed}",
        f"  margin [m]         {f(cert.margin)}   (binding: {cert.binding})",
        f"  clearance [m]      {f(cert.clearance)}   ({cert.clearance_body})",
        f"  self-clearance [m] {f(cert.self_clearance)}   tip contact: "
        f"{'yes' if cert.tip_contact else 'no'}",
        f"  enclosure          {cert.enclosure:g} ({kind} number)",
        f"  proof              {cert.proof}"
        + (f": {cert.disk_proof.summary}" if cert.disk_proof is not None else ""),
        *([f"  cells after flood  {cert.disk_cells.verdict.value}: {cert.disk_cells.summary}"]
          if cert.disk_cells is not None else []),
        "  condition        residual [m]",
    ]
    for name, value in cert.conditions.items():
        mark = "ok" if (value > 0 if name == "eq7" else value >= 0) else "FAILS"
        lines.append(f"    {name:<14} {f(value):>12}  {mark}")
    return lines


def certificate_body(problem: Problem, certificate: Certificate | None) -> list[str]:
    """The lines of a certificate's report under a command's own header (the
    caller prints the hints, with its own)."""
    if certificate is None:
        return []
    lines = _numbers(problem, certificate)
    if not certificate.caged:
        lines.insert(0, f"  certificate fails  {', '.join(certificate.failures)}"
                     if certificate.failures else
                     "  certificate: every requirement checked holds; the disk proof was "
                     "not run")
    return lines
