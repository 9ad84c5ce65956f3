"""Cages in a physics engine (MuJoCo): MJCF export and the shake test.

``cageopt.sim`` simulates with ``mujoco`` (``cageopt.mjcf``, the only other
package that imports it, reads hands from MJCF files); the modules that
need it (:mod:`.shake`, :mod:`.movie`) are imported on first use, so
``import cageopt.sim`` and :mod:`.scene` (plain XML) work without it.

* :mod:`.scene` — the MJCF scene (bodies, contact model, keyframe ``cage``);
* :mod:`.shake` — the shake test and its report;
* :mod:`.inputs` — the configuration to simulate (a mesh object with its
  composite certificate);
* :mod:`.pieces` — convex pieces of a mesh object (CoACD), cached;
* :mod:`.movie` — a GIF of a recorded test (MuJoCo's offscreen renderer).
"""

from __future__ import annotations

import importlib
from typing import Any

from cageopt.errors import CageoptError, install_hint

_LAZY = {
    "ShakeReport": "cageopt.sim.shake",
    "ShakeSettings": "cageopt.sim.shake",
    "ShakeVerdict": "cageopt.sim.shake",
    "shake": "cageopt.sim.shake",
    "write_gif": "cageopt.sim.movie",
    "ContactModel": "cageopt.sim.scene",
    "scene_xml": "cageopt.sim.scene",
    "SimulatedCase": "cageopt.sim.inputs",
    "simulated_case": "cageopt.sim.inputs",
}

__all__ = [*sorted(_LAZY), "require_mujoco"]


def require_mujoco() -> None:
    """Raise a one-line CageoptError when MuJoCo is not installed."""
    try:
        import mujoco  # noqa: F401 - imported only to see whether it is there
    except ImportError:
        raise CageoptError(f"simulate needs MuJoCo: {install_hint('sim')}") from None


def __getattr__(name: str) -> Any:
    # Lazy: importing cageopt.sim must not import mujoco.
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'cageopt.sim' has no attribute {name!r}")
