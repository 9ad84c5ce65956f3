"""Where a sweep's chunks run: this process, a local process pool, or Dask.

:func:`make_runner` turns the ``executor`` argument of :func:`cageopt.sweep.sweep`
into a :class:`Runner`. ``start`` begins the start-up: a local pool's workers
boot and import cageopt (about 0.5 s) while the sweep expands and checks its
designs (about 0.35 s for 2,304 designs on a 2-core machine), so overlapping
them matters for small sweeps. ``run`` yields ``(task, rows)`` as chunks
finish, and ``close`` stops whatever is still running (a :class:`WorkerPool`
keeps its workers for the next sweep when this one ended well).

Dask's runner is :mod:`cageopt.sweep.cluster`.

Failures: a pool worker that dies breaks the pool and every chunk in flight
with it; those chunks are rerun one at a time in a pool of their own, so only
the chunk that kills its worker ends up as error rows — but workers that die
or fail while booting stop the sweep with one :class:`ProblemError`. Pool
workers do not import the calling script (:func:`_main_hidden`), so a script
may call ``sweep()`` at its top level; a local Dask cluster's workers do,
and there a script without a ``__main__`` guard gets one error
(:data:`MAIN_GUARD`). Dask reruns a chunk
whose worker died and retries one that raised. Pool workers ignore Ctrl-C
(the sweep stops the pool) and exit as soon as the sweep process is gone.
"""

from __future__ import annotations

import contextlib
import importlib
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Generator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from cageopt._validate import integer
from cageopt.errors import ProblemError, one_line

#: Start method of the local pool's workers. "spawn" makes every worker a direct
#: child of the sweep (no forkserver left behind when the sweep is killed), and
#: each worker watches its parent (:func:`_init_worker`) and exits when it dies.
POOL_START_METHOD = "spawn"
#: How often a pool worker checks that the sweep process is still alive [s].
WATCH_INTERVAL = 0.2
ERROR = "error"  #: ``status`` of a design whose solve failed after its retries
#: Set in a pool worker's environment unless the user set them: one BLAS/OpenMP
#: thread per worker, as Dask sets for its own (``distributed.nanny.pre-spawn-
#: environ``). A worker's work is serial and its matrices small; BLAS threads
#: only take cores from the other workers (starting, then spinning for work).
WORKER_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                      "MKL_NUM_THREADS": "1"}

#: Why a spawned worker cannot start when the sweep runs from a script's top level.
MAIN_GUARD = ("a script that calls sweep() must call it under `if __name__ == \"__main__\":` "
              "(the pool's workers are spawned, and each imports the script)")

Task = dict[str, Any]
Row = dict[str, Any]
Work = Callable[[Task], list[Row]]  #: solves one chunk (a module-level function)
Results = Generator[tuple[Task, list[Row]], None, None]


class Runner:
    """Runs chunks with ``work``; this base class runs them in this process."""

    def __init__(self, work: Work) -> None:
        self.work = work

    def start(self) -> None:
        """Begin the start-up in the background (nothing to do here)."""

    def run(self, tasks: list[Task]) -> Results:
        return ((task, self.work(task)) for task in tasks)

    def close(self) -> None:
        """Stop whatever :meth:`start` or :meth:`run` left running."""


