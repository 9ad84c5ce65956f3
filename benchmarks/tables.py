"""The docs' tables of measured numbers, each built by one function from one results file.

``TABLES[NAME](data)`` is the markdown of table NAME, ``data`` the parsed
``benchmarks/results/FILE.json`` where FILE is NAME up to its first dot
(:func:`results_name`: ``speed`` and ``speed.sweep`` both read ``speed.json``).
``render_docs.py`` writes these into the docs between ``<!-- table: NAME -->``
and ``<!-- /table -->``; the benchmark scripts print them when they finish.
Every table ends with the line saying where and how it was measured
(:func:`measured`). Only formatting here: nothing is measured or imported from
cageopt.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from typing import Any

Data = dict[str, Any]


def results_name(table: str) -> str:
    """The results file (without ``.json``) that table ``table`` is rendered from."""
    return table.split(".", 1)[0]


# ----------------------------------------------------------------------------- helpers

def _missing(value: Any) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def num(value: Any, digits: int = 4, scale: float = 1.0, unit: str = "") -> str:
    """``value × scale`` with ``digits`` decimals (and `` unit``), or "—"."""
    return "—" if _missing(value) else f"{value * scale:.{digits}f}{unit}"


def metres(value: Any) -> str:
    """A length [m]: 4 decimals, or 2 significant digits below a millimetre."""
    if _missing(value):
        return "—"
    return f"{value:.1e}" if abs(value) < 1e-3 else f"{value:.4f}"


def count(value: Any) -> str:
    """An integer with thousands separators, or "—"."""
    return "—" if _missing(value) else f"{int(value):,}"


def grid(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> list[str]:
    """A markdown table's lines."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


def _cpu(data: Data) -> str | None:
    if data.get("cpu"):
        return str(data["cpu"])
    for holder in (data, data.get("meta") or {}, data.get("summary") or {}):
        machine = holder.get("machine") if isinstance(holder, dict) else None
        if isinstance(machine, str) and not machine.startswith(("x86_64", "aarch64", "arm")):
            return machine.split(",")[0].strip()
    return None


def measured(data: Data, command: str) -> str:
    """The provenance line under a table: CPU, cores, date, the command, and
    whether the run was cut short. Results files written before these fields
    existed say so."""
    cpu = _cpu(data)
    cores = data.get("cpus")
    where = ((f"{cpu} ({cores} CPUs)" if cpu and cores else cpu)
             or "a CPU the results file does not record")
    when = f", {data['date']}" if data.get("date") else ""
    took = f", in {_duration(data['run_time_s'])}" if data.get("run_time_s") else ""
    line = f"Measured on {where}{when}{took}: `{data.get('command') or command}`."
    if data.get("complete") is False:
        line += " **The run was interrupted: this is what it measured before.**"
    return line


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def _finish(lines: list[str], data: Data, command: str) -> str:
    return "\n".join([*lines, "", measured(data, command)])


# ------------------------------------------------------------------ paper problems, solvers

def synthesis(data: Data) -> str:
    rows = [(r["problem"], num(r["margin"], 5), num(r["paper_margin"], 5),
             num(r["grid_margin"], 5), num(r["optimiser_over_grid"], 3),
             f"{num(r['solve_median_ms'], 2)} ms ({r['iterations_median']:.0f} iterations)",
             num(r["synthesis_median_ms"], 1, unit=" ms"),
             f"{num(r['ipopt_solve_median_ms'], 2)} ms, "
             f"{num(r['ipopt_synthesis_median_ms'], 1)} ms")
            for r in data["rows"]]
    lines = grid(("problem", "margin [m]", "margin at the paper's θ̄ [m]",
                  "best certified grid margin [m]", "optimiser / grid", "one solve (median)",
                  "synthesis (median)", "IPOPT alone: one solve, synthesis"), rows)
    return _finish(lines, data, "python benchmarks/synthesis_benchmark.py --repeats 10 --grid 41")


def solver_comparison(data: Data) -> str:
    s = data["summary"]
    rows = [("same status, default and IPOPT", f"{s['status_agree']} / {s['designs']}"),
            ("both caged", s["both_caged"]),
            ("same margin (within 1e-6 m)", f"{s['same_margin']} / {s['both_caged']}"),
            ("better margin: default / IPOPT", f"{s['default_better']} / {s['ipopt_better']}"),
            ("largest relative margin gap", f"{s['largest_relative_gap']:.1%}"),
            ("default fell back to IPOPT", f"{s['fell_back']} / {s['designs']}"),
            ("median synthesis: default / IPOPT / SQP alone",
             f"{s['median_default_ms']:.1f} / {s['median_ipopt_ms']:.1f} / "
             f"{s['median_sqp_ms']:.1f} ms"),
            ("median per-design time, IPOPT / default",
             f"{s['median_ratio_ipopt_over_default']:.2f}×"),
            ("SQP alone: same status as IPOPT",
             f"{s['sqp_status_agree_with_ipopt']} / {s['designs']}"),
            ("SQP alone misses a cage of the default / of IPOPT",
             f"{len(s['sqp_misses_cages_of']['auto'])} / "
             f"{len(s['sqp_misses_cages_of']['ipopt'])}")]
    return _finish(grid(("measure", "value"), rows), data,
                   "python benchmarks/solver_comparison.py")


def fallback_study(data: Data) -> str:
    a, b = "uncertified", "promising"

    def row(name: str, t: Data, missed: int) -> tuple[Any, ...]:
        return (name, count(t["designs"]), count(t["caged"] if isinstance(t["caged"], int)
                                                 else t["caged"][a]),
                f"{count(t['ipopt_runs'][a])} / {count(t['ipopt_runs'][b])}", missed,
                f"{t['total_s'][a]:,.0f} / {t['total_s'][b]:,.0f}")

    rows = [row(shape, t, t["missed_by_promising"]) for shape, t in data["by_shape"].items()]
    rows.append(row("all", data, len(data["missed_by_promising"])))
    lines = grid(("shape", "designs", "caged", f"IPOPT runs, `{a}` / `{b}`",
                  f"cages `{b}` misses", f"synthesis time [s], `{a}` / `{b}`"), rows)
    lines += ["", f"Same status under both rules: {count(data['same_status'])} of "
              f"{count(data['designs'])} designs; median synthesis "
              f"{data['median_ms'][a]:.0f} ms (`{a}`) against {data['median_ms'][b]:.0f} ms "
              f"(`{b}`)."]
    return _finish(lines, data, "python benchmarks/fallback_study.py")


