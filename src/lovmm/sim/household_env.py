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
import pybullet as p

from lovmm.data.episode import Observation
from lovmm.mapping.grid import GridMap
from lovmm.registry import SCENES, TASKS
from lovmm.sim import poses
from lovmm.sim.env import VALID_SPLITS, EpisodeStatus, episode_rng
from lovmm.sim.occupancy import occupancy_map
from lovmm.sim.ovmm_tasks import OvmmError, OvmmTask, household_instruction, ovmm_spec
from lovmm.sim.robot import MobileSuctionRobot
from lovmm.sim.scenes.base import SceneLayout, SceneWorkspace
from lovmm.sim.tasks.base import Task, TaskResetError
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


@dataclass
class OvmmStepResult:
    """Outcome of a pick, a place or a pick-and-place in ``OvmmEnv``."""

    ok: bool
    reason: str
    tsr: float
    done: bool


@dataclass
class _Held:
    body: int
    rel: np.ndarray  # object pose in the tool frame


class OvmmEnv(EpisodeStatus):
    """One OVMM episode: the scene, the task's objects on its workspaces, the mobile robot."""

    def __init__(self, task: str, split: str = "test", seed: int = 0, renderer: str | None = None) -> None:
        if split not in VALID_SPLITS:
            raise OvmmError(f"unknown split '{split}'; choose one of {', '.join(VALID_SPLITS)}")
        if int(seed) < 0:
            raise OvmmError(f"seed must be a non-negative integer; got {seed}")
        self.spec = ovmm_spec(task)
        task = self.spec.name  # an alias names the same episodes
        self.task_name, self.split, self.seed, self.renderer = task, split, int(seed), renderer
        self.world: World | None = None
        self.task: Task | None = None
        self.layout: SceneLayout | None = None
        self.robot: MobileSuctionRobot | None = None
        self.n_steps = 0
        self.held: _Held | None = None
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
        self.n_steps, self.held, self._obs_cache = 0, None, {}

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
        self.robot.move_base(_base_pose7(self.base))
        if self.held is not None:  # the carried object rides along with the parked tool
            self.world.set_pose(self.held.body, poses.multiply(self.robot.tool_pose(), self.held.rel))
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
    @property
    def graspable(self) -> set[int]:
        """Bodies the suction may pick."""
        return {b for b, o in self.world.objects.items() if o.graspable and not o.fixed}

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

    def _lose_step(self, reason: str) -> OvmmStepResult:
        """Count a step that failed (bad pose, nothing in view, failed pick) and report why."""
        self.n_steps += 1
        return OvmmStepResult(False, reason, self._require().tsr(), self.done)

    def step(self, pick_pose: np.ndarray, place_pose: np.ndarray) -> OvmmStepResult:
        """Pick and place on the one workspace in front of the robot (single-workspace tasks)."""
        task = self._require()
        if self.done:
            return OvmmStepResult(False, "the episode is over", task.tsr(), True)
        try:
            _, _, ws = self._render()
        except OvmmError as exc:
            return self._lose_step(str(exc))
        frame = self._frame(ws)
        try:
            res = self.robot.pick_and_place(frame, pick_pose, frame, place_pose, self.graspable)
        except ValueError as exc:  # a pose that is not a pose (NaN, wrong shape): the step is lost
            return self._lose_step(str(exc))
        self.n_steps += 1
        self._obs_cache = {}
        return OvmmStepResult(res.ok, res.reason, task.tsr(), self.done)

    def pick(self, pick_pose: np.ndarray, approach: float = 0.1) -> OvmmStepResult:
        """Suction an object at ``pick_pose`` (frame of the workspace in front) and hold it for carrying."""
        task = self._require()
        if self.held is not None:
            return OvmmStepResult(False, "already holding an object; place it first", task.tsr(), self.done)
        if self.done:
            return OvmmStepResult(False, "the episode is over", task.tsr(), True)
        try:
            _, _, ws = self._render()
        except OvmmError as exc:
            return self._lose_step(str(exc))
        frame = self._frame(ws)
        try:
            pick_pose = poses.check_pose(pick_pose, "pick pose")
        except ValueError as exc:
            return self._lose_step(str(exc))
        fail = self._pick(frame, pick_pose, approach)
        self._obs_cache = {}
        if fail:
            return self._lose_step(fail)  # a failed pick uses up the step
        return OvmmStepResult(True, "holding", task.tsr(), self.done)

    def _pick(self, frame, pick_pose: np.ndarray, approach: float) -> str:
        robot = self.robot
        if not frame.contains_xy(pick_pose[:3]):
            return f"pick position {np.round(pick_pose[:3], 3).tolist()} is outside the {frame.name} workspace"
        pick_w = frame.to_world(pick_pose)
        down = poses.rotate(pick_w[3:], np.array([0.0, 0.0, -1.0]))
        top_z = frame.bounds[2, 1]
        start = pick_w[:3] - down * (top_z - pick_pose[2] + 0.05)
        end = start + down * (top_z - frame.bounds[2, 0] + 0.15)
        if robot.joint_values(poses.make_pose(start, pick_w[3:])) is None:
            return "pick pose is out of the arm's reach"
        hit = p.rayTest(start.tolist(), end.tolist(), physicsClientId=self.world.cid)[0]
        body = hit[0]
        if body < 0 or body not in self.graspable:
            what = "nothing" if body < 0 else self.world.objects[body].name if body in self.world.objects else "a fixed surface"
            return f"nothing attached: the suction touched {what}"
        contact = poses.make_pose(np.array(hit[3]), pick_w[3:])
        lift = poses.make_pose(contact[:3] + np.array([0, 0, approach + 0.1]), contact[3:])
        q = robot.joint_values(lift)
        if robot.joint_values(contact) is None or q is None:
            return "pick contact is out of the arm's reach"
        # The object is held relative to the commanded pick pose, the frame in which the oracle
        # (and so the demonstrations) express the place pose: for hollow objects the collision
        # ray hits a hull centimetres above the heightmap's pick height, and holding relative to
        # that contact would place them that much too low.
        rel = poses.multiply(poses.invert(pick_w), self.world.pose(body))
        robot.set_joints(q)
        self.world.set_pose(body, poses.multiply(lift, rel))
        robot.home()  # carry with the tool parked above the base
        self.held = _Held(body, rel)
        self.world.set_pose(body, poses.multiply(robot.tool_pose(), rel))
        return ""

    def place(self, place_pose: np.ndarray, approach: float = 0.1) -> OvmmStepResult:
        """Place the held object at ``place_pose`` (frame of the workspace in front) and release it."""
        task = self._require()
        if self.held is None:
            return OvmmStepResult(False, "not holding anything; pick first", task.tsr(), self.done)
        reason = ""
        try:
            place_pose = poses.check_pose(place_pose, "place pose")
        except ValueError as exc:
            reason, place_pose = f"{exc}; the object was dropped", None
        try:
            if place_pose is None:
                raise OvmmError("no valid place pose")
            _, _, ws = self._render()
            frame = self._frame(ws)
            if not frame.contains_xy(place_pose[:3]):
                reason = f"place position {np.round(place_pose[:3], 3).tolist()} is outside the {frame.name} workspace"
            else:
                place_w = frame.to_world(place_pose)
                if self.robot.joint_values(place_w) is None:
                    reason = "place pose is out of the arm's reach; the object was dropped"
                else:
                    self.robot.set_joints(self.robot.joint_values(place_w))
                    self.world.set_pose(self.held.body, poses.multiply(place_w, self.held.rel))
        except OvmmError as exc:
            reason = reason or f"{exc}; the object was dropped"
        if reason:  # dropped where the robot stands
            tool = self.robot.tool_pose()
            drop = poses.make_pose([self.base[0], self.base[1], 0.3], tool[3:])
            self.world.set_pose(self.held.body, poses.multiply(drop, self.held.rel))
        self.held = None
        self.robot.home()
        self.world.settle()
        self.n_steps += 1
        self._obs_cache = {}
        return OvmmStepResult(not reason, reason or "placed", task.tsr(), self.done)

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
