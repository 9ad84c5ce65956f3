"""The provers' clock leaves out the time spent loading and compiling kernels,
so a proof deadline bounds the proof's own work: a machine that compiles the
numba kernels for the first time must reach the verdicts of one that has them
cached."""

from __future__ import annotations

import time

import pytest

from cageopt import kernels
from cageopt.kernels import _TimedFirstCall
from cageopt.proofs.budget import Budget, clock

PAUSE = 0.3


def _slow_first_call() -> _TimedFirstCall:
    calls = []

    def compile_then_run(value: int) -> int:
        if not calls:  # the call that would compile the machine code
            time.sleep(PAUSE)
        calls.append(value)
        return 2 * value

    return _TimedFirstCall(compile_then_run)


def test_a_kernels_first_call_does_not_spend_a_deadline() -> None:
    kernel = _slow_first_call()
    budget = Budget().within(PAUSE / 3)
    before = kernels.paused_seconds()
    assert kernel(4) == 8
    assert kernels.paused_seconds() - before >= PAUSE
    assert not budget.expired()


def test_later_calls_and_other_work_do_spend_it() -> None:
    kernel = _slow_first_call()
    kernel(1)
    paused = kernels.paused_seconds()
    budget = Budget().within(0.05)
    time.sleep(0.1)  # the proof's own work
    assert kernel(2) == 4
    assert kernels.paused_seconds() == paused
    assert budget.expired()


def test_the_clock_runs_with_monotonic_time_otherwise() -> None:
    start_clock, start_wall = clock(), time.monotonic()
    time.sleep(0.05)
    assert abs((clock() - start_clock) - (time.monotonic() - start_wall)) < 0.01


def test_a_kernel_is_loaded_once_and_timed() -> None:
    if not kernels.available():
        pytest.skip("numba is not installed")
    from cageopt.kernels import disk

    first = kernels.kernel("disk", "depth")
    assert kernels.kernel("disk", "depth") is first
    assert isinstance(first, _TimedFirstCall) and first.function is disk.depth