def synthesis_equivalence(data: Data) -> str:
    s = data["summary"]
    low, high = s["clearance_gap_range"]
    rows = [("status differs", f"{s['status_differ']} / {s['designs']}"),
            ("margin differs by more than 1e-6 m",
             f"{s['margin_differ']} / {s['designs']} (fast better on {s['fast_better']}, "
             f"worse on {s['fast_worse']})"),
            ("both caged: clearance within 1e-6 m",
             f"{s['clearance_within_1e-6']} / {s['both_caged']} "
             f"(fast − exhaustive: {low:.1g} … {high:.1g} m)"),
            ("solves run in all: exhaustive / fast",
             f"{s['solves_total']['exhaustive']} / {s['solves_total']['fast']}")]
    rows += [(f"differs: {d['design']} ({d['shape']})",
              f"exhaustive {d['exhaustive'][0]} {num(d['exhaustive'][1], 7, 1e3)} mm, "
              f"fast {d['fast'][0]} {num(d['fast'][1], 7, 1e3)} mm") for d in s["differ"]]
    return _finish(grid(("fast against exhaustive", "value"), rows), data,
                   "python benchmarks/synthesis_equivalence.py")


def start_rules(data: Data) -> str:
    rows = []
    for t in data["table"]:
        rule = t["stop"] if t["order"] == "in order" else f"{t['stop']}, {t['order']}"
        paper = ", ".join(str(t["paper_cost"].get(s, "—")) for s in ("sphere", "disk", "ring"))
        rows.append((rule, f"{len(t['misses'])} ({', '.join(t['misses']) or 'none'})",
                     f"{t['median_cost']:.1f}", paper))
    lines = grid(("rule (agree-K: stop once K starts reach the best margin)",
                  "designs missed (seed:design)", "median cost [single solves]",
                  "cost on the paper's sphere, disk, ring"), rows)
    beaten = data.get("beaten_by_more_starts", [])
    lines += ["", f"The best of all 8 starts is beaten by 24 more starts on {len(beaten)} "
              f"design(s) ({', '.join(beaten) or 'none'})."]
    return _finish(lines, data, "python benchmarks/start_rules.py")


def disk_proof_attempts(data: Data) -> str:
    rows = data["rows"]
    caged = sum(r["status"] == "caged" for r in rows)
    every = sum(p["time_s"] for r in rows for p in r["proofs"])
    slowest = max(r["time_s"] for r in rows)
    table = [(f"stop after K = {t['budget']}", len(t["cages_lost"]), f"{t['proof_s']:,.0f}")
             for t in data["table"]]
    table.append(("no limit (every point proven once)", 0, f"{every:,.0f}"))
    lines = grid((f"candidates whose proof ran out of cells, of {len(rows)} disks "
                  f"({caged} caged)", "cages lost", "proof time, all designs [s]"), table)
    lines += ["", f"With no limit the slowest design's synthesis took {slowest:.0f} s."]
    verdicts, designs = data["verdicts"], data["designs_by_outcome"]
    lines += ["", *grid(("every proof (no limit)", "caged", "escape proven", "unresolved"),
                        [(f"{sum(verdicts.values())} proofs", verdicts["caged"],
                          verdicts["escape_proven"], verdicts["unresolved"]),
                         (f"{len(rows)} designs ({designs['no_proof']} without a proof: "
                          "no cage)", designs["caged"], designs["escape_proven"],
                          designs["unresolved"])])]
    first_floods = (next((p.get("per_cube") for p in r["proofs"]
                          if p["verdict"] == "caged" and p["proof"] == "centre_flood"), None)
                    for r in rows if r["status"] == "caged")
    rungs = Counter(per_cube for per_cube in first_floods if per_cube is not None)
    if rungs:
        lines += ["", "The rung of the centre flood that proved each design's first proven "
                  "candidate: " + ", ".join(f"{count} at {per_cube:,} cells a cube"
                                            for per_cube, count in sorted(rungs.items())) + "."]
    lines += ["", f"The cells after an undecided flood ran {data['cells_runs']} times and "
              f"proved {data['caged_by_cells']} of the {caged} cages; they took "
              f"{data['cells_s']:.0f} s of the {data['synthesis_s']:.0f} s of all syntheses."]
    alone = data["flood_alone"]
    lines += ["", f"The same syntheses side by side with the flood alone (no cells after it): "
              f"{alone['designs_by_outcome']['caged']} caged, "
              f"{alone['designs_by_outcome']['unresolved']} unresolved, in "
              f"{alone['synthesis_s']:.0f} s (× {data['synthesis_s'] / alone['synthesis_s']:.2f} "
              "with the cells)."]
    return _finish(lines, data, "python benchmarks/disk_proof_attempts.py")


#: The disk cascade's steps, in its order (their provers: ``CASCADES["disk"]``), by the
#: names unresolved_disk_steps.py records them under, and in words.
CASCADE_STEPS = {"cells": "first cells (20 k)", "try": "escape try (2,000 iterations)",
                 "flood": "centre flood (12 M cells, three rungs)",
                 "search": "longer escape search (30 k iterations, 3 seeds)",
                 "last_cells": "last cells (16 M)"}


def unresolved_disk_steps(data: Data) -> str:
    rows = data["rows"]
    if not rows:
        return _finish(["No candidate's centre flood ran out of its cells or its time in "
                        "the syntheses with the flood alone: nothing is left to prove again."],
                       data, "python benchmarks/unresolved_disk_steps.py")
    table = []
    for step, words in CASCADE_STEPS.items():
        runs = [r["steps"][step] for r in rows if step in r["steps"]]
        if not runs:
            continue
        reasons = Counter(p["reason"] for p in runs if p["verdict"] == "unknown")
        table.append((words, len(runs), sum(p["verdict"] == "caged" for p in runs),
                      sum(p["verdict"] == "escapes" for p in runs),
                      ", ".join(f"{n} {reason}" for reason, n in sorted(reasons.items())) or "0",
                      num(statistics.median(p["time_s"] for p in runs), 1),
                      num(max(p["time_s"] for p in runs), 1)))
    lines = grid(("step, alone", "candidates", "caged", "escapes", "unknown (reason)",
                  "median time [s]", "longest [s]"), table)
    decided = Counter(r["decided_by"] for r in rows)
    designs = len({(r["seed"], r["design"]) for r in rows})
    outcome = [f"{n} decided by the {CASCADE_STEPS[k]}" for k, n in decided.items()
               if k in CASCADE_STEPS]
    outcome += [f"{decided[None]} undecided after every step"] if decided[None] else []
    outcome += ([f"{decided['not run']} undecided before the last cells (not run on them)"]
                if decided["not run"] else [])
    lines += ["", f"`verify`'s cascade on these {len(rows)} candidates of {designs} designs: "
              f"{'; '.join(outcome)}."]
    checked = [r["verify"] for r in rows if "verify" in r]
    if checked:
        lines += ["", f"`verify` itself on {len(checked)} of them: "
                  + ", ".join(f"{c['verdict']} ({c['method']}, {c['time_s']:.0f} s)"
                              for c in checked) + "."]
    return _finish(lines, data, "python benchmarks/unresolved_disk_steps.py")


