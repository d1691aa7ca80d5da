"""Task-B sofa-pack-google-group: pack all the objects of one kind into the brown box on the sofa.

Several instances of one named object (the targets) and objects of other kinds (distractors)
lie on the sofa beside the brown box. TSR: volume of the targets inside the box over their
total volume.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.world import SimObject


def box_cells(inner: np.ndarray, rows: int, cols: int) -> list[np.ndarray]:
    """Centres (x, y) of a rows x cols grid over a box interior of full extents ``inner``."""
    xs = (np.arange(rows) + 0.5) / rows * inner[0] - inner[0] / 2
    ys = (np.arange(cols) + 0.5) / cols * inner[1] - inner[1] / 2
    return [np.array([x, y]) for x in xs for y in ys]


def spawn_google(task: Task, rng: np.random.Generator, ws, name: str) -> SimObject:
    """A named mesh object at a free spot of ``ws``, upright, random yaw."""
    spec = objects.GOOGLE_OBJECTS[name]
    x, y = task.free_spot(rng, ws, spec.size * 0.62)
    obj = objects.google_object(task.world, task.place_on(ws, x, y, 0.0, float(rng.uniform(0, 2 * math.pi))), name)
    task.world.set_pose(obj.body, task.place_on(ws, x, y, obj.bottom + 0.002, float(rng.uniform(0, 2 * math.pi))))
    return obj


def packing_target(task: Task, obj: SimObject, box: SimObject, cell: np.ndarray) -> np.ndarray:
    """World pose that puts ``obj`` on the box floor at ``cell``, its footprint turned square to the
    box walls (so it fits its cell), keeping how it lies (its tilt); tilted with a tilted box."""
    world = task.world
    box_pose = world.pose(box.body)
    pose = world.pose(obj.body)
    lo, _ = p.getAABB(obj.body, physicsClientId=world.cid)
    bottom = float(pose[2] - lo[2])  # origin height above the object's lowest point, as it lies now
    untwisted = geometry.quat_multiply(poses.yaw_quat(-float(geometry.euler_from_quat(pose[3:])[2])), pose[3:])
    return poses.multiply(box_pose, poses.make_pose([cell[0], cell[1], bottom + 0.004], untwisted))


@TASKS.register("sofa-pack-google-group")
class SofaPackGoogleGroup(Task):
    """Pack all the {object} to the brown box (single workspace: the sofa)."""

    pick_surface = "sofa"
    place_surface = None
    object_names = objects.SEEN_GOOGLE_OBJECTS
    unseen_object_names = objects.UNSEEN_GOOGLE_OBJECTS

    def build(self, rng: np.random.Generator) -> None:
        names = list(objects.pick_split(self.split, self.object_names, self.unseen_object_names, self.unseen))
        target = str(rng.choice(names))
        n = int(rng.integers(2, 4))
        inner = np.array([rng.uniform(0.30, 0.33), rng.uniform(0.20, 0.23), 0.08])
        bx, by = self.free_spot(rng, self.place_ws, float(np.hypot(*inner[:2]) / 2 + 0.012))
        self.box = objects.brown_box(self.world, self.place_on(self.place_ws, bx, by, 0.011, float(rng.uniform(0, 2 * math.pi))), inner)
        self.targets = [spawn_google(self, rng, self.pick_ws, target) for _ in range(n)]
        others = [x for x in names if x != target]
        for name in rng.choice(others, size=min(int(rng.integers(2, 4)), len(others)), replace=False):
            spawn_google(self, rng, self.pick_ws, str(name))
        cells = box_cells(inner, 3, 2)
        order = rng.permutation(len(cells))[:n]
        self.cells = [cells[i] for i in order]
        if len(self.cells) < n:
            raise TaskResetError("more targets than box cells")
        self.n_targets = n
        plural = target if target.endswith("s") else f"{target}s"
        self.steps_lang = [f"pack all the {plural} to the brown box"]

    def plan(self) -> tuple[int, np.ndarray] | None:
        for obj, cell in zip(self.targets, self.cells):
            if not self.in_container(obj, self.box):
                return obj.body, packing_target(self, obj, self.box, cell)
        return None

    def tsr(self) -> float:
        return self.volume_tsr(self.targets, self.box)
