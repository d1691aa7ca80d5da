"""Task-K desk-corner-tidy-food: toss the food boxes on the office desk into the grey trash bin in the corner.

Food boxes of several kinds and distractor objects lie on the desk; a round grey trash bin
stands in the corner. "toss the food boxes to the grey trash bin" (verb toss, put or pick):
"toss" is never heard in the seen tasks. The bin takes the boxes in two layers. TSR: volume of
the food boxes inside the bin over their total volume.
"""

from __future__ import annotations

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.bed_table_organize_bottles import ContainerPackingTask, spawn_distractors

VERBS_TOSS = ("toss", "put", "pick")
# Food box kinds by split: train/val see three kinds, test adds two never shown.
SEEN_FOOD_KINDS = ("cereal box", "cracker box", "cookie box")
UNSEEN_FOOD_KINDS = tuple(uo.FOOD_BOX_KINDS)
FOOD_HALF_XY = (0.081, 0.051)
FOOD_HEIGHT = 0.056


@TASKS.register("desk-corner-tidy-food")
class DeskCornerTidyFood(ContainerPackingTask):
    """Toss the food boxes to the grey trash bin (office desk -> corner)."""

    pick_surface = "desk"
    place_surface = "corner"
    surface_styles = ("wood", "concrete")
    max_layers = 2

    def build_scene(self, rng: np.random.Generator) -> None:
        radius = float(rng.uniform(0.155, 0.17))
        x, y, yaw = self.container_spot(rng, (radius + 0.012, radius + 0.012))
        self.bin = uo.trash_bin(self.world, self.place_on(self.place_ws, x, y, 0.008 + 0.0005, yaw), radius)
        kinds = objects.pick_split(self.split, SEEN_FOOD_KINDS, UNSEEN_FOOD_KINDS, self.unseen)
        for _ in range(int(rng.integers(2, 5))):
            box = self.spawn(rng, uo.food_box, FOOD_HALF_XY, FOOD_HEIGHT, kind=str(rng.choice(kinds)))
            if not self.add_target(box, self.bin):
                break
        spawn_distractors(self, rng, int(rng.integers(2, 4)), ("bottle", "toy", "towel"))
        self.steps_lang = [f"{rng.choice(VERBS_TOSS)} the food boxes to the grey trash bin"]