def disk_proof(data: Data) -> str:
    rows = [(r["configuration"], r["status"], f"{count(r['cubes'])} / {count(r['walls'])}",
             count(r["cells"]), num(r["time_s"], 2), r["reason"]) for r in data["rows"]]
    lines = grid(("configuration", "verdict", "cubes reached / walls", "cells", "time [s]",
                  "reason"), rows)
    return _finish(lines, data, "python benchmarks/disk_proof_table.py")


# ----------------------------------------------------------------------------------- speed

def speed(data: Data) -> str:
    rows = []
    for r in data["synthesis"]:
        fast, full = r["fast"], r["exhaustive"]
        proof = r["problem"] == "disk"
        rows.append((r["problem"],
                     f"{fast['synthesis_over_single']:.1f} / {full['synthesis_over_single']:.1f}",
                     (f"{fast['without_proof_over_single']:.1f} / "
                      f"{full['without_proof_over_single']:.1f}") if proof else "(no proof)",
                     f"{fast['solves']} / {full['solves']}",
                     f"{fast['polish_iterations']} / {full['polish_iterations']}",
                     num(r["certify_ms"], 2, unit=" ms"),
                     num(r["certify_unproven_ms"], 2, unit=" ms") if proof else "(no proof)",
                     num(r.get("certify_pose_free_ms"), 1, unit=" ms")))
    lines = grid(("problem", "synthesis in single SQP solves, fast / exhaustive",
                  "the same without the disk proof", "solves run", "polish iterations",
                  "`certify`, pose given", "without the disk proof",
                  "`certify`, pose free"), rows)
    return _finish(lines, data, "python benchmarks/speed_benchmark.py")


def speed_sweep(data: Data) -> str:
    s = data["sweep"]
    rows = [("warm 2-worker `WorkerPool` sweep", f"{s['warm_pool_designs_per_s']:.0f}", "—"),
            ("the same, `polish=False`", f"{s['warm_pool_no_polish_designs_per_s']:.0f}", "—")]
    for strategy in ("fast", "exhaustive"):
        rows.append((f"one `synthesize` per design, `strategy=\"{strategy}\"`",
                     f"{s[f'synthesize_{strategy}_designs_per_s']:.0f}",
                     f"{s[f'warm_pool_over_synthesize_{strategy}']:.1f}× "
                     f"({s[f'warm_pool_no_polish_over_synthesize_{strategy}']:.1f}× "
                     "without the polish)"))
    rows.append(("a one-design `sweep` per design, same pool",
                 f"{s['one_design_sweeps_designs_per_s']:.0f}",
                 f"{s['warm_pool_over_one_design_sweeps']:.1f}×"))
    w = s["warm_pool"]
    lines = grid((f"{s['designs']} sphere designs", "designs/s", "warm sweep over it"), rows)
    lines += ["", f"Against one `synthesize` per design the warm sweep's status differs on "
              f"{w['status_differ_from_synthesize']} designs and its margin is worse by more "
              f"than 1e-6 m on {w['margin_worse_than_synthesize']}."]
    return _finish(lines, data, "python benchmarks/speed_benchmark.py")


def startup(data: Data) -> str:
    rows = [(r["case"], num(r["median_s"], 2), num(r["ratio_to_bare"], 2),
             f"≤ {r['target']}" if r.get("target") else "")
            for r in data["rows"] if not r["case"].startswith("baseline")]
    lines = grid(("process", "median [s]", "× bare `import numpy, casadi`", "target"), rows)
    return _finish(lines, data, "python benchmarks/startup.py --repeats 11")


# ---------------------------------------------------------------------------------- sweeps

def smallest_sphere_vs_palm(data: Data) -> str:
    sqp = data["sqp_alone"]
    status = data["status"]
    rows = [(data["designs"], status.get("caged", 0), num(data["wall_s"], 1),
             num(sqp["wall_s"], 1), f"{sqp['same_status']} / {data['designs']}",
             f"{sqp['largest_margin_gap_m']:.1e}")]
    lines = grid(("designs", "caged", "sweep, default solver [s]", "the same, `--solver sqp` [s]",
                  "same status", "largest margin difference [m]"), rows)
    return _finish(lines, data, "python benchmarks/sweep_example.py")


def smallest_sphere_vs_palm_boundary(data: Data) -> str:
    rows = [(num(e["palm_side"], 3), num(e.get("smallest_caged_radius")),
             num(e.get("threshold")), num(e["eq12_bound"], 4),
             num(e.get("largest_caged_radius"))) for e in data["boundary"]]
    lines = grid(("palm side [m]", "smallest caged r [m]", "its threshold r − margin [m]",
                  "side / 2 [m]", "largest caged r [m]"), rows)
    return _finish(lines, data, "python benchmarks/sweep_example.py")


def small_sweeps(data: Data) -> str:
    medians, pool = data["median_s"], data["median_s"]["worker_pool"]
    labels = {"process": "a new process pool per sweep", "worker_pool": "one `WorkerPool`",
              "serial": "serial, in-process"}
    rows = [(labels[way], num(medians[way], 1), num(medians[way] / pool, 1, unit="×"))
            for way in ("process", "worker_pool", "serial")]
    lines = grid((f"{data['sweeps']} sweeps of {data['designs_per_sweep']} designs, "
                  f"{data['workers']} workers", "total [s]", "× `WorkerPool`"), rows)
    lines += ["", f"The same rows from all three: {'yes' if data['same_rows'] else 'no'}."]
    return _finish(lines, data, "python benchmarks/small_sweeps.py")


