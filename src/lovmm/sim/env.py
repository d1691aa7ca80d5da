"""``TabletopEnv``: one task on its tabletop surfaces, observed top-down, driven by pick-and-place.

Each workspace is its own raised platform (sofa, chair, carpet, bed...), 1.0 m x 0.5 m of
observed surface; the mobile suction robot stands beside them and reaches both, so no
navigation is involved. ``observe`` renders one orthographic heightmap per workspace (the
pick one doubles as the place one for single-workspace tasks) and caches it until the scene
changes, so the oracle's segmentation comes free with the observation.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.data.episode import Observation
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.robot import MobileSuctionRobot
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World

# surface name -> (colour, height of its top above the floor in m); SURFACE_TEXTURES patterns some
SURFACES: dict[str, tuple[tuple[float, float, float, float], float]] = {
    "sofa": ((0.33, 0.37, 0.52, 1.0), 0.45),
    "chair": ((0.30, 0.42, 0.36, 1.0), 0.50),
    "carpet": ((0.56, 0.27, 0.24, 1.0), 0.03),
    "bed": ((0.86, 0.83, 0.76, 1.0), 0.55),
    "table": ((0.72, 0.62, 0.50, 1.0), 0.74),
    "desk": ((0.55, 0.45, 0.36, 1.0), 0.75),
    "ground": ((0.62, 0.60, 0.57, 1.0), 0.01),
    "corner": ((0.70, 0.70, 0.68, 1.0), 0.01),
    "basket": ((0.60, 0.50, 0.35, 1.0), 0.60),
    "floor": ((0.62, 0.60, 0.57, 1.0), 0.01),
}
_SURFACE_MARGIN = 0.06  # platform extends past the observed area so images show only the surface
VALID_SPLITS = ("train", "val", "test")


@dataclass
class StepResult:
    """Outcome of a step of either env: ``TabletopEnv.step``, ``OvmmEnv.step``/``pick``/``place``."""

    ok: bool
    reason: str
    tsr: float
    done: bool


def carpet_texture() -> np.ndarray:
    """A woven-carpet pattern (uint8 RGB): diamonds, a checked core and fibre noise, fixed seed."""
    h, w = 256, 512
    y, x = np.mgrid[0:h, 0:w]
    d = np.abs((x % 64) - 32) + np.abs((y % 64) - 32)
    img = np.zeros((h, w, 3)) + (143, 69, 61)
    img[(d > 26) & (d < 30)] = (190, 150, 90)
    img[((x // 8 + y // 8) % 2 == 0) & (d < 10)] = (105, 45, 40)
    img += np.random.Generator(np.random.PCG64(7)).integers(-8, 9, (h, w, 1))
    return np.clip(img, 0, 255).astype(np.uint8)


SURFACE_TEXTURES = {"carpet": carpet_texture}


def _texture_path(name: str) -> str:
    """The surface texture PNG in the cache directory (written once, atomically)."""
    import io
    import os
    import tempfile
    from pathlib import Path

    import imageio.v3 as iio

    from lovmm.data.episode import atomic_write_bytes

    root = Path(os.environ.get("LOVMM_CACHE", Path(tempfile.gettempdir()) / f"lovmm-cache-{os.getuid()}"))
    img = SURFACE_TEXTURES[name]()
    path = root / "textures" / f"{name}_{zlib.crc32(img.tobytes()):08x}.png"
    if not path.is_file():
        buf = io.BytesIO()
        iio.imwrite(buf, img, extension=".png")
        atomic_write_bytes(path, buf.getvalue())
    return str(path)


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


class TaskNameError(ValueError):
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
        if split not in VALID_SPLITS:
            raise error(f"unknown split '{split}'; choose one of {', '.join(VALID_SPLITS)}")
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
    def done(self) -> bool:
        """All goals met or the step budget used up."""
        task = self._require()
        return self.n_steps >= task.max_steps or task.done()


class TabletopEnv(EpisodeStatus):
    """A task on its tabletop workspaces with the mobile suction robot (see the module docstring)."""

    def __init__(self, task: str, split: str = "test", seed: int = 0, renderer: str | None = None) -> None:
        seed = self._check_episode(split, seed)
        self.task_name = task
        self.task_cls = task_class(task)
        self.split, self.seed, self.renderer = split, seed, renderer
        self.world: World | None = None
        self.task: Task | None = None
        self.n_steps = 0
        self._obs_cache: dict[str, tuple[Observation, np.ndarray]] = {}
        self.last_result: StepResult | None = None

    # -- setup ------------------------------------------------------------------------
    def _surface(self, name: str, center_xy: tuple[float, float]) -> Workspace:
        if name not in SURFACES:
            raise ValueError(f"unknown surface '{name}'; known surfaces: {', '.join(SURFACES)}")
        color, h = SURFACES[name]
        sx, sy = geometry.WORKSPACE_SIZE[0] + 2 * _SURFACE_MARGIN, geometry.WORKSPACE_SIZE[1] + 2 * _SURFACE_MARGIN
        body = objects.make_box_body(self.world, poses.make_pose([center_xy[0], center_xy[1], h / 2]),
                                     np.array([sx, sy, h]), (1.0, 1.0, 1.0, 1.0) if name in SURFACE_TEXTURES else color,
                                     mass=0.0)
        if name in SURFACE_TEXTURES:  # the carpet's pattern: the "complex background" of Tasks E-H
            tex = p.loadTexture(_texture_path(name), physicsClientId=self.world.cid)
            p.changeVisualShape(body, -1, textureUniqueId=tex, physicsClientId=self.world.cid)
        return Workspace(name, poses.make_pose([center_xy[0], center_xy[1], h]))

    def reset(self) -> None:
        """Build a fresh world for (task, split, seed): surfaces, robot, the task's objects."""
        self.close()
        self.world = World(self.renderer)
        objects.make_box_body(self.world, poses.make_pose([0, 0, -0.05]), np.array([4.0, 4.0, 0.1]), (0.5, 0.5, 0.5, 1.0), mass=0.0)
        cls = self.task_cls
        if cls.place_surface is None:
            self.pick_ws = self._surface(cls.pick_surface, (0.0, 0.0))
            self.place_ws = self.pick_ws
        else:
            half_gap = geometry.WORKSPACE_SIZE[1] / 2 + _SURFACE_MARGIN + 0.04
            self.pick_ws = self._surface(cls.pick_surface, (0.0, half_gap))
            self.place_ws = self._surface(cls.place_surface, (0.0, -half_gap))
        self.robot = MobileSuctionRobot(self.world, poses.make_pose([-0.95, 0.0, 0.0]))
        self.task = cls()
        self.task.reset(self.world, self.pick_ws, self.place_ws, episode_rng(self.task_name, self.split, self.seed), self.split)
        self.n_steps = 0
        self._obs_cache = {}
        self.last_result = None

    # -- the interface ------------------------------------------------------------------
    def _render(self, role: str) -> tuple[Observation, np.ndarray]:
        if role not in ("pick", "place"):
            raise ValueError(f"observation role must be 'pick' or 'place'; got '{role}'")
        self._require()
        ws = self.pick_ws if role == "pick" else self.place_ws
        key = ws.name
        if key not in self._obs_cache:
            self._obs_cache[key] = self.world.render_workspace(ws)
        return self._obs_cache[key]

    def observe(self, role: str = "pick") -> Observation:
        """Top-down RGB-D heightmap of the pick or place workspace."""
        return self._render(role)[0]

    def segmentation(self, role: str = "pick") -> np.ndarray:
        """Body-id segmentation (-1 = background) aligned with ``observe(role)``."""
        return self._render(role)[1]

    @property
    def same_workspace(self) -> bool:
        """Whether pick and place happen on the same workspace."""
        return self.place_ws is self.pick_ws

    @property
    def lang(self) -> str:
        """The instruction of the current step."""
        return self._require().lang

    def oracle_act(self) -> tuple[np.ndarray, np.ndarray]:
        """The expert's (pick_pose, place_pose) for the current state, in workspace frames."""
        task = self._require()
        obs, seg = self._render("pick")
        act = task.oracle(obs, seg)
        if act is None:
            raise TaskResetError(f"{self.task_name}: the oracle has no move (nothing left, or the target is hidden)")
        return act

    def step(self, pick_pose: np.ndarray, place_pose: np.ndarray) -> StepResult:
        """Execute one pick-and-place; failures come back in the result (``ok`` False, ``reason``)."""
        task = self._require()
        if self.done:
            return StepResult(False, "the episode is over", task.tsr(), True)
        res = self.robot.pick_and_place(self.pick_ws, pick_pose, self.place_ws, place_pose, self.world.graspable_bodies())
        self.n_steps += 1
        self._obs_cache = {}
        self.last_result = StepResult(res.ok, res.reason, task.tsr(), self.done)
        return self.last_result

    def render_scene(self, width: int = 640, height: int = 480) -> np.ndarray:
        """A perspective colour image of the whole scene, for debugging."""
        self._require()
        return self.world.render_scene(width, height, focus=np.array([0.0, 0.0, 0.3]))

    def close(self) -> None:
        """Release the simulator."""
        if self.world is not None:
            self.world.close()
        self.world, self.task = None, None

    def __enter__(self) -> TabletopEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
