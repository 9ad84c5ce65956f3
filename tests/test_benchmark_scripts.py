"""How every benchmark script stops (benchmarks/_common.run): a real Ctrl-C
(SIGINT to the running script) exits 130 and writes the results measured so
far with ``complete: false``, never counting the measurement it cut short; a
missing optional dependency is one line naming the extra, exit 2, nothing
written. The scripts write into a temporary folder (``BENCHMARK_RESULTS``),
never into the committed results."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "benchmarks"
READY = "measuring (Ctrl-C stops it"


def _environment(results: Path) -> dict[str, str]:
    return {**os.environ, "BENCHMARK_RESULTS": str(results), "MPLBACKEND": "Agg",
            "PYTHONPATH": str(ROOT)}


def _interrupt_when_ready(argv: list[str], results: Path, after: float
                          ) -> tuple[int, str, str]:
    """Run ``argv``, wait until it is measuring, send SIGINT ``after`` s later."""
    with _started(argv, results) as process:
        assert process.stderr is not None
        first = process.stderr.readline()  # run() prints it once its handler is in place
        assert READY in first, first
        time.sleep(after)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=120)
    return process.returncode, out, first + err


@contextlib.contextmanager
def _started(argv: list[str], results: Path) -> Iterator[subprocess.Popen[str]]:
    """The running script; killed if the test fails before it ends."""
    process = subprocess.Popen(argv, cwd=ROOT, env=_environment(results), text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        yield process
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()


def test_sigint_exits_130_and_keeps_only_finished_measurements(tmp_path: Path) -> None:
    # 2,000 syntheses of the paper's sphere: the signal lands inside one of them
    # (synthesize catches Ctrl-C and returns what it has) or between two.
    code, out, err = _interrupt_when_ready(
        [sys.executable, str(BENCHMARKS / "synthesis_benchmark.py"), "--repeats", "1000"],
        tmp_path, after=1.5)
    assert code == 130, err
    assert "Traceback" not in err, err
    assert "interrupted" in err.splitlines()[-1] and "complete: false" in err, err
    assert "table synthesis" not in out  # no tables from an interrupted run
    data = json.loads((tmp_path / "synthesis.json").read_text())
    assert data["complete"] is False
    assert data["rows"] == []  # the sphere's repeats never finished: no row from them
    assert data["cpu"] and data["date"] and data["command"].startswith(
        "python benchmarks/synthesis_benchmark.py --repeats 1000")


def test_sigint_keeps_the_rows_finished_before_it(tmp_path: Path) -> None:
    # The first row (the optimiser's disk cage, proven in about a second) is
    # kept; the paper's disk θ̄ (several seconds of proof) is cut short.
    with _started([sys.executable, str(BENCHMARKS / "disk_proof_table.py")],
                  tmp_path) as process:
        assert process.stderr is not None
        assert READY in process.stderr.readline()
        finished = process.stderr.readline()
        assert "optimiser's cage" in finished and "proven" in finished, finished
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    data = json.loads((tmp_path / "disk_proof.json").read_text())
    assert data["complete"] is False
    assert [row["status"] for row in data["rows"]] == ["proven"]


@pytest.mark.parametrize(("script", "module", "extra"), [
    ("optimiser_vs_rrt.py", "ompl", "bench"), ("shake_table.py", "mujoco", "sim")])
def test_a_missing_extra_is_one_line_naming_it(script: str, module: str, extra: str,
                                               tmp_path: Path) -> None:
    # The module is hidden from the import system, installed or not.
    launcher = (f"import runpy, sys; sys.modules[{module!r}] = None; "
                f"sys.path.insert(0, {str(BENCHMARKS)!r}); "
                f"sys.argv = [{str(BENCHMARKS / script)!r}]; "
                f"runpy.run_path(sys.argv[0], run_name='__main__')")
    run = subprocess.run([sys.executable, "-c", launcher], cwd=ROOT, text=True,
                         env=_environment(tmp_path), capture_output=True, timeout=120)
    assert run.returncode == 2, run.stderr
    assert run.stderr.count("\n") == 1, run.stderr
    assert f"(the {extra} extra)" in run.stderr
    assert f"pip install -e '.[{extra}]' -c requirements/lock.txt" in run.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_one_problems_shake_rows_replace_only_its_own(tmp_path: Path) -> None:
    """``shake_table.py --problem disk`` keeps the sphere's and the ring's rows of
    the results file as they were and puts the disk's new steps between them,
    in their order."""
    sys.path.insert(0, str(BENCHMARKS))
    import shake_table

    def step(problem: str, s: float, verify: str) -> dict[str, object]:
        return {"problem": problem, "source": "paper", "s": s, "verify": verify}

    old = [step("sphere", 1.0, "caged"), step("disk", 1.0, "caged"),
           step("disk", 0.95, "unknown"), step("ring", 1.0, "caged"), step("ring", 0.9, "escapes")]
    path = tmp_path / "shake_table.json"
    path.write_text(json.dumps({"date": "2026-12-01", "command": "python x", "rows": old}))
    kept, origin = shake_table.kept_rows(path, "disk")
    assert kept == [old[0], old[3], old[4]]
    assert origin == {"problems": ["ring", "sphere"], "date": "2026-12-01",
                      "command": "python x"}
    new = [step("disk", 1.0, "caged"), step("disk", 0.95, "caged"), step("disk", 0.9, "escapes")]
    assert shake_table.merged(new, kept) == [old[0], *new, old[3], old[4]]
    assert shake_table.kept_rows(tmp_path / "missing.json", "disk") == ([], {})


def test_the_proof_memo_hits_across_deadlines_and_keeps_no_timed_out_proof(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Inside a synthesis every proof's budget carries a new deadline (a clock
    reading): the memo must still answer the same (problem, θ̄, pose, cells)
    from its first proof, and must not keep a proof its deadline ended."""
    sys.path.insert(0, str(BENCHMARKS))
    from types import SimpleNamespace

    from _common import disk_proofs_memoised

    import cageopt.certificate as certificate
    from cageopt.proofs import Budget
    from cageopt.proofs.result import Reason

    proofs: list[Budget] = []
    reason = {"now": None}

    def proven(problem, theta, pose, prove, budget):  # type: ignore[no-untyped-def]
        proofs.append(budget)
        return "caged", SimpleNamespace(reason=reason["now"])

    monkeypatch.setattr(certificate, "_disk_verdict", proven)
    problem = SimpleNamespace(name="p")
    pose = SimpleNamespace(position=np.zeros(3), quaternion=np.array([1.0, 0, 0, 0]))
    memo: dict[tuple[object, ...], object] = {}

    def prove(theta: float, cells: int, deadline: float) -> None:
        certificate._disk_verdict(problem, [theta], pose, True,
                                  Budget(cells=cells, deadline=deadline))

    with disk_proofs_memoised(memo):
        prove(0.5, 9, 1.0)
        prove(0.5, 9, 2.0)
        assert len(proofs) == 1
        prove(0.5, 10, 3.0)
        assert len(proofs) == 2  # other cells: another proof
        reason["now"] = Reason.TIME
        prove(0.6, 9, 4.0)
        prove(0.6, 9, 5.0)
        assert len(proofs) == 4  # ended by its deadline: proven again
    assert certificate._disk_verdict is proven


