"""Design sweeps: many hand/object designs, one certified cage each.

The public API is :func:`sweep`, :class:`WorkerPool`, :class:`Span` (a range of
values), :data:`MAX_DESIGNS` and :class:`SweepInterrupted`
(``from cageopt.sweep import sweep, WorkerPool``). Inside:

* :mod:`.run` — the driver: designs → ordered chunks → rows;
* :mod:`.grid` — the grid of designs (``--vary``, ``--samples``) and its checks;
* :mod:`.executors` — where chunks run: serial, a process pool, a kept
  :class:`WorkerPool`, Dask;
* :mod:`.cluster` — chunks as Dask tasks (a local cluster, a running scheduler);
* :mod:`.store` — Parquet part files, resume and read-back.

pandas, pyarrow and Dask are imported only here (and in :mod:`cageopt.viz`),
never by ``cageopt solve``.
"""

from cageopt.errors import SweepInterrupted
from cageopt.sweep.executors import ERROR, WorkerPool
from cageopt.sweep.grid import MAX_DESIGNS, Span
from cageopt.sweep.run import sweep

__all__ = ["ERROR", "MAX_DESIGNS", "Span", "SweepInterrupted", "WorkerPool", "sweep"]
