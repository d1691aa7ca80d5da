"""``OvmmEnv``: one OVMM episode in a household scene, with navigation and pick/place.

``OvmmEnv(task, split, seed)`` runs one episode of a task of ``lovmm.sim.ovmm_tasks``::

    env = OvmmEnv("officeroom-table-corner-tidy-food", "test", 0)
    env.reset()
    env.instruction          # "toss the food boxes on the office room desk to the grey trash bin in the corner"
    env.lang                 # the manipulation phrase the model hears: "toss the food boxes to the grey trash bin"
    env.navigate(env.standing_pose("office room desk"))  # plan on the ground-truth grid and drive
    obs = env.observe()      # top-down heightmap of the workspace in front of the robot
    env.pick(pick_pose)      # in that workspace's frame; the object is carried while driving
    env.navigate(...); env.place(place_pose)
    env.tsr, env.done

The robot starts at a random free pose from which it can drive to the task's workspaces.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lovmm.data.episode import Observation
from lovmm.mapping.grid import GridMap
from lovmm.registry import SCENES, TASKS
from lovmm.sim import poses
from lovmm.sim.env import EpisodeStatus, StepResult, episode_rng
from lovmm.sim.occupancy import occupancy_map
from lovmm.sim.ovmm_tasks import OvmmError, OvmmTask, household_instruction, ovmm_spec
from lovmm.sim.robot import MobileSuctionRobot, PrimitiveResult
from lovmm.sim.scenes.base import SceneLayout, SceneWorkspace
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World

ROBOT_RADIUS = 0.36  # half-diagonal of the 0.55 m x 0.45 m base
NAV_STEP = 0.05  # metres between the poses the base is moved through while following a path
# The robot starts at least this far from every obstacle, so any start can turn in place.
START_CLEARANCE = ROBOT_RADIUS + 0.1


@dataclass
class NavResult:
    """Outcome of ``OvmmEnv.navigate``: the driven path and whether the goal was reached."""

    ok: bool
    reason: str
    path: np.ndarray  # (n, 2) world xy of the poses the base went through
    length: float = 0.0


class OvmmEnv(EpisodeStatus):
    """One OVMM episode: the scene, the task's objects on its workspaces, the mobile robot."""

    def __init__(self, task: str, split: str = "test", seed: int = 0, renderer: str | None = None) -> None:
        seed = self._check_episode(split, seed, OvmmError)
        self.spec = ovmm_spec(task)
        task = self.spec.name  # an alias names the same episodes
        self.task_name, self.split, self.seed, self.renderer = task, split, seed, renderer
        self.world: World | None = None
        self.task: Task | None = None
        self.layout: SceneLayout | None = None
        self.robot: MobileSuctionRobot | None = None
        self.n_steps = 0
        self.driven: list[np.ndarray] = []
        self._verb = self.spec.verbs[0]
        self._obs_cache: dict[str, tuple[Observation, np.ndarray]] = {}

    # -- setup ------------------------------------------------------------------------
    def reset(self, start_pose: np.ndarray | None = None) -> None:
        """Build the scene, the task's objects and the robot at a random free pose."""
        self.close()
        self.world = World(self.renderer)
        self.layout = SCENES.build(self.spec.scene, seed=self.seed).load(self.world.cid)
        pick_ws = self.layout.workspace(self.spec.pick_workspace).as_workspace()
        place_name = self.spec.place_workspace
        place_ws = pick_ws if place_name is None else self.layout.workspace(place_name).as_workspace()
        self.workspace_frames = {pick_ws.name: pick_ws, place_ws.name: place_ws}
        rng = episode_rng(self.task_name, self.split, self.seed)
        task_cls: type[OvmmTask] = TASKS.get(self.task_name)
        self.task = task_cls().tabletop
        self.task.reset(self.world, pick_ws, place_ws, rng, self.split)
        self._verb = self.spec.verbs[int(rng.integers(len(self.spec.verbs)))]
        self.grid = occupancy_map(self.layout, self.world)
        base = self._random_start(rng) if start_pose is None else np.asarray(start_pose, dtype=np.float64)
        self.robot = MobileSuctionRobot(self.world, _base_pose7(base))
        self.base = np.asarray(base[:3], dtype=np.float64)
        self.start = self.base.copy()
        self.driven = [self.base[:2].copy()]
        self.n_steps, self._obs_cache = 0, {}

    def _random_start(self, rng: np.random.Generator) -> np.ndarray:
        from scipy import ndimage

        free = ~self.grid.blocked(START_CLEARANCE)
        # only where the robot can drive to the task's workspaces (not a pocket behind a plant)
        comp, _ = ndimage.label(~self.grid.blocked(ROBOT_RADIUS), structure=np.ones((3, 3), dtype=bool))
        goals = {comp[self.grid.world_to_cell(self.standing_pose(n)[:2])] for n in self.spec.workspaces}
        if 0 in goals or len(goals) != 1:
            raise OvmmError(f"scene '{self.layout.name}': the standing poses of {', '.join(self.spec.workspaces)} "
                            "are not connected by free floor")
        free &= comp == goals.pop()
        rr, cc = np.nonzero(free)
        if not len(rr):
            raise OvmmError(f"scene '{self.layout.name}' has no free start pose")
        # start away from the workspaces' standing poses, so navigation has something to do, and
        # off the workspaces themselves (a robot is not parked on the carpet it is to work on)
        xy = self.grid.cell_to_world(np.stack([rr, cc], axis=1))
        stands = np.array([ws.standing_pose[:2] for ws in self.layout.workspaces.values()])
        far = np.min(np.hypot(xy[:, None, 0] - stands[None, :, 0], xy[:, None, 1] - stands[None, :, 1]), axis=1) > 0.5
        for ws in self.layout.workspaces.values():
            far &= np.array([not ws.contains_xy(q, margin=START_CLEARANCE) for q in xy])
        xy = xy[far] if far.any() else xy
        i = int(rng.integers(len(xy)))
        return np.array([xy[i, 0], xy[i, 1], float(rng.uniform(-math.pi, math.pi))])

    # -- language ---------------------------------------------------------------------
    @property
    def lang(self) -> str:
        """The manipulation phrase of the current step (what the tabletop model was trained on)."""
        return self._require().lang

    @property
    def instruction(self) -> str:
        """The full household instruction of the current step (Table V, this episode's verb)."""
        return household_instruction(self.spec, self.lang, self._verb)

    @property
    def subtasks(self) -> list[dict[str, Any]]:
        """Ground-truth subtasks of a step: workspace phrase, role, standing pose (the D_i entries)."""
        names = self.spec.workspaces
        roles = ["pick-place"] if len(names) == 1 else ["pick", "place"]
        return [{"workspace": n, "role": r, "target": self.layout.workspace(n).standing_pose.tolist()}
                for n, r in zip(names, roles)]

    def standing_pose(self, workspace: str) -> np.ndarray:
        """The ground-truth (x, y, yaw) standing pose of a workspace of this scene."""
        return self.layout.workspace(workspace).standing_pose.copy()

    # -- navigation -------------------------------------------------------------------
    def navigate(self, goal: np.ndarray, grid: GridMap | None = None, planner: str = "astar") -> NavResult:
        """Plan a path to ``goal`` (x, y, yaw) on ``grid`` (default: the ground truth) and drive it.

        The base moves through poses ``NAV_STEP`` apart; each is checked against the
        ground-truth obstacles, so a path from an imperfect map that would hit something stops
        there (``ok`` False, the robot where it stopped).
        """
        from lovmm.nav.planners import NoPathError, plan_path

        self._require()
        goal = np.asarray(goal, dtype=np.float64)
        grid = grid if grid is not None else self.grid
        try:
            waypoints = plan_path(grid, self.base[:2], goal[:2], planner=planner, robot_radius=ROBOT_RADIUS)
        except NoPathError as exc:
            return NavResult(False, f"no path: {exc}", np.array([self.base[:2]]))
        truth = self.grid.blocked(ROBOT_RADIUS - 0.08, unknown_is_blocked=True)
        driven = [self.base[:2].copy()]
        heading = float(self.base[2])
        for a, b in itertools.pairwise(waypoints):
            seg = np.asarray(b) - np.asarray(a)
            n = max(1, math.ceil(np.linalg.norm(seg) / NAV_STEP))
            if np.linalg.norm(seg) > 1e-6:
                heading = math.atan2(seg[1], seg[0])
            for k in range(1, n + 1):
                xy = np.asarray(a) + seg * k / n
                cell = self.grid.world_to_cell(xy)
                if not self.grid.in_grid(cell) or (truth[cell] and len(driven) > 1 and not truth[self.grid.world_to_cell(driven[0])]):
                    self._set_base(np.array([*driven[-1], heading]))
                    self.driven += driven[1:]
                    return NavResult(False, f"collision ahead at ({xy[0]:.2f}, {xy[1]:.2f})", np.array(driven),
                                     _polyline_length(driven))
                driven.append(xy)
        self._set_base(np.array([goal[0], goal[1], goal[2]]))
        self.driven += driven[1:]
        return NavResult(True, "arrived", np.array(driven), _polyline_length(driven))

    def _set_base(self, base: np.ndarray) -> None:
        self.base = np.asarray(base, dtype=np.float64)
        self.robot.move_base(_base_pose7(self.base))  # a held object rides along
        self._obs_cache = {}

    # -- observation ----------------------------------------------------------------------
    def observed_workspace(self) -> SceneWorkspace | None:
        """The scene workspace in front of the robot (None when it faces none)."""
        self._require()
        return self.layout.observed_workspace(self.base)

    def _render(self) -> tuple[Observation, np.ndarray, SceneWorkspace]:
        ws = self.observed_workspace()
        if ws is None:
            raise OvmmError(
                f"the robot at ({self.base[0]:.2f}, {self.base[1]:.2f}) faces no workspace; navigate to one of "
                f"{', '.join(self.layout.workspaces)} first"
            )
        if ws.name not in self._obs_cache:
            self._obs_cache[ws.name] = self.world.render_workspace(self._frame(ws))
        obs, seg = self._obs_cache[ws.name]
        return obs, seg, ws

    def _frame(self, ws: SceneWorkspace):
        return self.workspace_frames.get(ws.name) or ws.as_workspace()

    def observe(self) -> Observation:
        """Top-down RGB-D heightmap of the workspace in front of the robot."""
        return self._render()[0]

    def segmentation(self) -> np.ndarray:
        """Body-id segmentation aligned with ``observe()``."""
        return self._render()[1]

    # -- manipulation ---------------------------------------------------------------------
    def oracle_act(self) -> tuple[np.ndarray, np.ndarray]:
        """The expert's (pick_pose, place_pose) from the pick workspace's observation.

        The robot must face the pick workspace; the place pose is in the place workspace frame.
        """
        task = self._require()
        obs, seg, ws = self._render()
        if ws.name != self.spec.pick_workspace:
            raise OvmmError(f"the oracle picks on the {self.spec.pick_workspace}; the robot faces the {ws.name}")
        act = task.oracle(obs, seg)
        if act is None:
            raise TaskResetError(f"{self.task_name}: the oracle has no move (nothing left, or the target is hidden)")
        return act

    def _result(self, res: PrimitiveResult, counted: bool = True) -> StepResult:
        """The step result of a primitive's outcome; ``counted`` steps use up the budget."""
        self.n_steps += int(counted)
        self._obs_cache = {}
        return StepResult(res.ok, res.reason, self._require().tsr(), self.done)

    def _facing(self) -> Workspace | PrimitiveResult:
        """The frame of the workspace in front of the robot, or the failure of facing none."""
        try:
            return self._frame(self._render()[2])
        except OvmmError as exc:
            return PrimitiveResult(False, str(exc))

    def step(self, pick_pose: np.ndarray, place_pose: np.ndarray) -> StepResult:
        """Pick and place on the one workspace in front of the robot (single-workspace tasks).

        The robot's ``pick_and_place``, as in ``TabletopEnv.step``; a pose that is not 7 finite
        numbers raises ``ValueError``.
        """
        task = self._require()
        poses.check_pose(pick_pose, "pick pose")
        poses.check_pose(place_pose, "place pose")
        if self.done:
            return StepResult(False, "the episode is over", task.tsr(), True)
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            return self._result(frame)
        graspable = self.world.graspable_bodies()
        return self._result(self.robot.pick_and_place(frame, pick_pose, frame, place_pose, graspable))

    def pick(self, pick_pose: np.ndarray, approach: float = 0.1) -> StepResult:
        """Suction an object at ``pick_pose`` (frame of the workspace in front) and hold it for carrying.

        The robot's ``pick``; then the arm parks above the base with the object, which rides
        along while the robot drives. A failed pick uses up a step.
        """
        task = self._require()
        poses.check_pose(pick_pose, "pick pose")
        if self.held is not None:
            return StepResult(False, "already holding an object; place it first", task.tsr(), self.done)
        if self.done:
            return StepResult(False, "the episode is over", task.tsr(), True)
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            return self._result(frame)
        res = self.robot.pick(frame, pick_pose, self.world.graspable_bodies(), approach)
        if not res.ok:
            return self._result(res)
        self.robot.home()  # carry with the tool parked above the base
        return self._result(res, counted=False)  # the step is counted when it is placed

    def place(self, place_pose: np.ndarray, approach: float = 0.1) -> StepResult:
        """Place the held object at ``place_pose`` (frame of the workspace in front) and release it.

        The robot's ``place``; facing no workspace (or a failed place) drops the object where
        the robot stands. This ends the pick's step.
        """
        task = self._require()
        poses.check_pose(place_pose, "place pose")
        if self.held is None:
            return StepResult(False, "not holding anything; pick first", task.tsr(), self.done)
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            self.robot.drop()
            return self._result(PrimitiveResult(False, f"{frame.reason}; the object was dropped"))
        return self._result(self.robot.place(frame, place_pose, approach))

    @property
    def held(self) -> int | None:
        """The body the suction holds (None: nothing)."""
        return None if self.robot is None else self.robot.held

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        """Release the simulator."""
        if self.world is not None:
            self.world.close()
        self.world, self.task, self.robot = None, None, None

    def __enter__(self) -> OvmmEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _base_pose7(base: np.ndarray) -> np.ndarray:
    return poses.make_pose([float(base[0]), float(base[1]), 0.0], poses.yaw_quat(float(base[2])))


def _polyline_length(pts: list[np.ndarray]) -> float:
    a = np.asarray(pts, dtype=np.float64)
    return float(np.sum(np.linalg.norm(np.diff(a, axis=0), axis=1))) if len(a) > 1 else 0.0
