"""The prover's geometry, in numpy: tolerances, rotations, distances and sound
bounds, the palm polygon, the hand's shape at one configuration, cube grids,
orientation cells (the axis lines of RP², and SO(3): :mod:`.so3_cells`) and the
blocked test on balls inside an object (:mod:`.sphere_set_bounds`). It imports
nothing of cageopt but the foundation (``errors``, ``_validate``): the model
and the prover build on it."""

from cageopt.geometry.hand_shape import HandShape
from cageopt.geometry.orientations import (
    AxisCells,
    OrientationCells,
    axis_cells,
    single_orientation,
)
from cageopt.geometry.palm import PalmPolygon
from cageopt.geometry.tolerances import SAFETY

__all__ = ["SAFETY", "AxisCells", "HandShape", "OrientationCells", "PalmPolygon",
           "axis_cells", "single_orientation"]
