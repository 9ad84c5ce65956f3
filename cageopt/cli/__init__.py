"""The cageopt command line: certified caging configurations for multifingered hands.

Each subcommand lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. Exit codes: one table for every command
(:mod:`cageopt.cli.exit_codes`); bad input is one line on stderr naming the
field, exit 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence
from typing import Any

from cageopt.cli import exit_codes
from cageopt.errors import CageoptError, ProblemError, one_line

EXIT_BAD_INPUT = exit_codes.EXIT_BAD_INPUT

#: Subcommand modules of ``cageopt.cli``, in the order ``--help`` lists them.
COMMANDS = ("check", "solve", "plan", "verify", "pareto", "sweep", "plot", "render",
            "simulate")

DESCRIPTION = ("Synthesise, certify, verify and plan caging configurations of a "
               "multifingered hand (Makita & Maeda). Run 'cageopt COMMAND --help' for the "
               "options of a command.")
EXAMPLES = """\
examples:
  cageopt solve problems/paper_sphere.toml --out cage.json
  cageopt check cage.json                       (re-certify a result)
  cageopt verify cage.json --json
  cageopt check problems/paper_ring.toml --theta 1.2533,0.6349,1.2533 \\
      --position -4.06e-07,0.0,0.19
  cageopt plan problems/paper_sphere.toml --method rrt --out plan.json
  cageopt render plan.json -o cage.png --gif approach.gif
  cageopt sweep problems/paper_sphere.toml --vary hand.palm_side=0.08:0.2:5 --out sweep/
"""

#: A value that starts like a negative number (or a list of them): ``-1``,
#: ``-.5,0,1``, ``-4.06e-07,0.0,0.19``, ``-inf``.
_NEGATIVE = re.compile(r"-\s*(\d|\.\d|inf|nan)", re.IGNORECASE)


class _Formatter(argparse.HelpFormatter):
    """argparse's formatter, but texts with line breaks (examples, the exit
    codes) are kept as written; one-line descriptions are still wrapped."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" not in text:
            return super()._fill_text(text, width, indent)
        return "".join(indent + line for line in text.splitlines(keepends=True))


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line and exit 2 like every bad input,
    an option's value may start with a minus (``--position -0.1,0,0.2``), and
    options are never abbreviated (``--start 4`` is refused, not read as
    ``--starts 4``; every subcommand's parser is one of these)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _Formatter)
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # type: ignore[override]
        # "argument --seed: must be >= 0" -> "--seed: must be >= 0", as a ProblemError reads.
        message = message.removeprefix("argument ")
        print(f"cageopt: error: {' '.join(message.split())}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        arguments = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(self._attach_negative_values(arguments), namespace)

    def _attach_negative_values(self, arguments: list[str]) -> list[str]:
        """``--opt -1,2`` -> ``--opt=-1,2`` for every option of this parser that
        takes one value: argparse reads a token starting with ``-`` as an option
        unless it is a single plain number, so comma lists of numbers with a
        leading minus were refused ("expected one argument")."""
        joined: list[str] = []
        k = 0
        while k < len(arguments):
            token = arguments[k]
            if token == "--":
                return joined + arguments[k:]
            following = arguments[k + 1] if k + 1 < len(arguments) else None
            if (following is not None and _NEGATIVE.match(following)
                    and following not in self._option_string_actions
                    and self._takes_one_value(token)):
                joined.append(f"{token}={following}")
                k += 2
                continue
            joined.append(token)
            k += 1
        return joined

    def _takes_one_value(self, token: str) -> bool:
        """Whether ``token`` names an option of this parser that takes exactly one value."""
        if not token.startswith("-") or "=" in token:
            return False
        action = self._option_string_actions.get(token)
        return action is not None and action.nargs is None


def _version() -> str:
    # cageopt.__version__ is the installed version (pyproject reads it from
    # there); importlib.metadata would cost ~0.1 s on every command.
    from cageopt import __version__

    return __version__


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or of ``command`` alone: each subcommand
    module imports what it runs on (``verify`` pulls in scipy.ndimage, ``plan``
    the planners), so ``cageopt solve`` imports only ``solve``'s."""
    parser = _Parser(prog="cageopt", description=DESCRIPTION,
                     epilog=EXAMPLES + "\n" + exit_codes.overview(COMMANDS))
    parser.add_argument("--version", action="version", version=f"cageopt {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                     metavar="COMMAND")
    for name in (command,) if command in COMMANDS else COMMANDS:
        importlib.import_module(f"cageopt.cli.{name}").add_parser(commands)
    return parser


#: The arguments naming a command's input file.
_FILE_ARGUMENTS = ("source", "problem", "sweep")
#: Tables of a problem file: an error about one of their fields is about the file.
_FILE_FIELDS = ("hand", "object", "start", "options", "problem")


def _message(error: CageoptError, args: argparse.Namespace, options: set[str]) -> str:
    """The one-line message of ``error``: a parameter of the Python API that
    is a flag of the command is named as the flag (``out`` -> ``--out``); an
    error about the content of the input file names that file."""
    if isinstance(error, ProblemError) and error.source is None:
        flag = "--" + error.field.replace("_", "-")
        if flag in options:
            return one_line(f"{flag}: {error.reason}")
        if error.field.split(".")[0].split("[")[0] not in _FILE_FIELDS:
            return one_line(str(error))  # a flag's or the grid's error: no file to name
    text = one_line(str(error))
    files = [getattr(args, name) for name in _FILE_ARGUMENTS
             if isinstance(getattr(args, name, None), str)]
    if not files or any(name in text for name in files):
        return text
    return f"{files[0]}: {text}"


def _options(parser: argparse.ArgumentParser, command: str | None) -> set[str]:
    """The option strings of ``command``'s parser."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return set(action.choices[command]._option_string_actions)
    return set()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cageopt`` script; returns the exit code."""
    words = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(words[0] if words else None)
    try:
        args = parser.parse_args(words)
    except SystemExit as stop:  # usage errors (one line, 2), --help and --version (0)
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.run(args))
    except CageoptError as error:
        message = _message(error, args, _options(parser, args.command))
        print(f"cageopt: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("cageopt: interrupted", file=sys.stderr)
        return exit_codes.EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        sys.stderr.close()
        return 0
