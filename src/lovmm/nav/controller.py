"""Planning a path and driving it: ``navigate`` (a ``BaseController``) and ``plan_and_drive`` (an ``OvmmEnv``).

The planners (``lovmm.nav.planners``) plan on a ``GridMap``; the simulator drives the plan
(``lovmm.sim.drive.BaseController``, ``OvmmEnv.drive``), which never plans itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lovmm.core.grid import GridMap
from lovmm.mapping.standing import DEFAULT_ROBOT_RADIUS
from lovmm.nav.planners import GridPlanner, NoPathError, plan_path
from lovmm.sim.drive import BaseController, DriveResult


def navigate(
    controller: BaseController,
    grid_map,
    goal: Sequence[float],
    planner: str | dict | GridPlanner = "astar",
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
) -> DriveResult:
    """Plan on ``grid_map`` from the controller's pose to ``goal`` (x, y, yaw) and drive there.

    A goal with no path gives ``ok=False`` and the planner's reason (nothing is driven).
    """
    start = (controller.x, controller.y)
    try:
        path = plan_path(grid_map, start, goal[:2], planner=planner, robot_radius=robot_radius)
    except NoPathError as exc:
        return DriveResult(ok=False, reason=f"no path: {exc}", final=np.array([controller.x, controller.y, controller.yaw]),
                           trajectory=np.array([[controller.x, controller.y, controller.yaw]]), distance=0.0)
    result = controller.follow(path[1:], final_yaw=float(goal[2]) if len(goal) > 2 else None)
    result.path = path
    return result


def plan_and_drive(env: Any, goal: Any, grid: GridMap | None = None, planner: str = "astar") -> Any:
    """Plan a path to ``goal`` (x, y, yaw) on ``grid`` (default: the env's ground truth) and drive it.

    The env's ``drive`` follows the path with its ``BaseController``: it turns on the spot and
    drives straight segments, checking the base's footprint against the simulator's bodies at
    every step (the first included), so a path from an imperfect map that would hit something
    stops before it (``ok`` False, the robot where it stopped, the body named in the reason). A
    goal with no path drives nothing (``ok`` False, ``no path: ...``). Returns the env's ``NavResult``.
    """
    from lovmm.sim.household_env import ROBOT_RADIUS, NavResult

    env._require()
    goal = np.asarray(goal, dtype=np.float64)
    grid = grid if grid is not None else env.grid
    try:
        waypoints = plan_path(grid, env.base[:2], goal[:2], planner=planner, robot_radius=ROBOT_RADIUS)
    except NoPathError as exc:
        return NavResult(False, f"no path: {exc}", np.array([env.base[:2]]))
    return env.drive(waypoints, final_yaw=float(goal[2]))
