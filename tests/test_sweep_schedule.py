"""How a sweep cuts its designs into chunks and starts its pool workers."""

from __future__ import annotations

import os
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cageopt.sweep_executors as sweep_executors
from cageopt.sweep import TAIL_CHUNK, _tasks
from cageopt.sweep_executors import PoolRunner
from cageopt.sweep_grid import Design


def fake_designs(structures: list[int]) -> list[Design]:
    """One design per entry, of structure ("sphere", N, 3) with N the entry."""
    return [Design(index=k, key=f"{k:016x}", values={"k": k}, problem={},
                   structure=("sphere", fingers, 3), unit=(0.0,))
            for k, fingers in enumerate(structures)]


def chunk_sizes(designs: list[Design], chunk_size: int) -> list[int]:
    return [len(task["designs"]) for task in _tasks(designs, {}, chunk_size, retries=0)]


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
    tasks = _tasks(designs, {}, chunk_size, retries=0)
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
    assert sweep_executors.WORKER_ENVIRONMENT["OPENBLAS_NUM_THREADS"] == "1"
