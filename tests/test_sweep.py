"""Design sweeps: rows equal to single syntheses, resume, failures, executors, the grid."""

from __future__ import annotations

import itertools
import math
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cageopt.sweep.executors as sweep_executors
import cageopt.sweep.run as sweep_module
from cageopt.errors import ProblemError
from cageopt.problem import load_problem, problem_from_dict
from cageopt.sweep import sweep
from cageopt.sweep.grid import Span, expand, neighbour_order
from cageopt.sweep.store import read_sweep
from cageopt.synthesis import synthesize

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"
SPHERE = PROBLEMS / "paper_sphere.toml"
GRID = {"hand.palm_side": np.linspace(0.08, 0.20, 5), "object.radius": np.linspace(0.05, 0.15, 5)}
# The corners and centre lines of GRID: the paper's design and the too-small sphere.
PALMS = [0.08, 0.14, 0.20]  # [m], = linspace(0.08, 0.20, 3)
RADII = [0.05, 0.1, 0.15]  # [m]
COARSE = {"hand.palm_side": np.linspace(0.08, 0.20, 3),
          "object.radius": np.linspace(0.05, 0.15, 3)}
FAST = {"starts": 2, "warm_starts": 1, "progress": False}  # small budgets, same on both sides


def sphere_file() -> dict[str, Any]:
    with SPHERE.open("rb") as handle:
        return tomllib.load(handle)


def paper_design(palm_side: float, radius: float) -> Any:
    """The paper's sphere problem with another palm and radius, built by hand."""
    data = sphere_file()
    data["hand"]["palm_side"] = palm_side
    data["object"]["radius"] = radius
    return problem_from_dict(data, name="reference")


def stored_keys(out: Path) -> list[str]:
    """Keys in the finished part files, read with pyarrow directly."""
    keys: list[str] = []
    for part in sorted(out.glob("part-*.parquet")):
        keys.extend(pq.read_table(part, columns=["key"]).column("key").to_pylist())
    return keys


def test_3x3_sweep_equals_synthesize_design_by_design() -> None:
    frame = sweep(load_problem(SPHERE), COARSE, executor="serial", **FAST)
    assert len(frame) == 9
    for _, row in frame.iterrows():
        palm, radius = row["hand.palm_side"], row["object.radius"]
        assert min(abs(palm - p) for p in PALMS) < 1e-12
        assert min(abs(radius - r) for r in RADII) < 1e-12
        alone = synthesize(paper_design(palm, radius), starts=2)
        assert row["status"] == alone.status.value, (palm, radius)
        if alone.caged:
            assert abs(row["margin"] - alone.margin) <= 1e-6, (palm, radius)
            assert row["margin"] > 0
            # The row's θ̄ really cages this design (checked by the certificate).
            from cageopt.certificate import certify
            assert certify(paper_design(palm, radius), np.array(row["theta"])).caged
        else:
            assert isinstance(row["reason"], str) and row["reason"]
    # The paper's own design (palm 0.1412 ≈ 0.14, r = 0.1) is caged.
    assert frame[(np.isclose(frame["hand.palm_side"], 0.14))
                 & (np.isclose(frame["object.radius"], 0.1))]["caged"].all()
    # A sphere of radius 0.05 m is too small for a palm of side 0.20 m: the
    # joint-0 distance 2 R_p sin(π/N) = 0.20 > 2r already violates eq. (12).
    small = frame[np.isclose(frame["hand.palm_side"], 0.20) & np.isclose(frame["object.radius"],
                                                                            0.05)]
    assert small["status"].tolist() == ["no_cage"]


