"""Task-E carpet-bed-pack-shapes (and Task-G, its 6-DoF variant).

Shaped pieces of random colours lie on the carpet; put the named shape into the brown box on
the balcony bed. TSR (count-based): target pieces inside the box over the number of targets.
The 6-DoF variant fixes the box at a random roll/pitch within +-pi/6, raised by up to 10 cm, and
makes it for the target piece: 8 cm deep, its interior the piece's outline plus
``SNUG_CLEARANCE`` a side, so a piece that does not come in at the box's tilt wedges between
the walls; the piece counts only when it is seated (flush on the floor, aligned with it:
``Task.seated``).
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject

PIECE = 0.08
THICK = 0.02
SNUG_CLEARANCE = 0.002  # m, each side of the target piece in the 6-DoF variant's box
SNUG_DEPTH = 0.08


@TASKS.register("carpet-bed-pack-shapes")
class CarpetBedPackShapes(Task):
    """Put the {shape} to the brown box (carpet -> balcony bed)."""

    pick_surface = "carpet"
    place_surface = "bed"
    shapes = objects.SEEN_SHAPES
    unseen_shapes = objects.UNSEEN_SHAPES
    colors = objects.SEEN_COLORS
    unseen_colors = objects.UNSEEN_COLORS

    def build(self, rng: np.random.Generator) -> None:
        shapes = list(objects.pick_split(self.split, self.shapes, self.unseen_shapes, self.unseen))
        colors = [c for c in objects.pick_split(self.split, self.colors, self.unseen_colors, self.unseen) if c != "brown"]
        chosen = [str(s) for s in rng.choice(shapes, size=min(int(rng.integers(3, 6)), len(shapes)), replace=False)]
        inner, self.slot_xy = self.box_and_slot(rng, chosen[0])
        yaw = float(rng.uniform(0, 2 * math.pi))
        bx, by = self.free_spot(rng, self.place_ws, float(np.hypot(*inner[:2]) / 2 + 0.015))
        tilted = self.tilt_range > 0
        if tilted:
            pose = self.tilted_pose(rng, self.place_ws, bx, by, np.array([inner[0] / 2 + 0.01, inner[1] / 2 + 0.01, inner[2]]), yaw, -0.01)
        else:
            pose = self.place_on(self.place_ws, bx, by, 0.011, yaw)
        self.box = objects.brown_box(self.world, pose, inner, fixed=tilted)
        pieces: list[SimObject] = []
        for s in chosen:
            x, y = self.free_spot(rng, self.pick_ws, PIECE * 0.6)
            pose = self.place_on(self.pick_ws, x, y, THICK / 2 + 0.001, float(rng.uniform(0, 2 * math.pi)))
            pieces.append(objects.shape_object(self.world, pose, s, str(rng.choice(colors)), PIECE, THICK))
        self.targets = pieces[:1]
        self.n_targets = 1
        self.steps_lang = [f"put the {chosen[0]} to the brown box"]

    def box_and_slot(self, rng: np.random.Generator, shape: str) -> tuple[np.ndarray, np.ndarray]:
        """Full interior extents (x, y, depth) of the brown box for a target of ``shape``, and where
        (x, y in the box frame) the oracle puts the piece's origin."""
        return np.array([rng.uniform(0.13, 0.17), rng.uniform(0.13, 0.17), 0.05]), np.zeros(2)

    def placed(self, obj: SimObject) -> bool:
        """Whether a piece counts as in the box (its centre inside it)."""
        return self.in_container(obj, self.box)

    def plan(self) -> tuple[int, np.ndarray] | None:
        for obj in self.targets:
            if not self.in_container(obj, self.box):
                box_pose = self.world.pose(self.box.body)
                slot = poses.make_pose([self.slot_xy[0], self.slot_xy[1], THICK / 2 + 0.003])
                return obj.body, poses.multiply(box_pose, slot)
        return None

    def tsr(self) -> float:
        return sum(self.placed(o) for o in self.targets) / len(self.targets)


@TASKS.register("carpet-bed-pack-shapes-6dof")
class CarpetBedPackShapes6Dof(CarpetBedPackShapes):
    """As carpet-bed-pack-shapes, with a made-to-measure deep box fixed at a random tilt and raise."""

    tilt_range = math.pi / 6
    raise_range = 0.10

    def box_and_slot(self, rng: np.random.Generator, shape: str) -> tuple[np.ndarray, np.ndarray]:
        """A deep box made for the target piece: its outline, square to the box, plus ``SNUG_CLEARANCE``
        a side; the slot puts the outline's centre (not always the piece's origin) at the box's."""
        verts = np.concatenate(objects.polygon(shape, PIECE))
        lo, hi = verts.min(axis=0), verts.max(axis=0)
        inner = np.array([hi[0] - lo[0] + 2 * SNUG_CLEARANCE, hi[1] - lo[1] + 2 * SNUG_CLEARANCE, SNUG_DEPTH])
        return inner, -(lo + hi) / 2

    def placed(self, obj: SimObject) -> bool:
        """Whether a piece is seated in the box: flush on its floor, aligned with it (``Task.seated``)."""
        return self.seated(obj, self.box)
