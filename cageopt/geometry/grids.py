"""Cube grids: neighbour tables, and the palm's plane as a wall.

Cubes are indexed by integer triples; cube (i, j, k) shares a face with the
six of :data:`FACES` and a face, an edge or a corner with the 26 of
:data:`NEIGHBOURS`.

**The palm wall.** A sphere or a disk contains its centre, so a
collision-free motion never takes the centre through the palm polygon (the
object would meet the palm there). When the palm's plane z = 0 is a plane of
cube faces, a step between two cubes on its two sides whose common face, edge
or corner lies strictly inside the polygon (every corner of it more than
:data:`~cageopt.geometry.tolerances.SAFETY` inside every edge; the polygon is
convex) is therefore no step a motion can take. Where a path of the centre
first passes between such cubes, it crosses their common set, inside the palm.
"""

from __future__ import annotations

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.palm import PalmPolygon

#: (26, 3) integer offsets of a cube's neighbours sharing a face, edge or corner,
#: in lexicographic order.
NEIGHBOURS = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)
                       if (i, j, k) != (0, 0, 0)], dtype=np.int64)
#: (6, 3) integer offsets of a cube's face neighbours.
FACES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                 dtype=np.int64)
#: (6,) the axis each of :data:`FACES` moves along.
FACE_AXES = np.flatnonzero(FACES) % 3
#: (8, 3) the corners of the cube [−1, 1]³: the offsets of its octants' centres.
OCTANTS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
for _table in (NEIGHBOURS, FACES, FACE_AXES, OCTANTS):
    _table.setflags(write=False)


class PalmWall:
    """The palm wall (module docstring) of a grid whose cube k along z lies below
    the plane z = 0 for k < ``plane`` and above it for k ≥ ``plane``.

    ``xs`` (nx + 1,) and ``ys`` (ny + 1,) are the x and y [m] of the grid's
    corners: corner c lies between cubes c − 1 and c.
    """

    def __init__(self, palm: PalmPolygon, xs: FloatArray, ys: FloatArray, plane: int) -> None:
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        self.inside = palm.strictly_inside(np.stack([gx, gy], axis=-1))  # (nx + 1, ny + 1)
        self.plane = plane

    def barred(self, here: np.ndarray, there: np.ndarray) -> np.ndarray:
        """Whether the steps between cubes ``here`` and ``there`` ((…, 3) integer
        indices each, broadcast together) cross the wall."""
        here, there = np.broadcast_arrays(here, there)
        crosses = (here[..., 2] < self.plane) != (there[..., 2] < self.plane)
        out = np.zeros(crosses.shape, dtype=bool)
        if not crosses.any():  # most steps: the corners need not be looked up
            return out
        here, there = here[crosses], there[crosses]
        # The common set's corners: from the larger index to the smaller one + 1.
        top = np.array(self.inside.shape) - 1
        lo = np.clip(np.maximum(here[:, :2], there[:, :2]), 0, top)
        hi = np.clip(np.minimum(here[:, :2], there[:, :2]) + 1, 0, top)
        out[crosses] = (self.inside[lo[:, 0], lo[:, 1]] & self.inside[hi[:, 0], lo[:, 1]]
                        & self.inside[lo[:, 0], hi[:, 1]] & self.inside[hi[:, 0], hi[:, 1]])
        return out


__all__ = ["FACES", "FACE_AXES", "NEIGHBOURS", "OCTANTS", "PalmWall"]
