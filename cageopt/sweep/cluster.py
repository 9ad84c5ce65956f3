"""Chunks of a sweep as Dask tasks: a local cluster started here, a running
scheduler (``dask://ADDRESS``, ``--scheduler``), or a ``distributed.Client``.

A running scheduler must answer within :data:`SCHEDULER_TIMEOUT`. Dask reruns
a chunk whose worker died and retries one that raised; what still fails
becomes error rows (:func:`cageopt.sweep.executors.error_rows`).
"""

from __future__ import annotations

import os
import threading
from typing import Any

from cageopt.errors import ProblemError, one_line
from cageopt.sweep.executors import (
    Results,
    Runner,
    Task,
    Work,
    _refuse_while_importing_main,
    error_rows,
)

#: How long a running Dask scheduler (``dask://ADDRESS``, ``--scheduler``) has to
#: answer: connect and Dask's comm handshake together [s]. Beyond it the sweep stops
#: with one ProblemError (an address that accepts connections but is not a Dask
#: scheduler would otherwise hang the sweep, or fail inside Dask's protocol).
SCHEDULER_TIMEOUT = 10.0

#: Dask settings of the local clusters a sweep starts itself
#: (benchmarks/dask_overhead.py, one worker each, worker CPU time for the same
#: designs). Dask's nanny sets ``MALLOC_TRIM_THRESHOLD_=65536`` in its workers
#: (glibc then hands freed memory back to the system at once): before the
#: certificate's allocations were cut it cost 15–25 % more CPU per design,
#: mostly in the kernel (a pool worker given the variable slowed alike); since,
#: it measures no difference, and it is dropped all the same (None drops it; a
#: value the user set is kept). The sampling profiler (every 10 ms, holding the
#: GIL while it walks the stack) feeds only the dashboard, which these clusters
#: do not serve: about 3 %. What remains, 12 % more CPU than a pool worker, is
#: the worker's own event loop, heartbeats and (de)serialisation, which share
#: the process and its GIL with the solves.
DASK_WORKER_CONFIG: dict[str, Any] = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
}



class DaskRunner(Runner):
    """Chunks as Dask tasks: on a ``Client``, a scheduler ``address``, or (both
    None) a local cluster of ``workers`` processes started and stopped here."""

    def __init__(self, work: Work, retries: int, client: Any = None,
                 address: str | None = None, workers: int | None = None) -> None:
        super().__init__(work)
        self.retries, self.client, self.address, self.workers = retries, client, address, workers

    def start(self) -> None:
        # A scheduler that does not answer is refused before the sweep writes
        # anything into its ``out`` folder.
        if self.client is None and self.address is not None:
            _connectable(self.address)

    def run(self, tasks: list[Task]) -> Results:
        if self.client is not None:
            return _run_dask(self.work, tasks, self.client, self.retries)
        return _run_dask_owned(self.work, tasks, self.address, self.workers, self.retries)


def _connectable(address: str) -> None:
    """ProblemError (one line) unless a Dask scheduler answers at ``address``."""
    try:
        _probe_scheduler(address, SCHEDULER_TIMEOUT)
    except ProblemError:
        raise
    except (OSError, ValueError, TypeError) as error:  # unreachable, malformed address …
        reason = one_line(f"{type(error).__name__}: {error}")
        raise ProblemError("scheduler", f"cannot connect to {address!r} ({reason})") from None


def _run_dask_owned(work: Work, tasks: list[Task], address: str | None,
                    workers: int | None, retries: int) -> Results:
    """A Dask client on ``address``, or on a local cluster started (and stopped) here."""
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if address is None:
            import dask

            _refuse_while_importing_main()
            with dask.config.set(DASK_WORKER_CONFIG):
                cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1,
                                       threads_per_worker=1, processes=True,
                                       dashboard_address=None)
            client = Client(cluster)
        else:
            _connectable(address)
            client = Client(address, timeout=SCHEDULER_TIMEOUT)
    except ProblemError:
        raise
    except (OSError, ValueError, TypeError) as error:  # unreachable, malformed address …
        reason = one_line(f"{type(error).__name__}: {error}")
        raise ProblemError("scheduler", f"cannot connect to {address!r} ({reason})") from None
    try:
        yield from _run_dask(work, tasks, client, retries)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _probe_scheduler(address: str, timeout: float) -> None:
    """ProblemError unless something at ``address`` completes Dask's comm
    handshake within ``timeout`` [s]. Dask's own ``connect`` bounds only the
    connection: it then waits for the peer's handshake without a limit, and
    reads a stranger's bytes as a frame length (``Unable to allocate 3.07 EiB``).
    Run in a thread of its own, so that it works under a running event loop."""
    import asyncio

    from distributed.comm import connect

    async def probe() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
        await comm.close()

    outcome: list[BaseException | None] = []

    def attempt() -> None:
        try:
            asyncio.run(probe())
            outcome.append(None)
        except BaseException as error:  # reported by the caller, one line
            outcome.append(error)

    thread = threading.Thread(target=attempt, daemon=True, name="cageopt-dask-probe")
    thread.start()
    thread.join(2 * timeout)
    error = outcome[0] if outcome else TimeoutError()
    if error is None:
        return
    if isinstance(error, OSError) and not isinstance(error, TimeoutError):
        raise error  # unreachable: the caller's "cannot connect"
    why = (f"nothing answered as a Dask scheduler within {timeout:g} s"
           if isinstance(error, TimeoutError | asyncio.TimeoutError)
           else f"it answered, but not as a Dask scheduler ({type(error).__name__})")
    raise ProblemError("scheduler", f"{address}: {why}")


def _run_dask(work: Work, tasks: list[Task], client: Any, retries: int) -> Results:
    """Chunks as Dask tasks; Dask reruns a chunk whose worker died and retries
    one that raised ``retries`` times; what still fails becomes error rows."""
    from distributed import as_completed

    futures = {client.submit(work, t, pure=False, retries=retries): t for t in tasks}
    try:
        for future in as_completed(list(futures)):
            task = futures[future]
            if future.status == "finished":
                yield task, future.result()
            else:
                error = future.exception()
                yield task, error_rows(task, one_line(f"{type(error).__name__}: {error}"),
                                       retries + 1)
    finally:
        client.cancel([f for f in futures if not f.done()])
