"""``cageopt check PROBLEM --theta …``: certify one configuration."""

from __future__ import annotations

import argparse
from typing import Any

from cageopt.certificate import Certificate, certify
from cageopt.cli import _common
from cageopt.problem import Problem


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "check", help="certify a configuration", description="Certify one configuration: "
        "the paper's conditions, collision, enclosure, self-collision, joint limits.")
    _common.add_problem_argument(parser)
    parser.add_argument("--theta", required=True, help="joint angles a,b,c [rad]")
    _common.add_pose_arguments(parser)
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    problem = _common.problem_from_args(args)
    theta = _common.theta_from_args(args, problem)
    pose = _common.pose_from_args(args, problem)
    if problem.object.shape == "mesh":  # through a primitive it contains (cageopt.composite)
        from cageopt.composite import certify_composite, render_composite_certificate

        composite = certify_composite(problem, theta, pose)
        if args.json:
            _common.print_json(composite.to_json())
        else:
            print(render_composite_certificate(composite, problem.name))
        return 0 if composite.caged else 1
    certificate = certify(problem, theta, pose)
    if args.json:
        _common.print_json(certificate.to_json())
    else:
        print(render_certificate(problem, certificate))
    return 0 if certificate.caged else 1


def render_certificate(problem: Problem, cert: Certificate) -> str:
    """A readable report of a certificate."""
    verdict = "CAGED" if cert.caged else "NOT CAGED (fails: " + ", ".join(cert.failures) + ")"
    f = _common.fmt
    position = ", ".join(f"{v:.4f}" for v in cert.object_pose.position)
    placed = "  [placed on the palm axis by check]" if cert.pose_chosen else ""
    kind = "linking" if problem.object.shape == "ring" else "winding"
    lines = [
        f"{problem.name}: {verdict}",
        f"  theta [rad]        {', '.join(f'{v:.4f}' for v in cert.theta)}",
        f"  object             {problem.object.shape} at ({position}){placed}",
        f"  margin [m]         {f(cert.margin)}   (binding: {cert.binding})",
        f"  clearance [m]      {f(cert.clearance)}   ({cert.clearance_body})",
        f"  self-clearance [m] {f(cert.self_clearance)}   tip contact: "
        f"{'yes' if cert.tip_contact else 'no'}",
        f"  enclosure          {cert.enclosure:g} ({kind} number)",
        "  condition        residual [m]",
    ]
    for name, value in cert.conditions.items():
        mark = "ok" if (value > 0 if name == "eq7" else value >= 0) else "FAILS"
        lines.append(f"    {name:<14} {f(value):>12}  {mark}")
    return "\n".join(lines)
