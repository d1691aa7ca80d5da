"""The two seen scenes: bedroom A (sofa, chair) and living room A (carpet, balcony bed).

Seen scenes have clean, flat workspaces and no clutter (paper appendix); the living room
carpet is patterned (the "complex carpet background" of tasks E-H).
"""

from __future__ import annotations

import math

from lovmm.registry import SCENES
from lovmm.sim.scenes import furniture as f
from lovmm.sim.scenes.base import HouseholdScene, SceneBuilder
from lovmm.sim.scenes.vocabulary import workspace_phrase

HALF_PI = math.pi / 2


@SCENES.register("bedroom-a")
class BedroomA(HouseholdScene):
    """Bedroom A: a sofa along the north wall and a wide chair by the west wall (tasks A-D)."""

    seen = True

    def furnish(self, b: SceneBuilder) -> None:
        b.room("bedroom", ((0.0, 4.5), (0.0, 4.0)), (0.78, 0.72, 0.62, 1.0), doors={"south": [2.6]})
        f.sofa(b, workspace_phrase("bedroom sofa"), (1.4, 3.54), 0.0, (0.78, 0.68, 0.52, 1.0),
               workspace=workspace_phrase("bedroom sofa"), room="bedroom")
        f.armchair(b, workspace_phrase("bedroom chair"), (0.43, 1.5), HALF_PI, (0.32, 0.45, 0.68, 1.0),
                   workspace=workspace_phrase("bedroom chair"), room="bedroom")
        f.bed(b, "bed", (3.81, 2.3), -HALF_PI, (0.85, 0.85, 0.9, 1.0))
        f.cabinet(b, "wardrobe", (4.19, 0.55), -HALF_PI, (1.0, 0.6, 2.0), f.LIGHT_WOOD, drawers=0)


@SCENES.register("living-room-a")
class LivingRoomA(HouseholdScene):
    """Living room A with a balcony: a carpet before the sofa and a daybed on the balcony (tasks E-H)."""

    seen = True

    def furnish(self, b: SceneBuilder) -> None:
        b.room("living room", ((0.0, 5.0), (0.0, 4.0)), (0.7, 0.62, 0.5, 1.0), doors={"east": [2.0]})
        b.room("balcony", ((5.1, 7.1), (0.0, 4.0)), (0.62, 0.62, 0.6, 1.0), walls=("south", "north", "east"))
        f.sofa(b, "sofa", (2.0, 3.54), 0.0, (0.45, 0.3, 0.3, 1.0))
        f.floor_area(b, workspace_phrase("living room carpet"), workspace_phrase("living room carpet"),
                     "living room", (2.0, 2.0), 0.0, (0.58, 0.52, 0.42, 1.0), size=(2.0, 1.3),
                     texture="woven carpet")  # the carpet background of tasks E-H
        f.cabinet(b, "tv stand", (2.0, 0.23), math.pi, (1.4, 0.45, 0.5), f.DARK, drawers=0)
        b.box("tv", (2.0, 0.12, 0.8), (0.55, 0.03, 0.3), (0.05, 0.05, 0.05, 1.0))
        f.bed(b, workspace_phrase("balcony bed"), (6.56, 2.0), -HALF_PI, (0.55, 0.7, 0.55, 1.0),
              workspace=workspace_phrase("balcony bed"), room="balcony", size=(1.9, 0.9))
        f.plant(b, (5.5, 3.55))