class PoolRunner(Runner):
    """Chunks on a local pool of ``workers`` spawned processes: its own, or the
    ``shared`` :class:`WorkerPool`'s (kept running when the sweep ends well)."""

    def __init__(self, work: Work, workers: int, retries: int,
                 shared: WorkerPool | None = None) -> None:
        super().__init__(work)
        self.workers, self.retries, self.shared = workers, retries, shared
        self._pool: ProcessPoolExecutor | None = None
        self._booted: list[Future[Any]] = []
        self._finished = True  # nothing sent to the workers yet

    def start(self) -> None:
        _refuse_while_importing_main()
        if self.shared is not None:
            self._pool, self._booted = self.shared.running(self.work)
        else:
            self._pool, self._booted = _start_pool(self.workers, self.work)

    def run(self, tasks: list[Task]) -> Results:
        self._finished = False  # until the last chunk is back (a failed boot included)
        if tasks:  # (a finished sweep resumed need not wait for the workers)
            self._check_boot()
        return self._results(tasks)

    def _results(self, tasks: list[Task]) -> Results:
        yield from _run_pool(self.work, tasks, self.workers, self.retries, self._pool,
                             keep=self.shared is not None)
        self._finished = True

    def _check_boot(self) -> None:
        # Workers that die while booting would otherwise fail every chunk, one
        # pool at a time, into a table of error rows.
        for future in self._booted:
            try:
                future.result()
            except BrokenProcessPool as error:
                raise ProblemError("executor", f"the pool's workers died while starting "
                                   f"({one_line(str(error))})") from None
            except Exception as error:
                raise ProblemError("executor", "the pool's workers cannot start: "
                                   f"{one_line(f'{type(error).__name__}: {error}')}") from None

    def close(self) -> None:
        if self.shared is not None and self._pool is not None:
            if not self._finished:  # Ctrl-C or an error mid-run: chunks may still run
                self.shared.close()
            self.shared.release()
        elif self._pool is not None:  # stopping it twice (after _run_pool) is harmless
            _stop_pool(self._pool)
        self._pool = None


