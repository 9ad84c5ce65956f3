"""Test-session settings shared by every test module."""

from __future__ import annotations

import os
import tempfile

# Built programs are cached across processes (cageopt.nlp.cache); the tests
# (and the subprocesses they start, which inherit this) use a folder of their
# own, never the user's cache.
os.environ["CAGEOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="cageopt-test-cache-")
