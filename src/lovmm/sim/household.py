"""The 16 OVMM tasks A-P and ``OvmmEnv``: tabletop tasks placed onto household scenes.

An OVMM task is a household scene (``lovmm.sim.scenes``) plus a tabletop task (``TASKS``)
built onto the frames of the scene's workspaces, plus the household instruction of the paper's
Table V (with its verb variants), with the robot starting at a random free pose. They are
registered in ``TASKS`` under the paper's names (``bedroom-sofa-pack-boxes`` ...), so the
registry lists them next to the tabletop tasks; every OVMM class has ``ovmm = True``.

``OvmmEnv(task, split, seed)`` runs one episode::

    env = OvmmEnv("officeroom-table-corner-tidy-food", "test", 0)
    env.reset()
    env.instruction          # "toss the food boxes on the office room desk to the grey trash bin in the corner"
    env.lang                 # the manipulation phrase the model hears: "toss the food boxes to the grey trash bin"
    env.navigate(env.standing_pose("office room desk"))  # plan on the ground-truth grid and drive
    obs = env.observe()      # top-down heightmap of the workspace in front of the robot
    env.pick(pick_pose)      # in that workspace's frame; the object is carried while driving
    env.navigate(...); env.place(place_pose)
    env.tsr, env.done

``generate_ovmm_episode(task, split, seed)`` is the oracle with ground-truth navigation: it
returns the manipulation steps (tabletop npz format) and the paper's demonstration record D_i
(per subtask: instruction, workspace phrase, navigation target, the manipulation step).
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pybullet as p

from lovmm.data.episode import Observation, Step
from lovmm.mapping.grid import GridMap
from lovmm.registry import SCENES, TASKS, RegistryError
from lovmm.sim import poses
from lovmm.sim.env import EpisodeStatus
from lovmm.sim.robot import MobileSuctionRobot
from lovmm.sim.scenes.base import SceneLayout, SceneWorkspace
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.world import World

ROBOT_RADIUS = 0.36  # half-diagonal of the 0.55 m x 0.45 m base
GRID_CELL = 0.05
NAV_STEP = 0.05  # metres between the poses the base is moved through while following a path
# The robot starts at least this far from every obstacle, so any start can turn in place.
START_CLEARANCE = ROBOT_RADIUS + 0.1
VALID_SPLITS = ("train", "val", "test")


class OvmmError(ValueError):
    """An OVMM task, scene or action that cannot be used (one line saying what was wrong)."""


# -- the 16 tasks ----------------------------------------------------------------------


@dataclass(frozen=True)
class OvmmTaskSpec:
    """One OVMM task: scene, tabletop task, its workspaces and how Table V phrases it."""

    letter: str
    name: str
    tabletop: str
    scene: str
    pick_workspace: str
    place_workspace: str | None  # None: pick and place on the same workspace
    pick_phrase: str  # inserted after the objects: "on the bedroom sofa"
    place_phrase: str  # inserted after the target: "on the bedroom chair" ("" for none)
    verbs: tuple[str, ...]  # Table V verb variants; the first is the tabletop task's own verb
    separator: str = " to "  # between the objects and the target in the manipulation phrase

    @property
    def workspaces(self) -> tuple[str, ...]:
        """The workspaces visited, in order."""
        return (self.pick_workspace,) if self.place_workspace is None else (self.pick_workspace, self.place_workspace)


OVMM_TASKS: tuple[OvmmTaskSpec, ...] = (
    OvmmTaskSpec("A", "bedroom-sofa-pack-boxes", "sofa-pack-boxes", "bedroom-a", "bedroom sofa", None,
                 "on the bedroom sofa", "", ("pack",)),
    OvmmTaskSpec("B", "bedroom-sofa-pack-google-group", "sofa-pack-google-group", "bedroom-a", "bedroom sofa", None,
                 "on the bedroom sofa", "", ("pack",)),
    OvmmTaskSpec("C", "bedroom-sofa-chair-pack-google-seq", "sofa-chair-pack-google-seq", "bedroom-a",
                 "bedroom sofa", "bedroom chair", "on the bedroom sofa", "on the bedroom chair", ("pack",)),
    OvmmTaskSpec("D", "bedroom-sofa-chair-assemble-kits", "sofa-chair-assemble-kits", "bedroom-a",
                 "bedroom sofa", "bedroom chair", "on the bedroom sofa", "on the bedroom chair", ("put",)),
    OvmmTaskSpec("E", "livingroom-carpet-bed-pack-shapes", "carpet-bed-pack-shapes", "living-room-a",
                 "living room carpet", "balcony bed", "on the living room carpet", "on the balcony bed", ("put",)),
    OvmmTaskSpec("F", "livingroom-carpet-bed-put-block-in-bowl", "carpet-bed-put-block-in-bowl", "living-room-a",
                 "living room carpet", "balcony bed", "on the living room carpet", "on the balcony bed", ("put",)),
    OvmmTaskSpec("G", "livingroom-carpet-bed-pack-shapes-6dof", "carpet-bed-pack-shapes-6dof", "living-room-a",
                 "living room carpet", "balcony bed", "on the living room carpet", "on the balcony bed", ("put",)),
    OvmmTaskSpec("H", "livingroom-carpet-bed-put-block-in-bowl-6dof", "carpet-bed-put-block-in-bowl-6dof",
                 "living-room-a", "living room carpet", "balcony bed", "on the living room carpet",
                 "on the balcony bed", ("put",)),
    OvmmTaskSpec("I", "guestroom-bed-table-organize-bottles", "bed-table-organize-bottles", "guest-room",
                 "guest room bed", "guest room table", "from the bed", "on the table in the guest room",
                 ("pack", "put", "pick")),
    OvmmTaskSpec("J", "laundry-bathroom-basket-pack-shoes", "basket-pack-shoes", "laundry-bathroom",
                 "laundry room floor", "bathroom sink", "in the laundry room", "in front of the bathroom sink",
                 ("pack", "put", "pick")),
    OvmmTaskSpec("K", "officeroom-table-corner-tidy-food", "desk-corner-tidy-food", "office-room",
                 "office room desk", "office room corner", "on the office room desk", "in the corner",
                 ("toss", "put", "pick")),
    OvmmTaskSpec("L", "livingroom-carpet-corner-stack-cups", "carpet-corner-stack-cups", "living-room-b",
                 "living room carpet", "living room corner", "from the living room carpet",
                 "to the living room corner", ("stack",), separator=""),
    OvmmTaskSpec("M", "bedroom-ground-drawer-sort-toys", "ground-drawer-sort-toys", "bedroom-b",
                 "bedroom floor", "drawer dresser", "on the bedroom ground", "beside the drawer dresser",
                 ("pick", "pack", "take")),
    OvmmTaskSpec("N", "kitchen-livingroom-basket-table-put-towels", "basket-table-put-towels",
                 "kitchen-living-room-c", "kitchen pantry basket", "living room table",
                 "from the kitchen pantry basket", "on the living room table", ("take", "put", "pick"),
                 separator=" and put it on "),
    OvmmTaskSpec("O", "bedroom-ground-drawer-sort-toys-6dof", "ground-drawer-sort-toys-6dof", "bedroom-b",
                 "bedroom floor", "drawer dresser", "on the bedroom ground", "beside the drawer dresser",
                 ("pick", "pack", "take")),
    OvmmTaskSpec("P", "kitchen-livingroom-basket-table-put-towels-6dof", "basket-table-put-towels-6dof",
                 "kitchen-living-room-c", "kitchen pantry basket", "living room table",
                 "from the kitchen pantry basket", "on the living room table", ("take", "put", "pick"),
                 separator=" and put it on "),
)
OVMM_BY_NAME: dict[str, OvmmTaskSpec] = {s.name: s for s in OVMM_TASKS}


def household_instruction(spec: OvmmTaskSpec, manipulation: str, verb: str | None = None) -> str:
    """The Table V instruction of a manipulation phrase: workspace phrases inserted, verb swapped.

    "pack all the red blocks to the brown box" -> "pack all the red blocks on the bedroom sofa to
    the brown box"; with ``verb="put"`` the leading verb is replaced.
    """
    text = " ".join(manipulation.split())
    if verb and text.split(" ", 1)[0] in spec.verbs and verb != text.split(" ", 1)[0]:
        text = verb + " " + text.split(" ", 1)[1] if " " in text else verb
    if spec.separator and spec.separator in text:
        head, tail = text.split(spec.separator, 1)
        parts = [head, spec.pick_phrase, spec.separator.strip(), tail, spec.place_phrase]
    else:
        parts = [text, spec.pick_phrase, spec.place_phrase]
    return " ".join(s for s in parts if s)


class OvmmTask:
    """A registered OVMM task: ``TASKS.build(name)`` gives one, ``.spec`` says what it is made of."""

    ovmm: ClassVar[bool] = True
    spec: ClassVar[OvmmTaskSpec]

    def __init__(self) -> None:
        try:
            self.tabletop: Task = TASKS.build(self.spec.tabletop)
        except RegistryError:
            raise OvmmError(
                f"OVMM task '{self.spec.name}' needs the tabletop task '{self.spec.tabletop}', which is not "
                f"registered; registered tasks: {', '.join(n for n in TASKS.names() if n not in OVMM_BY_NAME)}"
            ) from None

    @classmethod
    def available(cls) -> bool:
        """Whether its tabletop task is registered (the second sim batch adds the last eight)."""
        return cls.spec.tabletop in TASKS


def _register_all() -> None:
    for spec in OVMM_TASKS:
        doc = (f"Task-{spec.letter} (OVMM, {spec.scene}: {' -> '.join(spec.workspaces)}): {spec.tabletop}; "
               f"verbs {'/'.join(spec.verbs)}.")
        cls = type(f"OvmmTask{spec.letter}", (OvmmTask,), {"spec": spec, "__doc__": doc,
                                                              "__module__": __name__})
        TASKS.add(spec.name, cls)


_register_all()


def ovmm_spec(name: str) -> OvmmTaskSpec:
    """The spec of an OVMM task by its registry name (one clear line for an unknown name)."""
    if name not in OVMM_BY_NAME:
        raise OvmmError(f"unknown OVMM task '{name}'; OVMM tasks: {', '.join(OVMM_BY_NAME)}")
    return OVMM_BY_NAME[name]


def is_ovmm_task(name: str) -> bool:
    """Whether ``name`` is one of the 16 OVMM tasks."""
    return name in OVMM_BY_NAME


# -- ground-truth occupancy ---------------------------------------------------------------


def occupancy_map(layout: SceneLayout, world: World, exclude: set[int] | None = None,
                  cell: float = GRID_CELL) -> GridMap:
    """A ``GridMap`` whose obstacle layer rasterises the scene's obstacles and the task objects.

    This is the ground truth the oracle plans on (no embeddings); floor cells are those inside
    a room, so doorways connect rooms and everything outside them counts as unknown.
    """
    ext = layout.floor_extent
    origin = ext[:, 0] - 0.2
    shape = (math.ceil((ext[0, 1] - ext[0, 0] + 0.4) / cell), math.ceil((ext[1, 1] - ext[1, 0] + 0.4) / cell))
    xs = origin[0] + (np.arange(shape[0]) + 0.5) * cell
    ys = origin[1] + (np.arange(shape[1]) + 0.5) * cell
    floor = np.zeros(shape, dtype=bool)
    for room in layout.rooms:
        e = room.extent
        floor[np.ix_((xs >= e[0, 0]) & (xs <= e[0, 1]), (ys >= e[1, 0]) & (ys <= e[1, 1]))] = True
    obstacle = np.zeros(shape, dtype=bool)
    bodies = set(layout.obstacle_ids) | {b for b, o in world.objects.items()}
    for body in bodies - (exclude or set()):
        lo, hi = p.getAABB(body, physicsClientId=world.cid)
        if hi[2] < 0.03 or lo[2] > 1.5:
            continue
        rows = (xs + cell / 2 > lo[0]) & (xs - cell / 2 < hi[0])
        cols = (ys + cell / 2 > lo[1]) & (ys - cell / 2 < hi[1])
        obstacle[np.ix_(rows, cols)] = True
    # wall openings between rooms (doorways) are floor; the walls themselves are obstacles
    floor = floor | obstacle | _doorways(layout, xs, ys)
    known = np.flatnonzero(floor)
    color = np.where(obstacle[..., None], 70, np.where(floor[..., None], 215, 0)).astype(np.uint8).repeat(3, axis=2)
    return GridMap(
        origin=origin.astype(np.float64), cell_size=cell, shape=shape, observed=known.astype(np.int64),
        embeddings=np.zeros((len(known), 1), dtype=np.float16), obstacle=obstacle, floor=floor,
        color=color, height=np.full(shape, np.nan, dtype=np.float32),
        meta={"scene": layout.name, "ground_truth": True},
    )


def _doorways(layout: SceneLayout, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Cells in the thin gap between two adjacent rooms' extents (where their shared wall and its
    doorways stand), as floor; the wall segments themselves stay obstacles."""
    gap = np.zeros((len(xs), len(ys)), dtype=bool)
    rooms = layout.rooms
    for i, a in enumerate(rooms):
        for b in rooms[i + 1:]:
            for axis in (0, 1):
                lo_room, hi_room = (a, b) if a.extent[axis, 1] <= b.extent[axis, 0] else (b, a)
                g0, g1 = lo_room.extent[axis, 1], hi_room.extent[axis, 0]
                if not 0 <= g1 - g0 <= 0.3:
                    continue
                other = 1 - axis
                o0 = max(a.extent[other, 0], b.extent[other, 0])
                o1 = min(a.extent[other, 1], b.extent[other, 1])
                if o1 <= o0:
                    continue
                along = (xs, ys)[axis]
                across = (xs, ys)[other]
                m_along = (along >= g0 - 0.05) & (along <= g1 + 0.05)
                m_across = (across >= o0) & (across <= o1)
                gap |= np.outer(m_along, m_across) if axis == 0 else np.outer(m_across, m_along)
    return gap


