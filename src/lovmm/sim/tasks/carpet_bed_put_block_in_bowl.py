"""Task-F carpet-bed-put-block-in-bowl (and Task-H, its 6-DoF variant).

Blocks of one colour (and distractor blocks) lie on the carpet; bowls of one colour (and
distractor bowls) stand on the balcony bed. Put every target block into a bowl of the target
colour, one block per bowl. TSR (count-based): target blocks inside a target-colour bowl over
the number of target blocks. The 6-DoF variant fixes each bowl at a random roll/pitch within
+-pi/6 and raises it by up to 10 cm, so the oracle places with roll, pitch and height. Its bowls
are deep and narrow (``DEEP_BOWL_RADIUS``: the block's corners clear the wall by 2.7 mm), so a
block that does not come in at the bowl's tilt jams on the wall, and a block counts only when
it is seated in its bowl (flush on the floor, aligned with it: ``Task.seated``).
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject

BLOCK_SIZE = 0.04
BOWL_RADIUS = 0.055
BOWL_HEIGHT = 0.035
DEEP_BOWL_RADIUS = 0.031
DEEP_BOWL_HEIGHT = 0.06


@TASKS.register("carpet-bed-put-block-in-bowl")
class CarpetBedPutBlockInBowl(Task):
    """Put the {color} blocks to the {color} bowl (carpet -> balcony bed)."""

    pick_surface = "carpet"
    place_surface = "bed"
    colors = objects.SEEN_COLORS
    unseen_colors = objects.UNSEEN_COLORS
    bowl_radius = BOWL_RADIUS
    bowl_height = BOWL_HEIGHT

    def build(self, rng: np.random.Generator) -> None:
        palette = list(objects.pick_split(self.split, self.colors, self.unseen_colors, self.unseen))
        block_color, bowl_color = (str(c) for c in rng.choice(palette, size=2, replace=False))
        n_blocks = int(rng.integers(1, 4))
        n_bowls = int(rng.integers(n_blocks, 4))
        tilted = self.tilt_range > 0
        self.bowls: list[SimObject] = []
        self.target_bowls: list[SimObject] = []
        bowl_colors = [bowl_color] * n_bowls + [str(c) for c in rng.choice([c for c in palette if c != bowl_color], size=int(rng.integers(1, 3)))]
        for color in bowl_colors:
            x, y = self.free_spot(rng, self.place_ws, self.bowl_radius + 0.03)
            yaw = float(rng.uniform(0, 2 * math.pi))
            if tilted:
                half = np.array([self.bowl_radius + 0.006] * 2 + [self.bowl_height])
                pose = self.tilted_pose(rng, self.place_ws, x, y, half, yaw, -0.006)
            else:
                pose = self.place_on(self.place_ws, x, y, 0.0065, yaw)
            bwl = objects.bowl(self.world, pose, color, self.bowl_radius, self.bowl_height, fixed=tilted)
            self.bowls.append(bwl)
            if color == bowl_color:
                self.target_bowls.append(bwl)
        self.targets: list[SimObject] = []
        block_colors = [block_color] * n_blocks + [str(c) for c in rng.choice([c for c in palette if c != block_color], size=int(rng.integers(1, 4)))]
        for color in block_colors:
            x, y = self.free_spot(rng, self.pick_ws, BLOCK_SIZE * 0.75)
            blk = objects.block(self.world, self.place_on(self.pick_ws, x, y, BLOCK_SIZE / 2 + 0.001, float(rng.uniform(0, 2 * math.pi))),
                                np.array([BLOCK_SIZE] * 3), color)
            if color == block_color:
                self.targets.append(blk)
        self.n_targets = n_blocks
        self.steps_lang = [f"put the {block_color} blocks to the {bowl_color} bowl"]

    def _occupant(self, bowl: SimObject) -> bool:
        return any(self.in_container(o, bowl) for o in self.world.objects.values() if o.kind == "block")

    def plan(self) -> tuple[int, np.ndarray] | None:
        free = [b for b in self.target_bowls if not self._occupant(b)]
        for blk in self.targets:
            if not any(self.in_container(blk, b) for b in self.target_bowls) and free:
                bowl_pose = self.world.pose(free[0].body)
                return blk.body, poses.multiply(bowl_pose, poses.make_pose([0, 0, BLOCK_SIZE / 2 + 0.003]))
        return None

    def placed(self, blk: SimObject, bowl: SimObject) -> bool:
        """Whether a block counts as in a bowl (its centre inside it)."""
        return self.in_container(blk, bowl)

    def tsr(self) -> float:
        placed = sum(any(self.placed(blk, b) for b in self.target_bowls) for blk in self.targets)
        return placed / len(self.targets)


@TASKS.register("carpet-bed-put-block-in-bowl-6dof")
class CarpetBedPutBlockInBowl6Dof(CarpetBedPutBlockInBowl):
    """As carpet-bed-put-block-in-bowl, with deep narrow bowls, each fixed at a random tilt and raise."""

    tilt_range = math.pi / 6
    raise_range = 0.10
    bowl_radius = DEEP_BOWL_RADIUS
    bowl_height = DEEP_BOWL_HEIGHT

    def placed(self, blk: SimObject, bowl: SimObject) -> bool:
        """Whether a block is seated in a bowl: flush on its floor, aligned with it (``Task.seated``)."""
        return self.seated(blk, bowl)