def test_the_cells_memo_hits_across_deadlines_and_keeps_no_timed_out_cells(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The same for the cells after an undecided flood."""
    sys.path.insert(0, str(BENCHMARKS))
    from types import SimpleNamespace

    from _common import disk_proofs_memoised

    import cageopt.certificate as certificate
    from cageopt.proofs import Budget
    from cageopt.proofs.result import Reason, Verdict

    runs: list[Budget] = []
    reason = {"now": None}

    def cells(problem, theta, pose, flood, budget):  # type: ignore[no-untyped-def]
        runs.append(budget)
        return SimpleNamespace(reason=reason["now"])

    monkeypatch.setattr(certificate, "_cells_after", cells)
    problem = SimpleNamespace(name="p")
    pose = SimpleNamespace(position=np.zeros(3), quaternion=np.array([1.0, 0, 0, 0]))
    flood = SimpleNamespace(verdict=Verdict.UNKNOWN, reason=Reason.BUDGET)

    def after(deadline: float) -> None:
        certificate._cells_after(problem, [0.5], pose, flood, Budget(cells=9, deadline=deadline))

    with disk_proofs_memoised({}):
        after(1.0)
        after(2.0)
        assert len(runs) == 1
        reason["now"] = Reason.TIME
        flood = SimpleNamespace(verdict=Verdict.UNKNOWN, reason=Reason.TIME)
        after(3.0)
        after(4.0)
        assert len(runs) == 3  # ended by its deadline: run again
    assert certificate._cells_after is cells
