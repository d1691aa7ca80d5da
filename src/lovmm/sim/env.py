"""``TabletopEnv``: the tabletop version of a task, observed top-down, driven by pick-and-place.

The tabletop version of a task *is* its household workspace(s) (paper Table IV, SPEC §4): the
task's scene from ``lovmm.task_table`` (same furniture, textures and light), the task's objects
laid out exactly as in the household episode of the same seed, and the robot placed at the
canonical standing pose of each workspace (for a two-workspace task, at each in turn,
teleported): no navigation. ``observe(role)`` is the robot's own view from that workspace's
standing pose (``World.render_view``; ``view="workspace-gt"`` renders the workspace's
ground-truth frame instead), cached until the scene changes, so the oracle's segmentation
comes free with the observation. Poses given to ``step`` are in the frames of those views.
"""

from __future__ import annotations

import zlib

import numpy as np

from lovmm import geometry
from lovmm.core.observation import Observation
from lovmm.core.step import StepResult
from lovmm.errors import LovmmError
from lovmm.protocol import SPLITS, VIEWS
from lovmm.registry import TASKS
from lovmm.sim import poses
from lovmm.sim.robot import MobileSuctionRobot
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World


def tabletop_task_names() -> list[str]:
    """Registered tabletop tasks (``Task`` subclasses; the household OVMM tasks are not)."""
    return [n for n, obj in TASKS.items() if isinstance(obj, type) and issubclass(obj, Task)]


def task_class(name: str) -> type[Task]:
    """The registered tabletop task class of ``name``; anything else raises one line listing them."""
    obj = TASKS.get(name)
    if not (isinstance(obj, type) and issubclass(obj, Task)):
        raise TaskNameError(
            f"task '{name}' is not a tabletop task (it needs a household scene); "
            f"tabletop tasks: {', '.join(tabletop_task_names())}"
        )
    return obj


class TaskNameError(LovmmError, ValueError):
    """A task name that is not a registered tabletop task."""


def episode_rng(task: str, split: str, seed: int) -> np.random.Generator:
    """The per-episode random generator: a function of task, split and seed only."""
    key = zlib.crc32(f"{task}|{split}".encode())
    return np.random.Generator(np.random.PCG64([int(seed), key]))


