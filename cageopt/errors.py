"""Exception taxonomy: one base class, a few subclasses.

Non-convergence of a solver is *not* an exception (it is a status of the
result); exceptions are for input that cannot be used and for misuse. Ctrl-C
during a sweep is a :class:`SweepInterrupted`, a ``KeyboardInterrupt``.
"""

from __future__ import annotations

import errno

#: Longest message kept by :func:`one_line` [characters].
MAX_TEXT = 500


def one_line(text: str) -> str:
    """``text`` on one line (whitespace runs made one space), at most
    :data:`MAX_TEXT` characters: for one-line errors and sweep rows."""
    line = " ".join(text.split())
    return line if len(line) <= MAX_TEXT else line[: MAX_TEXT - 1] + "…"


class CageoptError(Exception):
    """Base class of every error raised by cageopt."""


class ProblemError(CageoptError, ValueError):
    """Bad input: a problem file, a dataclass field or a CLI argument.

    The message is one line and names the offending field (dotted, as in the
    problem file: ``hand.link_lengths``) and, when known, the file.
    """

    def __init__(self, field: str, message: str, source: str | None = None) -> None:
        self.field = field
        self.reason = message
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{field}: {message}")

    def in_file(self, source: str) -> ProblemError:
        """The same error (of the same class), attributed to ``source``."""
        return type(self)(self.field, self.reason, source)


class MissingFileError(ProblemError, FileNotFoundError):
    """An input file (problem, result, mesh) that does not exist: a
    :class:`ProblemError` that is also a :class:`FileNotFoundError`
    (``errno`` ENOENT, ``filename`` the file)."""

    def __init__(self, field: str, message: str, source: str | None = None) -> None:
        super().__init__(field, message, source)
        self.errno, self.strerror, self.filename = errno.ENOENT, message, source

    def __str__(self) -> str:  # the one-line message, not OSError's "[Errno 2] …"
        return str(self.args[0])


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`cageopt.sweep.sweep`.

    Attributes:
        kept: this sweep's finished designs stored in its ``out`` directory
            (0 without one; None when interrupted before its designs were
            checked).
    """

    def __init__(self, kept: int | None) -> None:
        super().__init__()
        self.kept = kept


def install_hint(extra: str) -> str:
    """How to install the optional dependencies ``extra`` (``sim``, ``bench``)
    in a clone of cageopt, as the README installs the package."""
    return f"pip install -e '.[{extra}]' -c requirements/lock.txt (in the cageopt folder)"


class UnsupportedProblemError(CageoptError):
    """A valid problem that a particular algorithm cannot handle (e.g. an
    object pose outside the family the optimiser parametrises)."""
