"""Task-M ground-drawer-sort-toys (and Task-O, its 6-DoF variant).

Toys of several kinds and distractor objects lie on the bedroom ground; three different
storage containers stand beside the drawer dresser. "pick the toy car and the toy robot to the
blue plastic bin" (verb pick, pack or take): the specified toys go into the specified
container; the other toys and containers are distractors. TSR: volume of the specified toys
inside the specified container over their total volume.

Task-O fixes the target container at a random roll and pitch within +-pi/4, raised by up to
10 cm, so the oracle places with roll, pitch and height (what trains the SE(3) heads).
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.bed_table_organize_bottles import ContainerPackingTask, spawn_distractors

VERBS_TOYS = ("pick", "pack", "take")
# Toy kinds by split: train/val see four kinds, test adds two never shown.
SEEN_TOY_KINDS = ("toy car", "toy robot", "toy airplane", "toy train")
UNSEEN_TOY_KINDS = uo.TOY_KINDS
TOY_HALF_XY = (0.07, 0.07)
TOY_HEIGHT = 0.075
CONTAINER_INNER = (0.22, 0.22, 0.07)
CONTAINER_WALL = 0.01
CONTAINER_FLOOR = 0.008


@TASKS.register("ground-drawer-sort-toys")
class GroundDrawerSortToys(ContainerPackingTask):
    """Pick the {toys} to the {container} (bedroom ground -> beside the drawer dresser)."""

    pick_surface = "ground"
    place_surface = "floor"
    surface_styles = ("wood", "tiles")

    def build_scene(self, rng: np.random.Generator) -> None:
        names = [n for n, _, _ in uo.STORAGE_CONTAINERS]
        chosen = [names[int(i)] for i in rng.choice(len(names), size=3, replace=False)]
        target_index = int(rng.integers(0, 3))
        tilted = self.tilt_range > 0
        half = CONTAINER_INNER[0] / 2 + CONTAINER_WALL
        self.containers = []
        b = self.place_ws.bounds
        row_step = (b[0, 1] - b[0, 0]) / 3
        for i, name in enumerate(chosen):
            # Three in a row beside the dresser, each jittered: random spots rarely fit three 24 cm boxes.
            x = float(b[0, 0] + (i + 0.5) * row_step + rng.uniform(-0.03, 0.03))
            y = float((b[1, 0] + b[1, 1]) / 2 + rng.uniform(-0.06, 0.06))
            yaw = float(rng.uniform(-0.25, 0.25) + rng.integers(0, 4) * math.pi / 2)
            if tilted and i == target_index:
                pose = self.tilted_pose(
                    rng,
                    self.place_ws,
                    x,
                    y,
                    np.array([half, CONTAINER_INNER[1] / 2 + CONTAINER_WALL, CONTAINER_INNER[2]]),
                    yaw,
                    -CONTAINER_FLOOR,
                )
            else:
                pose = self.place_on(self.place_ws, x, y, CONTAINER_FLOOR + 0.0005, yaw)
            self.containers.append(uo.storage_container(self.world, pose, name, CONTAINER_INNER))
        self.target = self.containers[target_index]
        kinds = list(objects.pick_split(self.split, SEEN_TOY_KINDS, UNSEEN_TOY_KINDS, self.unseen))
        order = [kinds[int(i)] for i in rng.permutation(len(kinds))]
        n_targets = int(rng.integers(1, 3))
        wanted: list[str] = []
        for kind in order[:n_targets]:
            obj = self.spawn(rng, uo.toy, TOY_HALF_XY, TOY_HEIGHT, kind=kind)
            if self.add_target(obj, self.target):
                wanted.append(kind)
        for kind in order[n_targets : n_targets + int(rng.integers(1, 3))]:
            self.spawn(rng, uo.toy, TOY_HALF_XY, TOY_HEIGHT, kind=kind)
        spawn_distractors(self, rng, int(rng.integers(1, 3)), ("bottle", "food box"))
        what = " and the ".join(wanted)
        self.steps_lang = [f"{rng.choice(VERBS_TOYS)} the {what} to the {self.target.name}"]


@TASKS.register("ground-drawer-sort-toys-6dof")
class GroundDrawerSortToys6Dof(GroundDrawerSortToys):
    """As ground-drawer-sort-toys, with the target container fixed at a random tilt (+-pi/4) and raise (10 cm)."""

    tilt_range = math.pi / 4
    raise_range = 0.10
