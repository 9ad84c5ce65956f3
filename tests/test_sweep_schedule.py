"""How a sweep cuts its designs into chunks and starts its pool workers."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cageopt.sweep.executors as sweep_executors
from cageopt.errors import ProblemError
from cageopt.sweep.cluster import DaskRunner
from cageopt.sweep.executors import PoolRunner
from cageopt.sweep.grid import Design
from cageopt.sweep.run import TAIL_CHUNK, chunk_tasks

SPHERE = Path(__file__).resolve().parent.parent / "problems" / "paper_sphere.toml"


def fake_designs(structures: list[int]) -> list[Design]:
    """One design per entry, of structure ("sphere", N, 3) with N the entry."""
    return [Design(index=k, key=f"{k:016x}", values={"k": k}, problem={},
                   structure=("sphere", fingers, 3), unit=(0.0,))
            for k, fingers in enumerate(structures)]


def chunk_sizes(designs: list[Design], chunk_size: int) -> list[int]:
    return [len(task["designs"]) for task in chunk_tasks(designs, {}, chunk_size, retries=0)]


def test_the_last_chunks_of_a_sweep_are_halved_down_to_four_designs() -> None:
    # 48 × 48 designs in chunks of 32: the rule (4 chunks of each halved size once
    # at most 4 such chunks remain, never below 4 designs) worked out by hand:
    # 2304 - 68·32 = 128 = 4·16 + 4·8 + 8·4.
    sizes = chunk_sizes(fake_designs([3] * 2304), 32)
    assert sizes == [32] * 68 + [16] * 4 + [8] * 4 + [4] * 8


def test_small_chunk_sizes_are_not_cut_further() -> None:
    assert chunk_sizes(fake_designs([3] * 23), 5) == [5, 5, 5, 5, 3]
    assert chunk_sizes(fake_designs([3] * 3), 1) == [1, 1, 1]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(3, 5), st.integers(1, 150)), min_size=1, max_size=3),
       st.integers(1, 64))
def test_chunks_cut_the_order_into_runs_of_one_structure(
        runs: list[tuple[int, int]], chunk_size: int) -> None:
    structures = [fingers for fingers, count in runs for _ in range(count)]
    designs = fake_designs(structures)
    tasks = chunk_tasks(designs, {}, chunk_size, retries=0)
    flat = [item["key"] for task in tasks for item in task["designs"]]
    assert flat == [d.key for d in designs]  # every design once, in order
    by_key = {d.key: d for d in designs}
    for task in tasks:
        assert 1 <= len(task["designs"]) <= chunk_size
        assert len({by_key[item["key"]].structure for item in task["designs"]}) == 1
    if chunk_size >= 2 * TAIL_CHUNK:  # the sweep never ends on one long chunk
        assert len(tasks[-1]["designs"]) < 2 * TAIL_CHUNK
    assert len({task["chunk"] for task in tasks}) == len(tasks)


def environment_of_worker(task: dict[str, Any]) -> list[dict[str, Any]]:
    """A pool "chunk" that reports the worker's environment (runs in the worker)."""
    return [{"key": name, "value": os.environ.get(name)} for name in task["names"]]


def run_in_pool(names: list[str]) -> dict[str, Any]:
    runner = PoolRunner(environment_of_worker, workers=1, retries=0)
    runner.start()
    try:
        [(_, rows)] = list(runner.run([{"names": names}]))
    finally:
        runner.close()
    return {row["key"]: row["value"] for row in rows}