class WorkerPool:
    """A local process pool that outlives one sweep.

    ``with WorkerPool(workers=2) as pool:`` then ``sweep(..., executor=pool)``
    as often as needed (a loop over hand designs, an outer optimiser): the
    workers boot once (about 0.5 s each) and keep the CasADi programs they
    built, so many small sweeps pay the start-up once. A sweep that ends
    badly (Ctrl-C, an error) stops the workers, and one that breaks them (a
    worker died) leaves them broken; the next sweep starts new ones. One sweep
    at a time: a second one while the first runs (another thread) is refused.

    Args:
        workers: processes (default: every core).
    """

    def __init__(self, workers: int | None = None) -> None:
        if workers is not None:
            integer("workers", workers, 1)
        self.workers = workers or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None
        self._booted: list[Future[Any]] = []
        self._in_use = threading.Lock()

    def running(self, work: Work) -> tuple[ProcessPoolExecutor, list[Future[Any]]]:
        """The pool, started now when it is not running, and its boot tasks,
        for one sweep until :meth:`release`."""
        if not self._in_use.acquire(blocking=False):
            raise ProblemError("executor", "this WorkerPool is running another sweep; "
                               "sweeps on one WorkerPool run one at a time")
        try:
            if self._pool is None or getattr(self._pool, "_broken", False):
                self.close()
                self._pool, self._booted = _start_pool(self.workers, work)
        except BaseException:
            self._in_use.release()
            raise
        return self._pool, self._booted

    def release(self) -> None:
        """The sweep that called :meth:`running` is done with the pool."""
        if self._in_use.locked():
            self._in_use.release()

    def close(self) -> None:
        """Stop the workers (a later sweep starts new ones)."""
        if self._pool is not None:
            _stop_pool(self._pool)
            self._pool, self._booted = None, []

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _refuse_while_importing_main() -> None:
    """Exit this process, with one line saying why, if it is a spawned worker
    still importing the main module: a script that starts a sweep's workers at
    its top level would start them again here (multiprocessing's own check for
    this, ``_check_not_importing_main``, raises with a page of traceback in every
    worker). The sweep that spawned it then reports the dead pool."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise SystemExit(f"cageopt: this worker process cannot start: {MAIN_GUARD}")


def make_runner(executor: Any, workers: int | None, retries: int, work: Work,
                at_most: int | None = None) -> Runner:
    """The :class:`Runner` of ``executor`` (see :func:`cageopt.sweep.sweep`); starts
    nothing. A local pool or cluster gets ``workers`` (default: every core)
    processes, but no more than ``at_most`` (the sweep's designs, when known):
    a worker with nothing to do still costs its boot."""
    local = workers or os.cpu_count() or 1
    if at_most is not None:
        local = max(1, min(local, at_most))
    if executor == "serial":
        return Runner(work)
    if executor == "process":
        return PoolRunner(work, local, retries)
    if isinstance(executor, WorkerPool):
        return PoolRunner(work, executor.workers, retries, shared=executor)
    from cageopt.sweep.cluster import DaskRunner  # (it builds on this module)

    if isinstance(executor, str) and (executor == "dask" or executor.startswith("dask://")):
        address = executor[len("dask://"):] if executor != "dask" else None
        return DaskRunner(work, retries, address=address, workers=local)
    if hasattr(executor, "submit") and hasattr(executor, "scheduler_info"):
        return DaskRunner(work, retries, client=executor)
    raise ProblemError("executor", f"expected 'serial', 'process', 'dask', 'dask://ADDRESS', "
                       f"a WorkerPool or a dask.distributed.Client, got {executor!r}")


# --------------------------------------------------------------------------- rows


def error_row(text: str, attempts: int, elapsed: float = 0.0) -> Row:
    """The row of a design that failed ``attempts`` times with ``text``."""
    return {"status": ERROR, "caged": False, "margin": float("nan"),
            "clearance": float("nan"), "theta": None, "object_position": None,
            "object_quaternion": None, "binding": "", "reason": None, "error": text,
            "warm": False, "solves": 0, "attempts": attempts, "time_s": elapsed}


def error_rows(task: Task, text: str, attempts: int) -> list[Row]:
    return [{"key": item["key"], **error_row(text, attempts)} for item in task["designs"]]


# --------------------------------------------------------------------------- pool workers



def _init_worker(sweep_pid: int) -> None:
    """Set up a pool worker: Ctrl-C is left to the sweep process (which stops the
    pool), and the worker exits as soon as the sweep process is gone — killed
    with SIGKILL it cannot stop its pool, and orphaned workers would otherwise
    finish (or hang in) their chunks for nothing."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()
    threading.Thread(target=_watch_sweep, args=(sweep_pid, parent), daemon=True,
                     name="cageopt-sweep-watch").start()


def _boot(module: str) -> None:
    """A pool worker's first task: import the module of the work."""
    importlib.import_module(module)


def _watch_sweep(sweep_pid: int, parent: int) -> None:
    # A changed parent means ours died (we were re-parented); the sweep's PID
    # is checked too for start methods whose parent is not the sweep itself.
    while True:
        time.sleep(WATCH_INTERVAL)
        if os.getppid() != parent or not _alive(sweep_pid):
            os._exit(70)  # no cleanup: the parent that would want the results is gone


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else (PID reused): not ours
        return False
    return True


# --------------------------------------------------------------------------- executors


@contextlib.contextmanager
def _spawning_workers(work: Work) -> Generator[None, None, None]:
    """Pool workers spawned inside get :data:`WORKER_ENVIRONMENT` and ignore
    Ctrl-C from their first instruction: an ignored signal stays ignored across
    exec, and Python then installs no KeyboardInterrupt handler (a worker still
    importing when Ctrl-C reaches the process group would otherwise print a
    traceback). The sweep process itself keeps its handler (only the main
    thread can change it) and gets its environment back. Unless ``work``
    itself lives in the main module, the workers do not import it
    (:func:`_main_hidden`)."""
    added = {k: v for k, v in WORKER_ENVIRONMENT.items() if k not in os.environ}
    os.environ.update(added)
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        with _main_hidden(work.__module__ != "__main__"):
            yield
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)
        for key, value in added.items():
            if os.environ.get(key) == value:  # unless someone set it meanwhile
                del os.environ[key]


@contextlib.contextmanager
def _main_hidden(hide: bool) -> Generator[None, None, None]:
    """Processes spawned inside (with ``hide``) do not import the main module.

    A spawned child re-imports the parent's main module (as ``__mp_main__``)
    from what ``multiprocessing.spawn.get_preparation_data`` finds on it when
    the process starts: ``__spec__.name``, else ``__file__``. A script that
    calls ``sweep()`` at its top level, without a ``__main__`` guard, would
    then sweep again in every worker. The workers need nothing from it (the
    work, the boot and the initializer are cageopt's, the tasks plain data),
    so while they start the main module shows neither; ProcessPoolExecutor
    starts its workers inside ``submit``, which runs here. A worker that
    does not run the user's script also boots faster."""
    module = sys.modules.get("__main__")
    if not hide or module is None:
        yield
        return
    saved = {name: vars(module)[name] for name in ("__file__", "__spec__")
             if name in vars(module)}
    module.__spec__ = None
    with contextlib.suppress(AttributeError):
        del module.__file__
    try:
        yield
    finally:
        for name, value in saved.items():
            setattr(module, name, value)


