"""Navigation on the grid map: planners (``PLANNERS`` plugins) and driving their plans.

``plan_path(map, start_xy, goal_xy, planner="astar")`` gives world waypoints on the map's
inflated obstacle grid; the simulator drives them (``lovmm.sim.drive.BaseController.follow``,
``OvmmEnv.drive``) with collision checks; ``navigate(controller, map, goal)`` and
``plan_and_drive(env, goal, grid)`` do both.
"""

from lovmm.nav.controller import navigate, plan_and_drive
from lovmm.nav.planners import GridPlanner, NoPathError, line_of_sight, plan_path, smooth_path

__all__ = ["GridPlanner", "NoPathError", "line_of_sight", "navigate", "plan_and_drive", "plan_path", "smooth_path"]
