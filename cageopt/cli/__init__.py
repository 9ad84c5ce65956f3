"""The ``cageopt`` command line.

Each subcommand lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. Exit codes (conventions.md): 0 success/caged, 1 ran but
found no cage, 2 bad input (one line on stderr naming the field, no traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from cageopt.errors import CageoptError

EXIT_OK, EXIT_NO_CAGE, EXIT_BAD_INPUT = 0, 1, 2

#: Subcommand modules of ``cageopt.cli``, in the order ``--help`` lists them.
_COMMANDS = ("check", "solve", "plan", "verify", "sweep", "plot", "render")


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors are one line and exit 2 like every bad input."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"cageopt: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cageopt", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in _COMMANDS:
        importlib.import_module(f"cageopt.cli.{name}").add_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``cageopt`` script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args))
    except CageoptError as error:
        print(f"cageopt: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("cageopt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        sys.stderr.close()
        return 0
