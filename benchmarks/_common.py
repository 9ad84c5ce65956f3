"""What the benchmark scripts share: where they read problems and write results,
the paper's own configurations (Makita & Maeda, Sec. VI), and how a script
starts, stops and writes (:func:`run`).

The scripts run as ``python benchmarks/NAME.py``, so this folder is on
``sys.path`` and ``from _common import …`` finds this module.

Every script ends in :func:`run`, which gives them one behaviour:

* the results are one JSON file, ``RESULTS/NAME.json``, holding what the
  script measured and ``cpu``, ``cpus``, ``python``, ``date``, ``command``,
  ``run_time_s`` and ``complete``; the docs' tables are rendered from it (``tables.py``,
  ``render_docs.py``), and the script prints them when it is done;
* Ctrl-C stops the script: exit 130, the results measured so far written with
  ``complete: false``. cageopt's own functions catch Ctrl-C and return what
  they found (an interrupted synthesis, proof or plan), so :func:`run` also
  remembers the signal and :func:`stop_if_interrupted` raises it again: a
  script calls it after each measurement, before keeping it, so that a
  measurement cut short is never counted;
* a missing optional dependency is one line on stderr naming the extra that
  installs it, exit 2, nothing written.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib.util
import json
import os
import platform
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

#: The repository's root folder.
ROOT = Path(__file__).resolve().parents[1]
#: Where every benchmark writes its ``.json`` (and pictures). ``BENCHMARK_RESULTS``
#: moves it, so that a test can run a script without touching the committed results.
RESULTS = Path(os.environ.get("BENCHMARK_RESULTS") or ROOT / "benchmarks" / "results")
#: The paper's θ̄ [rad] for its sphere, disk and ring problems (Sec. VI).
PAPER_THETA: dict[str, list[float]] = {
    "sphere": [1.063, 0.994, 0.402],
    "disk": [0.991, 1.240, 1.276],
    "ring": [0.914, 1.069, 0.669],
}
#: Optional dependencies of the benchmarks → the extra of pyproject.toml that has them.
EXTRAS = {"ompl": "bench", "mujoco": "sim", "coacd": "sim"}
#: Exit codes, as the cageopt command uses them.
EXIT_MISSING, EXIT_INTERRUPTED = 2, 130

_interrupted = False


def cpu_model() -> str:
    """The CPU's model name from ``lscpu`` (else what ``platform`` knows)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or platform.machine()
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return platform.machine()


