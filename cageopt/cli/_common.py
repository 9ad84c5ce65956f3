"""Helpers shared by the subcommands: argument parsing, output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from cageopt._validate import FloatArray, frozen_array
from cageopt.errors import ProblemError
from cageopt.objects import Pose
from cageopt.problem import Problem, load_problem


def vector(text: str, field: str, length: int | None = None) -> FloatArray:
    """A comma-separated list of numbers, as a read-only array."""
    try:
        values = [float(part) for part in text.split(",")]
    except ValueError:
        raise ProblemError(field, f"expected comma-separated numbers, got {text!r}") from None
    array = frozen_array(field, values, (None,))
    if length is not None and array.size != length:
        raise ProblemError(field, f"expected {length} values, got {array.size}")
    return array


def add_problem_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", help="problem file (TOML)")


def add_pose_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--position", help="object position x,y,z in the palm frame [m]")
    parser.add_argument("--quaternion", help="object orientation w,x,y,z (P <- object)")


def add_solver_argument(parser: argparse.ArgumentParser) -> None:
    from cageopt.synthesis import SOLVERS

    parser.add_argument("--solver", choices=SOLVERS, default="auto",
                        help="NLP method: auto (SQP; IPOPT when SQP yields no certified cage; "
                        "the default), sqp or ipopt")


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def problem_from_args(args: argparse.Namespace) -> Problem:
    return load_problem(args.problem)


def theta_from_args(args: argparse.Namespace, problem: Problem) -> FloatArray:
    return vector(args.theta, "--theta", problem.hand.links)


def pose_from_args(args: argparse.Namespace, problem: Problem) -> Pose | None:
    """The pose given with --position/--quaternion (or None to let the problem decide)."""
    if args.position is None and args.quaternion is None:
        return None
    if args.position is not None:
        position = vector(args.position, "--position", 3)
    elif problem.position is not None:
        position = problem.position
    else:
        raise ProblemError("--position", "needed with --quaternion when the problem has none")
    quaternion = (vector(args.quaternion, "--quaternion", 4) if args.quaternion is not None
                  else problem.orientation)
    try:
        return Pose(position, quaternion)
    except ProblemError as error:
        flag = "--quaternion" if error.field.endswith("quaternion") else "--position"
        raise ProblemError(flag, error.reason) from None


def clean(value: Any) -> Any:
    """JSON-safe: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return clean(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_json(payload: dict[str, Any]) -> None:
    """Exactly one JSON object on stdout."""
    json.dump(clean(payload), sys.stdout, allow_nan=False)
    sys.stdout.write("\n")


def fmt(value: float, digits: int = 6) -> str:
    return "—" if not math.isfinite(value) else f"{value:.{digits}f}"


def progress_printer(unit: str) -> Any:
    """A ``progress(done, total)`` callback drawing one updating line on stderr."""

    def show(done: int, total: int) -> None:
        end = "\n" if done == total else ""
        sys.stderr.write(f"\r  {done}/{total} {unit}{end}")
        sys.stderr.flush()

    return show


def number(text: str, field: str) -> float:
    """One finite number given on the command line (ProblemError naming ``field``)."""
    try:
        value = float(text)
    except ValueError:
        raise ProblemError(field, f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise ProblemError(field, f"expected a finite number, got {text.strip()!r}")
    return value