def sweep_throughput(data: Data) -> str:
    names = {"process": "local process pool (the default)", "serial": "serial, in-process",
             "dask": "local Dask cluster, started by the sweep",
             "dask-client": "Dask cluster already running"}
    rows = []
    for r in data["runs"]:
        label = names[r["executor"]]
        if not r["polish"]:
            label += ", `polish=False`"
        if r["solver"] != "auto":
            label += f", `solver=\"{r['solver']}\"`"
        rows.append((label, r["workers"], f"{r['certified_per_s']:.0f}",
                     f"{r['first_chunk_s']:.2f}", f"{r['steady_designs_per_s']:.0f}"))
    lines = grid(("executor", "workers", "certified designs/s, end to end",
                  "first chunk done [s]", "designs/s, steady state"), rows)
    designs = data["runs"][0]["designs"]
    lines += ["", f"{designs:,} designs (palm side × sphere radius, "
              f"{data['runs'][0]['caged']:,} caged), Parquet output, best of the interleaved "
              "repeats. Every executor gave the same rows: "
              f"{'yes' if data['same_rows_all_executors'] else 'no'}."]
    return _finish(lines, data, "python benchmarks/sweep_throughput.py")


def sweep_throughput_design(data: Data) -> str:
    rows = [(name.replace("_", " "), p["nlp_solves"], num(p["total"], 1, 1e3),
             num(p["solves"], 1, 1e3), num(p["polish"], 1, 1e3), num(p["certify"], 1, 1e3),
             num(p["other"], 1, 1e3)) for name, p in data["profile_one_design_s"].items()]
    lines = grid(("design", "NLP solves", "total [ms]", "solves [ms]", "polish [ms]",
                  "certificate [ms]", "the rest [ms]"), rows)
    policy = data.get("warm_policy")
    if policy:
        lines += ["", f"Warm starts against a cold `synthesize(starts=8)` of every design: "
                  f"{policy['mismatches']} of {policy['designs']:,} differ in status or by more "
                  f"than 1e-6 m in margin (largest gap {policy['worst_margin_gap_m']:.0e} m), in "
                  f"{policy['sweep_design_time_s']:.1f} s of design time against "
                  f"{policy['standalone_s']:.1f} s."]
    return _finish(lines, data, "python benchmarks/sweep_throughput.py")


def sweep_scaling(data: Data) -> str:
    m = data["medians"]
    rows = [("ideal: plain processes on the same chunks", num(m["ideal_2_over_1"], 2), "1"),
            ("sweep, steady state", num(m["sweep_2_over_1_steady"], 2),
             num(m["steady_share_of_ideal"], 2)),
            ("sweep, end to end", num(m["sweep_2_over_1"], 2),
             num(m["sweep_share_of_ideal"], 2))]
    lines = grid((f"median of {len(data['rounds'])} rounds", "2 workers / 1",
                  "share of the ideal"), rows)
    return _finish(lines, data, "python benchmarks/sweep_scaling.py --rounds 7")


def dask_overhead(data: Data) -> str:
    rows = [(r["executor"], num(r["worker_cpu_s"], 2), num(r["worker_cpu_over_pool"], 2))
            for r in data["rows"]]
    lines = grid((f"one worker, {data['rows'][0]['designs']} designs", "worker CPU [s]",
                  "× pool"), rows)
    return _finish(lines, data, "python benchmarks/dask_overhead.py --size 20 --repeats 5")


# ------------------------------------------------------------------------ planners, provers

RRT_METHODS = ("rrt", "rrt_paper_geom", "rrt_optimiser_pose", "rrt_margin50", "rrt_margin80",
               "ompl_rrt", "optimise", "optimise_max_margin")
RRT_LABELS = {"rrt": "our RRT", "rrt_paper_geom": "our RRT, the paper's polyhedra",
              "rrt_optimiser_pose": "our RRT, object where the optimiser put it",
              "rrt_margin50": "our RRT, goal ≥ 50 % of the optimiser's margin",
              "rrt_margin80": "our RRT, goal ≥ 80 % of the optimiser's margin",
              "ompl_rrt": "OMPL's RRT", "optimise": "optimiser + approach path",
              "optimise_max_margin": "the same, less the choice among equal-margin cages"}


def optimiser_vs_rrt(data: Data) -> str:
    rows = []
    for name, block in data["problems"].items():
        for method in RRT_METHODS:
            s = block["summary"][method]
            repaired = f" ({s['path_repaired']} repaired)" if s.get("path_repaired") else ""
            rows.append((name, RRT_LABELS[method], f"{s['successes']}/{s['runs']}{repaired}",
                         num(s["time_median_s"], 3),
                         "—" if s["time_q25_s"] is None
                         else f"{num(s['time_q25_s'], 3)}–{num(s['time_q75_s'], 3)}",
                         num(s["margin_median"], 1, 1e3),
                         num(s["path_length_median"], 2),
                         data["paper_time_s"][name] if method == "rrt" else ""))
    lines = grid(("problem", "method", "success", "time, median [s]", "time, IQR [s]",
                  "margin, median [mm]", "path length, median [rad]",
                  "the paper's RRT [s]"), rows)
    return _finish(lines, data, "python benchmarks/optimiser_vs_rrt.py")


def optimiser_vs_rrt_ratios(data: Data) -> str:
    rows = []
    for name, block in data["problems"].items():
        r = block["ratios"]
        rows.append((name, num(r.get("rrt_time_over_optimise_time"), 2),
                     num(r.get("rrt_time_over_max_margin_time"), 2),
                     num(r.get("rrt80_time_over_optimise_time"), 2),
                     num(r.get("ompl_time_over_our_rrt_time"), 2),
                     num(r.get("optimise_margin_over_rrt_margin"), 1)))
    lines = grid(("problem", "our RRT's time / the optimiser's",
                  "the same / the optimiser's, less the choice",
                  "our RRT to 80 % of the margin: time / the optimiser's",
                  "OMPL's time / our RRT's", "the optimiser's margin / our RRT's"), rows)
    return _finish(lines, data, "python benchmarks/optimiser_vs_rrt.py")


def prover_table(data: Data) -> str:
    rows = []
    for r in data["rows"]:
        capture = r.get("capture") or {}
        tilt = capture.get("rotation")
        shift = (f"{num(capture.get('translation'), 1, 1e3)}, "
                 f"{'—' if tilt is None else num(math.degrees(tilt), 1)}") if capture else "—"
        cell = (f"{1e3 * r['cell_size']:.1f} mm × {math.degrees(r['cell_angle'] or 0):.1f}°"
                if r.get("cell_size") else "—")
        verdict = r["verdict"] + (f" ({r['reason']})" if r["verdict"] == "unknown"
                                  and r.get("reason") else "")
        bracket = (f"[{num(r.get('escape_lo'))}, {num(r.get('escape_hi'))}]"
                   if "escape_lo" in r else "—")
        rows.append((f"{r['shape']}, {r['source']}'s θ̄", verdict, r["method"],
                     num(r["time_s"], 2), count(r.get("cells_visited")), cell, shift,
                     num(r["certified"]), bracket, num(r.get("threshold_time_s"), 0)))
    lines = grid(("cage", "verdict", "method", "time [s]", "cells visited", "finest cell",
                  "capture: shift [mm], tilt [deg]", "certified size [m]",
                  "true escape size [lo, hi] [m]", "bracket [s]"), rows)
    meta = data.get("meta", {})
    lines += ["", f"Cell budget: {count(meta.get('budget'))} cells per proof and "
              f"{count(meta.get('bracket_budget'))} per bisection test."]
    return _finish(lines, data, "python benchmarks/prover_table.py")


