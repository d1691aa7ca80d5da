"""``OvmmEnv``: one OVMM episode in a household scene, with navigation and pick/place.

``OvmmEnv(task, split, seed)`` runs one episode of a task of ``lovmm.sim.ovmm_tasks``::

    env = OvmmEnv("officeroom-table-corner-tidy-food", "test", 0)
    env.reset()
    env.instruction          # "toss the food boxes on the office room desk to the grey trash bin in the corner"
    env.lang                 # the manipulation phrase the model hears: "toss the food boxes to the grey trash bin"
    plan_and_drive(env, env.standing_pose("office room desk"))  # lovmm.nav: plan on the ground truth, env.drive it
    obs = env.observe()      # the robot's own view: top-down heightmap of the area in front of it
    env.pick(pick_pose)      # in that view's frame; the object is carried while driving
    plan_and_drive(env, ...); env.place(place_pose)      # in the frame of the view the robot has then
    env.tsr, env.done

**Views.** ``view="robot"`` (the default) is the robot's own view (paper §3.1): the 1.0 m x 0.5 m
area at the calibrated offset ``lovmm.geometry.VIEW_OFFSET`` in front of wherever the base
stands, so a robot that stopped 20 cm or 15 deg off its mark sees a shifted, rotated, partly
cut-off workspace, and the poses it chooses on that image are mapped to the world through its
own pose. ``view="workspace-gt"`` is the oracle option: the observation is rendered in the
ground-truth frame of the workspace the robot faces, wherever it stopped. ``env.view`` says which.

**Navigation.** ``env.drive(waypoints)`` follows a path planned by ``lovmm.nav`` (``plan_and_drive``)
with ``lovmm.sim.drive.BaseController``: every step
of the drive, the first included, is checked against the simulator's bodies (objects that were
moved included); the ground-truth occupancy grid the planner uses by default is rebuilt from
the objects where they are after every pick and place.

The robot starts at a random free pose from which it can drive to the task's workspaces.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm import geometry
from lovmm.core.grid import GridMap
from lovmm.core.observation import Observation
from lovmm.core.step import StepResult
from lovmm.protocol import VIEWS
from lovmm.registry import SCENES, TASKS
from lovmm.sim import poses
from lovmm.sim.drive import BaseController
from lovmm.sim.env import EpisodeStatus, episode_rng
from lovmm.sim.env import same_plane_frame as _same_plane_frame
from lovmm.sim.occupancy import occupancy_map
from lovmm.sim.ovmm_tasks import OvmmError, OvmmTask, household_instruction, ovmm_spec
from lovmm.sim.robot import MobileSuctionRobot, PrimitiveResult, suction_contact
from lovmm.sim.scenes.base import SceneLayout, SceneWorkspace
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World

ROBOT_RADIUS = 0.36  # half-diagonal of the 0.55 m x 0.45 m base
# The base box's underside is this high: objects lower than it pass between the wheels.
BASE_CLEARANCE = 0.06
# The robot starts at least this far from every obstacle, so any start can turn in place.
START_CLEARANCE = ROBOT_RADIUS + 0.1
# ``robot_hidden`` moves the robot this far down (m): below the floor, out of every camera's frame.
HIDDEN_Z = -20.0


@dataclass
class NavResult:
    """Outcome of ``OvmmEnv.drive`` (``lovmm.nav.plan_and_drive``): the driven path and whether the goal was reached."""

    ok: bool
    reason: str
    path: np.ndarray  # (n, 2) world xy of the poses the base went through
    length: float = 0.0
    planned: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (k, 2) the planner's waypoints
    collided_with: str | None = None


class OvmmEnv(EpisodeStatus):
    """One OVMM episode: the scene, the task's objects on its workspaces, the mobile robot."""

    def __init__(self, task: str, split: str = "test", seed: int = 0, renderer: str | None = None,
                 view: str = "robot") -> None:
        seed = self._check_episode(split, seed, OvmmError)
        if view not in VIEWS:
            raise OvmmError(f"unknown view '{view}'; choose robot (the robot's own view) or workspace-gt (oracle)")
        self.spec = ovmm_spec(task)
        task = self.spec.name  # an alias names the same episodes
        self.task_name, self.split, self.seed, self.renderer, self.view = task, split, seed, renderer, view
        self.world: World | None = None
        self.task: Task | None = None
        self.layout: SceneLayout | None = None
        self.robot: MobileSuctionRobot | None = None
        self.n_steps = 0
        self.driven: list[np.ndarray] = []
        self._verb = self.spec.verbs[0]
        self._grid: GridMap | None = None
        self._clear_caches()

    def _clear_caches(self) -> None:
        self._obs_cache: dict[str, tuple[Observation, np.ndarray, Workspace]] = {}
        self._oracle_place_world: np.ndarray | None = None
        self._last_place: tuple[int, np.ndarray, np.ndarray] | None = None  # body, tool pose, body pose after the last place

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
        self.pick_ws, self.place_ws = pick_ws, place_ws
        rng = episode_rng(self.task_name, self.split, self.seed)
        task_cls: type[OvmmTask] = TASKS.get(self.task_name)
        self.task = task_cls().tabletop
        self.task.reset(self.world, pick_ws, place_ws, rng, self.split)
        self._verb = self.spec.verbs[int(rng.integers(len(self.spec.verbs)))]
        self._grid = None
        base = self._random_start(rng) if start_pose is None else np.asarray(start_pose, dtype=np.float64)
        self.robot = MobileSuctionRobot(self.world, geometry.planar_pose(*base[:3]))
        self.base = np.asarray(base[:3], dtype=np.float64)
        self.start = self.base.copy()
        self.driven = [self.base[:2].copy()]
        self.n_steps = 0
        self._clear_caches()

    @property
    def grid(self) -> GridMap:
        """The ground-truth occupancy grid of the scene and the objects where they are now (not the held one)."""
        self._require()
        if self._grid is None:
            held = self.robot.held if self.robot is not None else None
            self._grid = occupancy_map(self.layout, self.world, exclude=None if held is None else {held})
        return self._grid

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
            far &= ~ws.contains_xy_many(xy, margin=START_CLEARANCE)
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
        """The canonical (x, y, yaw) standing pose of a workspace of this scene (its view is the region)."""
        return self.layout.workspace(workspace).standing_pose.copy()

    # -- navigation -------------------------------------------------------------------
    def drive(self, waypoints: np.ndarray, final_yaw: float | None = None) -> NavResult:
        """Drive the base along ``waypoints`` ((k, 2) world xy of a planned path, the first where
        the base stands) and turn to ``final_yaw`` at the end; planning is ``lovmm.nav``'s
        (``plan_and_drive``).

        ``lovmm.sim.drive.BaseController`` follows the path: it turns on the spot and drives
        straight segments, checking the base's footprint against the simulator's bodies at every
        step (the first included), so a path that would hit something stops before it (``ok``
        False, the robot where it stopped, the body named in the reason).
        """
        self._require()
        waypoints = np.asarray(waypoints)
        ignore = set(self.layout.floor_ids) | {self.robot.body}
        if self.held is not None:
            ignore.add(self.held)
        ctl = BaseController(self.world.cid, self.base, ignore=ignore, categories=self._body_names(),
                             ground_z=BASE_CLEARANCE)
        drive = ctl.follow(waypoints[1:], final_yaw=final_yaw)
        self._set_base(drive.final)
        driven = [np.asarray(q[:2], dtype=np.float64) for q in drive.trajectory]
        self.driven += driven[1:]
        reason = "arrived" if drive.ok else drive.reason
        return NavResult(drive.ok, reason, np.array(driven), float(drive.distance), waypoints,
                         drive.collided_with)

    def _body_names(self) -> dict[int, str]:
        names = dict(self.layout.categories)
        names.update({b: o.name for b, o in self.world.objects.items()})
        return names

    @contextlib.contextmanager
    def robot_hidden(self) -> Iterator[None]:
        """The robot out of every camera's frame for the block (moved ``HIDDEN_Z`` below its base:
        a mapping tour, training frames); back at its base afterwards."""
        self.robot.move_base(poses.make_pose([self.base[0], self.base[1], HIDDEN_Z]))
        try:
            yield
        finally:
            self._set_base(self.base)

    def _set_base(self, base: np.ndarray) -> None:
        self.base = np.asarray(base, dtype=np.float64)
        self.robot.move_base(geometry.planar_pose(*self.base))  # a held object rides along
        self._obs_cache = {}

    # -- observation ----------------------------------------------------------------------
    def observed_workspace(self) -> SceneWorkspace | None:
        """The scene workspace the robot's calibrated view covers (most of; None when it covers none)."""
        self._require()
        return self.layout.observed_workspace(self.base)

    def _gt_render(self, ws: Workspace) -> tuple[Observation, np.ndarray, Workspace]:
        key = f"gt:{ws.name}"
        if key not in self._obs_cache:
            obs, seg = self.world.render_workspace(ws)
            self._obs_cache[key] = (obs, seg, ws)
        return self._obs_cache[key]

    def _render(self) -> tuple[Observation, np.ndarray, Workspace]:
        """The current observation, its segmentation and the frame it is in (the view's or the workspace's)."""
        self._require()
        if self.view == "robot":
            if "robot" not in self._obs_cache:
                self._obs_cache["robot"] = self.world.render_view(self.base)
            return self._obs_cache["robot"]
        ws = self.observed_workspace()
        if ws is None:
            raise OvmmError(
                f"the robot at ({self.base[0]:.2f}, {self.base[1]:.2f}) faces no workspace; navigate to one of "
                f"{', '.join(self.layout.workspaces)} first"
            )
        return self._gt_render(self._frame(ws))

    def _frame(self, ws: SceneWorkspace) -> Workspace:
        return self.workspace_frames.get(ws.name) or ws.as_workspace()

    def observe(self) -> Observation:
        """The top-down RGB-D heightmap the robot takes now (see the module docstring's views)."""
        return self._render()[0]

    def segmentation(self) -> np.ndarray:
        """Body-id segmentation aligned with ``observe()``."""
        return self._render()[1]

    @property
    def view_frame(self) -> Workspace:
        """The frame of the current observation: poses given to ``pick``/``place``/``step`` are in it."""
        return self._render()[2]

    # -- manipulation ---------------------------------------------------------------------
    def oracle_act(self) -> tuple[np.ndarray, np.ndarray]:
        """The expert's (pick_pose, place_pose) for the current state; the robot must face the pick workspace.

        The pick pose is in the frame of the current observation. For a single-workspace task
        so is the place pose; for a cross-workspace one the place pose is in the place
        workspace's ground-truth frame (its view from the canonical standing pose): after
        driving there, ``oracle_place()`` gives it in the frame of the view the robot has then.
        """
        task = self._require()
        ws = self.observed_workspace()
        if ws is None or ws.name != self.spec.pick_workspace:
            raise OvmmError(f"the oracle picks on the {self.spec.pick_workspace}; the robot faces "
                            f"{'no workspace' if ws is None else 'the ' + ws.name}")
        # The expert chooses on the ground-truth frame of the pick workspace; its poses are then
        # mapped into the frame of what the robot sees (the same frame at the canonical pose).
        gt_obs, gt_seg, _ = self._gt_render(self.pick_ws)
        act = task.oracle(gt_obs, gt_seg)
        if act is None:
            raise TaskResetError(f"{self.task_name}: the oracle has no move (nothing left, or the target is hidden)")
        pick_gt, place_gt = act
        frame = self.view_frame
        pick_world, place_world = self.pick_ws.to_world(pick_gt), self.place_ws.to_world(place_gt)
        if not _same_plane_frame(frame, self.pick_ws):
            pick_world, place_world = self._visible_pick(pick_gt, pick_world, place_world, frame)
        self._oracle_place_world = place_world
        pick = frame.to_local(pick_world)
        if self.spec.place_workspace is None:
            return pick, frame.to_local(place_world)
        return pick, self.place_ws.to_local(place_world)

    def _visible_pick(self, pick_gt: np.ndarray, pick_world: np.ndarray, place_world: np.ndarray,
                      frame: Workspace) -> tuple[np.ndarray, np.ndarray]:
        """The expert's pick moved onto the part of its object the robot's view shows, and the place
        that still puts the object where the expert wanted it (world poses of the tool)."""
        _, body, _ = suction_contact(self.world, self.pick_ws, pick_gt)
        obs, seg, _ = self._render()
        mask = seg == body
        if body < 0 or not mask.any():
            return pick_world, place_world  # out of sight: the expert's pick (it will fail as a robot's would)
        dist = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
        px = np.unravel_index(int(np.argmax(dist)), dist.shape)
        local = poses.make_pose(geometry.pixel_to_xyz(px, obs.height, obs.bounds))
        _, hit_body, hit = suction_contact(self.world, frame, local)
        if hit_body != body:
            return pick_world, place_world
        obj = self.world.pose(body)
        target_obj = poses.multiply(place_world, poses.multiply(poses.invert(pick_world), obj))
        new_pick = frame.to_world(poses.make_pose(frame.point_to_local(hit)))
        return new_pick, poses.multiply(target_obj, poses.invert(poses.multiply(poses.invert(new_pick), obj)))

    def oracle_place(self) -> np.ndarray:
        """The expert's place pose for the held object, in the frame of the current observation."""
        self._require()
        if self.held is None or self._oracle_place_world is None:
            raise OvmmError("oracle_place needs an object picked with the oracle's pick (oracle_act, then pick)")
        return self.view_frame.to_local(self._oracle_place_world)

    def _result(self, res: PrimitiveResult, counted: bool = True, pick_and_place: bool = False) -> StepResult:
        """The step result of a primitive's outcome; ``counted`` steps use up the budget; a
        ``pick_and_place`` result says which half failed (``pick_ok``, ``place_ok``)."""
        self.n_steps += int(counted)
        self._obs_cache = {}
        self._grid = None  # objects moved: the occupancy follows them
        make = StepResult.of_step if pick_and_place else StepResult
        return make(res.ok, res.reason, self._require().tsr(), self.done)

    def _facing(self) -> Workspace | PrimitiveResult:
        """The frame poses are given in now, or (workspace-gt view) the failure of facing no workspace."""
        try:
            return self._render()[2]
        except OvmmError as exc:
            return PrimitiveResult(False, str(exc))

    def step(self, pick_pose: np.ndarray, place_pose: np.ndarray, counted: bool = True) -> StepResult:
        """Pick and place on the one workspace in front of the robot (single-workspace tasks).

        The robot's ``pick_and_place`` with both poses in the frame of the current observation,
        as in ``TabletopEnv.step``; a pose that is not 7 finite numbers raises ``ValueError``.
        ``counted=False``: the step does not use up the budget (the agent's additional
        pick-and-place after a cross-workspace place belongs to the step before it).
        """
        task = self._require()
        poses.check_pose(pick_pose, "pick pose")
        poses.check_pose(place_pose, "place pose")
        if self.done:
            return StepResult.of_step(False, "the episode is over", task.tsr(), True)
        self.robot.last_lifted = None  # what this step lifts (the evaluator's ``lifted_object``)
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            return self._result(frame, pick_and_place=True)
        graspable = self.world.graspable_bodies()
        res = self.robot.pick_and_place(frame, pick_pose, frame, place_pose, graspable)
        return self._result(res, counted, pick_and_place=True)

    def pick(self, pick_pose: np.ndarray, approach: float = 0.1) -> StepResult:
        """Suction an object at ``pick_pose`` (frame of the current observation) and hold it for carrying.

        The robot's ``pick``; then the arm parks above the base with the object, which rides
        along while the robot drives. A failed pick uses up a step.
        """
        task = self._require()
        poses.check_pose(pick_pose, "pick pose")
        if self.held is not None:
            return StepResult(False, "already holding an object; place it first", task.tsr(), self.done)
        if self.done:
            return StepResult(False, "the episode is over", task.tsr(), True)
        self.robot.last_lifted = None
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            return self._result(frame)
        res = self.robot.pick(frame, pick_pose, self.world.graspable_bodies(), approach)
        if not res.ok:
            return self._result(res)
        self.robot.home()  # carry with the tool parked above the base
        return self._result(res, counted=False)  # the step is counted when it is placed

    def place(self, place_pose: np.ndarray, approach: float = 0.1) -> StepResult:
        """Place the held object at ``place_pose`` (frame of the current observation) and release it.

        The robot's ``place``; a place outside the observed area (or, in the workspace-gt view,
        facing no workspace) drops the object where the robot stands. This ends the pick's step.
        """
        task = self._require()
        poses.check_pose(place_pose, "place pose")
        if self.held is None:
            return StepResult(False, "not holding anything; pick first", task.tsr(), self.done)
        frame = self._facing()
        if isinstance(frame, PrimitiveResult):
            self.robot.drop()
            return self._result(PrimitiveResult(False, f"{frame.reason}; the object was dropped"))
        body = self.held
        res = self.robot.place(frame, place_pose, approach)
        self._last_place = None
        if res.ok and body is not None:
            self._last_place = (body, frame.to_world(np.asarray(place_pose, dtype=np.float64)), self.world.pose(body))
        return self._result(res)

    def oracle_extra(self) -> tuple[np.ndarray, np.ndarray]:
        """The expert's additional pick-and-place at the place workspace, after a cross-workspace place.

        The paper's demonstrations take one more pick-and-place where the robot placed ("for more
        robust manipulation"): the expert picks the object it just put down where that object
        lies now (the tool where it let go, moved with the object since) and places it at the
        pose it meant to place it at (``oracle_act``'s). Both poses are in the frame of the
        current observation. ``OvmmError`` when there was no oracle place to follow.
        """
        self._require()
        if self._last_place is None or self._oracle_place_world is None:
            raise OvmmError("oracle_extra follows a place of an object picked with the oracle's pick "
                            "(oracle_act, pick, oracle_place, place)")
        body, tool_world, obj_then = self._last_place
        grasp = poses.multiply(poses.invert(obj_then), tool_world)  # the tool in the object's frame
        pick_world = poses.multiply(self.world.pose(body), grasp)
        frame = self.view_frame
        return frame.to_local(pick_world), frame.to_local(self._oracle_place_world)

    @property
    def lifted_object(self) -> str | None:
        """The name of the object the last ``step`` or ``pick`` lifted (None: it lifted nothing).

        The evaluator's ground truth, recorded beside a step (``GroundTruthObserver.lifted``); the
        agent's ``RobotInterface`` does not give it (the gripper knows it holds something, not what).
        """
        body = None if self.robot is None else self.robot.last_lifted
        if body is None:
            return None
        obj = self.world.objects.get(body)
        return obj.name if obj is not None else f"body {body}"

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
