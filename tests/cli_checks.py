"""The CLI's contract for bad input, checked alike by every CLI test: exit code 2,
nothing on stdout, one line on stderr, no traceback."""

from __future__ import annotations

import argparse
import json
import subprocess
from typing import Any

from cageopt.cli import build_parser, main


def one_line_exit_2(code: int | None, out: str, err: str) -> str:
    """The one stderr line of a run that must have refused its input."""
    assert code == 2, (code, out, err)
    assert out == "", out
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def run_exit_2(result: subprocess.CompletedProcess[str]) -> str:
    """:func:`one_line_exit_2` of a finished ``python -m cageopt`` subprocess."""
    return one_line_exit_2(result.returncode, result.stdout, result.stderr)


def main_exit_2(capsys: Any, code: int) -> str:
    """:func:`one_line_exit_2` of an in-process ``cageopt.cli.main`` call
    (``capsys``: pytest's fixture, holding what the call printed)."""
    out, err = capsys.readouterr()
    return one_line_exit_2(code, out, err)


def subcommands() -> dict[str, argparse.ArgumentParser]:
    """Each command's own parser, by name."""
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def main_output(capsys: Any, *argv: str) -> tuple[int, Any, str]:
    """An in-process ``cageopt.cli.main(argv)``: its exit code, its stdout
    (parsed when it is JSON, else the text) and its stderr."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    try:
        return code, json.loads(out), err
    except json.JSONDecodeError:
        return code, out, err