def _s(value: Any) -> str:
    return num(value, 2)


def shake_table(data: Data) -> str:
    rows = [(r["problem"], r["source"], _s(r["check_caged_down_to"]),
             _s(r["shake_stayed_down_to"]), _s(r["verify_caged_down_to"]),
             _s(r["shake_proven_escape_from"]), _s(r["verify_escape_from"]))
            for r in data["summary"]]
    lines = grid(("problem", "cage", "`check` caged down to s", "shake stayed down to s",
                  "`verify` caged down to s", "shake: proven escape from s",
                  "`verify`: escape from s"), rows)
    return _finish(lines, data, "python benchmarks/shake_table.py")


def shake_table_steps(data: Data) -> str:
    rows = []
    for r in data["rows"]:
        proven = {None: "—", True: "yes", False: "no"}[r["escape_proven"]]
        rows.append((r["problem"], r["source"], _s(r["s"]), r["pose"],
                     "caged" if r["check"] else "not caged", r["shake"],
                     "—" if r["escaped_tests"] is None else r["escaped_tests"], proven,
                     num(r["max_penetration"], 2, 1e3), num(r["shake_s"], 2),
                     r.get("verify", "—"), num(r.get("verify_s"), 1)))
    lines = grid(("problem", "cage", "s", "pose", "check", "shake", "escaped tests",
                  "escape proven", "max penetration [mm]", "shake [s]", "verify",
                  "verify [s]"), rows)
    return _finish(lines, data, "python benchmarks/shake_table.py")


# ---------------------------------------------------------------------------------- meshes

def pictures_meshes(data: Data) -> str:
    rows = [(f"`problems/{r['problem']}.toml`",
             f"{r['primitive']} ({r['primitive_size']})", num(r["margin"]),
             metres(r["clearance"]), num(r["time_s"], 1))
            for r in data["rows"] if r.get("primitive")]
    lines = grid(("problem", "caged through", "margin [m]",
                  "clearance of the whole mesh [m]", "synthesis [s]"), rows)
    return _finish(lines, data, "python benchmarks/pictures.py")


# ------------------------------------------------------------------ mesh proof pieces

def mesh_pieces(data: Data) -> str:
    rows = [(r["mesh"], r["fingers"], count(r["triangles"]), num(r["reach"], 3),
             count(r["lower_poses_per_s"]), num(r["free_share"], 2), r["spheres"],
             num(r["largest_radius"]), num(r["spheres_s"], 1), count(r["blocked_poses_per_s"]))
            for r in data["meshes"]]
    header = ("mesh", "N", "triangles", "reach ρ [m]", "MeshClearance.lower [poses/s]",
              "free share", "inner spheres", "largest [m]", "spheres [s]",
              "blocked test [poses/s]")
    return _finish(grid(header, rows), data, "python benchmarks/mesh_pieces.py")


def mesh_pieces_so3(data: Data) -> str:
    rows = [(r["level"], count(r["cells"]), count(r["edges"]),
             f"{r['radius_min_deg']:.2f}–{r['radius_max_deg']:.2f}", num(r["build_s"], 2))
            for r in data["so3"]]
    header = ("level", "cells", "edges", "angular radius [°]", "build [s]")
    return _finish(grid(header, rows), data, "python benchmarks/mesh_pieces.py")


def _attempt(row: dict[str, Any]) -> str:
    words = {"contained-primitive": "primitive", "cspace-cells": "cells",
             "se3-rrt-connect": "planner"}
    text = f"{words.get(row['method'], row['method'])} {row['verdict']} {row['time_s']:.1f} s"
    if row.get("cells"):
        text += f" ({count(row['cells'])} cells, {count(row['cells_per_s'])}/s)"
    balls = row.get("balls") or []
    caged = [ball for ball in balls if ball["verdict"] == "caged"]
    if caged:
        text += f" (its inner ball r = {caged[0]['radius']:.4f} m)"
    elif balls:
        text += f" (and {len(balls)} inner balls)"
    return text


def mesh_verify(data: Data) -> str:
    rows = [(r["case"], r["hand"], r["verdict"], r["method"] or "—", num(r["time_s"], 1),
             "—" if r.get("cpu_s") is None else num(r["cpu_s"], 1),
             "; ".join(_attempt(a) for a in r["attempts"]))
            for r in data["rows"]]
    header = ("mesh", "hand", "verdict", "method", "verify [s]", "CPU [s]",
              "attempts (time, cells visited)")
    return _finish(grid(header, rows), data, "python benchmarks/mesh_verify.py")


def mesh_plan(data: Data) -> str:
    rows = []
    for r in data["plans"]:
        goal = "—" if r["goal_verdict"] is None else f"{r['goal_verdict']} ({r['goal_method']})"
        approach = r["approach"] or f"{r['iterations']} RRT iterations"
        rows.append((r["problem"], r["method"], r["status"], goal,
                     f"{r['states']} ({approach})", metres(r["path_min_clearance"]),
                     count(r["collision_checks"]), num(r["synthesis_time_s"], 1),
                     num(r["goal_time_s"], 1), num(r["approach_time_s"], 1),
                     num(r["time_s"], 1)))
    header = ("mesh", "method", "status", "goal proven by the cascade", "path states",
              "path clearance [m]", "collision checks", "synthesis [s]", "goal proof [s]",
              "approach [s]", "plan [s]")
    return _finish(grid(header, rows), data, "python benchmarks/mesh_plan.py")


def mesh_plan_sweep(data: Data) -> str:
    s = data["sweep"]
    rows = [(num(d["scale"], 2), d["status"], d["verdict"] or "—", num(d["margin"], 4),
             num(d["verify_time_s"], 1), num(d["time_s"], 1)) for d in s["designs"]]
    lines = grid(("scale", "status", "cascade's verdict", "margin [m]", "proof [s]",
                  "design [s]"), rows)
    lines += ["", f"The {s['problem']}, `--vary {s['field']}=…`, one process: "
              f"{num(s['time_s'], 1)} s."]
    return _finish(lines, data, "python benchmarks/mesh_plan.py")


