"""The centre flood's blocked cubes, one cube at a time in one compiled call
(numba): the algorithm and its numpy reference are
:func:`cageopt.proofs.disk_cubes.cube_search`; the arithmetic here follows it
step by step (the cells' centres, half diagonals, axis triangles, their centre
axes and Δ), so both paths give the same class and the same cell count for
every cube (``tests/test_kernels.py``).

Arrays: the hand's bodies as in :mod:`.disk`; cube ``centres`` (C, 3) [m];
``probe_offsets`` (P, 3) [m] from a cube's centre and ``probe_axes`` (A, 3);
``roots`` (R, 3, 3) the root axis triangles.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cageopt.kernels.disk import FREE, OPEN, _classify_one, _free

_SQRT3 = math.sqrt(3.0)


@njit(cache=True, fastmath=False)
def _unit(x: float, y: float, z: float) -> tuple[float, float, float]:
    norm = math.sqrt(x * x + y * y + z * z)
    return x / norm, y / norm, z / norm


@njit(cache=True, fastmath=False)
def _axis_cell(tris: np.ndarray, g: int, i: int, radius: float
               ) -> tuple[float, float, float, float]:
    """The centre axis of the triangle ``tris[g, i]`` (3, 3) and the largest
    motion of a disk point when its axis turns within it, 2 r sin(α/2) [m]."""
    cx, cy, cz = _unit(tris[g, i, 0, 0] + tris[g, i, 1, 0] + tris[g, i, 2, 0],
                       tris[g, i, 0, 1] + tris[g, i, 1, 1] + tris[g, i, 2, 1],
                       tris[g, i, 0, 2] + tris[g, i, 1, 2] + tris[g, i, 2, 2])
    cosine = math.inf
    for v in range(3):
        cosine = min(cosine, tris[g, i, v, 0] * cx + tris[g, i, v, 1] * cy
                     + tris[g, i, v, 2] * cz)
    cosine = min(max(cosine, -1.0), 1.0)
    return cx, cy, cz, radius * math.sqrt(max(2.0 - 2.0 * cosine, 0.0))


@njit(cache=True, fastmath=False)
def _cell_at(where: np.ndarray, tris: np.ndarray, g: int, i: int, radius: float,
             centre: np.ndarray, normal: np.ndarray) -> float:
    """Cell ``i`` of generation ``g``: its centre into ``centre`` (3,), its
    centre axis into ``normal`` (3,), and its axis turn 2 r sin(α/2) [m]."""
    for k in range(3):
        centre[k] = where[g, i, k]
    normal[0], normal[1], normal[2], turn = _axis_cell(tris, g, i, radius)
    return turn


@njit(cache=True, fastmath=False)
def _split_axes(tris: np.ndarray, g: int, i: int, h: int, at: int) -> None:
    """The four children of the geodesic triangle ``tris[g, i]`` into
    ``tris[h, at:at + 4]`` (``split_triangles``' order)."""
    # Element by element: no temporary arrays (one allocation per split cost a
    # tenth of the kernel's time).
    t = tris[g, i]  # one view for the whole split, not one per element read
    ab = _unit(t[0, 0] + t[1, 0], t[0, 1] + t[1, 1], t[0, 2] + t[1, 2])
    bc = _unit(t[1, 0] + t[2, 0], t[1, 1] + t[2, 1], t[1, 2] + t[2, 2])
    ca = _unit(t[2, 0] + t[0, 0], t[2, 1] + t[0, 1], t[2, 2] + t[0, 2])
    for k in range(3):
        a, b, c = t[0, k], t[1, k], t[2, k]
        tris[h, at, 0, k], tris[h, at, 1, k], tris[h, at, 2, k] = a, ab[k], ca[k]
        tris[h, at + 1, 0, k], tris[h, at + 1, 1, k], tris[h, at + 1, 2, k] = ab[k], b, bc[k]
        tris[h, at + 2, 0, k], tris[h, at + 2, 1, k], tris[h, at + 2, 2, k] = ca[k], bc[k], c
        tris[h, at + 3, 0, k], tris[h, at + 3, 1, k], tris[h, at + 3, 2, k] = ab[k], bc[k], ca[k]


@njit(cache=True, fastmath=False)
def _probe(starts: np.ndarray, ends: np.ndarray, finger_radius: float,
           edge_starts: np.ndarray, edge_ends: np.ndarray, centre: np.ndarray,
           offsets: np.ndarray, axes: np.ndarray, radius: float, steps: int,
           safety: float) -> bool:
    """Whether a probe disk of the cube is provably free (points first, then axes)."""
    point = np.empty(3)
    for p in range(offsets.shape[0]):
        for k in range(3):
            point[k] = centre[k] + offsets[p, k]
        for a in range(axes.shape[0]):
            if _free(starts, ends, finger_radius, edge_starts, edge_ends, point, axes[a],
                     radius, steps, safety):
                return True
    return False


@njit(cache=True, fastmath=False)
def _split_cell(where: np.ndarray, rho: np.ndarray, tris: np.ndarray, now: int, i: int,
                made: int, turn: float, cube_split: float, octants: np.ndarray) -> int:
    """The children of cell ``i`` of generation ``now`` written into the other
    generation from ``made`` on (``cube_search``'s order): its cube into 8
    when ρ ≥ ``cube_split`` × ``turn`` [m], else its axis triangle into 4;
    the new count of the other generation's cells."""
    nxt = 1 - now
    if rho[now, i] >= cube_split * turn:  # the cube into 8
        offset = rho[now, i] / (2.0 * _SQRT3)
        for j in range(8):
            for k in range(3):
                where[nxt, made + j, k] = where[now, i, k] + offset * octants[j, k]
            rho[nxt, made + j] = 0.5 * rho[now, i]
            for v in range(3):
                for k in range(3):
                    tris[nxt, made + j, v, k] = tris[now, i, v, k]
        return made + 8
    _split_axes(tris, now, i, nxt, made)  # the axis triangle into 4
    for j in range(4):
        for k in range(3):
            where[nxt, made + j, k] = where[now, i, k]
        rho[nxt, made + j] = rho[now, i]
    return made + 4


@njit(cache=True, fastmath=False)
def blocked_cubes(starts: np.ndarray, ends: np.ndarray, finger_radius: float,
                  edge_normals: np.ndarray, apothem: float, edge_starts: np.ndarray,
                  edge_ends: np.ndarray, centres: np.ndarray, side: float, radius: float,
                  probe_offsets: np.ndarray, probe_axes: np.ndarray, roots: np.ndarray,
                  octants: np.ndarray, finest: float, per_cube: int, cube_split: float,
                  steps: int, chord_steps: int, safety: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(C,) whether each cube is blocked, (C,) the cells it took and (C,)
    whether it ran into ``per_cube`` (``cube_search``; a cell splits its cube
    when ρ ≥ ``cube_split`` × its axis turn). Cells are copied
    element by element: numba's slice assignments and views cost a quarter of
    the kernel's time."""
    count = centres.shape[0]
    blocked = np.zeros(count, dtype=np.bool_)
    capped = np.zeros(count, dtype=np.bool_)
    spent = np.zeros(count, dtype=np.int64)
    capacity = 8 * per_cube + 8
    where = np.empty((2, capacity, 3))
    rho = np.empty((2, capacity))
    tris = np.empty((2, capacity, 3, 3))
    normal, centre = np.empty(3), np.empty(3)
    order, hit = np.arange(starts.shape[0]), np.empty(1, dtype=np.int64)
    probes = probe_offsets.shape[0] * probe_axes.shape[0]
    for c in range(count):
        spent[c] = probes
        if _probe(starts, ends, finger_radius, edge_starts, edge_ends, centres[c],
                  probe_offsets, probe_axes, radius, steps, safety):
            continue
        now, size = 0, roots.shape[0]
        for i in range(size):
            for k in range(3):
                where[now, i, k] = centres[c, k]
                for v in range(3):
                    tris[now, i, v, k] = roots[i, v, k]
            rho[now, i] = 0.5 * side * _SQRT3
        while True:
            if size == 0:
                blocked[c] = True
                break
            if spent[c] - probes + size > per_cube:
                capped[c] = True
                break
            nxt, made, decided = 1 - now, 0, False
            for i in range(size):
                turn = _cell_at(where, tris, now, i, radius, centre, normal)
                delta = rho[now, i] + turn
                spent[c] += 1
                kind = _classify_one(starts, ends, finger_radius, edge_normals, apothem,
                                     edge_starts, edge_ends, centre, normal, radius,
                                     delta + safety, turn, steps, chord_steps, safety, order,
                                     hit)
                if kind == FREE or (kind == OPEN and delta <= finest):
                    decided = True
                    break
                if kind != OPEN:
                    continue
                made = _split_cell(where, rho, tris, now, i, made, turn, cube_split, octants)
            if decided:
                break
            now, size = nxt, made
    return blocked, spent, capped
