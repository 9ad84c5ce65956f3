"""The hand at one configuration as the prover sees it: link segments with
their capsule radius, and the palm (a convex polygon, or a segment for a
two-fingered hand). Our own numpy geometry, not fcl's."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import numpy as np

from cageopt._validate import FloatArray
from cageopt.geometry.distances import (
    circle_samples,
    nearest_segment_distance,
    point_polygon_distance,
    polygon_normal,
    samples_for,
    segments_disk_distance,
)
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.rotations import perpendicular_basis


class Kinematics(Protocol):
    """What :meth:`HandShape.of` needs of a hand (:class:`cageopt.hand.Hand`,
    :class:`cageopt.hand_model.HandModel`)."""

    @property
    def palm_vertices(self) -> FloatArray: ...

    def segments(self, theta: Any) -> tuple[FloatArray, FloatArray, FloatArray]: ...


@dataclass(frozen=True)
class HandShape:
    """A hand at one configuration as plain geometry.

    Attributes:
        starts: (K, 3) link segment starts [m].
        ends: (K, 3) link segment ends [m].
        finger_radius: the largest radius of the capsules around the link
            segments [m] (every body lies within it of its core).
        palm: (N, 3) palm polygon vertices in order (a segment for N = 2) [m].
        radii: (K,) each link's capsule radius [m], or None: all ``finger_radius``.
    """

    starts: FloatArray
    ends: FloatArray
    finger_radius: float
    palm: FloatArray
    radii: FloatArray | None = None

    @classmethod
    def of(cls, hand: Kinematics, theta: FloatArray) -> HandShape:
        starts, ends, radii = hand.segments(theta)
        thickest = float(radii.max())
        return cls(starts, ends, thickest, np.asarray(hand.palm_vertices, dtype=float),
                   None if bool(np.all(radii == thickest)) else radii)

    @cached_property
    def link_radii(self) -> FloatArray:
        """(K,) each link's capsule radius [m]."""
        if self.radii is not None:
            return np.asarray(self.radii, dtype=float)
        return np.full(len(self.starts), float(self.finger_radius))

    @cached_property
    def polygon(self) -> PalmPolygon | None:
        """The palm as a polygon with its half-planes (None for a palm segment)."""
        return None if len(self.palm) == 2 else PalmPolygon(self.palm)

    @property
    def vertices(self) -> FloatArray:
        """(n, 3) every vertex of every body: their convex hull contains the hand bodies'
        axes and polygon (the capsules stick out by ``finger_radius``)."""
        return np.concatenate([self.starts, self.ends, self.palm])

    def box(self) -> tuple[FloatArray, FloatArray]:
        """(3,) lower and upper corners [m] of a box containing every hand body."""
        points = self.vertices
        return points.min(axis=0) - self.finger_radius, points.max(axis=0) + self.finger_radius

    def bounding_sphere(self) -> tuple[FloatArray, float]:
        """Centre (3,) and radius [m] of a ball containing every hand body."""
        points = self.vertices
        centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
        radius = float(np.linalg.norm(points - centre, axis=1).max()) + self.finger_radius
        return centre, radius

    def palm_edges(self) -> list[tuple[FloatArray, FloatArray]]:
        """The palm's edges (its one segment for N = 2)."""
        if len(self.palm) == 2:
            return [(self.palm[0], self.palm[1])]
        return [(self.palm[i], self.palm[(i + 1) % len(self.palm)])
                for i in range(len(self.palm))]

    def sphere_clearance(self, centres: FloatArray, radius: float) -> FloatArray:
        """Signed clearance [m] of spheres of ``radius`` at (M, 3) ``centres``:
        min over bodies of (distance to the body's core − radius − body thickness).
        > 0 free, ≤ 0 touching or penetrating; 1-Lipschitz in the centre."""
        links = nearest_segment_distance(centres, self.starts, self.ends,
                                         radius + self.link_radii)
        return np.minimum(point_polygon_distance(centres, self.palm) - radius, links)

    def curve_clearance(self, samples: FloatArray, cover: float, thickness: float) -> float:
        """Lower bound [m] on the clearance of a tube of radius ``thickness`` around
        a curve known by (M, 3) ``samples`` with covering bound ``cover``."""
        return float(self.sphere_clearance(samples, thickness).min()) - cover

    def _palm_within(self, centre: FloatArray, normal: FloatArray, radius: float,
                     distance: float) -> bool:
        """Whether the palm could be nearer than ``distance`` to the disk: no disk
        point is nearer to the palm's plane than the centre's height less
        ``radius · sin(tilt)``, nor nearer to the palm than the centre's
        distance less ``radius``."""
        palm_normal = polygon_normal(self.palm)
        height = abs(float((centre - self.palm[0]) @ palm_normal))
        tilt = float(np.linalg.norm(np.cross(normal, palm_normal)))
        bound = max(height - radius * tilt,
                    float(point_polygon_distance(centre[None], self.palm)[0]) - radius)
        return bound < distance

    def disk_clearance(self, centre: FloatArray, normal: FloatArray, radius: float,
                       tolerance: float) -> float:
        """Lower bound [m] on the clearance of a zero-thickness disk (centre (3,),
        unit normal (3,), ``radius`` [m]); at most ``tolerance`` [m] below the truth.

        Links: :func:`segments_disk_distance` minus the finger radius. Palm: the
        closest pair of two planar convex sets has a palm edge point or a rim
        point (if both were interior the planes would be parallel and the same
        distance is reached on a boundary), so its edges (exact, as segments)
        and the rim sampled within ``tolerance`` suffice.
        """
        links = segments_disk_distance(self.starts, self.ends, centre, normal, radius)
        best = float((links - self.link_radii).min())
        edges = self.palm_edges()
        palm = segments_disk_distance(np.array([a for a, _ in edges]),
                                      np.array([b for _, b in edges]), centre, normal, radius)
        best = min(best, float(palm.min()))
        if len(self.palm) > 2 and self._palm_within(centre, normal, radius, best):
            axis_x, axis_y = perpendicular_basis(normal)
            rim, cover = circle_samples(centre, axis_x, axis_y, radius,
                                        samples_for(radius, tolerance))
            best = min(best, float(point_polygon_distance(rim, self.palm).min()) - cover)
        return float(best)


__all__ = ["HandShape", "Kinematics"]
