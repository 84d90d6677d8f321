"""Where to look next: the hybrid optimizer of Chapter 2 and the waypoint generator of §3.3.1.

Pure numerics: numpy in, numpy out; no I/O, no clocks, no asyncio.
"""

from companion.planner.hybrid import METHODS, HybridOptimizer, Result, maximize
from companion.planner.oracle import gm_oracle, grid_oracle, map_oracle
from companion.planner.tuning import Parameters, optimal_parameters
from companion.planner.waypoints import Waypoint, WaypointGenerator

__all__ = [
    "METHODS",
    "HybridOptimizer",
    "Result",
    "maximize",
    "gm_oracle",
    "grid_oracle",
    "map_oracle",
    "Parameters",
    "optimal_parameters",
    "Waypoint",
    "WaypointGenerator",
]