def stop_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` when Ctrl-C came during the last measurement,
    even if the cageopt function measured caught it and returned."""
    if _interrupted:
        raise KeyboardInterrupt


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt


def missing_extra(modules: Sequence[str]) -> str | None:
    """The one-line message for the first of ``modules`` that is not installed, or None."""
    for module in modules:
        if importlib.util.find_spec(module) is None:
            return _install_hint(module)
    return None


def _install_hint(module: str) -> str:
    extra = EXTRAS.get(module)
    how = (f"pip install -e '.[{extra}]' -c requirements/lock.txt" if extra
           else f"pip install {module}")
    return (f"{Path(sys.argv[0]).name}: needs {module}"
            + (f" (the {extra} extra)" if extra else "") + f": {how}")


def metadata(argv: Sequence[str]) -> dict[str, Any]:
    """What every results file records about the run: the machine, the day, the command."""
    command = " ".join(["python", f"benchmarks/{Path(sys.argv[0]).name}", *argv]).strip()
    return {"cpu": cpu_model(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "date": datetime.date.today().isoformat(), "command": command,
            "load_1min_start": round(os.getloadavg()[0], 2), "complete": False}


def write_json(name: str, payload: Any) -> Path:
    """Write ``RESULTS/NAME.json`` (``payload``, indented by 2, a final newline)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2) + "\n")
    return path


def run(name: str, measure: Callable[[argparse.Namespace, dict[str, Any]], None],
        parser: argparse.ArgumentParser, *, needs: Sequence[str] = (),
        argv: Sequence[str] | None = None) -> NoReturn:
    """Parse the arguments, measure into one results dictionary, write it, exit.

    ``measure(args, results)`` fills ``results`` as it goes (so that Ctrl-C
    keeps what it holds). ``needs``: optional modules checked before anything
    runs. Exit 0 when complete, 130 on Ctrl-C, 2 when a dependency is missing
    (one line on stderr)."""
    args = parser.parse_args(argv)
    message = missing_extra(needs)
    if message:
        _fail(message)
    results = metadata(sys.argv[1:] if argv is None else list(argv))
    started = time.perf_counter()
    signal.signal(signal.SIGINT, _on_sigint)
    print(f"{Path(sys.argv[0]).name}: measuring (Ctrl-C stops it and keeps what was measured)",
          file=sys.stderr, flush=True)
    code = 0
    try:
        measure(args, results)
        stop_if_interrupted()
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except ModuleNotFoundError as error:
        if (error.name or "").split(".")[0] not in EXTRAS:
            raise
        _fail(_install_hint((error.name or "").split(".")[0]))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the results are written whole
    results["complete"] = code == 0
    results["run_time_s"] = round(time.perf_counter() - started, 1)
    results["load_1min_end"] = round(os.getloadavg()[0], 2)
    path = write_json(name, results)
    if code:
        print(f"{Path(sys.argv[0]).name}: interrupted; what was measured is in {path} "
              "(complete: false)", file=sys.stderr)
    else:
        _print_tables(name, results)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # not sys.exit: some bindings (OMPL's) print pages at interpreter exit


def _fail(message: str) -> NoReturn:
    print(message, file=sys.stderr)
    sys.stderr.flush()
    os._exit(EXIT_MISSING)


def _print_tables(name: str, results: dict[str, Any]) -> None:
    from tables import TABLES, results_name

    for table, render in TABLES.items():
        if results_name(table) == name:
            print(f"table {table}:\n{render(results)}")


@contextlib.contextmanager
def disk_proofs_memoised(memo: dict[tuple[Any, ...], Any]) -> Iterator[None]:
    """Inside: the disk proof's verdict of a (problem, θ̄, pose) in ``memo`` is
    looked up, not proven again (a new one is proven and kept there), and so
    are the cells after an undecided flood.

    The proof costs up to minutes on some disks and depends on nothing else
    but its cells and its deadline: a hit answers as a proof that took no
    time (a repeat that a real proof would have run past its deadline gets
    the kept verdict), and a proof its deadline ended is not kept. It patches the
    private ``cageopt.certificate._disk_verdict`` and ``_cells_after`` (the
    places the proof runs) and puts them back on leaving."""
    import dataclasses

    import numpy as np  # (here: this module is imported by every script)

    import cageopt.certificate as certificate
    from cageopt.proofs.result import Reason

    verdict, cells_after = certificate._disk_verdict, certificate._cells_after

    def key_of(problem: Any, theta: Any, pose: Any, budget: Any, *rest: Any) -> tuple[Any, ...]:
        # The deadline is a clock reading, new at every call: the key leaves it
        # out, and a proof that ended at its deadline is not kept.
        timeless = None if budget is None else dataclasses.replace(budget, deadline=None)
        return (problem.name, np.asarray(theta).tobytes(), pose.position.tobytes(),
                pose.quaternion.tobytes(), timeless, *rest)

    def kept(key: tuple[Any, ...], proof: Any, answer: Any) -> Any:
        if proof is None or proof.reason is not Reason.TIME:
            memo[key] = answer
        return answer

    def looked_up(problem: Any, theta: Any, pose: Any, prove: bool, budget: Any) -> Any:
        key = key_of(problem, theta, pose, budget, prove)
        if key in memo:
            return memo[key]
        status, proof = verdict(problem, theta, pose, prove, budget)
        return kept(key, proof, (status, proof))

    def cells_looked_up(problem: Any, theta: Any, pose: Any, flood: Any, budget: Any) -> Any:
        decided = None if flood is None else (flood.verdict, flood.reason)
        key = key_of(problem, theta, pose, budget, "cells", decided)
        if key in memo:
            return memo[key]
        cells = cells_after(problem, theta, pose, flood, budget)
        return kept(key, cells, cells)

    certificate._disk_verdict, certificate._cells_after = looked_up, cells_looked_up
    try:
        yield
    finally:
        certificate._disk_verdict, certificate._cells_after = verdict, cells_after


def ignore_sigint() -> None:
    """A worker process's initialiser: Ctrl-C is the parent's to handle (it
    stops the workers), so the workers print no traceback of their own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