def _new_pool(workers: int) -> ProcessPoolExecutor:
    context = multiprocessing.get_context(POOL_START_METHOD)
    return ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_init_worker, initargs=(os.getpid(),))


def _start_pool(workers: int, work: Work) -> tuple[ProcessPoolExecutor, list[Future[Any]]]:
    """A new pool whose ``workers`` start booting now (one boot task each)."""
    pool = _new_pool(workers)
    with _spawning_workers(work):
        booted = [pool.submit(_boot, work.__module__) for _ in range(workers)]
    return pool, booted


#: How long stopping a pool waits for its manager thread to wind down [s].
STOP_JOIN_S = 5.0


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    # Chunks still running would otherwise finish first; Ctrl-C must be prompt.
    # (shutdown forgets the processes and the manager thread, so take them
    # first; Python 3.14 has ProcessPoolExecutor.terminate_workers for this.)
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        with contextlib.suppress(Exception):
            process.terminate()
    # The manager thread closes its wake-up pipe once it sees the workers gone.
    # Left running, it races the interpreter's exit hook, which writes to that
    # pipe: "Exception ignored ... OSError: Bad file descriptor" on a script's
    # stderr (CPython gh-125451, fixed in 3.12.8 and 3.13.1, not in 3.11).
    if manager is not None:
        with contextlib.suppress(KeyboardInterrupt):  # a second Ctrl-C: go on stopping
            manager.join(STOP_JOIN_S)


def _run_pool(work: Work, tasks: list[Task], workers: int, retries: int,
              first: ProcessPoolExecutor | None = None, keep: bool = False) -> Results:
    """Chunks on a local process pool (``first``, when already started; left
    running at the end with ``keep``). A worker that dies breaks the pool and
    every chunk in flight with it; those chunks are then rerun one at a time in
    a pool of their own, ``retries`` times, so only the chunk that kills its
    worker ends up recorded as an error."""
    suspects: list[Task] = []
    pending = list(tasks)
    pool = first
    try:
        while pending:
            if pool is None or getattr(pool, "_broken", False):
                if pool is not None and pool is not first:
                    _stop_pool(pool)
                pool = _new_pool(min(workers, len(pending)))
            with _spawning_workers(work):
                futures: dict[Future[list[Row]], Task] = {pool.submit(work, t): t
                                                          for t in pending}
            pending = []
            waiting = set(futures)
            while waiting:
                done, waiting = wait(waiting, return_when=FIRST_COMPLETED)
                for future in done:
                    task = futures[future]
                    try:
                        yield task, future.result()
                    except BrokenProcessPool:
                        suspects.append(task)
                    except Exception as error:  # not picklable, out of memory …
                        task["_tries"] = task.get("_tries", 0) + 1
                        if task["_tries"] <= retries:
                            pending.append(task)
                        else:
                            text = one_line(f"{type(error).__name__}: {error}")
                            yield task, error_rows(task, text, task["_tries"])
    finally:
        for used in {id(p): p for p in (first, pool) if p is not None}.values():
            if not (keep and used is first):
                _stop_pool(used)
    for task in suspects:
        yield task, _run_alone(work, task, retries)


def _run_alone(work: Work, task: Task, retries: int) -> list[Row]:
    text = ""
    for _ in range(retries + 1):
        pool = _new_pool(1)
        try:
            with _spawning_workers(work):
                future = pool.submit(work, task)
            return future.result()
        except Exception as error:
            text = one_line(f"worker died: {type(error).__name__}: {error}")
        finally:
            _stop_pool(pool)
    return error_rows(task, text, retries + 1)
