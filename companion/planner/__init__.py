"""Where to look next: the hybrid optimizer of Chapter 2 and the waypoint generator of §3.3.1.

Pure numerics: numpy in, numpy out; no I/O, no clocks, no asyncio. Seams: a local method is
one module in ``companion.planner.methods`` (``local_method.LocalMethod``); what happens at a
stop is a ``stop_policy.StopPolicy`` (``ThesisPolicy``, ``CoveragePolicy``); what the sensor
sees is a ``companion.sensor.Footprint``.
"""

from companion.planner.coverage_policy import CoveragePolicy
from companion.planner.hybrid import METHODS, HybridOptimizer, Result, maximize
from companion.planner.methods import hybrid_methods, local_methods
from companion.planner.oracle import gm_oracle, grid_oracle, map_oracle
from companion.planner.settings import PlannerConfig
from companion.planner.stop_policy import StopPolicy
from companion.planner.thesis_policy import ThesisPolicy
from companion.planner.tuning import Parameters, optimal_parameters
from companion.planner.waypoints import Waypoint, WaypointGenerator

__all__ = [
    "METHODS",
    "HybridOptimizer",
    "Result",
    "maximize",
    "hybrid_methods",
    "local_methods",
    "gm_oracle",
    "grid_oracle",
    "map_oracle",
    "Parameters",
    "optimal_parameters",
    "PlannerConfig",
    "StopPolicy",
    "ThesisPolicy",
    "CoveragePolicy",
    "Waypoint",
    "WaypointGenerator",
]
