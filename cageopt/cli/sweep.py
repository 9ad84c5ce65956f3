"""``cageopt sweep PROBLEM --vary FIELD=lo:hi:count … --out DIR``: a design sweep.

Every finished chunk of designs is written to ``DIR`` (Parquet part files) at
once; rerunning the same command after an interruption computes only the
designs still missing. Exit codes: 0 every design solved (caged or not),
1 some designs are recorded as errors, 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import TYPE_CHECKING, Any

from cageopt.cli import _common, exit_codes
from cageopt.errors import ProblemError, SweepInterrupted
from cageopt.proofs.budget import PROOF_SECONDS
from cageopt.proofs.height_result import gravity_vector

if TYPE_CHECKING:
    from cageopt.sweep.grid import Span


def add_parser(commands: Any) -> None:
    parser = commands.add_parser(
        "sweep", help="synthesise cages over a grid of hand/object designs",
        description="Vary numeric fields of a problem (dotted names as in the file), "
        "synthesise the max-margin cage of every design, and store one row per design "
        "in a Parquet directory. Rerun the same command to resume.",
        epilog=exit_codes.command_help("sweep"))
    _common.add_problem_argument(parser)
    parser.add_argument("--vary", action="append", required=True, metavar="FIELD=VALUES",
                        help="field and values: lo:hi:count (evenly spaced) or v1,v2,…; "
                        "e.g. hand.palm_side=0.08:0.20:25, hand.link_lengths[0]=0.08,0.1; "
                        "repeat for a grid")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="output folder (Parquet parts; missing parent folders are created)")
    parser.add_argument("--samples", type=int,
                        help="K Latin-hypercube designs instead of the full grid: over the "
                        "range of a lo:hi:count field, among the values of a v1,v2,… field")
    parser.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", help="address of a Dask scheduler (tcp://host:port)")
    parser.add_argument("--executor", choices=("process", "serial", "dask"), default="process",
                        help="local process pool (default), this process, or a local Dask "
                        "cluster")
    parser.add_argument("--starts", type=int, default=8,
                        help="multi-starts of a cold design (default 8)")
    parser.add_argument("--warm-starts", type=int, default=0,
                        help="extra starts of a warm-started design besides the warm start "
                        "(default 0; a warm design that is not certified is re-solved cold)")
    _common.add_seed_argument(parser, "starts and samples")
    parser.add_argument("--force", action="store_true",
                        help="run a sweep of more designs than the cap (100,000)")
    parser.add_argument("--chunk-size", type=int, default=32,
                        help="designs per chunk / part file (default 32)")
    parser.add_argument("--no-polish", action="store_true",
                        help="skip maximising the clearance at the optimal margin")
    parser.add_argument("--exhaustive", action="store_true",
                        help="solve every start of a cold design (default: stop once two "
                        "agree on the best margin)")
    _common.add_solver_argument(parser)
    parser.add_argument("--gravity", metavar="GX,GY,GZ",
                        help="record each design's escape height under this gravity "
                        "[m/s^2] in the palm frame, or palm-up / palm-down (columns hold, "
                        "escape_lower, escape_upper)")
    parser.add_argument("--verify-time-limit", type=float, metavar="S",
                        help="a mesh problem: the verify cascade's time to prove each "
                        "design's cage [s] (default 60)")
    parser.add_argument("--proof-time-limit", metavar="S",
                        help="disks: the deadline of each candidate's disk proof in a design's "
                        f"synthesis [s] (default {PROOF_SECONDS:g})")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    _common.add_json_argument(parser)
    parser.set_defaults(run=run)


def parse_vary(text: str) -> tuple[str, Span | list[float]]:
    """``FIELD=lo:hi:count`` (a :class:`Span`) or ``FIELD=v1,v2,…`` → (field, values)."""
    if "=" not in text:
        raise ProblemError("--vary", f"expected FIELD=VALUES, got {text!r}")
    field, _, spec = (part.strip() for part in text.partition("="))
    if not field:
        raise ProblemError("--vary", f"no field name in {text!r}")
    name = f"--vary {field}"
    if not spec:
        raise ProblemError(name, "no values (empty range)")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise ProblemError(name, f"expected lo:hi:count, got {spec!r}")
        low, high = (_common.number(p, name) for p in parts[:2])
        try:
            count = int(parts[2])
        except ValueError:
            raise ProblemError(name, f"count must be an integer, got {parts[2]!r}") from None
        if count < 1:
            raise ProblemError(name, f"count must be >= 1 (empty range), got {count}")
        from cageopt.sweep.grid import Span

        return field, Span(low, high, count)  # values made later, after the design cap
    return field, [_common.number(part, name) for part in spec.split(",")]


def run(args: argparse.Namespace) -> int:
    from cageopt.sweep import ERROR, sweep

    grid: dict[str, Span | list[float]] = {}
    for text in args.vary:
        field, values = parse_vary(text)
        if field in grid:
            raise ProblemError(f"--vary {field}", "given twice")
        grid[field] = values
    problem = _common.problem_from_args(args)
    # --seed needs no check here: its argparse type (_common.seed) refuses < 0.
    for flag, value in (("--samples", args.samples), ("--workers", args.workers)):
        if value is not None and value < 1:
            raise ProblemError(flag, f"must be >= 1, got {value}")
    limit = args.verify_time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0.0):
        raise ProblemError("--verify-time-limit", f"must be a positive number, got {limit:g}")
    proof_time_limit = _common.positive_number(args.proof_time_limit, "--proof-time-limit")
    executor: str = f"dask://{args.scheduler}" if args.scheduler else args.executor
    gravity = None if args.gravity is None else gravity_vector(args.gravity, "--gravity")
    started = time.perf_counter()
    try:
        frame = sweep(problem, grid, samples=args.samples, executor=executor,
                      workers=args.workers, out=args.out, starts=args.starts,
                      warm_starts=args.warm_starts, seed=args.seed, polish=not args.no_polish,
                      solver=args.solver, chunk_size=args.chunk_size,
                      strategy="exhaustive" if args.exhaustive else "fast",
                      progress=False if args.quiet else "auto", force=args.force,
                      gravity=gravity, verify_time_limit=args.verify_time_limit,
                      proof_time_limit=proof_time_limit)
    except SweepInterrupted as interrupt:
        print(f"cageopt: {_kept(interrupt.kept, args.out)}", file=sys.stderr)
        raise
    counts = frame["status"].value_counts().to_dict()
    summary = {"designs": len(frame), "caged": int(frame["caged"].sum()),
               "no_cage": int(counts.get("no_cage", 0)),
               "not_certified": int(counts.get("not_certified", 0)),
               "solver_failed": int(counts.get("solver_failed", 0)),
               "errors": int(counts.get(ERROR, 0)),
               "computed": frame.attrs["computed"], "reused": frame.attrs["reused"],
               "out": args.out, "time_s": time.perf_counter() - started}
    if gravity is not None:
        holds = frame["hold"].value_counts().to_dict()
        summary["held"] = int(holds.get("held", 0))
        summary["falls_out"] = int(holds.get("falls-out", 0))
    if args.json:
        _common.print_json(summary)
    else:
        print(f"{problem.name}: {summary['designs']} designs, {summary['caged']} caged, "
              f"{summary['no_cage']} no cage, {summary['not_certified']} not certified, "
              f"{summary['solver_failed']} solver failed, {summary['errors']} errors "
              f"({summary['computed']} computed, {summary['reused']} reused, "
              f"{summary['time_s']:.1f} s) -> {args.out}")
    return 1 if summary["errors"] else 0


def _kept(kept: int | None, out: str) -> str:
    """What an interrupted sweep left in ``out``, for the user."""
    if kept is None:
        return "interrupted while the designs were being checked"
    if kept == 0:
        return "interrupted before any design finished; nothing was kept"
    designs = "1 finished design is" if kept == 1 else f"{kept} finished designs are"
    return f"{designs} kept in {out}; rerun the same command to resume"