class EpisodeStatus:
    """Step budget, TSR and end of episode: what the tabletop and the household env share."""

    task: Task | None
    n_steps: int

    @staticmethod
    def _check_episode(split: str, seed: int, error: type[ValueError] = ValueError) -> int:
        """The seed as an int, after checking split and seed (``error`` with one line if bad)."""
        if split not in SPLITS:
            raise error(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
        if int(seed) < 0:
            raise error(f"seed must be a non-negative integer; got {seed}")
        return int(seed)

    def _require(self) -> Task:
        if self.task is None:
            raise RuntimeError(f"call {type(self).__name__}.reset() before using the environment")
        return self.task

    @property
    def max_steps(self) -> int:
        """The step budget of this episode."""
        return self._require().max_steps

    @property
    def tsr(self) -> float:
        """Task success rate so far."""
        return self._require().tsr()

    @property
    def tsr_planar(self) -> float:
        """The same state's TSR under the planar (CLIPort-style) check (``Task.tsr_planar``)."""
        return self._require().tsr_planar()

    @property
    def done(self) -> bool:
        """All goals met or the step budget used up."""
        task = self._require()
        return self.n_steps >= task.max_steps or task.done()


class TabletopEnv(EpisodeStatus):
    """The tabletop version of a task on its household workspace(s) (see the module docstring)."""

    def __init__(self, task: str, split: str = "test", seed: int = 0, renderer: str | None = None,
                 view: str = "robot") -> None:
        seed = self._check_episode(split, seed)
        if view not in VIEWS:
            raise ValueError(f"unknown view '{view}'; choose robot (the robot's own view) or workspace-gt (oracle)")
        self.task_name = task
        self.task_cls = task_class(task)
        self.spec = household_spec(task)
        self.split, self.seed, self.renderer, self.view = split, seed, renderer, view
        self.world: World | None = None
        self.task: Task | None = None
        self.n_steps = 0
        self._obs_cache: dict[str, tuple[Observation, np.ndarray, Workspace]] = {}
        self.last_result: StepResult | None = None

    # -- setup ------------------------------------------------------------------------
    def reset(self) -> None:
        """Build a fresh world for (task, split, seed): the task's scene, its objects, the robot."""
        from lovmm.registry import SCENES

        self.close()
        self.world = World(self.renderer)
        self.layout = SCENES.build(self.spec.scene, seed=self.seed).load(self.world.cid)
        self.pick_ws = self.layout.workspace(self.spec.pick_workspace).as_workspace()
        self.place_ws = (self.pick_ws if self.spec.place_workspace is None
                         else self.layout.workspace(self.spec.place_workspace).as_workspace())
        self.stands = {role: self.layout.workspace(ws.name).standing_pose.copy()
                       for role, ws in (("pick", self.pick_ws), ("place", self.place_ws))}
        self.task = self.task_cls()
        # the household episode's random stream: the same seed lays out the same objects in both versions
        self.task.reset(self.world, self.pick_ws, self.place_ws, episode_rng(self.spec.name, self.split, self.seed),
                        self.split)
        self.robot = MobileSuctionRobot(self.world, geometry.planar_pose(*self.stands["pick"]))
        self.n_steps = 0
        self._obs_cache = {}
        self.last_result = None

    # -- the interface ------------------------------------------------------------------
    def _render(self, role: str) -> tuple[Observation, np.ndarray, Workspace]:
        if role not in ("pick", "place"):
            raise ValueError(f"observation role must be 'pick' or 'place'; got '{role}'")
        self._require()
        if self.same_workspace:
            role = "pick"
        if role not in self._obs_cache:
            if self.view == "robot":
                self._obs_cache[role] = self.world.render_view(self.stands[role])
            else:
                ws = self.pick_ws if role == "pick" else self.place_ws
                self._obs_cache[role] = (*self.world.render_workspace(ws), ws)
        return self._obs_cache[role]

    def observe(self, role: str = "pick") -> Observation:
        """Top-down RGB-D heightmap of the pick or place workspace, from its standing pose."""
        return self._render(role)[0]

    def segmentation(self, role: str = "pick") -> np.ndarray:
        """Body-id segmentation (-1 = background) aligned with ``observe(role)``."""
        return self._render(role)[1]

    def view_frame(self, role: str = "pick") -> Workspace:
        """The frame of ``observe(role)``: the poses given to ``step`` are in these frames."""
        return self._render(role)[2]

    @property
    def same_workspace(self) -> bool:
        """Whether pick and place happen on the same workspace."""
        return self.place_ws is self.pick_ws

    @property
    def lang(self) -> str:
        """The instruction of the current step."""
        return self._require().lang

    def oracle_act(self) -> tuple[np.ndarray, np.ndarray]:
        """The expert's (pick_pose, place_pose) for the current state, in the frames of the two views."""
        task = self._require()
        obs, seg, frame = self._render("pick")
        if not same_plane_frame(frame, self.pick_ws):  # the canonical view is the workspace's frame
            obs, seg = self.world.render_workspace(self.pick_ws)
        act = task.oracle(obs, seg)
        if act is None:
            raise TaskResetError(f"{self.task_name}: the oracle has no move (nothing left, or the target is hidden)")
        pick_gt, place_gt = act
        pick = frame.to_local(self.pick_ws.to_world(pick_gt))
        return pick, self.view_frame("place").to_local(self.place_ws.to_world(place_gt))

    def step(self, pick_pose: np.ndarray, place_pose: np.ndarray) -> StepResult:
        """Execute one pick-and-place; failures come back in the result (``ok`` False, ``reason``).

        The robot picks from the pick workspace's standing pose and places from the place
        workspace's (teleported between them with the object held), each pose in its view's frame.
        """
        task = self._require()
        pick_pose = poses.check_pose(pick_pose, "pick pose")
        place_pose = poses.check_pose(place_pose, "place pose")
        if self.done:
            return StepResult.of_step(False, "the episode is over", task.tsr(), True)
        pick_frame, place_frame = self.view_frame("pick"), self.view_frame("place")
        graspable = self.world.graspable_bodies()
        if self.same_workspace:
            res = self.robot.pick_and_place(pick_frame, pick_pose, place_frame, place_pose, graspable)
        elif not place_frame.contains_xy(place_pose[:3]) and pick_frame.contains_xy(pick_pose[:3]):
            res = self.robot.pick_and_place(pick_frame, pick_pose, place_frame, place_pose, graspable)  # refused whole
        else:
            res = self.robot.pick(pick_frame, pick_pose, graspable)
            if res.ok:
                self.robot.move_base(geometry.planar_pose(*self.stands["place"]))  # the held object rides along
                res = self.robot.place(place_frame, place_pose)
                self.robot.move_base(geometry.planar_pose(*self.stands["pick"]))
        self.n_steps += 1
        self._obs_cache = {}
        self.last_result = StepResult.of_step(res.ok, res.reason, task.tsr(), self.done)
        return self.last_result

    def render_scene(self, width: int = 640, height: int = 480) -> np.ndarray:
        """A perspective colour image of the pick workspace and its surroundings, for debugging."""
        self._require()
        return self.world.render_scene(width, height, focus=self.pick_ws.pose[:3] + np.array([0.0, 0.0, 0.3]))

    def close(self) -> None:
        """Release the simulator."""
        if self.world is not None:
            self.world.close()
        self.world, self.task = None, None

    def __enter__(self) -> TabletopEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def household_spec(task: str):
    """The task-table row (``lovmm.task_table.OvmmTaskSpec``) whose tabletop version is ``task``."""
    from lovmm.task_table import BY_TABLETOP

    if task not in BY_TABLETOP:
        raise TaskNameError(f"tabletop task '{task}' has no household workspace in lovmm.task_table; "
                            f"tasks with one: {', '.join(BY_TABLETOP)}")
    return BY_TABLETOP[task]


def same_plane_frame(a: Workspace, b: Workspace, tol: float = 1e-6) -> bool:
    """Whether two frames agree in x, y and yaw (their surface heights may differ)."""
    rel = poses.multiply(poses.invert(a.pose), b.pose)
    return bool(np.hypot(rel[0], rel[1]) < tol and abs(rel[5]) < tol)
