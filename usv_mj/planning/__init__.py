"""Global path planning on the static map (paper §3.3): inflated occupancy grid, Theta* and grid A*."""

from usv_mj.planning.grid import OccupancyGrid, OccupancyGridConfig
from usv_mj.planning.theta_star import PlanningError, PlanResult, astar, path_length, prune_waypoints, theta_star

__all__ = [
    "OccupancyGrid",
    "OccupancyGridConfig",
    "PlanResult",
    "PlanningError",
    "astar",
    "path_length",
    "prune_waypoints",
    "theta_star",
]
