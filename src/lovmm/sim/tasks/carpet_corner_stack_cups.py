"""Task-L carpet-corner-stack-cups: stack the cups of one colour on the cup of that colour in the corner.

Plant container cups of different colours stand on the living-room carpet and in the corner;
each colour appears at most once in the corner. "stack the green cups": every green cup on the
carpet goes on top of the green cup in the corner (a second one on top of the first). TSR
(count-based): specified cups stacked upright on the corner cup of their colour over the
number of specified cups.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject

STACK_CLEARANCE = 0.003
STACK_XY_TOLERANCE = 0.5 * uo.CUP_RADIUS  # centre offset that still counts as "on top"
STACK_TILT_TOLERANCE = math.radians(15)
CUP_PALETTE_EXCLUDE = ("brown", "gray", "black")  # too close to the carpet and soil colours


@TASKS.register("carpet-corner-stack-cups")
class CarpetCornerStackCups(Task):
    """Stack the {color} cups (living-room carpet -> corner)."""

    pick_surface = "carpet"
    place_surface = "corner"
    unseen = True

    def build(self, rng: np.random.Generator) -> None:
        uo.decorate_surface(self.world, self.pick_ws.pose, self.pick_ws.bounds, "carpet", rng)
        uo.decorate_surface(self.world, self.place_ws.pose, self.place_ws.bounds, "wood", rng)
        pick_layout, place_layout = (
            uo.Layout(self.pick_ws.bounds),
            uo.Layout(self.place_ws.bounds, clearance=0.04),
        )
        palette = [
            c
            for c in objects.pick_split(self.split, objects.SEEN_COLORS, objects.UNSEEN_COLORS, self.unseen)
            if c not in CUP_PALETTE_EXCLUDE
        ]
        corner_colors = [str(c) for c in rng.choice(palette, size=3, replace=False)]
        color = corner_colors[0]
        half = uo.CUP_HEIGHT / 2
        self.bases: dict[str, SimObject] = {}
        for c in corner_colors:
            x, y, _ = place_layout.sample(rng, uo.CUP_RADIUS, uo.CUP_RADIUS, yaw=0.0)
            self.bases[c] = uo.plant_cup(self.world, self.place_on(self.place_ws, x, y, half + 0.0005), c)
        n_targets = int(rng.integers(1, 3))
        others = [c for c in palette if c != color]
        carpet_colors = [color] * n_targets + [
            str(c) for c in rng.choice(others, size=int(rng.integers(2, 4)))
        ]
        self.targets: list[SimObject] = []
        for c in carpet_colors:
            x, y, _ = pick_layout.sample(rng, uo.CUP_RADIUS, uo.CUP_RADIUS, yaw=0.0)
            cup = uo.plant_cup(self.world, self.place_on(self.pick_ws, x, y, half + 0.0005), c)
            if c == color:
                self.targets.append(cup)
        self.color = color
        self.n_targets = len(self.targets)
        self.steps_lang = [f"stack the {color} cups"]

    def stacked(self, cup: SimObject) -> bool:
        """Whether ``cup`` stands upright above the corner cup of its colour, within the stacking tolerance."""
        base = self.bases.get(cup.color)
        if base is None:
            return False
        pose, base_pose = self.world.pose(cup.body), self.world.pose(base.body)
        up = poses.rotate(pose[3:], np.array([0.0, 0.0, 1.0]))
        return bool(
            math.hypot(*(pose[:2] - base_pose[:2])) <= STACK_XY_TOLERANCE
            and pose[2] > base_pose[2] + 0.5 * uo.CUP_HEIGHT
            and up[2] >= math.cos(STACK_TILT_TOLERANCE)
        )

    def plan(self) -> tuple[int, np.ndarray] | None:
        base = self.bases[self.color]
        for cup in self.targets:
            if self.stacked(cup):
                continue
            bpose = self.world.pose(base.body)
            # The top of the column: a ray down the base cup's axis meets the highest rim.
            start, end = bpose[:3] + [0, 0, 0.5], bpose[:3] - [0, 0, 0.01]
            hit = p.rayTest(start.tolist(), end.tolist(), physicsClientId=self.world.cid)[0]
            top = float(hit[3][2]) if hit[0] >= 0 else bpose[2] + uo.CUP_HEIGHT / 2
            target = poses.make_pose(
                [bpose[0], bpose[1], top + uo.CUP_HEIGHT / 2 + STACK_CLEARANCE], bpose[3:]
            )
            return cup.body, target
        return None

    def tsr(self) -> float:
        return sum(self.stacked(c) for c in self.targets) / len(self.targets)
