"""Planners: the paper's RRT as the baseline, and collision-free approach
paths to the optimiser's cage.

``plan(problem, method="optimise" | "rrt", seed=0, ...)`` returns a
:class:`PlanResult` (status, path from ``start.theta``, final certificate,
statistics).
"""

from cageopt.planners.api import METHOD_ALIASES, METHODS, plan
from cageopt.planners.connect import ConnectResult, rrt_connect
from cageopt.planners.model import Optimum, PlanningModel, ShapePlanning
from cageopt.planners.motion import GEOMETRIES, default_pose
from cageopt.planners.result import PlanResult, PlanStats, PlanStatus
from cageopt.planners.rrt import RRTOptions, rrt

__all__ = [
    "GEOMETRIES",
    "METHODS",
    "METHOD_ALIASES",
    "ConnectResult",
    "Optimum",
    "PlanResult",
    "PlanStats",
    "PlanStatus",
    "PlanningModel",
    "RRTOptions",
    "ShapePlanning",
    "default_pose",
    "plan",
    "rrt",
    "rrt_connect",
]
