"""Progress of long work, shown on stderr while it runs.

Library code says what it is doing and does not know who listens:
``with progress.step("disk proof"): …`` around a stage, and
``progress.note("3/8 starts")`` (or :func:`count`) for where a stage has got
to. A listener is installed for a block of code with :func:`reporting` (the
CLI does, for the commands that may run longer than a second); without one —
the default, and in every sweep worker — a step or a note costs one
context-variable lookup.

The listener redraws one line, ``solve: certifying candidate 1 › disk proof
[6 s]``, from a background thread, by time and not by amount of work: on a
terminal every :data:`TERMINAL_INTERVAL` seconds in place (cleared at the
end), elsewhere (a log file) as a new line every :data:`LOG_INTERVAL`
seconds when it has changed. Work shorter than the first interval shows
nothing.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import TextIO

#: Seconds between redraws of the line on a terminal (and before the first one).
TERMINAL_INTERVAL = 0.5
#: Seconds between lines written to a stream that is not a terminal.
LOG_INTERVAL = 2.0


class _Line:
    """The progress line of one command: its stages, each with a note."""

    def __init__(self, name: str, stream: TextIO) -> None:
        self.name, self.stream = name, stream
        self.terminal = bool(getattr(stream, "isatty", lambda: False)())
        self.started = time.monotonic()
        self.stages: list[list[str]] = []  # [text, note] per open stage
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.shown = ""  # the last text drawn (without the time)
        self.thread = threading.Thread(target=self._run, name="cageopt-progress", daemon=True)

    def push(self, text: str) -> None:
        with self.lock:
            self.stages.append([text, ""])

    def pop(self) -> None:
        with self.lock:
            if self.stages:
                self.stages.pop()

    def note(self, text: str) -> None:
        with self.lock:
            if self.stages:
                self.stages[-1][1] = text
            else:
                self.stages.append(["", text])

    def text(self) -> str:
        """What the command is doing now (without the time)."""
        with self.lock:
            parts = [" ".join(part for part in stage if part) for stage in self.stages]
        return " › ".join(part for part in parts if part)

    def _run(self) -> None:
        interval = TERMINAL_INTERVAL if self.terminal else LOG_INTERVAL
        while not self.done.wait(interval):
            self.draw()

    def draw(self) -> None:
        """Write the line now (in place on a terminal; a new line elsewhere, if changed)."""
        text = self.text()
        if not text or (not self.terminal and text == self.shown):
            return
        self.shown = text
        line = f"{self.name}: {text} [{time.monotonic() - self.started:.0f} s]"
        try:
            if self.terminal:
                self.stream.write(f"\r{line}\x1b[K")
            else:
                self.stream.write(line + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # stderr closed (a broken pipe): stop drawing
            self.done.set()

    def close(self) -> None:
        self.done.set()
        self.thread.join(timeout=1.0)
        if self.terminal and self.shown:
            try:
                self.stream.write("\r\x1b[K")
                self.stream.flush()
            except (OSError, ValueError):
                pass


_LISTENER: ContextVar[_Line | None] = ContextVar("cageopt_progress", default=None)


@contextmanager
def reporting(name: str, enabled: bool = True, stream: TextIO | None = None
              ) -> Iterator[None]:
    """Show the progress of the work done inside the block on ``stream``
    (default stderr) as ``name: …``; ``enabled`` False shows nothing."""
    if not enabled:
        yield
        return
    line = _Line(name, stream if stream is not None else sys.stderr)
    token = _LISTENER.set(line)
    line.thread.start()
    try:
        yield
    finally:
        _LISTENER.reset(token)
        line.close()


@contextmanager
def step(text: str) -> Iterator[None]:
    """Report ``text`` as the current stage while the block runs."""
    line = _LISTENER.get()
    if line is None:
        yield
        return
    line.push(text)
    try:
        yield
    finally:
        line.pop()


def note(text: str) -> None:
    """Where the current stage has got to (replaces its previous note)."""
    line = _LISTENER.get()
    if line is not None:
        line.note(text)


def count(done: int, total: int, unit: str) -> None:
    """``done`` of ``total`` ``unit`` finished in the current stage."""
    if _LISTENER.get() is not None:
        note(f"{done}/{total} {unit}")


def listening() -> bool:
    """Whether a listener is installed (skip building costly notes otherwise)."""
    return _LISTENER.get() is not None
