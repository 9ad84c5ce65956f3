"""Test-session settings shared by every test module."""

from __future__ import annotations

import os
import signal
import sys
import tempfile

import pytest
import reach
from hypothesis import settings

# CI draws the same examples on every run, so a branch-reach count cannot fail by
# chance; HYPOTHESIS_PROFILE=explore draws fresh ones.
settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

# Built programs are cached across processes (cageopt.nlp.cache); the tests
# (and the subprocesses they start, which inherit this) use a folder of their
# own, never the user's cache.
os.environ["CAGEOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="cageopt-test-cache-")

# A suite started in the background of a non-interactive shell inherits Ctrl-C
# ignored, and so would every process it starts: the tests that send SIGINT to
# a cageopt process test what a terminal's Ctrl-C does, so the session takes
# the terminal's handler back (a handled signal is default again after exec).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_terminal_summary(terminalreporter) -> None:  # type: ignore[no-untyped-def]
    """The property tests' branch counts (tests/reach.py)."""
    if reach.COUNTS:
        terminalreporter.section("branch reach")
        for name, counts in sorted(reach.COUNTS.items()):
            terminalreporter.write_line(f"{name}: " + ", ".join(
                f"{key} {value}" for key, value in sorted(counts.items())))


@pytest.fixture
def fresh_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernels' switch as in a fresh process: numba not loaded, no cell
    classified yet, no path forced (cageopt.kernels)."""
    from cageopt import kernels

    monkeypatch.delitem(sys.modules, "numba", raising=False)
    monkeypatch.setitem(kernels._state, "numpy_cells", 0)
    monkeypatch.setitem(kernels._state, "forced", None)
    monkeypatch.delenv(kernels.SWITCH, raising=False)
