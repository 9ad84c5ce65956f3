"""What the exit codes (:class:`cageopt.exit_codes.ExitCode`) mean for every
``cageopt`` command: one table, shown in ``--help`` and written to
``docs/exit-codes.md`` (:func:`markdown`; a test keeps the two equal).

Code 1 always means "the command ran to the end and the answer is no": no
certified cage, an escape, or no proof either way (``verify``'s ``unknown``;
the verdict printed says which). Code 2 is bad input, refused before any work
with one line on stderr naming the field (and the file). 130 is Ctrl-C.
"""

from __future__ import annotations

import textwrap
from collections.abc import Iterable

from cageopt.exit_codes import ExitCode

EXIT_OK, EXIT_NO, EXIT_BAD_INPUT, EXIT_INTERRUPTED = (
    ExitCode.OK, ExitCode.NO, ExitCode.BAD_INPUT, ExitCode.INTERRUPTED)

#: Per command: what exit codes 0 and 1 mean.
MEANINGS: dict[str, tuple[str, str]] = {
    "check": ("the configuration is a certified cage",
              "it is not (the failed conditions are printed)"),
    "solve": ("a certified cage was found (status caged), or with --gravity a posture "
              "proven to hold (status held)",
              "none was (status no_cage, not_certified or solver_failed)"),
    "plan": ("a certified cage reached by a path proven collision-free",
             "no cage, or no proven path to it (the status says which)"),
    "verify": ("the cage is proven (verdict caged)",
               "an escape was found (escapes) or nothing was proven (unknown)"),
    "pareto": ("the front has at least one proven cage",
               "no cage was proven (the synthesis found none)"),
    "simulate": ("the object stayed in the hand (or, with --no-shake, the scene was exported)",
                 "it escaped"),
    "sweep": ("every design was solved (caged or not)",
              "some designs are recorded as errors"),
    "plot": ("the figure was written", "(not used)"),
    "render": ("the pictures were written and the drawn configuration is a certified cage",
               "they were written, but it is not a cage"),
}
#: What exit codes 2 and 130 mean, for every command.
COMMON = ((EXIT_BAD_INPUT, "bad input: one line on stderr naming the field (and the file); "
                           "nothing was computed"),
          (EXIT_INTERRUPTED, "interrupted (Ctrl-C)"))


def command_help(command: str) -> str:
    """The exit codes of one command, for its ``--help`` epilog."""
    ok, no = MEANINGS[command]
    rows = [(EXIT_OK, ok), (EXIT_NO, no), *COMMON]
    return "exit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in rows)


def overview(commands: Iterable[str]) -> str:
    """The table of every command, for the top-level ``--help`` epilog."""
    lines = ["exit codes:"]
    rows = [(command, f"0 {MEANINGS[command][0]}; 1 {MEANINGS[command][1]}")
            for command in commands]
    rows.append(("all", "; ".join(f"{code} {text}" for code, text in COMMON)))
    for name, text in rows:
        lines += textwrap.wrap(text, 79, initial_indent=f"  {name:<9} ",
                               subsequent_indent=" " * 12)
    return "\n".join(lines)


def markdown(commands: Iterable[str]) -> str:
    """``docs/exit-codes.md``: the same table in Markdown."""
    lines = ["# Exit codes", "",
             "Every `cageopt` command exits with one of these codes (also in "
             "`cageopt --help` and `cageopt COMMAND --help`).", "",
             "| command | 0 | 1 |", "|---|---|---|"]
    lines += [f"| `{command}` | {MEANINGS[command][0]} | {MEANINGS[command][1]} |"
              for command in commands]
    lines += ["", "For every command:", ""]
    lines += [f"- **{code}**: {text}." for code, text in COMMON]
    lines += ["", "Code 1 always means that the command ran to the end and the answer is "
              "no. A result file given to a command is never trusted: its configuration is "
              "certified again, and the exit code is that new verdict's.", ""]
    return "\n".join(lines)

