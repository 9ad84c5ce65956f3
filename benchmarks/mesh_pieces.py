"""Speeds and sizes of the pieces a mesh proof is built from: the SO(3) cells
(cells, edges, angular radii and build time per level), MeshClearance.lower
(poses per second for each shipped mesh against its problem's hand), the inner
spheres (balls, largest radius, reach, time) and the blocked test on them
(poses per second).

MeshClearance and the blocked test are timed on uniformly random poses whose
reference lies where the object can touch the hand (the hand's bounding ball
grown by the object's reach: the region a cell prover floods):
``--poses`` poses, ``--repeats`` times, the median reported. The hands: the
mug's problem (the paper's two-fingered hand) at the paper's ring θ̄
[0.914, 1.069, 0.669]; the cuboid's and the ellipsoid's problems at θ̄ = [1, 1, 1].

Usage: ``python benchmarks/mesh_pieces.py [--poses 4000] [--repeats 3] [--level 6]``.
Writes ``benchmarks/results/mesh_pieces.json`` and ``.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

from cageopt.collision import MeshClearance
from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.so3_cells import so3_cells
from cageopt.geometry.sphere_set_bounds import spheres_blocked
from cageopt.mesh.inner_spheres import inner_spheres
from cageopt.problem import load_problem

#: (problem file, θ̄) per shipped mesh problem.
MESHES = {"mug": ("mug.toml", PAPER_THETA["ring"]),
          "cuboid": ("cuboid.toml", [1.0, 1.0, 1.0]),
          "ellipsoid": ("ellipsoid.toml", [1.0, 1.0, 1.0])}


def so3_levels(top: int) -> list[dict[str, Any]]:
    rows = []
    for level in range(top + 1):
        so3_cells.cache_clear()
        began = time.perf_counter()
        cells = so3_cells(level)
        rows.append({"level": level, "cells": cells.count, "edges": len(cells.edges),
                     "radius_min_deg": float(np.degrees(cells.radius.min())),
                     "radius_max_deg": float(np.degrees(cells.radius.max())),
                     "build_s": time.perf_counter() - began})
        print(f"  level {level}: {cells.count:,} cells", file=sys.stderr)
    return rows


def random_poses(shape: HandShape, reach: float, count: int, seed: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Positions uniform in the ball where the object can touch the hand (the hand's
    bounding ball grown by the reach), uniform rotations (Shoemake)."""
    rng = np.random.default_rng(seed)
    centre, radius = shape.bounding_sphere()
    radius += reach
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    positions = centre + radius * rng.random((count, 1)) ** (1.0 / 3.0) * direction
    u1, u2, u3 = rng.random((3, count))
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    quaternions = np.stack([b * np.cos(2 * np.pi * u3), a * np.sin(2 * np.pi * u2),
                            a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3)], axis=1)
    return positions, quaternions


def timed(run: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        run()
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def mesh_row(name: str, poses: int, repeats: int) -> dict[str, Any]:
    file, theta = MESHES[name]
    problem = load_problem(ROOT / "problems" / file)
    mesh = problem.object.mesh  # type: ignore[attr-defined]
    began = time.perf_counter()
    spheres = inner_spheres(mesh)
    spheres_s = time.perf_counter() - began
    clearance = MeshClearance(problem.hand, np.array(theta), np.asarray(mesh.vertices),
                              np.asarray(mesh.faces), spheres.reference)
    shape = HandShape.of(problem.hand, np.array(theta))
    positions, quaternions = random_poses(shape, clearance.reach, poses, seed=1)
    lower = clearance.lower(positions, quaternions)
    lower_s = timed(lambda: clearance.lower(positions, quaternions), repeats)
    delta = np.full(poses, 0.005)
    blocked = spheres_blocked(lambda x: shape.sphere_clearance(x, 0.0), positions, quaternions,
                              delta, spheres.centres, spheres.radii, spheres.reference)
    blocked_s = timed(lambda: spheres_blocked(
        lambda x: shape.sphere_clearance(x, 0.0), positions, quaternions, delta,
        spheres.centres, spheres.radii, spheres.reference), repeats)
    print(f"  {name}: {poses / lower_s:,.0f} poses/s", file=sys.stderr)
    return {"mesh": name, "problem": file, "theta": theta, "fingers": problem.hand.fingers,
            "triangles": len(mesh.faces), "reach": clearance.reach,
            "lower_poses_per_s": poses / lower_s, "free_share": float(np.mean(lower > 0.0)),
            "spheres": spheres.count, "largest_radius": float(spheres.radii[0]),
            "spheres_s": spheres_s, "blocked_poses_per_s": poses / blocked_s,
            "blocked_share_at_5mm": float(np.mean(blocked))}


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    results.update(poses=args.poses, repeats=args.repeats, so3=[], meshes=[])
    print("SO(3) cells", file=sys.stderr)
    results["so3"] = so3_levels(args.level)
    stop_if_interrupted()
    print("meshes", file=sys.stderr)
    for name in MESHES:
        results["meshes"].append(mesh_row(name, args.poses, args.repeats))
        stop_if_interrupted()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=4000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--level", type=int, default=6)
    run("mesh_pieces", measure, parser)


if __name__ == "__main__":
    main()
