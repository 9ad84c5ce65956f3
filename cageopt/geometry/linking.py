"""The Gauss linking number of two closed polylines (numpy only)."""

from __future__ import annotations

import numpy as np

from cageopt._validate import FloatArray


def linking_number(loop_a: FloatArray, loop_b: FloatArray) -> float:
    """Gauss linking number of two closed polylines, (n, 3) and (m, 3)
    (each closes from its last vertex to its first).

    Exact for polylines: the sum over segment pairs of the signed solid angle
    of the quadrilateral they span (Klenin & Langowski, 2000), over 4π.
    """
    a0, a1 = loop_a, np.roll(loop_a, -1, axis=0)
    b0, b1 = loop_b, np.roll(loop_b, -1, axis=0)
    p1, p2 = a0[:, None, :], a1[:, None, :]
    p3, p4 = b0[None, :, :], b1[None, :, :]
    r13, r14, r23, r24 = p3 - p1, p4 - p1, p3 - p2, p4 - p2

    def unit(v: FloatArray) -> FloatArray:
        norm = np.linalg.norm(v, axis=-1, keepdims=True)
        return np.divide(v, norm, out=np.zeros_like(v), where=norm > 0)

    n1, n2 = unit(np.cross(r13, r14)), unit(np.cross(r14, r24))
    n3, n4 = unit(np.cross(r24, r23)), unit(np.cross(r23, r13))

    def angle(u: FloatArray, v: FloatArray) -> FloatArray:
        return np.arcsin(np.clip(np.einsum("...k,...k->...", u, v), -1.0, 1.0))

    omega = angle(n1, n2) + angle(n2, n3) + angle(n3, n4) + angle(n4, n1)
    sign = np.sign(np.einsum("...k,...k->...", np.cross(p4 - p3, p2 - p1), r13))
    return float((omega * sign).sum() / (4.0 * np.pi))


__all__ = ["linking_number"]
