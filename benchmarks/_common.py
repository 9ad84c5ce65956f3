"""What the benchmark scripts share: where they read problems and write results,
and the paper's own configurations (Makita & Maeda, Sec. VI).

The scripts run as ``python benchmarks/NAME.py``, so this folder is on
``sys.path`` and ``from _common import …`` finds this module.
"""

from __future__ import annotations

from pathlib import Path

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
