"""Pictures for the README: the optimiser's cages of the paper's three problems
and of the mesh examples (cuboid, ellipsoid, mug), as ``cageopt render`` draws them.

For each problem, in one run and side by side: the certified max-margin cage
(``synthesize``, or composite synthesis through a primitive for a mesh), the
margin and clearance, and for the paper's problems the margin of the paper's
own configuration and the ratio of the two.

Usage: ``python benchmarks/render_readme.py [--starts 8] [--dpi 90]``.
Writes ``benchmarks/results/<problem>.png``, ``render_readme.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, RESULTS, ROOT, write_results

from cageopt import certify, load_problem
from cageopt.mesh.composite import synthesize_composite
from cageopt.synthesis import synthesize
from cageopt.viz.render import render_png
from cageopt.viz.scene import scene_from_payload

PAPER = {f"paper_{shape}": theta for shape, theta in PAPER_THETA.items()}
MESHES = ("cuboid", "ellipsoid", "mug")


def _metres(value: float) -> str:
    return f"{value:.1e}" if abs(value) < 1e-3 else f"{value:.4f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=8)
    parser.add_argument("--dpi", type=int, default=90)
    args = parser.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    for name in (*PAPER, *MESHES):
        problem = load_problem(ROOT / "problems" / f"{name}.toml")
        started = time.perf_counter()
        result: Any
        if problem.object.shape == "mesh":
            result = synthesize_composite(problem, starts=args.starts)
        else:
            result = synthesize(problem, starts=args.starts)
        elapsed = time.perf_counter() - started
        payload = result.to_json()
        row: dict[str, Any] = {
            "problem": name, "status": result.status.value,
            "theta": None if result.theta is None else [round(float(v), 4)
                                                        for v in result.theta],
            "margin": result.margin, "clearance": result.clearance, "time_s": elapsed,
        }
        if name in PAPER:
            paper = certify(problem, np.array(PAPER[name]))
            row.update({"paper_theta": PAPER[name], "paper_margin": paper.margin,
                        "paper_caged": paper.caged,
                        "margin_ratio": result.margin / paper.margin
                        if paper.margin > 0 else math.nan})
        else:
            row["primitive"] = payload.get("primitive", {}).get("shape")
        out = RESULTS / f"{name}.png"
        render_png(scene_from_payload(payload, problem), out, surface=True, dpi=args.dpi)
        row["png"] = str(out.relative_to(ROOT))
        rows.append(row)
        print(f"{name:14s} {row['status']:9s} margin {row['margin']:.4f} m"
              + (f"  paper {row['paper_margin']:.4f} m  ratio {row['margin_ratio']:.2f}"
                 if name in PAPER else f"  (through its {row['primitive']})")
              + f"  {elapsed:.1f} s")
    lines = ["| problem | status | θ̄ found [rad] | margin [m] | clearance [m] | paper θ̄ [rad] "
             "| paper margin [m] | ratio | time [s] |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        paper = (f"{row['paper_theta']} | {row['paper_margin']:.4f} | {row['margin_ratio']:.2f}"
                 if "paper_theta" in row else f"(mesh through its {row['primitive']}) | — | —")
        lines.append(f"| {row['problem']} | {row['status']} | {row['theta']} | "
                     f"{row['margin']:.4f} | {_metres(row['clearance'])} | {paper} | "
                     f"{row['time_s']:.1f} |")
    write_results("render_readme", rows, "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
