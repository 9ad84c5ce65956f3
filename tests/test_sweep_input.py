"""Sweep input refused before any work, each in one line: a negative
seed, a grid above the design cap, a design error (naming its problem file), an
--out folder of another problem, a scheduler address that is not Dask; and
--samples drawing from a list of values."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_checks import main_exit_2

from cageopt.cli import main
from cageopt.errors import ProblemError
from cageopt.problem import load_problem
from cageopt.sweep import MAX_DESIGNS, Span, cluster, sweep
from cageopt.sweep.grid import expand

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE, DISK, MUG = (str(PROBLEMS / f"{n}.toml") for n in ("paper_sphere", "paper_disk", "mug"))


def test_negative_seed_is_refused_before_any_work(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ProblemError) as error:
        sweep(SPHERE, {"object.radius": [0.1]}, seed=-1, out=tmp_path / "api", progress=False)
    assert error.value.field == "seed"
    out = tmp_path / "cli"
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "object.radius=0.1",
                                     "--out", str(out), "--seed", "-1"]))
    assert "--seed" in line and ">= 0" in line
    assert not out.exists() and not (tmp_path / "api").exists()


def test_a_grid_above_the_cap_is_refused_unless_forced(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "huge"
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary",
                                     "object.radius=0.08:0.12:100000000", "--out", str(out)]))
    assert "100,000,000 designs" in line and "--force" in line
    assert not out.exists()
    side = MAX_DESIGNS // 1000 + 1  # 1000 × side > MAX_DESIGNS, never built
    with pytest.raises(ProblemError, match="force=True"):
        sweep(SPHERE, {"object.radius": Span(0.08, 0.12, 1000),
                       "hand.palm_side": Span(0.1, 0.2, side)}, progress=False)


def test_design_errors_name_the_problem_file(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ProblemError) as error:
        sweep(SPHERE, {"object.radius": [0.1, -0.1]}, executor="serial", progress=False)
    assert error.value.source == SPHERE and "design object.radius=-0.1" in str(error.value)
    line = main_exit_2(capsys, main(["sweep", MUG, "--vary", "object.scale=1,-1",
                                     "--out", str(tmp_path / "s"), "--executor", "serial"]))
    assert line.startswith(f"cageopt: error: {MUG}: object.scale")


def test_out_of_another_problem_is_refused_naming_both(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    out = tmp_path / "s"
    common = ["--out", str(out), "--executor", "serial", "--starts", "1", "--quiet"]
    assert main(["sweep", SPHERE, "--vary", "object.radius=0.1", *common]) == 0
    capsys.readouterr()
    parts = sorted(out.iterdir())
    line = main_exit_2(capsys, main(["sweep", DISK, "--vary", "object.radius=0.1", *common]))
    assert SPHERE in line and DISK in line
    assert sorted(out.iterdir()) == parts  # nothing added
    # The same problem again resumes (and another grid of it may share the folder).
    assert main(["sweep", SPHERE, "--vary", "object.radius=0.1,0.11", *common]) == 0


def test_samples_of_a_value_list_are_drawn_from_it(tmp_path: Path) -> None:
    problem = load_problem(SPHERE)
    radii, sides = [0.09, 0.1, 0.13], [0.12, 0.15]
    designs = expand(problem, {"object.radius": radii, "hand.palm_side": sides}, {},
                     samples=6, seed=3)
    assert {d.values["object.radius"] for d in designs} <= set(radii)
    assert {d.values["hand.palm_side"] for d in designs} <= set(sides)
    spanned = expand(problem, {"object.radius": Span(0.09, 0.13, 2),
                               "hand.palm_side": sides}, {}, samples=6, seed=3)
    inside = [d.values["object.radius"] for d in spanned]
    assert all(0.09 <= r <= 0.13 for r in inside) and len(set(inside)) == 6  # continuous


def test_cli_samples_of_a_value_list(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import pandas as pd

    out = tmp_path / "sampled"
    assert main(["sweep", SPHERE, "--vary", "object.radius=0.09,0.1,0.13", "--vary",
                 "hand.palm_side=0.12:0.16:2", "--samples", "3", "--out", str(out),
                 "--executor", "serial", "--starts", "1", "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["errors"] == 0
    frame = pd.read_parquet(out)
    assert set(frame["object.radius"]) <= {0.09, 0.1, 0.13}


@pytest.fixture
def not_dask() -> Iterator[tuple[str, str]]:
    """Two plain TCP servers on 127.0.0.1: one answers HTTP-like bytes, one never speaks."""
    servers, threads, stop = [], [], threading.Event()

    def serve(server: socket.socket, reply: bytes) -> None:
        server.settimeout(0.1)
        held = []
        while not stop.is_set():
            try:
                connection, _ = server.accept()
            except TimeoutError:
                continue
            if reply:
                connection.sendall(reply)
            held.append(connection)  # kept open, silent
        for connection in held:
            connection.close()

    addresses = []
    for reply in (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 20, b""):
        server = socket.create_server(("127.0.0.1", 0))
        servers.append(server)
        threads.append(threading.Thread(target=serve, args=(server, reply), daemon=True))
        threads[-1].start()
        addresses.append(f"tcp://127.0.0.1:{server.getsockname()[1]}")
    yield addresses[0], addresses[1]
    stop.set()
    for thread in threads:
        thread.join()
    for server in servers:
        server.close()


def test_a_scheduler_that_is_not_dask_is_one_line(not_dask: tuple[str, str], tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    chatty, silent = not_dask
    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT", 1.0)
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "object.radius=0.1",
                                     "--out", str(tmp_path / "a"), "--scheduler", chatty,
                                     "--quiet"]))
    assert "not as a Dask scheduler" in line and chatty in line
    line = main_exit_2(capsys, main(["sweep", SPHERE, "--vary", "object.radius=0.1",
                                     "--out", str(tmp_path / "b"), "--scheduler", silent,
                                     "--quiet"]))
    assert "within 1 s" in line and silent in line
    # Refused before anything is written: neither --out folder exists.
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_the_checking_phase_reports_progress() -> None:
    from cageopt.sweep.grid import CHECKED_EVERY

    told: list[int] = []
    count = CHECKED_EVERY + 44  # one full report, then the rest
    designs = expand(load_problem(SPHERE), {"object.radius": Span(0.08, 0.12, count)}, {},
                     checked=told.append)
    assert len(designs) == count and told == [CHECKED_EVERY, 44]
