"""Navigation on the grid map: planners (``PLANNERS`` plugins) and the base controller.

``plan_path(map, start_xy, goal_xy, planner="astar")`` gives world waypoints on the map's
inflated obstacle grid; ``BaseController.follow(waypoints, final_yaw)`` drives them in PyBullet
with collision checks; ``navigate(controller, map, goal)`` does both.
"""

from lovmm.nav.controller import BaseController, DriveResult, navigate, planar_pose
from lovmm.nav.planners import GridPlanner, NoPathError, line_of_sight, plan_path, smooth_path

__all__ = ["BaseController", "DriveResult", "GridPlanner", "NoPathError", "line_of_sight", "navigate",
           "plan_path", "planar_pose", "smooth_path"]
