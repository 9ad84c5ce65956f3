"""Helpers shared by the subcommands: argument parsing, output files."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import numpy as np

from cageopt import progress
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


#: The rule of every ``--out``/``-o`` file, for the commands' help.
OUTPUT_RULE = "missing parent folders are created; an existing folder is refused"


def seed(text: str) -> int:
    """argparse type of every ``--seed``: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def add_seed_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """``--seed N`` (default 0), refused in one line unless an integer >= 0."""
    parser.add_argument("--seed", type=seed, default=0, help=f"seed of {what} (an integer "
                        ">= 0; default 0)")


def output_path(flag: str, name: str, formats: Sequence[str] | None = None) -> Path:
    """``name`` as the file ``flag`` writes, checked before any work is done.

    The rule of every ``--out``/``-o`` (:data:`OUTPUT_RULE`): the suffix must
    be one of ``formats`` (when given, without dots); an existing folder, or a
    file where a parent folder should be, is a ProblemError naming ``flag``
    and the path. Missing parents are created when the file is written
    (:func:`make_parents`), so a refused command leaves nothing behind.
    """
    path = Path(name)
    if formats is not None:
        suffix = path.suffix.lower().lstrip(".")
        if suffix not in formats:
            got = f"{path.suffix!r}" if path.suffix else "no suffix"
            raise ProblemError(flag, f"{name!r}: expected a file ending in "
                               f"{', '.join('.' + f for f in formats)} (got {got})")
    if path.is_dir() or not name:
        raise ProblemError(flag, f"{name!r} is a folder (expected a file name)")
    for parent in path.absolute().parents:
        if parent.exists():
            if not parent.is_dir():
                raise ProblemError(flag, f"{name!r}: {str(parent)!r} is not a folder")
            break
    return path


def make_parents(flag: str, path: Path) -> Path:
    """Create the missing parent folders of ``path`` (the output of ``flag``)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ProblemError(flag, f"cannot create the folder of {str(path)!r} "
                           f"({error.strerror or error})") from None
    return path


def write_text(flag: str, path: Path, text: str) -> None:
    """Write ``text`` to ``path`` (checked by :func:`output_path`), parents created."""
    make_parents(flag, path)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise ProblemError(flag, f"cannot write {str(path)!r} ({error.strerror or error})"
                           ) from None


def write_result(flag: str, path: Path, payload: dict[str, Any], problem: Problem) -> None:
    """A result JSON with its problem embedded (``problem``: the file's tables,
    a mesh path absolute; ``problem_name``), so that it can be given to every
    command that takes a configuration in place of ``PROBLEM --theta …``."""
    record = {**payload, "problem": problem.to_dict(), "problem_name": problem.name}
    write_text(flag, path, json.dumps(clean(record), indent=2, allow_nan=False) + "\n")


def add_problem_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", help="problem file (TOML)")


def add_pose_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--position", metavar="X,Y,Z",
                        help="object position in the palm frame [m] (replaces a result's)")
    parser.add_argument("--quaternion", metavar="W,X,Y,Z",
                        help="object orientation (P <- object; replaces a result's)")


def add_solver_argument(parser: argparse.ArgumentParser) -> None:
    from cageopt.synthesis import SOLVERS

    parser.add_argument("--solver", choices=SOLVERS, default="auto",
                        help="NLP method: auto (SQP; IPOPT when SQP yields no certified cage; "
                        "the default), sqp or ipopt")


def add_json_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def problem_from_args(args: argparse.Namespace) -> Problem:
    """The problem file of a command that takes no configuration (solve, sweep)."""
    if Path(args.problem).suffix.lower() == ".json":
        raise ProblemError("problem", "a result JSON; this command takes a problem file (TOML) "
                           "(check, verify, plan and render take results)", args.problem)
    return load_problem(args.problem)


def theta_from_args(args: argparse.Namespace, problem: Problem) -> FloatArray:
    return vector(args.theta, "--theta", problem.hand.coordinates)


def pose_from_args(args: argparse.Namespace, problem: Problem,
                   base: Pose | None = None) -> Pose | None:
    """The pose given with --position/--quaternion, each replacing its part of
    ``base`` (a result file's pose) or of the problem's fixed pose; None when
    neither flag nor ``base`` gives one (the problem decides)."""
    if args.position is None and args.quaternion is None:
        return base
    if args.position is not None:
        position = vector(args.position, "--position", 3)
    elif base is not None:
        position = base.position
    elif problem.position is not None:
        position = problem.position
    else:
        raise ProblemError("--position", "needed with --quaternion when the problem has none")
    if args.quaternion is not None:
        quaternion = vector(args.quaternion, "--quaternion", 4)
    else:
        quaternion = base.quaternion if base is not None else problem.orientation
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


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress``, the same for every command that may
    run long: by default progress is shown on a terminal, except with ``--json``."""
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress on stderr (default: when stderr is a terminal and "
                        "there is no --json)")


def progress_wanted(args: argparse.Namespace) -> bool:
    """Whether to show progress (see :func:`add_progress_argument`)."""
    if args.progress is not None:
        return bool(args.progress)
    return sys.stderr.isatty() and not getattr(args, "json", False)


def reporting(args: argparse.Namespace) -> AbstractContextManager[None]:
    """The block of a command whose progress is shown (:mod:`cageopt.progress`)."""
    return progress.reporting(args.command, progress_wanted(args))


def integer(text: str, field: str, minimum: int) -> int:
    """One integer >= ``minimum`` given on the command line (ProblemError naming ``field``)."""
    try:
        value = int(text)
    except ValueError:
        raise ProblemError(field, f"expected an integer, got {text!r}") from None
    if value < minimum:
        raise ProblemError(field, f"must be >= {minimum}, got {value}")
    return value


def positive_number(text: str | None, field: str) -> float | None:
    """An optional positive number given on the command line (None when absent)."""
    if text is None:
        return None
    value = number(text, field)
    if value <= 0.0:
        raise ProblemError(field, f"must be a positive number, got {text!r}")
    return value


def number(text: str, field: str) -> float:
    """One finite number given on the command line (ProblemError naming ``field``)."""
    try:
        value = float(text)
    except ValueError:
        raise ProblemError(field, f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise ProblemError(field, f"expected a finite number, got {text.strip()!r}")
    return value
