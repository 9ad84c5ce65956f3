"""Test-session settings shared by every test module."""

from __future__ import annotations

import os
import tempfile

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


def pytest_terminal_summary(terminalreporter) -> None:  # type: ignore[no-untyped-def]
    """The property tests' branch counts (tests/reach.py)."""
    if reach.COUNTS:
        terminalreporter.section("branch reach")
        for name, counts in sorted(reach.COUNTS.items()):
            terminalreporter.write_line(f"{name}: " + ", ".join(
                f"{key} {value}" for key, value in sorted(counts.items())))
