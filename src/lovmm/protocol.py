"""The evaluation protocol's names and thresholds, defined once.

This module is in the bottom layer: it imports nothing from lovmm.

Two sets of navigation modes exist because they name different things:

- :data:`AGENT_NAV_MODES` are how the household agent drives (``OvmmAgent(nav=...)``,
  ``lovmm run --nav``, ``lovmm demos --nav``): ``"map"`` queries the vision-language map for a
  standing pose and plans on the agent's grid; ``"gt"`` drives to the scene's annotated
  ground-truth standing poses.
- :data:`EVAL_NAV_MODES` are the evaluation conditions of the paper's tables (``lovmm eval
  --nav``, the ``nav`` of a result): ``"map"`` as above; ``"fnr"`` the fixed navigation routes
  (the tables' FNR rows), which the agent runs as its ``"gt"`` mode
  (:data:`AGENT_NAV_OF_EVAL_NAV`).
"""

from __future__ import annotations

__all__ = ["AGENT_NAV_MODES", "AGENT_NAV_OF_EVAL_NAV", "EVAL_NAV_MODES", "SOLVED_TSR", "SPLITS", "VIEWS", "solved"]

SPLITS = ("train", "val", "test")  # the seed splits: demos train/val, checkpoint selection val, tables test
VIEWS = ("robot", "workspace-gt")  # the observation frames (``OvmmEnv(view=...)``): the robot's camera, or the workspace's

AGENT_NAV_MODES = ("map", "gt")  # how the agent drives: the map's standing poses, or the annotated ground-truth ones
EVAL_NAV_MODES = ("map", "fnr")  # the tables' navigation conditions: the map, or fixed navigation routes (FNR)
AGENT_NAV_OF_EVAL_NAV = {"map": "map", "fnr": "gt"}  # the agent mode an evaluation condition runs

SOLVED_TSR = 1.0 - 1e-6  # a task success rate at or above this is a solved episode (TSR 1 up to float error)


def solved(tsr: float) -> bool:
    """Whether an episode of this task success rate counts as solved."""
    return float(tsr) >= SOLVED_TSR
