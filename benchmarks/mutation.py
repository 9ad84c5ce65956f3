"""Mutation testing of the soundness-critical code: mutmut over each module of
:data:`TARGETS`, with that module's relevant tests only.

Each target runs in a scratch copy of the repository (mutmut copies it once
more, into ``mutants/``, and runs the tests there): one mutmut session per row,
so each row's mutants see only its own tests. A mutant is *killed* when a test
fails or the tests run out of time (a timeout counts as a kill: the change did
not go unnoticed), *survived* when they pass, and *equivalent* when it is
listed, with the reason, in ``benchmarks/mutation_equivalent.toml`` (keyed by
function and the mutated line, old → new, which survives moving the code).
A function that no selected test calls leaves its mutants *untested*: they
count as survivors. The score is killed / (mutants − equivalent). Lines that
raise an error, return a failure with its reason, report progress or continue
a message string are not mutated (their wording is not what a proof rests on).

Usage: ``nice -n 10 python benchmarks/mutation.py [--workers 1] [--only PATTERN]
[--minutes M] [--reclassify]`` (``--only``: the targets whose module contains
PATTERN; the others keep their results from the last run; ``--minutes``: stop
then, the mutants not checked yet counted as not run, outside the score;
``--reclassify``: run nothing, count the stored survivors that the equivalent
list now names as equivalent). Writes
``benchmarks/results/mutation.json``; ``python benchmarks/render_docs.py`` then
the table of ``docs/mutation.md``.

When code moves, edit :data:`TARGETS` (module paths, function globs, test
files) and re-run; mutant names change with the module path, equivalents do not.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from _common import RESULTS, ROOT, metadata, write_json


@dataclass(frozen=True)
class Target:
    """One mutmut session: the module to mutate, the tests that guard it (pytest
    paths or node ids, plus options), and the functions of it in scope (globs
    over mutmut's names: ``x_<function>`` and ``xǁ<Class>ǁ<method>``)."""

    module: str
    tests: tuple[str, ...]
    functions: tuple[str, ...] = ("*",)


#: The tests of the disk's centre flood (the proof, its blocked cubes, its walls).
_FLOOD_TESTS = ("tests/test_flood_fast.py", "tests/test_blocked_cubes.py",
                "tests/test_centre_flood_rungs.py",
                "tests/test_disk_proof.py::test_the_flood_does_not_step_through_the_palm")
#: The cell prover's tests that run in seconds (the escape radius of the closed
#: box, ten seconds, guards the bracket: it runs with threshold.py's).
_CELL_TESTS = ("tests/test_cells_outcomes.py", "tests/test_cells_by_hand.py",
               "tests/test_capture_by_hand.py",
               "tests/test_verify_cspace.py", "-k",
               "not ring and not jammed and not lid_box and not thick_box and not bounds_against"
               " and not escape_radius")
#: The clearance bounds' tests (distances, the hand's shape, the object bounds).
_BOUND_TESTS = ("tests/test_distances.py", "tests/test_object_bounds.py",
                "tests/test_path_recheck.py", "tests/test_verify_se3.py",
                "tests/test_verify_cspace.py", "-k",
                "bound or refused or accepted or test_distances",
                "tests/test_disk_proof.py::test_segment_disk"
                "_bounds_bracket_the_sampled_distance")
_SECOND = "tests/test_verify_second.py::test_"

#: The soundness-critical modules and the tests relevant to each.
TARGETS: tuple[Target, ...] = (
    Target("cageopt/certificate.py",
           ("tests/test_certify_paper.py", "tests/test_certificate_by_hand.py",
            "tests/test_disk_cells_after_flood.py", "-k",
            "not automatic_placement and not disk_caged",
            "tests/test_disk_proof.py::test_prove_false_is_unproven_never_caged",
            "tests/test_disk_proof.py::test_counterexample_is_not_caged_by_the_api_and_the"
            "_residuals_still_hold")),
    Target("cageopt/proofs/centre_flood.py",
           (*_FLOOD_TESTS, "tests/test_centre_flood_outcomes.py",
            "tests/test_centre_flood_by_hand.py",
            f"{_SECOND}flood_capture_of_cube_sets",
            f"{_SECOND}disk_counterexample_is_not_proven_by_the_centre_flood")),
    # The cubes are searched compiled once numba is loaded: the test that compares
    # that search with numpy's, cube by cube, guards the numpy path.
    Target("cageopt/proofs/disk_cubes.py",
           (*_FLOOD_TESTS, "tests/test_disk_cubes_by_hand.py",
            "tests/test_kernels.py::test_the_cube_kernel_decides_every_cube_as"
            "_the_numpy_search")),
    # The numpy bounds are the reference the compiled kernels follow: a change
    # to either shows in the tests that compare them, besides the sampled checks.
    Target("cageopt/proofs/disk_depth.py",
           ("tests/test_kernels.py", "tests/test_object_bounds.py", "-k",
            "equal_the_numpy or disk or depth or tolerances", "tests/test_flood_fast.py",
            "tests/test_disk_bodies.py", "tests/test_disk_depth_by_hand.py",
            "tests/test_sub_disk_depth.py",
            "tests/test_disk_proof.py::test_depth_bounds_survive_every_motion_below_them",
            "tests/test_verify_cspace.py::test_cells_blocked_only_by_the_depth_bound_collide"
            "_everywhere")),
    Target("cageopt/proofs/flood.py", (*_FLOOD_TESTS, "tests/test_capture_by_hand.py",
                                        "tests/test_flood_priority.py",
                                        "tests/test_flood_resume.py",
                                        "tests/test_time_budget.py", "tests/test_adaptive.py",
                                        "tests/test_flood_engine.py")),
    Target("cageopt/proofs/cells.py", _CELL_TESTS),
    # The disk's cells run the compiled depth test first: the test that compares
    # them with the numpy bounds guards that path.
    Target("cageopt/proofs/bounds.py",
           ("tests/test_object_bounds.py", "tests/test_object_bounds_by_hand.py",
            "tests/test_verify_cspace.py", "-k",
            "test_object_bounds or blocked_and_free or depth_bound or same_on_both_paths",
            "tests/test_kernels.py::test_the_cells_bounds_of_a_disk_are_the_same_on_both"
            "_paths")),
    Target("cageopt/geometry/distances.py", (*_BOUND_TESTS, "tests/test_distances_by_hand.py")),
    Target("cageopt/geometry/hand_shape.py", _BOUND_TESTS),
    Target("cageopt/proofs/linking.py",
           ("tests/test_linking_by_hand.py",
            "tests/test_verify_se3.py::test_linking_number_matches_gauss_integral",
            *(_SECOND + name for name in (
                "unlinked_ring_is_not_proven_by_linking",
                "linked_ring_with_open_tips_is_not_proven_by_linking",
                "linking_capture_of_a_ring_around_one_finger",
                "linking_capture_of_rings_around_the_tip_gap_and_the_palm",
                "linking_names_why_it_does_not_prove_and_reports_its_numbers")))),
    # The torus' loop argument for any hand of capsules on a palm face (the
    # Shadow hand's tests: they need the test extra's MJCF file).
    Target("cageopt/proofs/serial_linking.py",
           ("tests/test_serial_linking.py", "tests/test_serial_linking_by_hand.py",
            "tests/test_shadow_ring.py")),
    # The sphere's voxel proof: its caged verdicts, and the bracket's escapes
    # (free voxel chains taken without a re-check).
    Target("cageopt/proofs/voxels.py", ("tests/test_voxels.py", "tests/test_voxels_by_hand.py",
                                        "tests/test_verify_sphere.py")),
    # The escape-size bracket and the opening bracket: which sizes and scales
    # they report caged and escaping.
    Target("cageopt/proofs/threshold.py",
           ("tests/test_threshold_bracket.py", "tests/test_threshold_by_hand.py",
            "tests/test_prefer_opening.py", "tests/test_opening_bracket_by_hand.py",
            "tests/test_verify_sphere.py::test_escape_radius_bracket",
            "tests/test_verify_cspace.py::test_sphere_in_a_closed_box_and_its_escape_radius",
            "tests/test_verify_cspace.py::test_resized_objects_keep_their_centre")),
    Target("cageopt/proofs/paths.py", ("tests/test_path_recheck.py",),
           ("x_recheck*", "x_motion*", "x_interpolate*")),
    Target("cageopt/geometry/rotations.py", ("tests/test_path_recheck.py",),
           ("x_slerp*", "x_rotation_angle*")),
)

EQUIVALENT = ROOT / "benchmarks" / "mutation_equivalent.toml"
KILLED = {"killed", "timeout", "segfault"}


def _scratch(target: Target) -> Path:
    """A copy of the repository for one mutmut session, configured for it."""
    where = Path(tempfile.mkdtemp(prefix="cageopt-mutation-"))
    for name in ("cageopt", "tests", "problems"):
        shutil.copytree(ROOT / name, where / name,
                        ignore=shutil.ignore_patterns("__pycache__", ".hypothesis"))
    config = {
        "source_paths": ["cageopt"], "only_mutate": [target.module], "also_copy": ["problems"],
        "pytest_add_cli_args_test_selection": list(target.tests),
        # Random property tests would make kills depend on the draw: one seed.
        "pytest_add_cli_args": ["-p", "no:cacheprovider", "--hypothesis-seed=0"],
        "timeout_multiplier": 1.5, "use_git_change_detection": False,
        # Error messages, failures' reasons and progress lines: their wording is not what
        # the proofs rest on.
        "do_not_mutate_patterns": [r"^\s*raise \w+\(", r"progress(\.\w+)?\(",
                                   r"return (fail|done)\(\"", r"^\s*f?\"[^\"]*\",?$"],
    }
    lines = ['[tool.pytest.ini_options]', 'testpaths = ["tests"]', "", "[tool.mutmut]"]
    lines += [f"{key} = {json.dumps(value)}" for key, value in config.items()]
    (where / "pyproject.toml").write_text("\n".join(lines) + "\n")
    return where


def _statuses(where: Path, target: Target) -> dict[str, str]:
    """Mutant name → mutmut's status, for the target's functions."""
    meta = where / "mutants" / (target.module + ".meta")
    if not meta.exists():
        return {}
    sys.path.insert(0, str(where))
    from mutmut.stats import status_by_exit_code  # the venv's mutmut: its own table

    codes = json.loads(meta.read_text())["exit_code_by_key"]
    return {name: status_by_exit_code[code] for name, code in codes.items()
            if any(fnmatch.fnmatch(name.rsplit(".", 1)[-1], f) for f in target.functions)}


#: Prints {mutant: its diff} for the names on stdin (run in the scratch copy).
_DIFFS = """
import json, sys
from pathlib import Path
from mutmut.mutation.diff_apply import get_diff_for_mutant
module, names = sys.argv[1], sys.stdin.read().split()
print(json.dumps({n: get_diff_for_mutant(n, path=Path(module)) for n in names}))
"""


def _descriptions(where: Path, module: str, names: list[str]) -> dict[str, str]:
    """``function: old line -> new line`` of each mutant (mutmut's diffs)."""
    if not names:
        return {}
    shown = subprocess.run([sys.executable, "-c", _DIFFS, module], cwd=where,
                           input=" ".join(names), capture_output=True, text=True, check=True)
    out = {}
    for name, diff in json.loads(shown.stdout).items():
        lines = diff.splitlines()
        old = [line[1:].strip() for line in lines if line.startswith("-")
               and not line.startswith("---")]
        new = [line[1:].strip() for line in lines if line.startswith("+")
               and not line.startswith("+++")]
        function = re.sub(r"__mutmut_\d+$", "", name.rsplit(".", 1)[-1]).removeprefix("x_")
        out[name] = f"{function}: {' '.join(old)} -> {' '.join(new)}"
    return out


def run_target(target: Target, workers: int, equivalent: dict[str, str], deadline: float
               ) -> dict[str, Any]:
    """One mutmut session (stopped at ``deadline``, a ``time.time()``: the mutants
    it has not checked then are counted as not run, outside the score)."""
    started = time.perf_counter()
    where = _scratch(target)
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": ""}
    dotted = target.module[:-3].replace("/", ".")
    run = subprocess.Popen([sys.executable, "-m", "mutmut", "run", "--max-children", str(workers),
                            *(f"{dotted}.{f}" for f in target.functions)],
                           cwd=where, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, start_new_session=True)
    try:
        left = None if math.isinf(deadline) else max(deadline - time.time(), 1.0)
        output, _ = run.communicate(timeout=left)
    except subprocess.TimeoutExpired:  # out of time: stop mutmut, keep what it checked
        os.killpg(run.pid, signal.SIGINT)
        try:
            output, _ = run.communicate(timeout=20.0)
        except subprocess.TimeoutExpired:  # a worker that ignores Ctrl-C
            os.killpg(run.pid, signal.SIGTERM)
            output, _ = run.communicate()
    statuses = _statuses(where, target)
    counts = dict.fromkeys(("killed", "survived", "equivalent", "timeouts", "untested",
                            "not_run"), 0)
    survivors = []
    described = _descriptions(where, target.module, [n for n, status in statuses.items()
                                                     if status not in ("killed", "not checked")])
    timed_out = []
    for name, status in sorted(statuses.items()):
        if status == "not checked":
            counts["not_run"] += 1
            continue
        if status in KILLED:
            counts["killed"] += 1
            if status != "killed":
                counts["timeouts"] += 1
                timed_out.append({"mutant": name, "status": status, "change": described[name]})
            continue
        description = described[name]
        if description in equivalent:
            counts["equivalent"] += 1
            continue
        counts["survived"] += 1
        counts["untested"] += status == "no tests"
        survivors.append({"mutant": name, "status": status, "change": description})
    total = len(statuses)
    denominator = total - counts["equivalent"] - counts["not_run"]
    shutil.rmtree(where, ignore_errors=True)
    return {"module": target.module, "functions": list(target.functions),
            "tests": list(target.tests), "workers": workers,
            "mutants": total, **counts,
            "score": counts["killed"] / denominator if denominator else None,
            "time_s": time.perf_counter() - started, "survivors": survivors,
            "timed_out": timed_out,
            "mutmut_exit": run.returncode,
            "mutmut_tail": output[-400:] if run.returncode else ""}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--only", default="", help="run the targets whose module contains it")
    parser.add_argument("--minutes", type=float, default=math.inf,
                        help="stop after this long; unchecked mutants count as not run")
    parser.add_argument("--reclassify", action="store_true",
                        help="run nothing: count the stored survivors now listed as equivalent")
    args = parser.parse_args()
    equivalent = tomllib.loads(EQUIVALENT.read_text())["equivalent"] if EQUIVALENT.exists() \
        else {}
    path = RESULTS / "mutation.json"
    previous = json.loads(path.read_text()) if path.exists() else {"targets": []}
    if args.reclassify:
        kept = _stored(previous)
        for result in kept.values():
            _reclassify(result, equivalent)
        _write(kept, previous.get("run_time_s", 0.0), previous.get("full_run"),
               {key: previous[key] for key in RUN_KEYS if key in previous})
        return
    started, started_at = time.perf_counter(), time.time()
    load = round(os.getloadavg()[0], 2)
    ran: dict[tuple[str, tuple[str, ...]], Any] = {}
    for target in TARGETS:
        if args.only not in target.module:
            continue
        result = run_target(target, args.workers, equivalent, started_at + 60.0 * args.minutes)
        ran[(target.module, target.functions)] = result
        # Read the file again: a run of other targets may have written it meanwhile.
        kept = {**_stored(json.loads(path.read_text()) if path.exists() else {}), **ran}
        print(f"{target.module} {','.join(target.functions)}: "
              f"{result['killed']}/{result['mutants']} killed, {result['survived']} survived, "
              f"{result['equivalent']} equivalent, {result['time_s']:.0f} s",
              file=sys.stderr, flush=True)
        elapsed = time.perf_counter() - started
        # The script's own time is that of a run of every target; a run of some keeps it.
        full = previous.get("full_run") if args.only else {
            "time_s": elapsed, "workers": args.workers, "date": time.strftime("%Y-%m-%d"),
            "load_1min_start": load, "targets": len(ran), "of": len(TARGETS)}
        _write(kept, elapsed, full)


def _stored(results: dict[str, Any]) -> dict[tuple[str, tuple[str, ...]], Any]:
    """The measured targets of a results file, by (module, functions)."""
    return {(t["module"], tuple(t["functions"])): t for t in results.get("targets", [])}


def _reclassify(result: dict[str, Any], equivalent: dict[str, str]) -> None:
    """Move the stored survivors whose change is now listed as equivalent (the
    equivalent list grew since the run) and recompute the score."""
    moved = [s for s in result["survivors"] if s["change"] in equivalent]
    if not moved:
        return
    result["survivors"] = [s for s in result["survivors"] if s["change"] not in equivalent]
    result["equivalent"] += len(moved)
    result["survived"] -= len(moved)
    result["untested"] -= sum(s["status"] == "no tests" for s in moved)
    denominator = result["mutants"] - result["equivalent"] - result["not_run"]
    result["score"] = result["killed"] / denominator if denominator else None


#: What describes the run itself, kept when a recount rewrites the file.
RUN_KEYS = ("command", "date", "load_1min_start")


def _write(kept: dict[tuple[str, tuple[str, ...]], Any], elapsed: float,
           full_run: dict[str, Any] | None, run: dict[str, Any] | None = None) -> None:
    """benchmarks/results/mutation.json, the targets in :data:`TARGETS`' order
    (after each target: an interrupted run keeps what it measured); ``full_run``:
    the last run of every target (its time, workers, day and load); ``run``: the
    run's :data:`RUN_KEYS`, when this only recounts it."""
    order = [(t.module, t.functions) for t in TARGETS]
    measured = [kept[key] for key in order if key in kept]
    payload = {
        **metadata(sys.argv[1:]), **(run or {}),
        # Cut short: some mutant was not checked before the deadline.
        "complete": not any(result["not_run"] for result in measured),
        "not_measured": [module for module, functions in order
                         if (module, functions) not in kept],
        "tool": "mutmut " + _mutmut_version(),
        "time_s": sum(kept[key]["time_s"] for key in order if key in kept),
        "run_time_s": elapsed,
        "full_run": full_run,
        "targets": measured,
    }
    write_json("mutation", payload)


def _mutmut_version() -> str:
    from importlib.metadata import version

    return version("mutmut")


if __name__ == "__main__":
    main()