# -- the environment ----------------------------------------------------------------------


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
        from lovmm.sim.env import episode_rng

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


# -- the oracle with ground-truth navigation ---------------------------------------------


@dataclass
class OvmmEpisode:
    """What one OVMM episode produced: manipulation steps, the D_i record and outcome."""

    steps: list[Step]
    record: list[dict[str, Any]]  # D_i: one entry per subtask
    tsr: float
    localized: bool  # every standing pose reached observed its workspace
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def run_oracle(env: OvmmEnv) -> OvmmEpisode:
    """Solve the reset ``env`` with the oracle and ground-truth navigation targets."""
    spec = env.spec
    steps: list[Step] = []
    record: list[dict[str, Any]] = []
    localized = True
    while not env.done:
        instruction, lang = env.instruction, env.lang
        pick_stand = env.standing_pose(spec.pick_workspace)
        nav = env.navigate(pick_stand)
        ws = env.observed_workspace()
        localized &= nav.ok and ws is not None and ws.name == spec.pick_workspace
        if not localized:
            break
        pick_obs = env.observe()
        try:
            pick_pose, place_pose = env.oracle_act()
        except TaskResetError:
            break
        entry = {"instruction": instruction, "workspace": spec.pick_workspace, "target": pick_stand.tolist(),
                 "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3)}
        if spec.place_workspace is None:
            res = env.step(pick_pose, place_pose)
            record.append({**entry, "role": "pick-place", "pick_pose": pick_pose.tolist(),
                           "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
            steps.append(Step(pick_obs, pick_obs, pick_pose, place_pose, lang))
            continue
        res = env.pick(pick_pose)
        record.append({**entry, "role": "pick", "pick_pose": pick_pose.tolist(), "lang": lang, "ok": res.ok})
        if not res.ok:
            continue
        place_stand = env.standing_pose(spec.place_workspace)
        nav = env.navigate(place_stand)
        ws = env.observed_workspace()
        localized &= nav.ok and ws is not None and ws.name == spec.place_workspace
        place_obs = env.observe() if ws is not None else pick_obs
        res = env.place(place_pose)
        record.append({"instruction": instruction, "workspace": spec.place_workspace, "target": place_stand.tolist(),
                       "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3), "role": "place",
                       "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
        steps.append(Step(pick_obs, place_obs, pick_pose, place_pose, lang))
        if not localized:
            break
    return OvmmEpisode(steps, record, env.tsr, localized, np.array(env.driven))


def generate_ovmm_episode(task: str, split: str, seed: int) -> tuple[list[Step], dict[str, Any]] | None:
    """Oracle demonstration of an OVMM task with ground-truth navigation, or None when it failed.

    ``meta`` has task, split, seed, tsr, lang (the first step's manipulation phrase),
    instruction, scene and ``ovmm`` (the D_i record: per subtask the instruction, workspace
    phrase, navigation target and manipulation step).
    """
    with OvmmEnv(task, split, seed) as env:
        try:
            env.reset()
        except TaskResetError:
            return None
        instruction, lang = env.instruction, env.lang
        episode = run_oracle(env)
    if not episode.steps or episode.tsr < 1.0 - 1e-6:
        return None
    meta = {"task": task, "split": split, "seed": int(seed), "tsr": float(episode.tsr), "lang": lang,
            "instruction": instruction, "scene": env.spec.scene, "ovmm": episode.record,
            "start": [float(v) for v in env.start], "localized": bool(episode.localized)}
    return episode.steps, meta


# -- writing demonstrations -----------------------------------------------------------------


def write_ovmm_demos(task: str, split: str, n: int, out: str | os.PathLike, progress: bool = False) -> Path:
    """Oracle demos of an OVMM task: ``out/<task>/<split>/<seed:06d>.npz`` (tabletop format) and
    ``<seed:06d>.json`` (the D_i record), plus ``index.json``; returns the index path.

    Seeds are ``lovmm.sim.demos.split_seed(split, i)`` for i = 0, 1, ...; failed oracle episodes
    are skipped until ``n`` demos exist. Episodes already on disk (both files readable) are kept.
    """
    from tqdm import tqdm

    from lovmm.data.episode import EpisodeFileError, atomic_write_json, load_episode, save_episode
    from lovmm.sim.demos import split_seed

    ovmm_spec(task)
    if split not in VALID_SPLITS:
        raise OvmmError(f"unknown split '{split}'; choose one of {', '.join(VALID_SPLITS)}")
    if int(n) < 1:
        raise OvmmError(f"the number of demos must be >= 1; got {n}")
    folder = Path(out) / task / split
    folder.mkdir(parents=True, exist_ok=True)
    entries, failed, i = [], [], 0
    bar = tqdm(total=int(n), desc=f"{task} {split}", disable=not progress)
    while len(entries) < int(n):
        if i > 20 * int(n) + 20:
            raise OvmmError(f"the oracle failed {len(failed)} of {i} episodes of {task}; giving up")
        seed = split_seed(split, i)
        i += 1
        npz, side = folder / f"{seed:06d}.npz", folder / f"{seed:06d}.json"
        record = None
        if npz.is_file() and side.is_file():
            try:
                load_episode(npz)
                record = json.loads(side.read_text())
            except (EpisodeFileError, ValueError):
                record = None
        if record is None:
            result = generate_ovmm_episode(task, split, seed)
            if result is None:
                failed.append(seed)
                continue
            steps, meta = result
            save_episode(npz, steps, meta)
            record = {**meta, "n_steps": len(steps)}
            atomic_write_json(side, record)
        entries.append({"seed": seed, "file": npz.name, "lang": record["lang"], "tsr": record["tsr"],
                        "n_steps": record["n_steps"], "record": side.name, "instruction": record["instruction"]})
        atomic_write_json(folder / "index.json", {"task": task, "split": split, "episodes": entries,
                                                  "failed_seeds": failed})
        bar.update(1)
    bar.close()
    return folder / "index.json"


def main(argv: list[str] | None = None) -> int:
    """``python -m lovmm.sim.household --task T --split S --n N --out DIR``: write OVMM oracle demos."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m lovmm.sim.household", description=write_ovmm_demos.__doc__)
    ap.add_argument("--task", required=True, help="an OVMM task: " + ", ".join(OVMM_BY_NAME))
    ap.add_argument("--split", default="train", choices=VALID_SPLITS)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--out", default="demos")
    args = ap.parse_args(argv)
    try:
        index = write_ovmm_demos(args.task, args.split, args.n, args.out, progress=True)
    except (OvmmError, RegistryError) as exc:
        print(f"lovmm household demos: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.n} demos; index {index}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
