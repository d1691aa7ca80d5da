"""Task-A sofa-pack-boxes: pack all the blocks of one colour tightly into the brown box on the sofa.

As CLIPort's packing-boxes: the box interior is split (k-d style) into pieces that become the
target blocks, so together they fill it; distractor blocks of other colours lie around.
TSR: volume of the target blocks inside the box over their total volume.
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject


def split_rectangle(rng: np.random.Generator, size: np.ndarray, max_pieces: int, min_side: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Split an (x, y) rectangle into at most ``max_pieces`` rectangles as (centre, size) pairs."""
    pieces = [(np.zeros(2), np.asarray(size, dtype=np.float64))]
    while len(pieces) < max_pieces:
        order = sorted(range(len(pieces)), key=lambda i: -float(np.max(pieces[i][1])))
        i = order[0]
        c, s = pieces[i]
        axis = int(np.argmax(s))
        if s[axis] < 2 * min_side:
            break
        frac = float(rng.uniform(0.35, 0.65))
        frac = min(max(frac, min_side / s[axis]), 1 - min_side / s[axis])
        a = s.copy()
        a[axis] = s[axis] * frac
        b = s.copy()
        b[axis] = s[axis] - a[axis]
        ca, cb = c.copy(), c.copy()
        ca[axis] = c[axis] - s[axis] / 2 + a[axis] / 2
        cb[axis] = c[axis] + s[axis] / 2 - b[axis] / 2
        pieces[i: i + 1] = [(ca, a), (cb, b)]
    return pieces


@TASKS.register("sofa-pack-boxes")
class SofaPackBoxes(Task):
    """Pack all the {color} blocks to the brown box (single workspace: the sofa)."""

    pick_surface = "sofa"
    place_surface = None
    colors = objects.SEEN_COLORS
    unseen_colors = objects.UNSEEN_COLORS

    def build(self, rng: np.random.Generator) -> None:
        ws = self.pick_ws
        palette = [c for c in objects.pick_split(self.split, self.colors, self.unseen_colors, self.unseen) if c != "brown"]
        color = str(rng.choice(palette))
        inner = np.array([rng.uniform(0.15, 0.24), rng.uniform(0.15, 0.22), 0.05])
        box_yaw = float(rng.uniform(0, 2 * math.pi))
        bx, by = self.free_spot(rng, ws, float(np.hypot(*inner[:2]) / 2 + 0.012))
        self.box = objects.brown_box(self.world, self.place_on(ws, bx, by, 0.01, box_yaw), inner)
        pieces = split_rectangle(rng, inner[:2], int(rng.integers(3, 6)), 0.05)
        self.targets: list[SimObject] = []
        self.slots: list[np.ndarray] = []  # slot poses in the box frame
        for centre, size in pieces:
            height = float(rng.uniform(0.03, 0.045))
            dims = np.array([size[0] - 0.008, size[1] - 0.008, height])
            x, y = self.free_spot(rng, ws, float(np.hypot(*dims[:2]) / 2))
            blk = objects.block(self.world, self.place_on(ws, x, y, height / 2 + 0.001, float(rng.uniform(0, 2 * math.pi))), dims, color)
            self.targets.append(blk)
            self.slots.append(poses.make_pose([centre[0], centre[1], height / 2 + 0.002]))
        others = [c for c in palette if c != color]
        for _ in range(int(rng.integers(2, 4))):
            dims = np.array([rng.uniform(0.04, 0.07), rng.uniform(0.04, 0.07), rng.uniform(0.03, 0.045)])
            x, y = self.free_spot(rng, ws, float(np.hypot(*dims[:2]) / 2))
            objects.block(self.world, self.place_on(ws, x, y, dims[2] / 2 + 0.001, float(rng.uniform(0, 2 * math.pi))), dims,
                          str(rng.choice(others)))
        self.n_targets = len(self.targets)
        self.steps_lang = [f"pack all the {color} blocks to the brown box"]

    def plan(self) -> tuple[int, np.ndarray] | None:
        box_pose = self.world.pose(self.box.body)
        for blk, slot in zip(self.targets, self.slots):
            if not self.in_container(blk, self.box):
                return blk.body, poses.multiply(box_pose, slot)
        return None

    def tsr(self) -> float:
        return self.volume_tsr(self.targets, self.box)
