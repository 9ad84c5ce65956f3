"""Cells in which an object surely meets the hand, proven by balls it contains.

The object (a mesh, say) contains closed balls B(c_k, s_k) in its own frame
(:mod:`cageopt.mesh.inner_spheres`); a pose puts its ``reference`` point at a
position p and turns it by R: c_k lands at X_k = p + R (c_k − reference).

**Argument.** A configuration-space cell is a cube of positions times a set
of orientations; moving from the cell's centre pose to any pose of it moves
every object point within ρ of the reference by at most Δ (half the cube's
diagonal plus :func:`cageopt.geometry.so3_cells.point_motion` of ρ and the
orientation cell's radius). Every c_k is such a point: it lies in the solid,
which lies within ρ of the reference. Let g(X) be the signed clearance of a
point to the hand — the smallest distance from X to a body's core less that
body's thickness — so that a ball of radius s at X meets a body when
g(X) < s. g is 1-Lipschitz. If g(X_k) − s_k < −Δ at the centre pose, then at
any pose of the cell c_k is at some X' with |X' − X_k| ≤ Δ, so
g(X') − s_k < 0: the ball meets the hand there, and so does the object. That
is, a capsule core within s_k + r_f − Δ of X_k, or the palm polygon within
s_k − Δ. Every comparison carries :data:`BLOCK_MARGIN`.

The clearance is passed in as a function of points (e.g. the prover's hand
shape, ``lambda x: shape.sphere_clearance(x, 0.0)``); it must never exceed
the true clearance (exact distances qualify).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from cageopt._validate import FloatArray
from cageopt.geometry.so3_cells import quaternion_matrices

#: Margin [m] in the blocked comparison (rounding of the distances, ~1e-16 m).
BLOCK_MARGIN = 1e-9


class PointClearance(Protocol):
    """(P,) the signed clearance [m] of (P, 3) points to the hand: the smallest
    distance to a body's core less its thickness (≤ 0 inside a body), never more
    than the true value."""

    def __call__(self, points: FloatArray, /) -> FloatArray: ...


def sphere_centres(positions: FloatArray, quaternions: FloatArray, centres: FloatArray,
                   reference: FloatArray) -> FloatArray:
    """(M, K, 3) where each of K ball centres (object frame [m]) lands when the
    object's ``reference`` (3,) is placed at each of (M, 3) ``positions`` [m],
    turned by (M, 4) ``quaternions`` [w, x, y, z]."""
    rotations = quaternion_matrices(quaternions)
    offsets = np.asarray(centres, dtype=float) - np.asarray(reference, dtype=float)
    return (np.atleast_2d(np.asarray(positions, dtype=float))[:, None, :]
            + np.einsum("mij,kj->mki", rotations, offsets))


def spheres_blocked(clearance: PointClearance, positions: FloatArray, quaternions: FloatArray,
                    delta: FloatArray, centres: FloatArray, radii: FloatArray,
                    reference: FloatArray) -> npt.NDArray[np.bool_]:
    """(M,) True where every pose within ``delta`` (M,) [m] of the centre pose
    (``positions`` (M, 3) [m], ``quaternions`` (M, 4)) puts one of the balls
    (``centres`` (K, 3), ``radii`` (K,) [m], object frame, ``reference`` (3,))
    into a hand body (module docstring). ``delta`` may also be (M, K): a bound
    on each ball centre's own motion over the cell."""
    placed = sphere_centres(positions, quaternions, centres, reference)
    count, balls = placed.shape[:2]
    gaps = clearance(placed.reshape(-1, 3)).reshape(count, balls) - np.asarray(radii)[None]
    motion = np.asarray(delta, dtype=float)
    motion = motion[:, None] if motion.ndim == 1 else motion
    return np.any(gaps < -(motion + BLOCK_MARGIN), axis=1)


__all__ = ["BLOCK_MARGIN", "PointClearance", "sphere_centres", "spheres_blocked"]