# ------------------------------------------------------------------ the prover's cost

def refactor_cost(data: Data) -> str:
    rows = []
    for r in data["rows"]:
        call, cage = r["case"].split(" ", 1)
        verdict = r["new_verdict"] + ("" if r["new_verdict"] == r["base_verdict"]
                                      else f" (reference: {r['base_verdict']})")
        rows.append((call, f"{cage.replace('-', ', ')}'s θ̄", num(r["base_s"], 3),
                     num(r["new_s"], 3), num(r["ratio"], 2), verdict))
    lines = grid(("call", "cage", "reference tree [s]", "this tree [s]", "ratio", "verdict"),
                 rows)
    lines += ["", f"The fastest of {data.get('repeats')} repeats (each the median of up to 50 "
              "calls); the trees alternate which runs first, each in its own subprocess."]
    return _finish(lines, data, "python benchmarks/refactor_cost.py --base REV")


def cell_kernels(data: Data) -> str:
    proofs = {"cells": f"uniform cells, 0.85 θ̄ ({count(data['cells_budget'])} cells)",
              "adaptive": f"leak-directed refinement, 0.8 θ̄ ({data['seconds']:.0f} s)"}
    lines = grid(("proof", "tree, path", "verdict", "cells visited", "cells classified",
                  "CPU [s]", "classified per CPU s"),
                 [(proofs[r["proof"]], r["case"], ", ".join(r["verdicts"]),
                   count(round(r["cells"])), count(round(r["evaluated"])), num(r["cpu_s"], 3),
                   count(round(r["evaluated_per_cpu_s"])))
                  for r in data["rows"]])
    lines += ["", "Medians over the repeats (CPU time after a warm-up proof in the same "
              "process)."]
    lines += ["", f"The kernels, this tree ÷ the reference tree ({data['base']}): uniform "
              f"cells {data['cells_over_reference']:.2f}×, leak-directed refinement "
              f"{data['adaptive_over_reference']:.2f}×; ÷ this tree's numpy path: "
              f"{data['cells_over_numpy']:.2f}× and {data['adaptive_over_numpy']:.2f}×."]
    return _finish(lines, data, f"python benchmarks/cell_kernels.py --base {data['base']}")


def prover_speed(data: Data) -> str:
    t = data["trees"]
    base, new = t["best"]["base"], t["best"]["new"]
    cases = [("certify optimiser prove=False", "certify, optimiser's disk cage, no proof"),
             ("certify optimiser prove=True", "certify, optimiser's disk cage, with the proof"),
             ("certify paper prove=True", "certify, paper's disk θ̄, with the proof"),
             ("cold_s", "first proof of a process (paper's θ̄)")]
    lines = grid(("call", "reference tree [CPU s]", "this tree [CPU s]", "this / reference"),
                 [(label, num(base[k], 4), num(new[k], 4), num(new[k] / base[k], 3))
                  for k, label in cases])
    ratio = t["optimiser_ratio"]
    lines += ["", f"With the proof ÷ without, optimiser's cage: reference "
              f"{ratio['base']:.0f}×, this tree {ratio['new']:.0f}× (target ≤ 25×). The "
              f"paper's θ̄: {t['paper_speedup']:.1f}× faster (target ≥ 5×).", ""]
    lines += grid(("proof", "path", "verdict", "cells", "cubes", "CPU [s]", "cells/s",
                   "peak allocations [MB]"),
                  [(r["cage"], r.get("path", "—"), r["verdict"], count(r["cells"]),
                    count(r["cubes"]),
                    num(r["seconds"], 3), count(round(r["cells_per_s"])),
                    num(r["peak_bytes"], 1, 1e-6)) for r in data["proofs"]])
    sw, rr = data["sweeps"], data["rrt"]
    lines += ["", *grid(("pair", "first", "disk designs (caged)", "sphere designs (caged)",
                         "disk designs/s", "sphere designs/s", "disk ÷ sphere",
                         "steady disk ÷ sphere"),
                        [(i, p["first"], f"{p['disk']['designs']} ({p['disk']['caged']})",
                          f"{p['sphere']['designs']} ({p['sphere']['caged']})",
                          num(p["disk"]["designs_per_s"], 2),
                          num(p["sphere"]["designs_per_s"], 2),
                          num(p["disk_over_sphere"], 3), num(p["disk_over_sphere_steady"], 3))
                         for i, p in enumerate(sw["pairs"])])]
    lines += ["", f"2-worker process-pool sweeps; disk ÷ sphere designs/s, the pairs' "
              f"median: {sw['disk_over_sphere']:.3f} end to end, "
              f"{sw['disk_over_sphere_steady']:.3f} steady (target ≥ 0.1).", ""]
    lines += grid(("paper's RRT", "seeds caged", "median CPU [s]", "proofs run (total)",
                   "proofs skipped (total)"),
                  [(shape, f"{rr[shape]['caged']}/{len(rr[shape]['runs'])}",
                    num(rr[shape]["median_s"], 3),
                    sum(r["proofs"] for r in rr[shape]["runs"]),
                    sum(r["proofs_skipped"] for r in rr[shape]["runs"]))
                   for shape in ("disk", "sphere")])
    lines += ["", f"Disk ÷ sphere RRT median: {rr['disk_over_sphere_median']:.1f}× "
              "(target ≤ 10×). Tree runs: the fastest of the repeats, each the median of "
              "several calls after a warm-up, each tree in its own subprocess."]
    return _finish(lines, data, "python benchmarks/prover_speed.py --base REV")


# ------------------------------------------------------------------ mutation testing

def _percent(value: float | None) -> str:
    return "—" if value is None else f"{100.0 * value:.1f} %"


def mutation(data: Data) -> str:
    """The mutation score per soundness-critical module (benchmarks/mutation.py)."""
    rows = [(f"`{r['module']}`", ", ".join(f"`{f}`" for f in r["functions"]), r["mutants"],
             r["killed"], r["survived"], r["equivalent"], r["timeouts"], r["not_run"],
             _percent(r["score"]), f"{r['time_s']:.0f} s", r["workers"])
            for r in data["targets"]]
    header = ("module", "functions", "mutants", "killed", "survived", "equivalent",
              "timeouts", "not run", "score", "time", "workers")
    lines = [*grid(header, rows), "",
             f"{data['tool']}, {_duration(data['time_s'])} in all (the rows' times added up; "
             f"each row's run had the workers of its column)."]
    full = data.get("full_run")
    if full:
        lines += ["", f"The last run of every target ({full['targets']} of {full['of']}, "
                      f"`--workers {full['workers']}`) took {_duration(full['time_s'])}, on "
                      f"{full['date']} (load {full['load_1min_start']} at its start)."]
    missing = data.get("not_measured", [])
    if missing:
        lines += ["", "Not measured yet: " + ", ".join(f"`{m}`" for m in missing) + "."]
    return _finish(lines, data, "python benchmarks/mutation.py --workers 2")


