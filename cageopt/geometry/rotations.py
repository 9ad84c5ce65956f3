"""Rotations: unit quaternions [w, x, y, z] (Hamilton convention, scalar first)
and 3 × 3 rotation matrices, in numpy.

A quaternion q rotates a vector v as q v q*; its matrix R gives R v. The
poses of the palm frame carry a quaternion (P ← object); the prover's cells
carry rotation matrices (the axis of a disk or torus is the third column).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cageopt._validate import FloatArray
from cageopt.errors import ProblemError
from cageopt.geometry.tolerances import DEGENERATE


def quaternion_matrix(w: float, x: float, y: float, z: float) -> FloatArray:
    """(3, 3) rotation matrix of the quaternion ``w + xi + yj + zk`` (normalised
    here, so any nonzero quaternion works): ``R v`` rotates ``v`` as ``q v q*``.

    numpy only (scipy.spatial costs ~0.6 s to import, more than a solve).
    """
    norm2 = w * w + x * x + y * y + z * z
    if not norm2 > 0.0 or not math.isfinite(norm2):
        raise ProblemError("object.quaternion", "must be a nonzero finite quaternion")
    s = 2.0 / norm2
    return np.array([
        [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
        [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
        [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
    ])


def multiply(p: FloatArray, q: FloatArray) -> FloatArray:
    """(4,) the Hamilton product p q of quaternions [w, x, y, z]."""
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def about(axis: Any, angle: float) -> FloatArray:
    """(4,) the quaternion of a rotation by ``angle`` [rad] about the unit ``axis`` (3,)."""
    half = 0.5 * angle
    return np.concatenate([[math.cos(half)], math.sin(half) * np.asarray(axis, float)])


def matrix_quaternion(matrix: FloatArray) -> FloatArray:
    """(4,) the unit quaternion [w, x, y, z] of a (3, 3) rotation matrix
    (Shepperd's method: the largest of 1 + trace and the diagonal's pivots)."""
    m = np.asarray(matrix, dtype=float)
    trace = float(np.trace(m))
    pivots = [trace, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(pivots))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    return out / np.linalg.norm(out)


def perpendicular_basis(normals: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors u, v spanning the plane of each unit normal n, with
    (u, v, n) right-handed: u = n × e (e = e_x, or e_y when n is near e_x),
    v = n × u. ``normals`` is (3,) or (M, 3); u and v have its shape."""
    normals = np.asarray(normals, dtype=float)
    if normals.ndim == 1:
        helper = (np.array([1.0, 0.0, 0.0]) if abs(normals[0]) < 0.9
                  else np.array([0.0, 1.0, 0.0]))
        u = np.cross(normals, helper)
        u /= np.linalg.norm(u)
        return u, np.cross(normals, u)
    # The cross products written out (this runs for every capsule fcl is given).
    nx, ny, nz = normals.T
    near = np.abs(nx) >= 0.9  # then e = e_y, else e_x
    zero = np.zeros_like(nx)
    u = np.stack([np.where(near, -nz, zero), np.where(near, zero, nz),
                  np.where(near, nx, -ny)], axis=1)
    u /= np.sqrt(np.einsum("ij,ij->i", u, u))[:, None]
    ux, uy, uz = u.T
    v = np.stack([ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux], axis=1)
    return u, v


def frames(normals: FloatArray) -> FloatArray:
    """(M, 3, 3) rotation matrices whose third columns are the (M, 3) unit
    ``normals`` exactly (the first two: :func:`perpendicular_basis`)."""
    u, v = perpendicular_basis(normals)
    return np.stack([u, v, np.asarray(normals, dtype=float)], axis=2)


def rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """(4,) the unit quaternion of the smallest rotation taking unit vector
    ``a`` to unit vector ``b`` (3,) each (half a turn when they are opposite)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cross = np.cross(a, b)
    q = np.array([1.0 + float(a @ b), *cross])
    norm = float(np.linalg.norm(q))
    if norm < DEGENERATE:  # opposite: any perpendicular axis, half a turn
        perp, _ = perpendicular_basis(a)
        return np.array([0.0, *perp])
    return q / norm


def slerp(qa: FloatArray, qb: FloatArray, s: float) -> FloatArray:
    """Spherical linear interpolation (shortest arc) at parameter s ∈ [0, 1]."""
    dot = float(qa @ qb)
    if dot < 0.0:
        qb, dot = -qb, -dot
    if dot > 1.0 - DEGENERATE:
        q = qa + s * (qb - qa)
        return q / np.linalg.norm(q)
    omega = math.acos(dot)
    q = (math.sin((1.0 - s) * omega) * qa + math.sin(s * omega) * qb) / math.sin(omega)
    return q / np.linalg.norm(q)


def rotation_angle(q: FloatArray, qs: FloatArray) -> FloatArray:
    """(n,) rotation angles [rad] between a quaternion (4,) and (n, 4) quaternions."""
    return 2.0 * np.arccos(np.clip(np.abs(qs @ q), 0.0, 1.0))


def matrix_quaternions(rotations: FloatArray) -> FloatArray:
    """(M, 4) unit quaternions [w, x, y, z] of (M, 3, 3) rotation matrices
    (Shepperd's method: the largest of the four squared components is taken
    from the trace, the others from off-diagonal sums, so no division is small)."""
    r = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    trace = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    squares = np.stack([1.0 + trace, 1.0 + 2.0 * r[:, 0, 0] - trace,
                        1.0 + 2.0 * r[:, 1, 1] - trace, 1.0 + 2.0 * r[:, 2, 2] - trace], axis=1)
    pick = np.argmax(squares, axis=1)
    big = 0.5 * np.sqrt(np.maximum(squares[np.arange(len(r)), pick], 0.0))
    four = 4.0 * big
    sums = {(0, 1): r[:, 2, 1] - r[:, 1, 2], (0, 2): r[:, 0, 2] - r[:, 2, 0],
            (0, 3): r[:, 1, 0] - r[:, 0, 1], (1, 2): r[:, 0, 1] + r[:, 1, 0],
            (1, 3): r[:, 0, 2] + r[:, 2, 0], (2, 3): r[:, 1, 2] + r[:, 2, 1]}
    out = np.empty((len(r), 4))
    for k in range(4):
        rows = pick == k
        out[rows, k] = big[rows]
        for j in range(4):
            if j != k:
                out[rows, j] = sums[(min(j, k), max(j, k))][rows] / four[rows]
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def random_quaternions(rng: np.random.Generator, count: int) -> FloatArray:
    """(count, 4) uniformly distributed unit quaternions (Shoemake 1992)."""
    u1, u2, u3 = rng.random((3, count))
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    return np.stack([b * np.cos(2 * np.pi * u3), a * np.sin(2 * np.pi * u2),
                     a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3)], axis=1)


__all__ = ["about", "frames", "matrix_quaternions", "multiply", "perpendicular_basis",
           "quaternion_matrix", "random_quaternions", "rotation_angle", "rotation_between",
           "slerp"]
