"""Pictures for the docs: the optimiser's cages of the paper's three problems
and of the mesh examples (cuboid, ellipsoid, mug), as ``cageopt render`` draws them.

For each problem, in one run and side by side: the certified max-margin cage
(``synthesize``, or composite synthesis through a primitive for a mesh), the
margin and clearance (of the whole mesh, for a mesh), the synthesis time, and
for the paper's problems the margin of the paper's own configuration.

Usage: ``python benchmarks/pictures.py [--starts 8] [--dpi 90]``.
Writes ``benchmarks/results/<problem>.png`` and ``pictures.json``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, RESULTS, ROOT, run, stop_if_interrupted

from cageopt import certify, load_problem
from cageopt.mesh.composite import synthesize_composite
from cageopt.synthesis import synthesize
from cageopt.viz.render import render_png
from cageopt.viz.scene import scene_from_payload

PAPER = {f"paper_{shape}": theta for shape, theta in PAPER_THETA.items()}
MESHES = ("cuboid", "ellipsoid", "mug")


def primitive_size(primitive: dict[str, Any]) -> str:
    """The fitted primitive's size, as the docs print it."""
    if "radius" in primitive:
        return f"r = {primitive['radius']:.4f} m"
    return (f"core {primitive['core_radius']:.4f} m, tube diameter "
            f"{primitive['tube_diameter']:.4f} m")


def picture(name: str, starts: int, dpi: int) -> dict[str, Any]:
    """Synthesise ``problems/NAME.toml``, render its cage; the row of the results."""
    problem = load_problem(ROOT / "problems" / f"{name}.toml")
    started = time.perf_counter()
    result: Any = (synthesize_composite(problem, starts=starts) if problem.object.shape == "mesh"
                   else synthesize(problem, starts=starts))
    elapsed = time.perf_counter() - started
    stop_if_interrupted()
    payload = result.to_json()
    row: dict[str, Any] = {
        "problem": name, "status": result.status.value,
        "theta": None if result.theta is None else [round(float(v), 4) for v in result.theta],
        "margin": result.margin, "clearance": result.clearance, "time_s": elapsed}
    if name in PAPER:
        paper = certify(problem, np.array(PAPER[name]))
        row.update({"paper_theta": PAPER[name], "paper_margin": paper.margin,
                    "paper_caged": paper.caged,
                    "margin_ratio": result.margin / paper.margin if paper.margin > 0
                    else math.nan})
    else:
        row["primitive"] = payload["primitive"]["shape"]
        row["primitive_size"] = primitive_size(payload["primitive"])
    out = RESULTS / f"{name}.png"
    render_png(scene_from_payload(payload, problem), out, surface=True, dpi=dpi)
    row["png"] = f"benchmarks/results/{out.name}"
    return row


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    RESULTS.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for name in (*PAPER, *MESHES):
        row = picture(name, args.starts, args.dpi)
        rows.append(row)
        print(f"{name:14s} {row['status']:9s} margin {row['margin']:.4f} m  "
              f"{row['time_s']:.1f} s", file=sys.stderr, flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--dpi", type=int, default=90)
    run("pictures", measure, parser)