def test_interrupted_sweep_resumes_with_only_the_missing_designs(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "sweep.parquet"
    chunks_done = []

    def stop_after_two(done: int, total: int) -> None:
        chunks_done.append(done)
        if len(chunks_done) == 2:
            raise KeyboardInterrupt

    problem = load_problem(SPHERE)
    options = {"executor": "serial", "out": out, "chunk_size": 5, "starts": 1,
               "warm_starts": 1}
    with pytest.raises(KeyboardInterrupt):
        sweep(problem, GRID, progress=stop_after_two, **options)
    kept = stored_keys(out)
    assert len(kept) == 10 == len(set(kept))
    assert list(out.glob(".*")) == []  # no half-written file

    solved: list[tuple[float, float]] = []
    real = sweep_module.synthesize

    def counting(problem: Any, **kwargs: Any) -> Any:
        side = 2 * problem.hand.palm_radius * math.sin(math.pi / 4)
        solved.append((round(side, 9), round(problem.object.radius, 9)))
        return real(problem, **kwargs)

    monkeypatch.setattr(sweep_module, "synthesize", counting)
    frame = sweep(problem, GRID, progress=False, **options)
    assert len(frame) == 25 and frame["key"].is_unique
    kept_designs = {(round(r["hand.palm_side"], 9), round(r["object.radius"], 9))
                    for _, r in frame[frame["key"].isin(kept)].iterrows()}
    assert len(kept_designs) == 10
    assert kept_designs.isdisjoint(solved)  # nothing finished is solved again
    assert len(set(solved)) == 15  # every missing design is
    assert len(stored_keys(out)) == 25

    solved.clear()  # a third run has nothing left to do
    again = sweep(problem, GRID, progress=False, **options)
    assert solved == [] and again["margin"].equals(frame["margin"])


def raise_at_radius_0_1(monkeypatch: pytest.MonkeyPatch, error: Exception) -> list[int]:
    """Make the sweep's synthesize raise ``error`` for the r = 0.1 design; the
    returned list grows by one per call that raised."""
    calls: list[int] = []
    real = sweep_module.synthesize

    def failing(problem: Any, **kwargs: Any) -> Any:
        if abs(problem.object.radius - 0.1) < 1e-12:
            calls.append(1)
            raise error
        return real(problem, **kwargs)

    monkeypatch.setattr(sweep_module, "synthesize", failing)
    return calls


def test_a_failing_design_is_retried_then_recorded(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = raise_at_radius_0_1(monkeypatch, RuntimeError("IPOPT exploded\nsecond line"))
    grid = {"object.radius": [0.09, 0.1, 0.11]}
    frame = sweep(load_problem(SPHERE), grid, executor="serial", retries=2, **FAST)
    assert frame["object.radius"].tolist() == [0.09, 0.1, 0.11]
    assert frame["status"].tolist() == ["caged", "error", "caged"]
    failed = frame.iloc[1]
    assert failed["error"] == "RuntimeError: IPOPT exploded second line"
    assert failed["attempts"] == 3 and len(calls) == 3 and math.isnan(failed["margin"])


def test_a_rerun_replaces_the_error_rows_it_solves_again(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out, grid = tmp_path / "out", {"object.radius": [0.09, 0.1, 0.11]}
    with monkeypatch.context() as patch:
        raise_at_radius_0_1(patch, RuntimeError("flaky"))
        first = sweep(SPHERE, grid, executor="serial", out=out, retries=0, **FAST)
    assert first["status"].tolist() == ["caged", "error", "caged"]
    again = sweep(SPHERE, grid, executor="serial", out=out, **FAST)
    assert again["status"].tolist() == ["caged"] * 3  # the new row, not the stored error
    assert again.attrs["computed"] == 1 and again.attrs["reused"] == 2
    assert read_sweep(out)["status"].tolist() == ["caged"] * 3


@pytest.mark.skipif("fork" not in __import__("multiprocessing").get_all_start_methods(),
                    reason="needs fork to pass the patched solver to the workers")
def test_a_killed_worker_is_rerun_and_a_repeated_killer_recorded(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = sweep_module.synthesize
    marker = tmp_path / "killed-once"

    def killer(problem: Any, **kwargs: Any) -> Any:
        radius = problem.object.radius
        if abs(radius - 0.1) < 1e-12 and not marker.exists():
            marker.touch()
            os._exit(3)  # the worker process dies mid-chunk
        if abs(radius - 0.12) < 1e-12:
            os._exit(4)  # every time
        return real(problem, **kwargs)

    monkeypatch.setattr(sweep_executors, "POOL_START_METHOD", "fork")
    monkeypatch.setattr(sweep_module, "synthesize", killer)
    grid = {"object.radius": [0.08, 0.09, 0.1, 0.11, 0.12, 0.13]}
    frame = sweep(load_problem(SPHERE), grid, executor="process", workers=2, chunk_size=2,
                  retries=1, out=tmp_path / "out", **FAST)
    assert marker.exists() and len(frame) == 6
    status = dict(zip(frame["object.radius"], frame["status"], strict=True))
    assert status[0.12] == status[0.13] == "error"  # the killer's chunk
    assert "worker died" in frame[frame["object.radius"] == 0.12]["error"].iloc[0]
    assert all(status[r] == "caged" for r in (0.08, 0.09, 0.1, 0.11))


def test_dask_cluster_gives_the_rows_of_the_process_pool(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    problem = load_problem(SPHERE)
    grid = {"hand.palm_side": [0.11, 0.17], "object.radius": [0.07, 0.1, 0.13]}
    options = {"chunk_size": 2, **FAST}
    pooled = sweep(problem, grid, executor="process", workers=2, **options)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        distributed = sweep(problem, grid, executor=client, out=tmp_path / "dask", **options)
    assert len(pooled) == len(distributed) == 6
    assert pooled["key"].tolist() == distributed["key"].tolist()
    assert pooled["status"].tolist() == distributed["status"].tolist()
    np.testing.assert_allclose(pooled["margin"], distributed["margin"], atol=1e-9)
    for a, b in zip(pooled["theta"], distributed["theta"], strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)
    assert len(read_sweep(tmp_path / "dask")) == 6


# --------------------------------------------------------------------------- the grid


def designs(grid: dict[str, Any], samples: int | None = None) -> list[Any]:
    return expand(load_problem(SPHERE), grid, {"starts": 1}, samples=samples)


def test_list_fields_take_a_scalar_for_every_element_or_an_index() -> None:
    (everything,) = designs({"hand.link_lengths": [0.09]})
    assert everything.problem["hand"]["link_lengths"] == [0.09, 0.09, 0.09]
    (first,) = designs({"hand.link_lengths[0]": [0.07]})
    assert first.problem["hand"]["link_lengths"] == [0.07, 0.1, 0.1]
    (upper,) = designs({"hand.joint_limits": [2.0]})
    assert upper.problem["hand"]["joint_limits"] == [[0.0, 2.0]] * 3
    # Two links: the joint limits and the start follow L.
    (short,) = designs({"hand.link_lengths": [[0.15, 0.15]]})
    assert short.structure == ("sphere", 4, 2)
    assert short.problem["hand"]["joint_limits"] == [[0.0, 1.5708]] * 2
    assert short.problem["start"]["theta"] == [0.0, 0.0]


def test_varying_the_finger_count_groups_designs_by_structure() -> None:
    ordered = neighbour_order(designs({"hand.fingers": [3, 4, 5], "object.radius": [0.1, 0.12]}))
    structures = [d.structure for d in ordered]
    assert structures == sorted(structures)
    assert {s[1] for s in structures} == {3, 4, 5}


@pytest.mark.parametrize(("grid", "field"), [
    ({"hand.palm_sid": [0.1]}, "hand.palm_sid"),
    ({"object.outer_diameter": [0.3]}, "object.outer_diameter"),  # a sphere has no such field
    ({"hand.fingers": [3.5]}, "hand.fingers"),
    ({"object.radius": []}, "object.radius"),
    ({"object.radius": ["big"]}, "object.radius"),
    ({"object.radius": [-0.1]}, "object.radius"),
    ({"hand.link_lengths[3]": [0.1]}, "hand.link_lengths[3]"),
    ({"object.radius": [[0.1, 0.2]]}, "object.radius"),
])
def test_bad_fields_and_values_name_the_field(grid: dict[str, Any], field: str) -> None:
    with pytest.raises(ProblemError) as raised:
        designs(grid)
    assert raised.value.field == field
    assert "\n" not in str(raised.value)


def test_keys_are_stable_and_depend_on_the_settings() -> None:
    problem = load_problem(SPHERE)
    first = expand(problem, {"object.radius": [0.1, 0.11]}, {"starts": 1})
    again = expand(problem, {"object.radius": np.array([0.1, 0.11])}, {"starts": 1})
    other = expand(problem, {"object.radius": [0.1, 0.11]}, {"starts": 2})
    assert [d.key for d in first] == [d.key for d in again]
    assert {d.key for d in first}.isdisjoint(d.key for d in other)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 4), min_size=1, max_size=3))
def test_a_grid_is_walked_one_step_at_a_time(sizes: list[int]) -> None:
    grid = {"object.radius": np.linspace(0.08, 0.12, sizes[0])}
    if len(sizes) > 1:
        grid["hand.palm_side"] = np.linspace(0.10, 0.14, sizes[1])
    if len(sizes) > 2:
        grid["hand.finger_radius"] = np.linspace(0.005, 0.01, sizes[2])
    ordered = neighbour_order(designs(grid))
    assert len(ordered) == math.prod(sizes)
    steps = [np.array(a.unit) - np.array(b.unit) for a, b in itertools.pairwise(ordered)]
    spacing = np.array([1 / (n - 1) if n > 1 else 1.0 for n in sizes])
    for step in steps:  # exactly one field moves, by one grid step
        moved = np.abs(step) > 1e-12
        assert moved.sum() == 1
        assert np.allclose(np.abs(step[moved]), spacing[moved])


@settings(max_examples=10, deadline=None)
@given(st.integers(2, 40), st.integers(0, 1000))
def test_samples_are_a_latin_hypercube_over_the_ranges(count: int, seed: int) -> None:
    grid = {"object.radius": Span(0.05, 0.15, 2), "hand.palm_side": Span(0.08, 0.20, 2)}
    sampled = expand(load_problem(SPHERE), grid, {}, samples=count, seed=seed)
    assert len(sampled) == count
    radii = np.array([d.values["object.radius"] for d in sampled])
    sides = np.array([d.values["hand.palm_side"] for d in sampled])
    assert radii.min() >= 0.05 and radii.max() <= 0.15
    for values, (low, high) in ((radii, (0.05, 0.15)), (sides, (0.08, 0.20))):
        bins = np.floor((values - low) / (high - low) * count).astype(int)
        assert sorted(bins.tolist()) == list(range(count))  # one sample per stratum


def test_sweep_refuses_bad_settings() -> None:
    with pytest.raises(ProblemError, match="executor"):
        sweep(SPHERE, {"object.radius": [0.1]}, executor="cloud", progress=False)
    with pytest.raises(ProblemError, match="starts"):
        sweep(SPHERE, {"object.radius": [0.1]}, starts=0, progress=False)
    with pytest.raises(ProblemError, match="samples"):
        sweep(SPHERE, {"object.radius": [0.1]}, samples=0, progress=False)


def test_half_written_parts_are_invisible(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "s"
    sweep(SPHERE, {"object.radius": [0.1]}, executor="serial", out=out, **FAST)
    (out / ".part-99999999999999999999-1-deadbeef.parquet.tmp").write_bytes(b"PAR1 garbage")
    assert len(read_sweep(out)) == 1
    assert len(pd.read_parquet(out)) == 1


def test_importing_cageopt_and_the_sweep_needs_no_plotting_or_dataframes() -> None:
    import subprocess
    import sys

    code = ("import sys, cageopt, cageopt.sweep, cageopt.cli.sweep, cageopt.viz; "
            "heavy = {'matplotlib', 'pandas', 'pyarrow', 'distributed', 'tqdm'}; "
            "print(sorted(heavy & set(sys.modules)))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, timeout=120)
    assert result.stdout.strip() == "[]"


def test_progress_bar_shows_rate_and_eta(capsys: pytest.CaptureFixture[str]) -> None:
    sweep(SPHERE, {"object.radius": [0.1, 0.11]}, executor="serial", starts=1,
          chunk_size=1, progress=True)
    err = capsys.readouterr().err
    assert "2/2" in err and ("design/s" in err or "s/design" in err)
    assert "<" in err  # tqdm's elapsed<remaining


# --------------------------------------------------------------------------- edge cases


@pytest.mark.parametrize(("grid", "second", "first"), [
    ({"hand.palm_side": [0.12, 0.14], "hand.palm_circumradius": [0.09, 0.1]},
     "hand.palm_circumradius", "hand.palm_side"),
    ({"hand.palm_length": [0.2], "hand.palm_side": [0.12]}, "hand.palm_side",
     "hand.palm_length"),
    ({"hand.link_lengths": [0.09, 0.1], "hand.link_lengths[0]": [0.08]},
     "hand.link_lengths[0]", "hand.link_lengths"),
    ({"hand.joint_limits[0][1]": [1.2], "hand.joint_limits[0]": [[0.0, 1.4]]},
     "hand.joint_limits[0]", "hand.joint_limits[0][1]"),
])
def test_fields_writing_one_entry_are_refused(grid: dict[str, Any], second: str,
                                             first: str) -> None:
    # Applied together one value would overwrite the other: rows labelled by a
    # value the design does not have, and designs merged.
    with pytest.raises(ProblemError) as raised:
        designs(grid)
    assert raised.value.field == second and first in raised.value.reason
    assert "\n" not in str(raised.value)


def test_every_grid_point_is_a_design_labelled_by_its_own_values() -> None:
    grid = {"hand.palm_side": [0.12, 0.14], "hand.link_lengths[0]": [0.08, 0.09],
            "hand.link_lengths[2]": [0.1, 0.11]}
    made = designs(grid)
    assert len(made) == 8 and len({d.key for d in made}) == 8
    for design in made:
        hand = design.problem["hand"]
        assert hand["palm_side"] == design.values["hand.palm_side"]
        assert hand["link_lengths"] == [design.values["hand.link_lengths[0]"], 0.1,
                                        design.values["hand.link_lengths[2]"]]


@pytest.mark.parametrize(("grid", "samples", "field"), [
    ({"object.radius": [0.1, 0.11, 0.1]}, None, "grid"),  # a repeated value
    ({"hand.link_lengths": [[0.09, 0.1, 0.1], [0.09, 0.1, 0.1]]}, None, "grid"),  # twice
    ({"hand.fingers": [3, 4]}, 5, "samples"),  # 5 samples of 2 designs
])
def test_grid_points_making_one_problem_are_refused_not_dropped(
        grid: dict[str, Any], samples: int | None, field: str) -> None:
    with pytest.raises(ProblemError) as raised:
        designs(grid, samples)
    assert raised.value.field == field and "same problem" in raised.value.reason


def test_designs_the_optimiser_cannot_solve_are_refused_up_front(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def never(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("nothing should be solved")

    monkeypatch.setattr(sweep_module, "synthesize", never)
    # One tilted disk among upright ones: refused, naming its design.
    tilt = [math.cos(0.3), math.sin(0.3), 0.0, 0.0]  # 0.6 rad about x
    with pytest.raises(ProblemError) as raised:
        sweep(PROBLEMS / "paper_disk.toml", {"object.quaternion": [[1.0, 0, 0, 0], tilt]},
              executor="serial", progress=False)
    assert raised.value.field == "object.quaternion" and "design" in raised.value.reason


def test_a_deterministic_error_is_recorded_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from cageopt.errors import UnsupportedProblemError

    calls = raise_at_radius_0_1(monkeypatch, UnsupportedProblemError("object.radius: not this one"))
    frame = sweep(load_problem(SPHERE), {"object.radius": [0.09, 0.1]}, executor="serial",
                  retries=2, **FAST)
    assert frame["status"].tolist() == ["caged", "error"]
    assert frame.iloc[1]["attempts"] == 1 and len(calls) == 1
    assert frame.iloc[1]["error"] == "UnsupportedProblemError: object.radius: not this one"


@pytest.mark.parametrize("address", ["garbage", "tcp://"])
def test_a_malformed_scheduler_address_is_a_problem_error(address: str) -> None:
    with pytest.raises(ProblemError) as raised:
        sweep(SPHERE, {"object.radius": [0.1]}, executor=f"dask://{address}", progress=False)
    assert raised.value.field == "scheduler" and "\n" not in str(raised.value)


def test_pool_workers_exit_when_the_sweep_process_is_gone() -> None:
    # The watchdog alone (no pool): a process running _init_worker with a
    # sweep PID that does not exist any more exits by itself within moments.
    import subprocess
    import sys

    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    code = (f"import time, cageopt.sweep.executors as s; s._init_worker({gone}); time.sleep(30); "
            "print('still here')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=25, check=False)
    assert result.returncode == 70 and "still here" not in result.stdout