def escape_height(data: Data) -> str:
    rows = []
    for r in data["rows"]:
        bracket = ("∞" if r["hold"] == "caged"
                   else f"[{num(r['lower'], 1, 1e3)}, {num(r['upper'], 1, 1e3)}]")
        rows.append((r["case"], r["gravity"], r["verdict"], r["hold"], bracket,
                     num(r.get("known_rise"), 1, 1e3), count(r["cells"]),
                     num(r["cell_size"] or None, 2, 1e3), num(r["verify_s"], 3),
                     num(r["height_s"], 3), num(r["ratio"], 1), num(r.get("verify_cpu_s"), 3),
                     num(r.get("height_cpu_s"), 3), num(r.get("cpu_ratio"), 1)))
    lines = grid(("case", "gravity", "verify", "under gravity", "h: [lower, upper] [mm]",
                  "pass over the tips [mm]", "cells", "finest cell [mm]", "verify [s]",
                  "verify --gravity [s]", "ratio", "verify CPU [s]", "--gravity CPU [s]",
                  "CPU ratio"), rows)
    lines += ["", f"The fastest of {data.get('repeats', '?')} calls of each, alternating "
              "which runs first; the bracket's time includes the plain verify. The "
              f"machine's load was {num(data.get('load_1min_start'), 1)} at the start."]
    return _finish(lines, data, "python benchmarks/escape_height.py")


def adaptive_refinement(data: Data) -> str:
    """Leak-directed refinement beside the uniform levels (benchmarks/adaptive_refinement.py)."""
    rows = [(r["case"], r["variant"], r["verdict"] + (f" ({r['reason']})" if r["reason"] else ""),
             count(r["cells"]), num(r["finest_mm"] or None, 2), num(r["time_s"], 2),
             count(r["cells_per_s"]), num(r["peak_mb"], 1)) for r in data["rows"]]
    lines = grid(("case", "variant", "verdict", "cells visited", "finest cell [mm]", "time [s]",
                  "cells/s", "peak memory [MB]"), rows)
    lines += ["", f"Each proof once, in a process of its own (peak memory: the growth of its "
              f"peak resident set), with a deadline of {num(data['seconds'], 0)} s and 2 M "
              f"cells; the machine's load was {num(data.get('load_1min_start'), 1)} at the "
              "start."]
    return _finish(lines, data, "python benchmarks/adaptive_refinement.py "
                   f"--seconds {num(data['seconds'], 0)}")

def pareto_front(data: Data) -> str:
    rows = []
    for front in data["fronts"]:
        for k, p in enumerate(front["points"]):
            rotation = "—" if p["rotation"] is None else num(math.degrees(p["rotation"]), 1)
            rows.append((front["problem"] if k == 0 else "", num(p["margin"], 3, 1e3),
                         num(p["translation"], 1, 1e3), rotation, num(p["proof_s"], 3),
                         ", ".join(f"{v:.3f}" for v in p["theta"])))
    lines = grid(("problem", "margin [mm]", "capture translation [mm]",
                  "capture rotation [deg]", "proof [s]", "θ̄ [rad]"), rows)
    lines += [""] + [f"{f['problem']}: {len(f['points'])} points of {f['proven']} proven cages "
                     f"among {f['postures']} postures ({f['evaluations_per_level']} per "
                     f"level), {num(f['time_s'], 1)} s." for f in data["fronts"]]
    lines += ["", "Levels: " + ", ".join(f"{v:g}" for v in data["levels"])
              + " of the best margin."]
    return _finish(lines, data, "python benchmarks/pareto_front.py")


def capture_shake(data: Data) -> str:
    scales = list(data["rows"][0]["shake"]) if data["rows"] else []
    rows = []
    for r in sorted(data["rows"], key=lambda r: (r["theta"][2], r["position"][2])):
        held = [s for s in scales if r["shake"][s] == "stayed"]
        down_to = next((scales[k - 1] for k, s in enumerate(scales)
                        if r["shake"][s] != "stayed"), scales[-1]) if held else "—"
        chosen = ", ".join(name for name, key in (("`opening` (default)", "chosen"),
                                                  ("`capture`", "chosen_by_capture"))
                           if r.get(key))
        rows.append((f"{r['theta'][2]:.3f}", f"{r['position'][2]:.4f}",
                     num(r["margin"], 4, 1e3), num(r["translation"], 1, 1e3),
                     f"[{num(r.get('opening_lo'), 3)}, {num(r.get('opening_hi'), 3)}]",
                     chosen, down_to))
    lines = grid(("θ₃ [rad]", "sphere height [m]", "margin [mm]",
                  "capture translation [mm]", "opening threshold s (escapes, caged)",
                  "chosen by", "shake stays down to s ="), rows)
    lines += ["", "θ₁, θ₂ = 1.469, 0.102 rad for every cage; shaken at s = "
              + ", ".join(scales) + " of θ̄, seed 0; the opening bracket's ends are "
              "proofs at s·θ̄ (escapes, caged)."]
    return _finish(lines, data, "python benchmarks/capture_shake.py")


def prefer_cost(data: Data) -> str:
    rows = []
    for r in data["rows"]:
        capture, opening = r["capture"], r["opening"]
        rows.append((r["problem"], str(opening["candidates"]), num(capture["time_s"], 2),
                     num(opening["time_s"], 2),
                     ", ".join(f"{v:.3f}" for v in capture["theta"]),
                     ", ".join(f"{v:.3f}" for v in opening["theta"]), opening["chosen_by"]))
    lines = grid(("problem", "cages compared", "`--prefer capture` [s]",
                  "`--prefer opening` [s]", "θ̄ by capture [rad]", "θ̄ by opening [rad]",
                  "default chosen by"), rows)
    return _finish(lines, data, "python benchmarks/prefer_cost.py")


#: Every docs table: NAME → the function that renders it from its results file.
# -------------------------------------------------------------- hands finger by finger

