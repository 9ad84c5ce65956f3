"""The configuration a command works on: ``PROBLEM --theta …`` or a result file.

Every command that takes a configuration (check, verify, plan, render,
simulate) accepts, in place of a problem file, the JSON that ``solve --out``
or ``plan --out`` wrote: its embedded problem, ``theta``, ``object_pose`` and
``path`` are read (:mod:`cageopt.results`), and ``--theta``, ``--position``,
``--quaternion`` each replace their part of it. Nothing else in the file is
trusted: the command certifies the configuration again.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cageopt._validate import FloatArray
from cageopt.cli import _common
from cageopt.errors import MissingFileError, ProblemError, one_line
from cageopt.objects import Pose
from cageopt.problem import Problem, load_problem, problem_from_dict
from cageopt.results import payload_configuration

#: The positional argument's name in messages.
SOURCE = "PROBLEM_OR_RESULT"


@dataclass(frozen=True)
class Configuration:
    """A problem and a configuration of it, from the command line.

    Attributes:
        problem: the problem (the file, or the one a result embeds).
        theta: (L,) joint angles [rad], or None (none given).
        pose: the object's pose, or None (the problem or certify places it).
        path: (K, L) a result's joint-space path [rad], or None.
        payload: the result JSON ({} for a problem file); its claims are not trusted.
        source: the file given.
    """

    problem: Problem
    theta: FloatArray | None
    pose: Pose | None
    path: FloatArray | None = None
    payload: dict[str, Any] = field(default_factory=dict)
    source: str = ""


def add_configuration_arguments(parser: argparse.ArgumentParser, theta: bool = True) -> None:
    """The source file, ``--problem`` and (with ``theta``) ``--theta``, and the pose flags."""
    parser.add_argument("source", metavar=SOURCE,
                        help="problem file (TOML), or a result JSON of solve --out or plan "
                        "--out (its problem, theta and object pose; re-certified, never "
                        "trusted)")
    parser.add_argument("--problem", metavar="FILE",
                        help="problem file (TOML) for a result JSON that embeds none")
    if theta:
        parser.add_argument("--theta", metavar="A,B,C",
                            help="joint angles [rad] (needed with a problem file; replaces "
                            "a result's)")
    _common.add_pose_arguments(parser)


def is_result(source: Path) -> bool:
    """A result JSON (by suffix; otherwise by a leading ``{``), not a problem file."""
    suffix = source.suffix.lower()
    if suffix in (".json", ".toml"):
        return suffix == ".json"
    try:
        with source.open("rb") as handle:
            return handle.read(256).lstrip()[:1] == b"{"
    except OSError:
        return False


def configuration_from_args(args: argparse.Namespace, need_theta: bool = True
                            ) -> Configuration:
    """The configuration of ``args`` (see the module); ProblemError names the
    field and the file. With ``need_theta``, a problem file needs ``--theta``."""
    source = Path(args.source)
    if source.is_dir():
        raise ProblemError(SOURCE, "is a folder (expected a problem or result file)",
                           str(source))
    payload: dict[str, Any] = {}
    if is_result(source):
        payload = read_result(source)
        problem = result_problem(payload, getattr(args, "problem", None), source)
        try:
            theta, pose, path = payload_configuration(payload, problem)
        except ProblemError as error:
            raise error.in_file(str(source)) from None
    else:
        problem = load_problem(source)
        theta, pose, path = None, None, None
    if getattr(args, "theta", None) is not None:
        theta = _common.theta_from_args(args, problem)
        path = None  # the result's path led to its own theta
    elif theta is None and need_theta:
        raise ProblemError("--theta", "needed with a problem file (or give a result file)")
    pose = _common.pose_from_args(args, problem, pose)
    return Configuration(problem, theta, pose, path, payload, str(source))


def read_result(source: Path) -> dict[str, Any]:
    """The JSON object of a result file."""
    try:
        payload = json.loads(source.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MissingFileError("result", "file not found", str(source)) from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ProblemError("result", f"cannot read JSON ({one_line(str(error))})",
                           str(source)) from None
    if not isinstance(payload, dict):
        raise ProblemError("result", "expected a JSON object", str(source))
    return payload


def result_problem(payload: dict[str, Any], problem_file: str | None, source: Path) -> Problem:
    """The problem of a result: ``--problem``, else the one ``solve --out`` embeds."""
    if problem_file is not None:
        return load_problem(problem_file)
    data = payload.get("problem")
    if not isinstance(data, dict):
        raise ProblemError("--problem", "the result has no embedded problem; give --problem",
                           str(source))
    name = payload.get("problem_name")
    try:
        # A mesh path in the result is absolute; a relative one is taken from the result's folder.
        return problem_from_dict(data, name=name if isinstance(name, str) else source.stem,
                                 base=source.parent)
    except ProblemError as error:
        raise error.in_file(str(source)) from None
