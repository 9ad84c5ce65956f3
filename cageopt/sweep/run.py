"""Design sweeps: synthesise the max-margin cage of many hand/object designs.

``sweep(problem, grid)`` varies numeric fields of a problem (see
:mod:`cageopt.sweep.grid`), solves every design with :func:`synthesize` and
returns one row per design (a pandas DataFrame). Designs are cut into chunks
of neighbours of one structure (shape, N, L); a chunk is the unit of work,
of retry and of storage (one Parquet part file, :mod:`cageopt.sweep.store`).

Warm-start policy (measured in ``benchmarks/sweep_throughput.py``): the first
design of a chunk is solved cold with ``starts`` multi-starts; each next one
starts from the last certified cage of its chunk (its θ̄ and object pose) plus
``warm_starts`` ordinary starts. A warm design that is not certified caged is
solved again cold with ``starts``, so a warm start can never turn a cage into
"no cage"; it can only miss a better local optimum that no start reaches.

Execution: ``"serial"`` in this process; ``"process"`` (default) a local pool
of ``workers`` processes (every core); a :class:`WorkerPool`, a local pool kept
across sweeps; ``"dask"`` a local Dask cluster; ``"dask://ADDRESS"`` or a
``distributed.Client`` an existing Dask cluster. Each worker process builds
the CasADi program of a structure once (:func:`cageopt.nlp.cage_program`
caches it) and reuses it for every design.

Nothing is lost: with ``out`` every finished chunk is written at once; a rerun
with the same arguments computes only the designs missing (or recorded as
errors) there. A failing design is retried ``retries`` times (unless it raised
a :class:`CageoptError`, which fails alike every time), a chunk whose
worker died is rerun — alone, to tell the culprit from its neighbours — and
what still fails is recorded as a row with status ``"error"``.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import sys
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cageopt import kernels
from cageopt._validate import integer, positive_float
from cageopt.errors import CageoptError, ProblemError, SweepInterrupted, one_line
from cageopt.formulation import formulate
from cageopt.hand_model import HandModel
from cageopt.holding import coarse_height
from cageopt.posture_search import SearchResult, search_cage, searchable
from cageopt.problem import Problem, load_problem, problem_from_dict
from cageopt.proofs.height_result import Hold, gravity_vector
from cageopt.sweep.executors import ERROR, Row, Task, error_row, make_runner
from cageopt.sweep.executors import WorkerPool as WorkerPool  # part of the sweep API
from cageopt.sweep.grid import MAX_DESIGNS, Design, Span, design_count, expand, neighbour_order
from cageopt.sweep.mesh_designs import VERIFY_TIME_LIMIT, mesh_row
from cageopt.sweep.store import (
    SweepStore,
    check_same_problem,
    load_table_library,
    newest_rows,
    read_part,
    rows_table,
)
from cageopt.synthesis import SOLVERS, STRATEGIES, Status, SynthesisResult, synthesize

Progress = Callable[[int, int], None]
#: Smallest chunk the end of a sweep is cut into [designs] (:func:`chunk_limit`).
TAIL_CHUNK = 4
#: Chunks of each halved size at the end of a sweep (:func:`chunk_limit`).
TAIL_COPIES = 4


def sweep(
    problem: Problem | str | os.PathLike[str],
    grid: Mapping[str, Any],
    *,
    samples: int | None = None,
    executor: Any = "process",
    workers: int | None = None,
    out: str | os.PathLike[str] | None = None,
    starts: int = 8,
    warm_starts: int = 0,
    seed: int = 0,
    polish: bool = True,
    solver: str = "auto",
    strategy: str = "fast",
    chunk_size: int = 32,
    retries: int = 2,
    progress: bool | str | Progress | None = "auto",
    force: bool = False,
    gravity: Any = None,
    verify_time_limit: float | None = None,
    proof_time_limit: float | None = None,
) -> Any:
    """Synthesise every design of ``grid``; one row per design (pandas DataFrame).

    Args:
        problem: the base problem (or its TOML file).
        grid: dotted field → sequence of values, e.g. ``{"hand.palm_side":
            [0.10, 0.12], "object.radius": Span(0.05, 0.15, 11)}`` (a
            :class:`Span` is ``numpy.linspace(low, high, count)``).
        samples: None for the full product; K for K Latin-hypercube designs:
            a :class:`Span` field over its continuous range [low, high], a
            field given values drawn from them.
        executor: ``"serial"``, ``"process"``, a :class:`WorkerPool`,
            ``"dask"``, ``"dask://ADDRESS"`` or a ``dask.distributed.Client``.
        workers: processes of the local pool / local Dask cluster (default:
            every core); ignored for a WorkerPool or an existing Dask cluster.
        out: directory of Parquet part files; resumes what is already there.
        starts: multi-starts of a cold design; warm_starts: ordinary starts
            besides the warm start for the next designs of a chunk.
        seed, polish, solver, strategy: passed to :func:`synthesize`
            (``strategy="exhaustive"``: every start of a cold design).
        chunk_size: designs per chunk (unit of work and of storage); the
            chunks at the end of the sweep are smaller (:func:`chunk_limit`).
        retries: extra attempts of a failing design or a chunk whose worker died.
        progress: ``"auto"`` (a bar when stderr is a terminal), True/False, or
            ``progress(done, total)`` called after every chunk. A bar also
            shows the checking of the designs when that takes over 0.5 s.
        force: run a sweep of more than :data:`MAX_DESIGNS` designs (refused
            otherwise, before anything is computed).
        gravity: (3,) [m/s²] in the palm frame or a preset (``"palm-up"``): each
            design's escape height under it, at the cage (∞) or at the best
            candidate, with coarse cells (:func:`cageopt.holding.coarse_height`).
        verify_time_limit: [s] the verify cascade's time per design of a mesh
            problem (default :data:`~cageopt.sweep.mesh_designs.VERIFY_TIME_LIMIT`),
            which proves its cage (:mod:`cageopt.sweep.mesh_designs`).
        proof_time_limit: [s] the deadline of each disk candidate's proof in a
            design's synthesis (:func:`synthesize`'s ``proof_time_limit``; default
            :data:`cageopt.proofs.budget.PROOF_SECONDS`).

    Returns:
        DataFrame with the varied fields, ``status`` (a :class:`Status` value or
        ``"error"``), ``caged``, ``margin`` [m], ``clearance`` [m], ``theta``
        (list [rad]) and ``theta_1 … theta_L``, ``object_position`` [m],
        ``object_quaternion``, ``binding``, ``reason`` (why no cage), ``error``,
        ``time_s`` [s] and bookkeeping; with ``gravity``, ``hold`` ("caged",
        "held", "falls-out", "undecided") and ``escape_lower``, ``escape_upper``
        [m] (∞ for a cage; else null). ``attrs["computed"]`` counts the designs
        solved by this call, ``attrs["reused"]`` those read back from ``out``.
    """
    if not isinstance(problem, Problem):
        problem = load_problem(Path(problem))
    for name, value, low in (("starts", starts, 1), ("warm_starts", warm_starts, 0),
                             ("chunk_size", chunk_size, 1), ("retries", retries, 0),
                             ("seed", seed, 0)):
        integer(name, value, low)
    count = design_count(grid, samples)
    if count is not None and count > MAX_DESIGNS and not force:
        raise ProblemError("grid", f"{count:,} designs is more than {MAX_DESIGNS:,}; "
                           "pass force=True (--force) to sweep them all")
    if out is not None:
        check_same_problem(out, problem)
    if workers is not None:
        integer("workers", workers, 1)
    if verify_time_limit is not None:
        positive_float("verify_time_limit", verify_time_limit)
    if proof_time_limit is not None:
        positive_float("proof_time_limit", proof_time_limit)
    if solver not in SOLVERS:
        raise ProblemError("solver", f"must be one of {', '.join(SOLVERS)}, got {solver!r}")
    if strategy not in STRATEGIES:
        raise ProblemError("strategy",
                           f"must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    settings: dict[str, Any] = {"starts": starts, "warm_starts": warm_starts, "seed": seed,
                                "polish": polish, "solver": solver}
    if strategy != "fast":  # (the default is not in the settings: the keys stay as before)
        settings["strategy"] = strategy
    if gravity is not None:  # (likewise)
        settings["gravity"] = [float(v) for v in gravity_vector(gravity)]
    if proof_time_limit is not None:  # (likewise)
        settings["proof_time_limit"] = float(proof_time_limit)
    if problem.object.shape == "mesh":  # (likewise)
        if gravity is not None:
            raise ProblemError("gravity", "applies to spheres, disks and tori")
        if proof_time_limit is not None:
            raise ProblemError("proof_time_limit", "applies to spheres, disks and rings "
                               "(a mesh's cage is proven within verify_time_limit)")
        settings["verify_time_limit"] = VERIFY_TIME_LIMIT if verify_time_limit is None \
            else verify_time_limit
    runner = make_runner(executor, workers, retries, solve_chunk,  # checks the executor
                         at_most=count)
    runner.start()  # a local pool's workers boot while the designs are prepared
    kept: int | None = None  # this sweep's finished designs in ``out``, once known
    try:
        load_table_library()  # (and while the parent loads what it builds the table with)
        # Every design must be one the optimiser handles (formulate raises
        # UnsupportedProblemError for meshes, tilted disks …): refused here, not
        # recorded as a column of error rows after solving nothing.
        checking = _checking_bar(progress, count)
        try:
            designs = expand(problem, grid, settings, samples=samples, seed=seed,
                             check=check_solvable, checked=checking)
        except ProblemError as error:  # a design's error names the problem's file
            raise (error.in_file(problem.source) if problem.source and error.source is None
                   else error) from None
        finally:
            checking(0, close=True)
        varied = list(designs[0].values)
        store = SweepStore(out) if out is not None else None
        # Read once: the rows already in ``out`` decide what is solved, and the
        # reused ones are returned with the new.
        earlier = [read_part(part) for part in store.parts()] if store is not None else []
        finished = _newest_status(earlier)
        missing = [d for d in designs if finished.get(d.key, ERROR) == ERROR]
        kept = len(designs) - len(missing)
        if store is not None:
            store.write_manifest({"problem": problem.to_dict(), "name": problem.name,
                                  "source": problem.source,
                                  "grid": {k: _plain(v) for k, v in grid.items()},
                                  "samples": samples, "settings": settings, "varied": varied,
                                  "designs": len(designs)})
        tasks = chunk_tasks(neighbour_order(missing), settings, chunk_size, retries)
        by_key = {d.key: d for d in designs}
        rows: list[Row] = []
        bar = _progress(progress, len(designs), len(designs) - len(missing))
        try:
            with contextlib.closing(runner.run(tasks)) as results:
                for task, chunk_rows in results:
                    full = [_with_design(row, by_key[row["key"]]) for row in chunk_rows]
                    if store is not None:
                        store.write(full, varied, task["chunk"])
                        kept += sum(row["status"] != ERROR for row in full)
                    rows.extend(full)
                    bar(len(full), sum(bool(r["caged"]) for r in full))
        finally:
            bar(0, 0, close=True)
    except KeyboardInterrupt:
        raise SweepInterrupted(kept) from None
    finally:
        runner.close()
    # The rows read from ``out`` before, and the rows solved here (not read back:
    # reading every part file costs as much as writing them).
    frames = list(earlier)
    if rows:
        frames.append(rows_table(rows, varied).to_pandas())
    frame = newest_rows(frames)
    frame = frame[frame["key"].isin(by_key)].copy()
    frame["design"] = frame["key"].map(lambda k: by_key[k].index)
    frame = frame.sort_values("design").reset_index(drop=True)
    front = [c for c in varied if c in frame.columns]
    frame = frame[front + [c for c in frame.columns if c not in front]]
    frame.attrs.update(computed=len(rows), reused=len(designs) - len(missing),
                       out=None if store is None else str(store.path))
    return frame


def _newest_status(frames: Sequence[Any]) -> dict[str, str]:
    """Design key → status of its newest row in ``frames`` (oldest first)."""
    statuses: dict[str, str] = {}
    for frame in frames:
        if {"key", "status"} <= set(frame.columns):
            statuses.update(zip(frame["key"], frame["status"], strict=True))
    return statuses


def check_solvable(problem: Problem) -> None:
    """UnsupportedProblemError unless :func:`synthesize` (or, for a hand written
    finger by finger, the posture search; for a mesh, the synthesis through its
    primitive with the paper's hand) can solve ``problem``."""
    if problem.object.shape == "mesh":
        problem.paper_hand("a sweep of a mesh")
    elif isinstance(problem.hand, HandModel):
        searchable(problem)
    else:
        formulate(problem)


def _checking_bar(progress: bool | str | Progress | None, total: int | None
                  ) -> Callable[..., None]:
    """``update(designs, close=False)``: a tqdm bar of the design checks, shown
    only when they take over 0.5 s (a grid of many designs), or nothing."""
    enabled = sys.stderr.isatty() if progress == "auto" else progress is True
    if not enabled:
        return lambda designs, close=False: None
    from tqdm import tqdm

    bar = tqdm(total=total, unit="design", desc="checking designs", file=sys.stderr,
               dynamic_ncols=True, delay=0.5, leave=False)

    def update(designs: int, close: bool = False) -> None:
        if close:
            bar.close()
        else:
            bar.update(designs)

    return update


def _plain(value: Any) -> Any:
    if isinstance(value, Span):
        return {"low": value.low, "high": value.high, "count": value.count}
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _with_design(row: Row, design: Design) -> Row:
    shape, fingers, links = design.structure
    return {**row, "design": design.index, "shape": shape, "fingers": fingers,
            "links": links, **design.values}


def chunk_tasks(ordered: Sequence[Design], settings: Mapping[str, Any], chunk_size: int,
                retries: int) -> list[Task]:
    """Chunks of consecutive designs of one structure, as plain (picklable) data;
    the last ones smaller (:func:`chunk_limit`)."""
    chunks: list[list[Design]] = []
    for done, design in enumerate(ordered):
        if (not chunks or len(chunks[-1]) >= chunk_limit(len(ordered) - done
                                                         + len(chunks[-1]), chunk_size)
                or chunks[-1][-1].structure != design.structure):
            chunks.append([])
        chunks[-1].append(design)
    tasks = []
    for chunk in chunks:
        digest = hashlib.sha256("".join(d.key for d in chunk).encode()).hexdigest()[:12]
        tasks.append({"chunk": digest, "settings": dict(settings), "retries": retries,
                      "designs": [{"key": d.key, "problem": d.problem,
                                   "name": f"design{d.index}"} for d in chunk]})
    return tasks


def chunk_limit(remaining: int, chunk_size: int) -> int:
    """Size of a chunk that starts with ``remaining`` designs left to cut.

    The chunks at the end of a sweep are halved, down to :data:`TAIL_CHUNK`, so
    that no worker is left with one long chunk while the others idle: a chunk's
    time is not known beforehand (a design without a cage costs 20 times a warm
    cage, and such designs cluster at the edge of a grid — the end of its
    neighbour order). The size halves once at most ``TAIL_COPIES`` chunks of it
    remain, which keeps up to that many workers busy; with ``chunk_size`` 32 a
    sweep ends in 4 chunks of 16, 4 of 8 and 8 of 4. The cut depends on the
    designs alone, never on the number of workers, so every executor gives the
    same rows.
    """
    size = chunk_size
    while size // 2 >= TAIL_CHUNK and remaining <= TAIL_COPIES * size:
        size //= 2
    return size


# --------------------------------------------------------------------------- worker side


def solve_chunk(task: Task) -> list[Row]:
    """Solve one chunk, warm-starting each design from the last cage (runs in a worker)."""
    settings = task["settings"]
    warm: tuple[Any, Any] | None = None
    rows = []
    if any(item["problem"].get("object", {}).get("shape") == "disk" for item in task["designs"]):
        kernels.preload()  # a worker proves many disks: the kernels' load pays at once
    for item in task["designs"]:
        row, result = _solve_design(item["problem"], item["name"], warm, settings,
                                    task.get("retries", 0))
        rows.append({"key": item["key"], **row})
        if result is not None and result.status is Status.CAGED:
            warm = (result.theta, result.object_pose)
    return rows


def _solve_design(data: Mapping[str, Any], name: str, warm: tuple[Any, Any] | None,
                  settings: Mapping[str, Any], retries: int
                  ) -> tuple[Row, SynthesisResult | None]:
    started = time.perf_counter()
    common = {"seed": settings["seed"], "polish": settings["polish"],
              "solver": settings["solver"], "strategy": settings.get("strategy", "fast"),
              "margin_tolerance": None}  # a design map records margins: no capture proofs
    if "proof_time_limit" in settings:
        common["proof_time_limit"] = settings["proof_time_limit"]
    last_error = ""
    for attempt in range(1, retries + 2):
        try:
            problem = problem_from_dict(data, name=name)
            if problem.object.shape == "mesh":
                return mesh_row(problem, settings, attempt, time.perf_counter() - started), None
            if isinstance(problem.hand, HandModel):
                found = search_cage(problem, seed=settings["seed"])
                return _search_row(found, attempt, time.perf_counter() - started), None
            solves = 0
            result = None
            if warm is not None and attempt == 1:
                result = synthesize(problem, starts=settings["warm_starts"], warm_start=warm,
                                    **common)
                solves += _solves(result)
            if result is None or result.status is not Status.CAGED:
                result = synthesize(problem, starts=settings["starts"], **common)
                solves += _solves(result)
        except CageoptError as error:  # deterministic: another attempt fails alike
            return error_row(one_line(f"{type(error).__name__}: {error}"), attempt,
                              time.perf_counter() - started), None
        except Exception as error:  # recorded in the row, never raised out of a sweep
            last_error = one_line(f"{type(error).__name__}: {error}")
            continue
        row = _result_row(result, warm is not None and attempt == 1, solves, attempt,
                          time.perf_counter() - started)
        if settings.get("gravity") is not None:
            row.update(_escape_columns(problem, result, np.array(settings["gravity"])))
        return row, result
    return error_row(last_error, retries + 1, time.perf_counter() - started), None


def _escape_columns(problem: Problem, result: SynthesisResult, gravity: np.ndarray
                    ) -> Row:
    """The escape height of a design: ∞ at its cage, else at its best candidate."""
    if result.caged:
        return {"hold": Hold.CAGED.value, "escape_lower": math.inf, "escape_upper": math.inf}
    if result.theta is None or result.object_pose is None:
        return {}
    height = coarse_height(problem, result.theta, result.object_pose, gravity)
    return {"hold": height.hold.value, "escape_lower": height.lower,
            "escape_upper": height.upper}


def _solves(result: SynthesisResult) -> int:
    return len(result.starts) + (result.polish is not None)


def _result_row(result: SynthesisResult, warm: bool, solves: int, attempts: int,
                elapsed: float) -> Row:
    pose = result.object_pose
    return {
        "status": result.status.value, "caged": result.caged,
        "margin": float(result.margin), "clearance": float(result.clearance),
        "theta": None if result.theta is None else [float(v) for v in result.theta],
        "object_position": None if pose is None else [float(v) for v in pose.position],
        "object_quaternion": None if pose is None else [float(v) for v in pose.quaternion],
        "binding": ",".join(result.binding), "reason": _reason(result), "error": None,
        "warm": warm, "solves": solves, "attempts": attempts, "time_s": elapsed,
    }


def _search_row(result: SearchResult, attempts: int, elapsed: float) -> Row:
    """A design's row from the posture search: its gap score is the margin."""
    c = result.candidate
    return {
        "status": "caged" if result.caged else "not_certified", "caged": result.caged,
        "margin": math.nan if c is None else c.score,
        "clearance": math.nan if c is None else c.clearance,
        "theta": None if c is None else [float(v) for v in c.theta],
        "object_position": None if c is None else [float(v) for v in c.pose.position],
        "object_quaternion": None if c is None else [float(v) for v in c.pose.quaternion],
        "binding": "", "reason": None if result.caged else "no candidate proven caged",
        "error": None, "warm": False, "solves": result.proven, "attempts": attempts,
        "time_s": elapsed,
    }


def _reason(result: SynthesisResult) -> str | None:
    if result.status is Status.CAGED:
        return None
    if result.status is Status.NO_CAGE:
        return result.blocking
    if result.status is Status.NOT_CERTIFIED and result.certificate is not None:
        skipped = (f"; {result.proofs_skipped} candidate points not proven (repeats, or "
                   "after the disk proof ran out of cells)" if result.proofs_skipped else "")
        refused = ", ".join(result.certificate.failures) or "disk proof not run"
        return "certificate refused: " + refused + skipped
    words = Counter(f"{s.solver} {s.solver_status}" for s in result.starts)
    return "no start converged: " + ", ".join(f"{w} x{n}" for w, n in words.items())


# --------------------------------------------------------------------------- progress


def _progress(progress: bool | str | Progress | None, total: int, initial: int
              ) -> Callable[..., None]:
    """``update(designs, caged, close=False)``: a tqdm bar, a callback, or nothing."""
    if callable(progress):
        done = [initial]

        def call(designs: int, caged: int, close: bool = False) -> None:
            if not close:
                done[0] += designs
                progress(done[0], total)

        return call
    enabled = sys.stderr.isatty() if progress == "auto" else bool(progress)
    if not enabled:
        return lambda designs, caged, close=False: None
    from tqdm import tqdm

    bar = tqdm(total=total, initial=initial, unit="design", desc="sweep", file=sys.stderr,
               dynamic_ncols=True, smoothing=0.1)
    caged_count = [0]

    def update(designs: int, caged: int, close: bool = False) -> None:
        if close:
            bar.close()
            return
        caged_count[0] += caged
        bar.set_postfix(caged=caged_count[0], refresh=False)
        bar.update(designs)

    return update

