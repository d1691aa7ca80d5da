"""Task-J basket-pack-shoes: pack every shoe of one kind from the laundry floor into the black basket.

Shoes of several kinds (boots, sneakers, slippers, sandals, high heels) lie on the laundry
floor; a black basket stands on the floor in front of the bathroom sink. "pack the boots to the
black basket" (verb pack, put or pick): the category word names all shoes of that kind, the
other kinds are distractors. TSR: volume of the shoes of that kind inside the basket over
their total volume.
"""

from __future__ import annotations

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.bed_table_organize_bottles import VERBS_PACK, ContainerPackingTask

# Shoe kinds by split: train/val see three kinds, test adds two never shown.
SEEN_SHOE_KINDS = ("boots", "sneakers", "slippers")
UNSEEN_SHOE_KINDS = uo.SHOE_KINDS
SHOE_HALF_XY = (0.096, 0.037)  # upper bound of a shoe's footprint
SHOE_HEIGHT = 0.125


@TASKS.register("basket-pack-shoes")
class BasketPackShoes(ContainerPackingTask):
    """Pack the {shoes} to the black basket (laundry floor -> in front of the bathroom sink)."""

    pick_surface = "floor"
    place_surface = "ground"
    surface_styles = ("tiles", "concrete")

    def build_scene(self, rng: np.random.Generator) -> None:
        inner = (0.38, float(rng.uniform(0.3, 0.34)), 0.08)
        x, y, yaw = self.container_spot(rng, (inner[0] / 2 + 0.01, inner[1] / 2 + 0.01))
        self.basket = uo.black_basket(
            self.world, self.place_on(self.place_ws, x, y, 0.008 + 0.0005, yaw), inner
        )
        kinds = list(objects.pick_split(self.split, SEEN_SHOE_KINDS, UNSEEN_SHOE_KINDS, self.unseen))
        kind = str(rng.choice(kinds))
        others = [k for k in kinds if k != kind]
        for _ in range(int(rng.integers(2, 4))):
            shoe = self.spawn(rng, uo.shoe, SHOE_HALF_XY, SHOE_HEIGHT, kind=kind)
            if not self.add_target(shoe, self.basket):
                break
        for _ in range(int(rng.integers(2, 4))):
            self.spawn(rng, uo.shoe, SHOE_HALF_XY, SHOE_HEIGHT, kind=str(rng.choice(others)))
        self.kind = kind
        self.steps_lang = [f"{rng.choice(VERBS_PACK)} the {kind} to the black basket"]
