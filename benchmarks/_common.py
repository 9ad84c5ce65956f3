"""What the benchmark scripts share: where they read problems and write results,
and the paper's own configurations (Makita & Maeda, Sec. VI).

The scripts run as ``python benchmarks/NAME.py``, so this folder is on
``sys.path`` and ``from _common import …`` finds this module.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import subprocess
from collections.abc import Iterator
from pathlib import Path
from typing import Any

#: The repository's root folder.
ROOT = Path(__file__).resolve().parents[1]
#: Where every benchmark writes its ``.json`` and ``.md``.
RESULTS = ROOT / "benchmarks" / "results"
#: The paper's θ̄ [rad] for its sphere, disk and ring problems (Sec. VI).
PAPER_THETA: dict[str, list[float]] = {
    "sphere": [1.063, 0.994, 0.402],
    "disk": [0.991, 1.240, 1.276],
    "ring": [0.914, 1.069, 0.669],
}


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


def machine(cpu: str | None = None) -> str:
    """``"CPU, N CPUs, Python X.Y.Z, 1-min load L at the end"``, the load read
    now (call it when the run is done); CPU is ``platform.machine()`` unless given."""
    return (f"{platform.machine() if cpu is None else cpu}, {os.cpu_count()} CPUs, Python "
            f"{platform.python_version()}, 1-min load {os.getloadavg()[0]:.1f} at the end")


def write_results(name: str, payload: Any, markdown: str) -> None:
    """Write ``RESULTS/NAME.json`` (``payload``, indented by 2, a final newline)
    and ``RESULTS/NAME.md`` (``markdown`` as it is)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(payload, indent=2) + "\n")
    (RESULTS / f"{name}.md").write_text(markdown)


@contextlib.contextmanager
def disk_proofs_memoised(memo: dict[tuple[Any, ...], Any]) -> Iterator[None]:
    """Inside: the disk proof's verdict of a (problem, θ̄, pose) in ``memo`` is
    looked up, not proven again (a new one is proven and kept there).

    The proof costs up to minutes on some disks and depends on nothing else,
    so the verdicts are unchanged; only its time is saved. It patches the
    private ``cageopt.certificate._disk_verdict`` (the one place the proof runs)
    and puts it back on leaving."""
    import numpy as np  # (here: this module is imported by every script)

    import cageopt.certificate as certificate

    verdict = certificate._disk_verdict

    def looked_up(problem: Any, theta: Any, pose: Any, prove: bool, cells: Any) -> Any:
        key = (problem.name, np.asarray(theta).tobytes(), pose.position.tobytes(),
               pose.quaternion.tobytes(), prove, cells)
        if key not in memo:
            memo[key] = verdict(problem, theta, pose, prove, cells)
        return memo[key]

    certificate._disk_verdict = looked_up
    try:
        yield
    finally:
        certificate._disk_verdict = verdict
