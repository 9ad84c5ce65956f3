"""``cageopt solve PROBLEM``: the certified max-margin cage."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from cageopt.cli import _common
from cageopt.cli.check import render_certificate
from cageopt.errors import ProblemError
from cageopt.problem import Problem
from cageopt.synthesis import SynthesisResult, synthesize


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "solve", help="synthesise the max-margin cage",
        description="Maximise the caging margin from several starts (SQP, with IPOPT as "
        "fallback); report the best configuration that the independent certificate accepts.")
    _common.add_problem_argument(parser)
    parser.add_argument("--starts", type=int, default=8, help="multi-starts (default 8)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random starts")
    _common.add_solver_argument(parser)
    parser.add_argument("--no-polish", action="store_true",
                        help="skip maximising the clearance at the optimal margin")
    _common.add_json_argument(parser)
    parser.add_argument("--out", help="also write the JSON result (with the problem) here")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    problem = _common.problem_from_args(args)
    if args.starts < 1:
        raise ProblemError("--starts", f"must be >= 1, got {args.starts}")
    show = _common.progress_printer("starts") if sys.stderr.isatty() and not args.json else None
    result: Any
    if problem.object.shape == "mesh":  # through a primitive it contains (cageopt.composite)
        from cageopt.composite import render_composite, synthesize_composite

        result = synthesize_composite(problem, starts=args.starts, seed=args.seed,
                                      polish=not args.no_polish, progress=show,
                                      solver=args.solver)
        text = render_composite(problem, result)
    else:
        result = synthesize(problem, starts=args.starts, seed=args.seed,
                            polish=not args.no_polish, progress=show, solver=args.solver)
        text = render_result(problem, result)
    payload = result.to_json()
    if args.out:
        record = {**payload, "problem": problem.to_dict(), "problem_name": problem.name}
        Path(args.out).write_text(json.dumps(_common.clean(record), indent=2) + "\n")
    if args.json:
        _common.print_json(payload)
    else:
        print(text)
    if result.interrupted:
        print("cageopt: interrupted; the result is from the starts that finished",
              file=sys.stderr)
        return 130
    return int(result.status.exit_code)


def render_result(problem: Problem, result: SynthesisResult) -> str:
    """A readable report of a synthesis."""
    converged = sum(s.status.converged for s in result.starts)
    head = [f"{problem.name}: {result.status.value}  "
            f"({converged}/{len(result.starts)} starts converged, {result.time_s * 1e3:.1f} ms)"]
    if result.blocking:
        head.append(f"  blocked by: {result.blocking}")
    if result.binding:
        head.append(f"  binding: {', '.join(result.binding)}")
    if result.certificate is None:
        return "\n".join(head)
    return "\n".join([*head, render_certificate(problem, result.certificate)])
