"""Synthesis speed and global optimality on the paper's three problems.

Measures, in one run and side by side:

* the median wall time of one NLP solve (every start of every repetition) and
  of a full synthesis (all starts, polish, certificate), for the default
  method (SQP with IPOPT as fallback) and, interleaved with it, for IPOPT
  alone; their ratio;
* the margin reached, next to the margin of the paper's own configuration;
* a dense grid search over θ̄ and the placement: margins, enclosure and
  clearance screened with code written independently of the package (its own
  kinematics, eqs. 11–17 and 2-D geometry), then the best screened points
  certified in order by ``certify`` (which adds self-collision): the best
  certified grid margin, and the ratio optimiser / grid.

Usage: ``python benchmarks/synthesis_benchmark.py [--repeats 10] [--grid 41]``.
Writes ``benchmarks/results/synthesis.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from typing import Any

import numpy as np
from _common import PAPER_THETA, ROOT, run, stop_if_interrupted

from cageopt import certify, load_problem
from cageopt.objects import Pose
from cageopt.synthesis import synthesize

# --- an independent model of the hand, vectorised over many configurations ---------

def profiles(theta: np.ndarray, palm_radius: float, length: float):
    """(M, L+1) signed radial coordinates and heights for (M, L) joint angles."""
    psi = np.cumsum(theta, axis=1)
    rho = palm_radius + np.concatenate([np.zeros((len(theta), 1)),
                                        np.cumsum(length * np.cos(psi), axis=1)], axis=1)
    z = np.concatenate([np.zeros((len(theta), 1)), np.cumsum(length * np.sin(psi), axis=1)],
                       axis=1)
    return rho, z


def point_segment(px, pz, ax, az, bx, bz):
    """Distance in 2-D from points (px, pz) to segments a–b (broadcast)."""
    dx, dz = bx - ax, bz - az
    t = np.clip(((px - ax) * dx + (pz - az) * dz) / (dx * dx + dz * dz), 0.0, 1.0)
    return np.hypot(ax + t * dx - px, az + t * dz - pz)


def segment_segment(a0, a1, b0, b1):
    """2-D distance between segments (no crossing test needed: we ask for > 0 gaps
    and a crossing has distance 0 at an endpoint-to-segment check only if it touches;
    crossings are caught by the sign test below)."""
    d = np.minimum.reduce([
        point_segment(*a0, *b0, *b1), point_segment(*a1, *b0, *b1),
        point_segment(*b0, *a0, *a1), point_segment(*b1, *a0, *a1)])

    def side(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    crossing = (side(a0, a1, b0) * side(a0, a1, b1) < 0) & (side(b0, b1, a0) * side(b0, b1, a1) < 0)
    return np.where(crossing, 0.0, d)


def enclosed_on_axis(rho, z, heights, fingers):
    """Winding number ≠ 0 for centres (0, h): signed crossings of the horizontal ray
    from the centre, in the mid-plane between two fingers, with the cage surface's
    trace there (the chord midpoints of every trapezoid: ρ·cos(π/N))."""
    scale = math.cos(math.pi / fingers)
    count = np.zeros(rho.shape[:1] + heights.shape[-1:])
    for j in range(rho.shape[1] - 1):
        z0, z1 = z[:, j:j + 1], z[:, j + 1:j + 2]
        r0, r1 = scale * rho[:, j:j + 1], scale * rho[:, j + 1:j + 2]
        h = heights[None, :]
        up = (z0 <= h) & (z1 > h)
        down = (z1 <= h) & (z0 > h)
        t = (h - z0) / np.where(z1 != z0, z1 - z0, 1.0)
        right = (r0 + t * (r1 - r0)) > 0.0
        count += np.where(up & right, 1, 0) - np.where(down & right, 1, 0)
    return count != 0


def sphere_margin(rho, length, fingers, radius):
    d = 2.0 * np.abs(rho) * math.sin(math.pi / fingers)

    def s(a, b):
        return np.sqrt(1.0 - ((a - b) / (2 * length)) ** 2)

    thresholds = [np.maximum(d[:, j], d[:, j + 1]) / 2 * s(d[:, j], d[:, j + 1])
                  for j in range(1, rho.shape[1] - 1)]
    s1 = s(d[:, 0], d[:, 1])
    a = s1 * np.maximum(d[:, 0], d[:, 1]) / (2 + s1 * np.abs(d[:, 0] - d[:, 1]) / length)
    thresholds.append(np.maximum(a, s1 * d[:, 1] / 2))  # paper's (12)-(13)
    thresholds.append(np.abs(rho[:, -1]))
    return radius - np.max(thresholds, axis=0)


def disk_margin(rho, z, fingers, radius):
    c = math.cos(2 * math.pi / fingers)
    tip = rho.shape[1] - 1
    worst = np.zeros(len(rho))
    for j in range(tip + 1):
        for k in range(tip + 1):
            if j < k:
                worst = np.maximum(worst, np.hypot(rho[:, j] - rho[:, k], z[:, j] - z[:, k]))
            if not j == k == tip:
                worst = np.maximum(worst, np.sqrt(rho[:, j] ** 2 + rho[:, k] ** 2
                                                  - 2 * c * rho[:, j] * rho[:, k]
                                                  + (z[:, j] - z[:, k]) ** 2))
    return radius - worst / 2


def grid_search(problem, shape, n, max_certified=5000):
    """Best grid margin among configurations with an enclosed, collision-free
    placement on the palm axis (sphere, disk)."""
    hand = problem.hand
    length = float(hand.link_lengths[0])
    lo, hi = hand.joint_limits[:, 0], hand.joint_limits[:, 1]
    axes = [np.linspace(lo[j], hi[j], n) for j in range(hand.links)]
    theta = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, hand.links)
    rho, z = profiles(theta, hand.palm_radius, length)
    r, rf, N = problem.object.size, hand.finger_radius, hand.fingers
    if shape == "sphere":
        margin = sphere_margin(rho, length, N, r)
    else:
        margin = disk_margin(rho, z, N, r)
        margin = np.where(np.abs(rho[:, -1]) * math.sin(math.pi / N) <= rf, margin, -np.inf)
    order = np.argsort(-margin)
    heights = np.linspace(0.0, 0.4, 401)
    checked = 0
    for start in range(0, len(order), 2000):  # best first, in blocks
        idx = order[start:start + 2000]
        if margin[idx[0]] == -np.inf:
            break
        R, Z = rho[idx], z[idx]
        ok = enclosed_on_axis(R, Z, heights, N)
        for j in range(hand.links):
            a = (R[:, j:j + 1], Z[:, j:j + 1])
            b = (R[:, j + 1:j + 2], Z[:, j + 1:j + 2])
            h = heights[None, :]
            if shape == "sphere":
                gap = point_segment(0.0, h, a[0], a[1], b[0], b[1]) - r - rf
            else:
                gap = segment_segment((a[0], a[1]), (b[0], b[1]), (-r, h), (r, h)) - rf
            ok &= gap > 0
        ok &= heights[None, :] > (r if shape == "sphere" else 0.0)
        # Grid points that pass the screen above, best first, until the package's
        # full certificate (self-collision included) accepts one.
        for k in np.flatnonzero(ok.any(axis=1)):
            checked += 1
            h = float(heights[np.flatnonzero(ok[k])[ok[k].sum() // 2]])
            if certify(problem, theta[idx[k]], Pose(np.array([0.0, 0.0, h]))).caged:
                return float(margin[idx[k]]), theta[idx[k]], h, len(theta), checked
            if checked >= max_certified:
                return float("nan"), None, None, len(theta), checked
    return float("nan"), None, None, len(theta), checked


def measure(args: argparse.Namespace, results: dict[str, Any]) -> None:
    rows: list[dict[str, Any]] = results.setdefault("rows", [])
    for shape in ("sphere", "disk", "ring"):
        problem = load_problem(ROOT / "problems" / f"paper_{shape}.toml")
        synthesize(problem)  # build and warm the program once
        synth_times: dict[str, list[float]] = {"auto": [], "ipopt": []}
        solve_times: dict[str, list[float]] = {"auto": [], "ipopt": []}
        iterations: dict[str, list[int]] = {"auto": [], "ipopt": []}
        found: dict[str, list[Any]] = {"auto": [], "ipopt": []}
        for _ in range(args.repeats):  # interleaved: both see the same machine load
            for solver in ("auto", "ipopt"):
                started = time.perf_counter()
                result = synthesize(problem, solver=solver)
                synth_times[solver].append(time.perf_counter() - started)
                stop_if_interrupted()
                solve_times[solver] += [s.time_s for s in result.starts]
                iterations[solver] += [s.iterations for s in result.starts]
                found[solver].append(result)
        result = found["auto"][-1]
        papers = certify(problem, PAPER_THETA[shape])
        row = {
            "problem": shape,
            "status": result.status.value,
            "margin": result.margin,
            "paper_margin": papers.margin,
            "theta": [round(float(v), 4) for v in result.theta],
            "height_or_centre": [round(float(v), 4) for v in result.object_pose.position],
            "solvers_used": sorted({s.solver for r in found["auto"] for s in r.starts}),
            "solve_median_ms": 1e3 * statistics.median(solve_times["auto"]),
            "iterations_median": statistics.median(iterations["auto"]),
            "synthesis_median_ms": 1e3 * statistics.median(synth_times["auto"]),
            "starts": len(result.starts),
            "starts_converged": sum(s.status.converged for s in result.starts),
            "ipopt_margin": found["ipopt"][-1].margin,
            "ipopt_solve_median_ms": 1e3 * statistics.median(solve_times["ipopt"]),
            "ipopt_iterations_median": statistics.median(iterations["ipopt"]),
            "ipopt_synthesis_median_ms": 1e3 * statistics.median(synth_times["ipopt"]),
        }
        row["synthesis_speedup_over_ipopt"] = (row["ipopt_synthesis_median_ms"]
                                               / row["synthesis_median_ms"])
        row["solve_speedup_over_ipopt"] = row["ipopt_solve_median_ms"] / row["solve_median_ms"]
        if shape == "ring":
            row.update(grid_margin=0.5 * problem.object.tube_diameter, grid_points=0,
                       grid_note="(18) bounds the margin by d_ring/2 (tips meeting)")
        else:
            started = time.perf_counter()
            grid_margin, grid_theta, grid_h, count, checked = grid_search(problem, shape,
                                                                          args.grid)
            stop_if_interrupted()
            row.update(grid_margin=grid_margin, grid_points=count, grid_certify_calls=checked,
                       grid_theta=None if grid_theta is None else grid_theta.round(4).tolist(),
                       grid_height=grid_h, grid_s=time.perf_counter() - started)
        row["optimiser_over_grid"] = row["margin"] / row["grid_margin"]
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=10)
    parser.add_argument("--grid", type=int, default=41, help="grid points per joint")
    run("synthesis", measure, parser)
