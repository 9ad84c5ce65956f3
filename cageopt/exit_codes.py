"""The exit codes of every ``cageopt`` command: one table.

Every status and verdict a command reports maps to one of these
(:mod:`cageopt.cli.exit_codes` says what each means per command). Code 1
always means "the command ran to the end and the answer is no".
"""

from __future__ import annotations

from enum import IntEnum


class ExitCode(IntEnum):
    """What a ``cageopt`` command exits with."""

    OK = 0  #: the answer is yes (a certified or proven cage, the object stayed, …)
    NO = 1  #: the command ran to the end and the answer is no
    BAD_INPUT = 2  #: refused before any work, one line on stderr naming the field
    INTERRUPTED = 130  #: Ctrl-C

    @classmethod
    def answer(cls, yes: bool) -> ExitCode:
        """0 for yes, 1 for no."""
        return cls.OK if yes else cls.NO


__all__ = ["ExitCode"]
