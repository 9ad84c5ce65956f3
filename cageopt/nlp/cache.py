"""Built programs kept across processes, in the user's cache folder.

Building a :class:`~cageopt.nlp.program.CageProgram` (the symbolic program,
then CasADi's ``nlpsol`` for SQP and IPOPT, which derive the Jacobians and
Hessians) costs 40–110 ms, many times a 3 ms solve; a one-design ``cageopt
solve`` pays it on every run. CasADi serialises whole solvers, ``nlpsol``
included (``Function.serialize``/``Function.deserialize``): loading one back
costs 5–20 ms. So each structure (shape, N, L) is built once per machine and
loaded afterwards.

The file of a structure is named by its key, and its header repeats the key
and the SHA-256 of its body:

* key — the structure, the cache format, the cageopt and CasADi versions, the
  Python version, and the SHA-256 of the source of every module the program
  is built from (:data:`PROGRAM_SOURCES`, so an edited checkout never loads
  a program of other code);
* a file whose header names another key, whose digest does not match, or that
  does not parse is *stale* or *corrupt*: it is rebuilt and overwritten;
* written to a temporary file in the same folder and moved into place with
  ``os.replace`` (atomic), so two processes that build at once both end with
  a whole file and neither reads a half-written one.

Folder: ``$CAGEOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/cageopt``, else
``~/.cache/cageopt``. ``CAGEOPT_NO_CACHE=1`` turns it off (every process
builds). A folder that cannot be written only costs the rebuild.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any

#: Folder override; and the switch that turns the cache off (tests, CI).
CACHE_DIR_ENV, NO_CACHE_ENV = "CAGEOPT_CACHE_DIR", "CAGEOPT_NO_CACHE"

#: Bumped when the file layout (or what a record holds) changes.
FORMAT = 1

_PACKAGE = Path(__file__).resolve().parent.parent

#: The modules a program is built from (relative to the package): the
#: program, its options, the paper's conditions and the hand's kinematics,
#: and what they import from cageopt (tests/test_program_cache.py checks the
#: list against the imports).
PROGRAM_SOURCES = (
    "nlp/program.py", "nlp/outcome.py", "nlp/cache.py", "hand.py", "hand_model.py",
    "serial_hand.py", "_validate.py", "errors.py",
    "conditions/__init__.py", "conditions/sphere.py", "conditions/disk.py", "conditions/ring.py",
)


def cache_dir() -> Path | None:
    """The folder of the cache, or None when it is turned off."""
    if os.environ.get(NO_CACHE_ENV, "").strip() not in ("", "0"):
        return None
    if os.environ.get(CACHE_DIR_ENV):
        return Path(os.environ[CACHE_DIR_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cageopt"


@functools.cache
def _source_digest() -> str:
    digest = hashlib.sha256()
    for name in PROGRAM_SOURCES:
        digest.update(name.encode())
        digest.update((_PACKAGE / name).read_bytes())
    return digest.hexdigest()


def cache_key(shape: str, fingers: int, links: int) -> dict[str, Any]:
    """What a cached program must match to be loaded."""
    import casadi

    from cageopt import __version__

    return {"format": FORMAT, "shape": shape, "fingers": fingers, "links": links,
            "cageopt": __version__, "casadi": casadi.CasadiMeta.version(),
            "python": f"{sys.version_info[0]}.{sys.version_info[1]}", "source": _source_digest()}


def cache_path(folder: Path, key: dict[str, Any]) -> Path:
    """The file of ``key`` in ``folder``."""
    name = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:20]
    return folder / f"program-{key['shape']}-{key['fingers']}-{key['links']}-{name}.json"


def read_record(path: Path, key: dict[str, Any]) -> dict[str, Any] | None:
    """The record stored at ``path`` for ``key``; None when the file is
    missing, of another key (stale) or damaged (corrupt)."""
    try:
        data = path.read_bytes()
    except OSError:
        return None
    head, _, body = data.partition(b"\n")
    try:
        header = json.loads(head)
        if header.get("key") != key or header.get("sha256") != hashlib.sha256(body).hexdigest():
            return None
        record = json.loads(body)
    except (ValueError, AttributeError):  # not JSON, or JSON of the wrong shape
        return None
    return record if isinstance(record, dict) else None


def write_record(path: Path, key: dict[str, Any], record: dict[str, Any]) -> bool:
    """Store ``record`` at ``path`` atomically; False when the folder cannot
    be written (the cache is an optimisation: never an error)."""
    import tempfile  # only when writing (it imports random, shutil…)

    body = json.dumps(record).encode()
    header = json.dumps({"key": key, "sha256": hashlib.sha256(body).hexdigest()}).encode()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    except OSError:
        return False
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(header + b"\n" + body)
        os.replace(temporary, path)
    except OSError:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        return False
    return True
