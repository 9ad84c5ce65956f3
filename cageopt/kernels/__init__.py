"""Compiled kernels of the prover's cell classification (numba).

The one owner of numba (docs/architecture.md). Nothing here is imported by
``import cageopt`` or ``import cageopt.proofs``: a prover asks
for a kernel (:mod:`cageopt.kernels.disk`) when it classifies its first batch of
cells, so ``solve`` and ``check`` of spheres and rings never load numba. Each
kernel computes the same sound bounds as the numpy code it replaces, in the
same order of operations (``tests/test_kernels.py`` compares them on random
cells), one cell at a time without temporaries; ``cache=True`` keeps the
machine code in ``__pycache__`` so that a process pays the compilation once
per machine, not once per start.

**When.** Loading numba and the cached machine code costs a process about
1 s of CPU, about what the numpy path takes for 50 k cells (the optimiser's
paper-disk cage takes 25 k). A process therefore classifies its first
:data:`WARM_CELLS` cells in numpy and switches to the kernels after them (or
at once when numba is already loaded): a short-lived process never pays more
than about twice the better choice. Both give the same classes, so the switch
changes no verdict. A process that will prove many disks (a sweep's worker)
calls :func:`preload` to use the kernels from the first cell.
``CAGEOPT_KERNELS=numba`` (or :func:`use_compiled`) uses the kernels from the
first cell, ``CAGEOPT_KERNELS=numpy`` never.

**Cache.** numba keys a function's cached machine code on its own source
file only (numba/numba#8396 would extend it, not merged): a kernel of one
file that calls one of another (the cube search calls the cell class of
:mod:`.disk`) would keep the old callee's machine code after only the
callee's file changed: a silent difference from the numpy bounds, or a crash
when a signature changed. So the first kernel a process loads compares a
hash of the kernel sources with the one the cache was built from, and
removes the cache when they differ. A process that loaded the old sources
and compiles after the change may still write old code under the new stamp:
restart long runs after editing the kernels.

**Deadlines.** A prover gets a kernel through :func:`kernel`, which times
loading numba and the kernel's module and the kernel's first call (when numba
compiles it, or reads it from the cache): :func:`paused_seconds`. The provers'
clock (:func:`cageopt.proofs.budget.clock`) does not count that time, so a
proof deadline bounds the proof's own work and a machine compiling the kernels
for the first time reaches the same verdicts as one that has them cached.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

#: The environment variable that chooses the path: "numba", "numpy" or unset.
SWITCH = "CAGEOPT_KERNELS"
#: Cells a process classifies in numpy before it loads the kernels.
WARM_CELLS = 50_000
_state: dict[str, Any] = {"forced": None, "numpy_cells": 0, "available": None,
                          "paused": 0.0}
_loaded: dict[tuple[str, str], Callable[..., Any]] = {}


def use_compiled(compiled: bool | None) -> None:
    """Force the kernels on (True) or off (False); None: the default (module
    docstring)."""
    _state["forced"] = compiled


def available() -> bool:
    """Whether numba is installed (without importing it)."""
    if _state["available"] is None:
        _state["available"] = importlib.util.find_spec("numba") is not None
    return bool(_state["available"])


def compiled(cells: int = 0) -> bool:
    """Whether the next ``cells`` cells are classified by the kernels (module
    docstring); counts them towards :data:`WARM_CELLS` when they are not."""
    forced = _state["forced"]
    if forced is None:
        choice = os.environ.get(SWITCH, "").strip().lower()
        forced = {"numba": True, "numpy": False}.get(choice)
    if forced is not None:
        return bool(forced) and available()
    if not available():
        return False
    if "numba" in sys.modules or _state["numpy_cells"] >= WARM_CELLS:
        return True
    _state["numpy_cells"] += cells
    return False


def preload() -> None:
    """Use the kernels from the next cell on (module docstring), unless
    ``CAGEOPT_KERNELS`` or :func:`use_compiled` says otherwise."""
    _state["numpy_cells"] = max(_state["numpy_cells"], WARM_CELLS)


def paused_seconds() -> float:
    """The seconds [s] this process has spent loading and compiling kernels
    (module docstring, "Deadlines")."""
    return float(_state["paused"])


class _TimedFirstCall:
    """A kernel whose first call, the one that compiles or loads its machine
    code, adds its duration to :func:`paused_seconds` (that call's own work, one
    batch of cells, is counted with it)."""

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.called = False

    def __call__(self, *args: Any) -> Any:
        if self.called:
            return self.function(*args)
        started = time.monotonic()
        try:
            return self.function(*args)
        finally:
            self.called = True
            _state["paused"] += time.monotonic() - started


def _stale_cache_removed(sources: Path, cache: Path) -> bool:
    """Removes numba's cached machine code (``*.nbi``, ``*.nbc`` in ``cache``)
    when any kernel source in ``sources`` differs from the ones it was
    compiled from (module docstring, "Cache"); whether it did. Another
    process racing here at worst compiles again."""
    digest = hashlib.sha256()
    for path in sorted(sources.glob("*.py")):
        if path.name != "__init__.py":  # no compiled code here
            data = path.read_bytes()
            digest.update(b"%s\0%d\0" % (path.name.encode(), len(data)) + data)
    stamp, mark = digest.hexdigest(), cache / "kernels.sources"
    try:
        if mark.read_text() == stamp:
            return False
    except OSError:
        pass
    try:
        cache.mkdir(parents=True, exist_ok=True)
        for old in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
            old.unlink(missing_ok=True)
        mark.write_text(stamp)
    except OSError:  # a cache numba cannot write either: it compiles afresh
        return False
    return True


def _cache_folder(function: Any) -> Path:
    """Where numba keeps ``function``'s machine code: its own choice (the
    tree's ``__pycache__``, ``NUMBA_CACHE_DIR``, or a user-wide folder when
    the tree is read-only; a private attribute, so the tree's folder when it
    is missing)."""
    path = getattr(getattr(function, "_cache", None), "_cache_path", None)
    return Path(path) if path else Path(__file__).parent / "__pycache__"


def kernel(module: str, name: str) -> Callable[..., Any]:
    """The compiled function ``name`` of ``cageopt.kernels.<module>``, its
    loading timed (module docstring, "Deadlines"). numba reads a function's
    cache at its first call, so the first kernel loaded checks the cache
    (:func:`_stale_cache_removed`) before any kernel runs."""
    key = (module, name)
    if key not in _loaded:
        started = time.monotonic()
        function = getattr(importlib.import_module(f"cageopt.kernels.{module}"), name)
        if not _loaded:
            _stale_cache_removed(Path(__file__).parent, _cache_folder(function))
        _state["paused"] += time.monotonic() - started
        _loaded[key] = _TimedFirstCall(function)
    return _loaded[key]


__all__ = ["SWITCH", "WARM_CELLS", "available", "compiled", "kernel", "paused_seconds",
           "preload", "use_compiled"]
