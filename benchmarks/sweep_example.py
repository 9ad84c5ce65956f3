"""The docs' sweep example: the smallest sphere the paper's hand cages, as its palm size varies.

Sweeps the paper's four-fingered hand (links 0.1 m, finger radius 0.01 m,
joints in [0, π/2]) over palm side × sphere radius, and reads off, for every
palm side, the smallest sphere radius with a certified cage. Its equivalent
on the command line::

    cageopt sweep problems/paper_sphere.toml --vary hand.palm_side=0.06:0.22:17 \\
        --vary object.radius=0.0225:0.2025:37 --out sweep.parquet
    cageopt plot sweep.parquet --x hand.palm_side --y object.radius --boundary -o margin.png

Independent check: eq. (12) bounds the distance between adjacent finger
bases — the palm side — by the sphere's diameter, so no sphere with
r < side / 2 can be caged; the boundary must lie on or above that line.

Usage: ``python benchmarks/sweep_example.py [--out DIR]`` (resumes from DIR).
Writes ``benchmarks/results/smallest_sphere_vs_palm.{png,json}``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from _common import RESULTS, ROOT, run

from cageopt.sweep import sweep
from cageopt.sweep.store import smallest_caged
from cageopt.viz import plot_sweep, save_figure

PROBLEM = ROOT / "problems" / "paper_sphere.toml"
PALM = np.linspace(0.06, 0.22, 17)  # palm side [m]
RADIUS = np.linspace(0.0225, 0.2025, 37)  # sphere radius [m]: 5 mm steps, off r = side/2


def boundary(frame: Any) -> list[dict[str, Any]]:
    """Per palm side: the smallest caged radius, the largest no-cage radius below it,
    its margin m (the conditions hold down to the threshold r − m at that cage, a
    sub-grid estimate of the boundary), and the largest caged radius."""
    line = smallest_caged(frame, "hand.palm_side", "object.radius")
    rows = []
    for side in PALM:
        here = frame[np.isclose(frame["hand.palm_side"], side)].sort_values("object.radius")
        hit = line[np.isclose(line["hand.palm_side"], side)]
        entry: dict[str, Any] = {"palm_side": float(side), "eq12_bound": float(side / 2)}
        if len(hit) == 0:
            entry.update(smallest_caged_radius=None)
        else:
            r_min = float(hit["object.radius"].iloc[0])
            below = here[(here["object.radius"] < r_min - 1e-12)]
            at = here[np.isclose(here["object.radius"], r_min)].iloc[0]
            caged = here[here["caged"].astype(bool)]
            entry.update(smallest_caged_radius=r_min,
                         largest_uncaged_below=float(below["object.radius"].max())
                         if len(below) else None,
                         margin_there=float(at["margin"]),
                         threshold=r_min - float(at["margin"]),
                         largest_caged_radius=float(caged["object.radius"].max()),
                         caged_between=bool(here[(here["object.radius"] >= r_min)
                                                 & (here["object.radius"]
                                                    <= caged["object.radius"].max())
                                                 ]["caged"].all()))
        rows.append(entry)
    return rows


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    grid = {"hand.palm_side": PALM, "object.radius": RADIUS}
    results["grid"] = {field: [float(v[0]), float(v[-1]), len(v)] for field, v in grid.items()}
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(args.out) if args.out else Path(scratch) / "sweep.parquet"
        started = time.perf_counter()
        frame = sweep(PROBLEM, grid, out=out, workers=args.workers)
        wall = time.perf_counter() - started
    counts = frame["status"].value_counts().to_dict()
    edge = boundary(frame)
    results.update({"designs": len(frame), "status": counts, "wall_s": wall,
                    "designs_per_s": len(frame) / wall, "boundary": edge,
                    "boundary_respects_eq12": all(
                        e["smallest_caged_radius"] is None
                        or e["smallest_caged_radius"] >= e["eq12_bound"] - 1e-9 for e in edge)})
    plot(frame)
    # The same grid with SQP alone (no IPOPT fallback), right after: the cost
    # of the default's fallback on a grid with many designs without a cage.
    started = time.perf_counter()
    fast = sweep(PROBLEM, grid, workers=args.workers, solver="sqp")
    sqp = {"wall_s": time.perf_counter() - started,
           "same_status": int((fast["status"] == frame["status"]).sum()),
           "largest_margin_gap_m": float((fast["margin"] - frame["margin"]).abs().max())}
    sqp["default_over_sqp_time"] = wall / sqp["wall_s"]
    results["sqp_alone"] = sqp


def plot(frame: Any) -> None:
    """The docs' picture: the margin over the grid, the boundary, and eq. (12)'s bound."""
    figure = plot_sweep(frame, "hand.palm_side", "object.radius", "margin", boundary=True,
                        title="Paper hand (N = 4, links 0.1 m): caging margin")
    axes = figure.axes[0]
    (bound,) = axes.plot(PALM, PALM / 2, ":", color="black", linewidth=1.0,
                         label="r = side / 2 (eq. 12 bound)")
    handles = [*axes.get_legend().legend_handles, bound]
    axes.legend(handles=handles, loc="upper left", fontsize="small", framealpha=0.8)
    RESULTS.mkdir(parents=True, exist_ok=True)
    save_figure(figure, RESULTS / "smallest_sphere_vs_palm.png")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="keep the sweep's Parquet directory here (resumable)")
    parser.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    run("smallest_sphere_vs_palm", measure, parser)
