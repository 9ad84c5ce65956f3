"""How much work a proof may do: one typed budget for every prover.

``cells`` bounds a flood: the cells the cell decomposition visits over all its
levels, the cells the disk's centre flood classifies, or the voxels of one of
the sphere's voxel grids. ``planner`` bounds the escape planner's
RRT-Connect iterations. ``deadline`` bounds the time: a reading of
:func:`time.monotonic` [s] after which every prover stops where it is (its
verdict ``unknown``, reason ``time``); :meth:`Budget.within` sets it from a
number of seconds. Deadlines are readings of :func:`clock`, which does not count
the time spent loading and compiling the numba kernels
(:func:`cageopt.kernels.paused_seconds`). A field left None is the prover's own default (no
deadline).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

from cageopt import kernels
from cageopt.errors import ProblemError

#: The cells of the cell decomposition, over all its levels.
CELLS = 1_000_000
#: The cells of the disk's centre flood over all its rungs, unless its caller
#: gives others: its compiled cube search classifies 1–2.3 M cells/s on a
#: 2-core machine (docs/prover.md), so an undecided flood ends within 5–12 s
#: (or at its deadline).
CENTRE_FLOOD_CELLS = 12_000_000
#: The deadline [s] of one candidate's disk proof inside a synthesis
#: (:mod:`cageopt.candidates`), unless the synthesis gives another.
PROOF_SECONDS = 10.0
#: The voxels of one grid of the sphere's voxel test.
VOXELS = 1 << 24
#: RRT-Connect iterations of the SE(3) escape planner.
PLANNER = 2000


def clock() -> float:
    """The provers' clock [s]: :func:`time.monotonic` less the time spent
    loading and compiling kernels (module docstring)."""
    return time.monotonic() - kernels.paused_seconds()


@dataclass(frozen=True)
class Budget:
    """The budget of a proof (module docstring); None: the prover's default."""

    cells: int | None = None
    planner: int | None = None
    deadline: float | None = None

    def __post_init__(self) -> None:
        for name in ("cells", "planner"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value < 1):
                raise ProblemError(f"budget.{name}", f"must be a positive integer, got {value!r}")
        if self.deadline is not None and (isinstance(self.deadline, bool)
                                          or not isinstance(self.deadline, int | float)
                                          or math.isnan(self.deadline)):
            raise ProblemError("budget.deadline",
                               f"must be a clock() reading, got {self.deadline!r}")

    def within(self, seconds: float | None) -> Budget:
        """This budget with a deadline ``seconds`` [s] from now (the earlier of
        it and any deadline already set); None: unchanged."""
        if seconds is None:
            return self
        if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not seconds > 0:
            raise ProblemError("time_limit", f"must be a positive number of seconds, "
                                             f"got {seconds!r}")
        deadline = clock() + float(seconds)
        if self.deadline is not None:
            deadline = min(deadline, self.deadline)
        return replace(self, deadline=deadline)

    def expired(self) -> bool:
        """Whether the deadline has passed."""
        return self.deadline is not None and clock() > self.deadline

    def cells_or(self, default: int) -> int:
        return default if self.cells is None else self.cells

    def planner_or(self, default: int = PLANNER) -> int:
        return default if self.planner is None else self.planner


__all__ = ["CELLS", "CENTRE_FLOOD_CELLS", "PLANNER", "PROOF_SECONDS", "VOXELS", "Budget",
           "clock"]