def finger_hands(data: Data) -> str:
    rows = []
    for label, key in (("`solve`", "solve"), ("derivative-free search alone", "search_only")):
        r = data[key]
        shaken = (f"{r['shake_tests'] - r['shake_escaped']} of {r['shake_tests']} stayed"
                  if "shake_tests" in r else "—")
        rows.append((label, r["status"], r.get("found_by") or "—", num(r["time_s"], 1),
                     count(r["evaluations"]), count(r["proven"]), metres(r.get("gap_score")),
                     r.get("verify", "—"), num(r.get("verify_s"), 2), metres(r.get("capture_m")),
                     shaken))
    lines = grid(("run", "status", "found by", "time [s]", "gap scores", "candidates proven",
                  "gap score [m]", "`verify`", "verify [s]", "capture [m]", "MuJoCo shake"),
                 rows)
    opened = data["opened"]
    lines += ["", f"The opened hand (its start θ̄ = 0): `verify` proves it "
              f"**{opened['verdict']}** in {num(opened['time_s'], 2)} s."]
    return _finish(lines, data, "python benchmarks/finger_hands.py")


def finger_hands_sweep(data: Data) -> str:
    sweep = data["sweep"]
    rows = [(num(r["value"], 4), "caged" if r["caged"] else "not proven",
             metres(r["margin"]), num(r["time_s"], 1)) for r in sweep["rows"]]
    lines = grid((f"`{sweep['field']}` [m]", "result", "gap score [m]", "time [s]"), rows)
    return _finish(lines, data, "python benchmarks/finger_hands.py")


def _from_scratch_rows(solve: Data) -> list[tuple[str, ...]]:
    """The Shadow search scored from scratch, as a row beside ``solve``'s."""
    if "from_scratch" not in solve:
        return []
    ref = solve["from_scratch"]
    return [("`solve`, scored from scratch", ref["status"], "search", num(ref["time_s"], 1),
             count(ref["evaluations"]), "—", "—", "—", "—", "—", "—")]


def shadow_hand(data: Data) -> str:
    r = data["solve"]
    shaken = (f"{r['shake_tests'] - r['shake_escaped']} of {r['shake_tests']} stayed"
              if "shake_tests" in r else "—")
    lines = grid(("run", "status", "found by", "time [s]", "gap scores", "candidates proven",
                  "clearance [m]", "`verify`", "verify [s]", "capture [m]", "MuJoCo shake"),
                 [("`solve`", r["status"], r.get("found_by") or "—", num(r["time_s"], 1),
                   count(r["evaluations"]), count(r["proven"]), metres(r.get("clearance")),
                   r.get("verify", "—"), num(r.get("verify_s"), 2), metres(r.get("capture_m")),
                   shaken), *_from_scratch_rows(r)])
    if "from_scratch" in r:
        same = "the same" if r["from_scratch"]["same_theta"] else "**another**"
        lines += ["", f"Scored from scratch (every capsule and the palm measured at every "
                  f"score, the way out by one-step updates), the search finds {same} θ̄."]
    if "plan" in data:
        lines += ["", *grid(("`plan --method`", "status", "approach", "states",
                             "collision checks", "path proven", "min clearance [m]",
                             "approach [s]", "time [s]", "CPU [s]"),
                            [(method, p["status"], p["approach"] or "—", count(p["states"]),
                              count(p["collision_checks"]),
                              "yes" if p["path_certified"] else "no",
                              metres(p["min_clearance"]), num(p["approach_s"], 2),
                              num(p["time_s"], 1), num(p["cpu_s"], 1))
                             for method, p in data["plan"].items()])]
    if "ring" in data:
        g = data["ring"]
        shaken = (f"{g['shake_tests'] - g['shake_escaped']} of {g['shake_tests']} stayed"
                  if "shake_tests" in g else "—")
        lines += ["", "The ring (problems/shadow_ring.toml), by the ring search:", "",
                  *grid(("run", "status", "time [s]", "CPU [s]", "gaps measured",
                         "candidates proven", "clearance [m]", "`verify`", "verify [s]",
                         "MuJoCo shake"),
                        [("`solve`", g["status"], num(g["time_s"], 1), num(g["cpu_s"], 1),
                          count(g["evaluations"]), count(g["proven"]),
                          metres(g.get("clearance")),
                          f"{g.get('verify', '—')} ({g.get('method') or '—'})",
                          num(g.get("verify_s"), 2), shaken)])]
    if "opened" in data:
        opened = data["opened"]
        lines += ["", f"The opened hand (θ̄ = 0), the sphere where the cage held it: `verify` "
                  f"proves it **{opened['verdict']}** in {num(opened['time_s'], 2)} s."]
    lines += ["", f"The machine's load average: {data['load_1min_start']} at the start, "
              f"{data['load_1min_end']} at the end (2 CPUs shared)."]
    return _finish(lines, data, "python benchmarks/shadow_hand.py")


TABLES: dict[str, Callable[[Data], str]] = {
    "prover_speed": prover_speed,
    "adaptive_refinement": adaptive_refinement,
    "mesh_verify": mesh_verify,
    "mesh_plan": mesh_plan,
    "mesh_plan.sweep": mesh_plan_sweep,
    "synthesis": synthesis,
    "solver_comparison": solver_comparison,
    "fallback_study": fallback_study,
    "synthesis_equivalence": synthesis_equivalence,
    "start_rules": start_rules,
    "disk_proof_attempts": disk_proof_attempts,
    "unresolved_disk_steps": unresolved_disk_steps,
    "disk_proof": disk_proof,
    "speed": speed,
    "speed.sweep": speed_sweep,
    "startup": startup,
    "smallest_sphere_vs_palm": smallest_sphere_vs_palm,
    "smallest_sphere_vs_palm.boundary": smallest_sphere_vs_palm_boundary,
    "small_sweeps": small_sweeps,
    "sweep_throughput": sweep_throughput,
    "sweep_throughput.design": sweep_throughput_design,
    "sweep_scaling": sweep_scaling,
    "dask_overhead": dask_overhead,
    "optimiser_vs_rrt": optimiser_vs_rrt,
    "optimiser_vs_rrt.ratios": optimiser_vs_rrt_ratios,
    "prover_table": prover_table,
    "cell_kernels": cell_kernels,
    "shake_table": shake_table,
    "shake_table.steps": shake_table_steps,
    "pictures.meshes": pictures_meshes,
    "mesh_pieces": mesh_pieces,
    "mesh_pieces.so3": mesh_pieces_so3,
    "refactor_cost": refactor_cost,
    "mutation": mutation,
    "escape_height": escape_height,
    "pareto_front": pareto_front,
    "capture_shake": capture_shake,
    "prefer_cost": prefer_cost,
    "finger_hands": finger_hands,
    "finger_hands.sweep": finger_hands_sweep,
    "shadow_hand": shadow_hand,
}
