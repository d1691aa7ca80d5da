"""Task-C sofa-chair-pack-google-seq: pack named objects, one instruction at a time, from the
sofa into the brown box on the chair.

TSR: volume of the named objects inside the box over their total volume. The instruction
names the next object still outside the box.
"""

from __future__ import annotations

import math

import numpy as np

from lovmm.registry import TASKS
from lovmm.sim import objects
from lovmm.sim.tasks.base import Task
from lovmm.sim.tasks.sofa_pack_google_group import box_cells, packing_target, spawn_google


@TASKS.register("sofa-chair-pack-google-seq")
class SofaChairPackGoogleSeq(Task):
    """Pack the {object} to the brown box (sofa -> chair), object by object."""

    pick_surface = "sofa"
    place_surface = "chair"
    object_names = objects.SEEN_GOOGLE_OBJECTS
    unseen_object_names = objects.UNSEEN_GOOGLE_OBJECTS

    def build(self, rng: np.random.Generator) -> None:
        names = list(objects.pick_split(self.split, self.object_names, self.unseen_object_names, self.unseen))
        n = min(int(rng.integers(2, 4)), len(names) - 1)
        n_all = min(n + int(rng.integers(1, 3)), len(names))
        chosen = [str(x) for x in rng.choice(names, size=n_all, replace=False)]
        inner = np.array([rng.uniform(0.30, 0.33), rng.uniform(0.20, 0.23), 0.08])
        bx, by = self.free_spot(rng, self.place_ws, float(np.hypot(*inner[:2]) / 2 + 0.012))
        self.box = objects.brown_box(self.world, self.place_on(self.place_ws, bx, by, 0.011, float(rng.uniform(0, 2 * math.pi))), inner)
        spawned = [spawn_google(self, rng, self.pick_ws, name) for name in chosen]
        self.targets = spawned[:n]
        cells = box_cells(inner, 3, 2)
        self.cells = [cells[i] for i in rng.permutation(len(cells))[:n]]
        self.n_targets = n

    def _next(self) -> int | None:
        for i, obj in enumerate(self.targets):
            if not self.in_container(obj, self.box):
                return i
        return None

    @property
    def lang(self) -> str:
        i = self._next()
        name = self.targets[i if i is not None else -1].name
        return f"pack the {name} to the brown box"

    def plan(self) -> tuple[int, np.ndarray] | None:
        i = self._next()
        if i is None:
            return None
        return self.targets[i].body, packing_target(self, self.targets[i], self.box, self.cells[i])

    def tsr(self) -> float:
        return self.volume_tsr(self.targets, self.box)