def test_pool_workers_run_one_blas_thread_and_leave_the_parent_as_it_was(
        monkeypatch: pytest.MonkeyPatch) -> None:
    names = ["OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"]
    for name in names:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # the user's own choice is kept
    seen = run_in_pool(names)
    assert seen == {"OMP_NUM_THREADS": "3", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    assert "OPENBLAS_NUM_THREADS" not in os.environ and "MKL_NUM_THREADS" not in os.environ
    assert os.environ["OMP_NUM_THREADS"] == "3"


def test_a_script_without_a_main_guard_sweeps_once(tmp_path: Path) -> None:
    # Spawned workers used to import the calling script and, at its top level,
    # call sweep() again (before the guard error: every chunk failed, pool after
    # pool, into error rows and pages of tracebacks). They no longer import it.
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import multiprocessing\n"
        "from cageopt.sweep import sweep\n"
        "print('top level of', multiprocessing.current_process().name)\n"
        f"frame = sweep({str(SPHERE)!r}, {{'object.radius': [0.09, 0.1]}}, "
        "executor='process', workers=2, starts=1, progress=False)\n"
        "print('rows', len(frame), int(frame['caged'].sum()))\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == ["top level of MainProcess", "rows 2 2"]
    assert "Traceback" not in done.stderr


def test_workers_that_cannot_import_the_work_are_one_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    module = tmp_path / "work_only_here.py"
    module.write_text("import multiprocessing\n"
                      "if multiprocessing.parent_process() is not None:\n"
                      "    raise ImportError('not importable in a worker')\n"
                      "def work(task):\n"
                      "    return []\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import work_only_here

    runner = PoolRunner(work_only_here.work, workers=1, retries=0)
    runner.start()
    try:
        with pytest.raises(ProblemError) as raised:
            runner.run([{"designs": []}])
    finally:
        runner.close()
    assert raised.value.field == "executor"
    assert "ImportError: not importable in a worker" in str(raised.value)


def record_new_pools(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The size of every process pool the sweeps start from now on."""
    sizes: list[int] = []
    real = sweep_executors._new_pool

    def recording(workers: int) -> Any:
        sizes.append(workers)
        return real(workers)

    monkeypatch.setattr(sweep_executors, "_new_pool", recording)
    return sizes


def test_a_pool_never_boots_more_workers_than_the_sweep_has_designs(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from cageopt.sweep import sweep

    sizes = record_new_pools(monkeypatch)
    frame = sweep(SPHERE, {"object.radius": [0.1]}, executor="process", workers=2, starts=1,
                  progress=False)
    assert len(frame) == 1 and sizes == [1]
    sizes.clear()
    sweep(SPHERE, {"object.radius": [0.1, 0.11, 0.12]}, executor="process", workers=2,
          starts=1, progress=False)
    assert sizes == [2]


def test_design_count_is_the_grid_product_or_the_samples() -> None:
    from cageopt.sweep.grid import design_count

    assert design_count({"a": [1, 2, 3], "b": np.linspace(0, 1, 4), "c": 0.5}, None) == 12
    assert design_count({"a": [1, 2, 3]}, 5) == 5
    assert design_count({"a": []}, None) is None  # expand names the empty field
    assert design_count({"a": object()}, None) is None


def test_a_serial_sweep_at_a_scripts_top_level_leaves_its_own_pools_alone(
        tmp_path: Path) -> None:
    # Only a sweep that spawns workers refuses to run inside a spawned child's
    # import of the script; a serial one simply runs again there, as before.
    script = tmp_path / "serial_top.py"
    script.write_text(
        "import multiprocessing\n"
        "from concurrent.futures import ProcessPoolExecutor\n"
        "from cageopt.sweep import sweep\n"
        f"frame = sweep({str(SPHERE)!r}, {{'object.radius': [0.1]}}, executor='serial', "
        "starts=1, progress=False)\n"
        "def square(x):\n"
        "    return x * x\n"
        "if __name__ == '__main__':\n"
        "    context = multiprocessing.get_context('spawn')\n"
        "    with ProcessPoolExecutor(1, mp_context=context) as pool:\n"
        "        print('squares', list(pool.map(square, [2, 3])), len(frame))\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "squares [4, 9] 1"


def test_a_worker_pool_serves_many_sweeps_and_recovers_from_ctrl_c(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import psutil

    from cageopt.errors import SweepInterrupted
    from cageopt.sweep import WorkerPool, sweep

    started = record_new_pools(monkeypatch)
    grid = {"object.radius": [0.09, 0.1, 0.11, 0.12]}
    options = {"starts": 1, "chunk_size": 2, "progress": False}
    alone = sweep(SPHERE, grid, executor="serial", **options)
    started.clear()

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with WorkerPool(workers=2) as pool:
        first = sweep(SPHERE, grid, executor=pool, **options)
        second = sweep(SPHERE, {"object.radius": [0.1, 0.13]}, executor=pool, **options)
        assert started == [2]  # one pool for both sweeps
        with pytest.raises(SweepInterrupted):
            sweep(SPHERE, grid, executor=pool, **{**options, "progress": stop})
        again = sweep(SPHERE, grid, executor=pool, **options)
        assert started == [2, 2]  # Ctrl-C stopped the workers; new ones started
        with pytest.raises(ProblemError):  # refused before any chunk is sent
            sweep(SPHERE, {"object.radius": [-0.1]}, executor=pool, **options)
        sweep(SPHERE, {"object.radius": [0.1]}, executor=pool, **options)
        assert started == [2, 2]  # a bad grid leaves the warm workers alone
        workers = [child for child in psutil.Process().children(recursive=True)
                   if "resource_tracker" not in " ".join(child.cmdline())]
    assert len(workers) == 2
    _, alive = psutil.wait_procs(workers, timeout=10)
    assert not alive  # closing the pool stopped its workers
    for frame in (first, again):
        assert frame["status"].tolist() == alone["status"].tolist()
        np.testing.assert_allclose(frame["margin"], alone["margin"], atol=1e-9)
    assert second["status"].tolist() == ["caged", "caged"]


def test_a_closed_worker_pool_leaves_no_manager_thread_for_the_exit_hook() -> None:
    """A pool's manager thread still running when the script ends races
    CPython 3.11's exit hook over the thread's wake-up pipe ("Exception ignored
    ... Bad file descriptor" on stderr, seen once in CI after the README's
    WorkerPool snippet): closing the pool, or a sweep stopped by Ctrl-C, must
    leave no such thread behind."""
    import threading
    from concurrent.futures.process import _ExecutorManagerThread

    from cageopt.errors import SweepInterrupted
    from cageopt.sweep import WorkerPool, sweep

    def managers() -> list[threading.Thread]:
        return [t for t in threading.enumerate()
                if isinstance(t, _ExecutorManagerThread) and t.is_alive()]

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    before = managers()
    options = {"starts": 1, "chunk_size": 1}
    with WorkerPool(workers=1) as pool:
        sweep(SPHERE, {"object.radius": [0.1]}, executor=pool, progress=False, **options)
        assert len(managers()) == len(before) + 1  # the warm pool's
        with pytest.raises(SweepInterrupted):
            sweep(SPHERE, {"object.radius": [0.1, 0.11]}, executor=pool, progress=stop,
                  **options)
        assert managers() == before  # Ctrl-C stopped it, thread and all
        sweep(SPHERE, {"object.radius": [0.1]}, executor=pool, progress=False, **options)
    assert managers() == before


def test_a_worker_pool_runs_one_sweep_at_a_time() -> None:
    from cageopt.sweep import WorkerPool

    with WorkerPool(workers=1) as pool:
        first = PoolRunner(environment_of_worker, 1, 0, shared=pool)
        first.start()
        second = PoolRunner(environment_of_worker, 1, 0, shared=pool)
        with pytest.raises(ProblemError) as raised:  # e.g. a sweep in another thread
            second.start()
        assert raised.value.field == "executor" and "another sweep" in str(raised.value)
        second.close()  # never started: releases nothing
        assert [rows for _, rows in first.run([{"names": ["MKL_NUM_THREADS"]}])] == [
            [{"key": "MKL_NUM_THREADS", "value": "1"}]]
        first.close()
        third = PoolRunner(environment_of_worker, 1, 0, shared=pool)
        third.start()  # free again
        third.close()


def test_a_worker_pool_whose_workers_could_not_start_starts_new_ones(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from cageopt.sweep import WorkerPool

    marker = tmp_path / "importable"
    module = tmp_path / "work_importable_later.py"
    module.write_text("import multiprocessing, pathlib\n"
                      f"if multiprocessing.parent_process() and not pathlib.Path({str(marker)!r})"
                      ".exists():\n"
                      "    raise ImportError('not yet')\n"
                      "def work(task):\n"
                      "    return [{'key': 'done'}]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import work_importable_later

    with WorkerPool(workers=1) as pool:
        runner = PoolRunner(work_importable_later.work, 1, 0, shared=pool)
        runner.start()
        with pytest.raises(ProblemError, match="ImportError: not yet"):
            runner.run([{"designs": []}])
        runner.close()
        marker.touch()  # fixed: the next sweep must not repeat the old failure
        runner = PoolRunner(work_importable_later.work, 1, 0, shared=pool)
        runner.start()
        assert [rows for _, rows in runner.run([{"designs": []}])] == [[{"key": "done"}]]
        runner.close()


def test_dask_workers_of_a_sweeps_own_cluster_keep_glibcs_trimming(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Dask's nanny sets MALLOC_TRIM_THRESHOLD_=65536 (15–20 % more time per
    # design, cluster.DASK_WORKER_CONFIG); a sweep's own cluster leaves it
    # out, and keeps the one BLAS thread Dask sets.
    names = ["MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS"]
    for name in names:
        monkeypatch.delenv(name, raising=False)

    def environment(task: dict[str, Any]) -> list[dict[str, Any]]:  # by value to the worker
        return [{"key": name, "value": os.environ.get(name)} for name in task["names"]]

    runner = DaskRunner(environment, retries=0, workers=1)
    [(_, rows)] = list(runner.run([{"names": names}]))
    assert {row["key"]: row["value"] for row in rows} == {"MALLOC_TRIM_THRESHOLD_": None,
                                                          "OMP_NUM_THREADS": "1"}
    assert "MALLOC_TRIM_THRESHOLD_" not in os.environ  # nor left in this process
