"""The unseen scenes: guest room, laundry room + bathroom, office room, living room B,
bedroom B, kitchen + living room C.

Unseen scenes have textured or uneven workspaces (patchwork quilts, tiles, planks), clutter
(pillows, books, lamps, plants) and distractor objects (``pybullet_data`` mugs, ducks, teddies)
beside the observed regions (paper appendix).
"""

from __future__ import annotations

import math

from lovmm.registry import SCENES
from lovmm.sim.scenes import furniture as f
from lovmm.sim.scenes.base import HouseholdScene, SceneBuilder
from lovmm.sim.scenes.vocabulary import workspace_phrase

HALF_PI = math.pi / 2


@SCENES.register("guest-room")
class GuestRoom(HouseholdScene):
    """Guest room: a quilted bed along the north wall and an uneven table by the east wall (task I)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("guest room", ((0.0, 4.5), (0.0, 4.0)), (0.7, 0.66, 0.6, 1.0), doors={"west": [0.8]})
        bed, table = workspace_phrase("guest room bed"), workspace_phrase("guest room table")
        f.bed(b, bed, (1.6, 3.2), 0.0, (0.6, 0.5, 0.75, 1.0), workspace=bed, room="guest room", style="textured",
              size=(2.0, 1.4), clutter=True)
        f.table(b, table, (4.14, 1.2), -HALF_PI, f.LIGHT_WOOD, workspace=table, room="guest room", style="uneven",
                size=(1.3, 0.7), clutter=True)
        f.cabinet(b, "wardrobe", (3.9, 3.69), 0.0, (1.0, 0.6, 2.0), f.WOOD)
        f.plant(b, (0.35, 3.6))
        # distractors outside the observed regions: a mug at the back of the table, a teddy on the bed
        b.urdf("mug", "objects/mug.urdf", (4.43, 1.2, 0.72), HALF_PI)
        b.urdf("teddy bear", "teddy_vhacd.urdf", (2.45, 3.55, 0.52), -0.4, scale=2.0)


@SCENES.register("laundry-bathroom")
class LaundryBathroom(HouseholdScene):
    """Laundry room and bathroom side by side: a tiled laundry floor and the floor before the sink (task J)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("laundry room", ((0.0, 3.5), (0.0, 3.5)), (0.66, 0.66, 0.7, 1.0), doors={"east": [1.0], "west": [2.5]})
        b.room("bathroom", ((3.6, 6.1), (0.0, 3.5)), (0.8, 0.82, 0.85, 1.0), walls=("south", "north", "east"))
        f.cabinet(b, "washing machine", (0.5, 3.19), 0.0, (0.6, 0.6, 0.85), f.WHITE)
        f.cabinet(b, "dryer", (1.15, 3.19), 0.0, (0.6, 0.6, 0.85), (0.85, 0.85, 0.88, 1.0))
        b.cylinder("laundry basket", (0.35, 0.4, 0.2), 0.22, 0.4, (0.85, 0.75, 0.55, 1.0))
        laundry = workspace_phrase("laundry room floor")
        f.floor_area(b, laundry, laundry, "laundry room", (1.6, 0.45), math.pi, (0.5, 0.55, 0.6, 1.0),
                     style="textured", size=(1.3, 0.7))
        f.sink(b, (5.83, 2.2), -HALF_PI)
        b.box("toilet", (5.7, 0.45, 0.2), (0.2, 0.3, 0.2), f.WHITE)
        front = workspace_phrase("bathroom sink")
        f.floor_area(b, front, front, "bathroom", (5.28, 2.2), -HALF_PI, (0.35, 0.55, 0.6, 1.0), style="textured",
                     size=(1.2, 0.7))
        b.urdf("toy duck", "duck_vhacd.urdf", (1.15, 3.19, 0.85), 0.5, scale=2.0)
        b.urdf("mug", "objects/mug.urdf", (5.83, 2.75, 0.82), 0.0)


@SCENES.register("office-room")
class OfficeRoom(HouseholdScene):
    """Office room: a cluttered wooden desk along the north wall and a tiled corner (task K)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("office room", ((0.0, 4.5), (0.0, 4.0)), (0.6, 0.6, 0.62, 1.0), doors={"west": [1.0]})
        desk = workspace_phrase("office room desk")
        f.table(b, desk, (1.5, 3.59), 0.0, f.WOOD, workspace=desk, room="office room", style="textured",
                size=(1.6, 0.8), height=0.75, clutter=True)
        b.box("monitor", (1.5, 3.9, 0.97), (0.3, 0.03, 0.2), (0.08, 0.08, 0.1, 1.0))
        b.box("office chair", (2.85, 3.2, 0.25), (0.25, 0.25, 0.25), (0.15, 0.15, 0.2, 1.0))
        corner = workspace_phrase("office room corner")
        f.floor_area(b, corner, corner, "office room", (4.2, 0.55), -HALF_PI, (0.55, 0.5, 0.45, 1.0), style="textured",
                     size=(1.1, 0.6))
        f.cabinet(b, "bookshelf", (4.28, 2.1), -HALF_PI, (1.0, 0.4, 1.8), f.LIGHT_WOOD, drawers=3)
        f.plant(b, (0.35, 0.35))
        b.urdf("mug", "objects/mug.urdf", (0.95, 3.88, 0.75), 0.3)
        b.urdf("toy duck", "duck_vhacd.urdf", (4.28, 2.1, 1.8), 2.0, scale=2.0)


@SCENES.register("living-room-b")
class LivingRoomB(HouseholdScene):
    """Living room B: a patchwork carpet before the sofa and a corner by the east wall (task L)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("living room", ((0.0, 5.0), (0.0, 4.5)), (0.72, 0.66, 0.56, 1.0), doors={"west": [3.5]})
        f.sofa(b, "sofa", (2.2, 4.04), 0.0, (0.3, 0.35, 0.42, 1.0))
        carpet = workspace_phrase("living room carpet")
        f.floor_area(b, carpet, carpet, "living room", (2.2, 2.4), 0.0, (0.55, 0.45, 0.3, 1.0), style="uneven",
                     size=(2.2, 1.4))
        corner = workspace_phrase("living room corner")
        f.floor_area(b, corner, corner, "living room", (4.7, 0.6), -HALF_PI, (0.6, 0.58, 0.5, 1.0), style="textured",
                     size=(1.1, 0.6))
        f.plant(b, (4.72, 1.6))
        f.armchair(b, "armchair", (0.43, 1.5), HALF_PI, (0.5, 0.4, 0.3, 1.0))
        f.cabinet(b, "tv stand", (2.2, 0.23), math.pi, (1.4, 0.45, 0.5), f.DARK)
        b.urdf("toy duck", "duck_vhacd.urdf", (2.7, 0.23, 0.5), 1.0, scale=2.0)
        b.urdf("teddy bear", "teddy_vhacd.urdf", (0.45, 1.1, 0.45), 0.8, scale=2.0)


@SCENES.register("bedroom-b")
class BedroomB(HouseholdScene):
    """Bedroom B: a planked floor before the bed and the floor beside the drawer dresser (tasks M, O)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("bedroom", ((0.0, 5.0), (0.0, 4.5)), (0.62, 0.5, 0.38, 1.0), doors={"south": [4.2]})
        f.bed(b, "bed", (1.5, 3.71), 0.0, (0.8, 0.8, 0.85, 1.0), size=(2.0, 1.4), clutter=True)
        ground = workspace_phrase("bedroom floor")
        f.floor_area(b, ground, ground, "bedroom", (1.6, 2.3), 0.0, (0.55, 0.42, 0.3, 1.0), style="textured",
                     size=(1.4, 0.8))
        f.cabinet(b, "dresser", (4.74, 2.6), -HALF_PI, (1.2, 0.5, 0.9), f.LIGHT_WOOD, drawers=4)
        beside = workspace_phrase("drawer dresser")
        f.floor_area(b, beside, beside, "bedroom", (4.7, 1.3), -HALF_PI, (0.5, 0.45, 0.4, 1.0), style="textured",
                     size=(1.1, 0.6))
        f.plant(b, (0.35, 0.35))
        b.urdf("teddy bear", "teddy_vhacd.urdf", (2.3, 4.0, 0.52), 0.0, scale=2.0)
        b.urdf("toy duck", "duck_vhacd.urdf", (4.74, 2.9, 0.9), -1.0, scale=2.0)


@SCENES.register("kitchen-living-room-c")
class KitchenLivingRoomC(HouseholdScene):
    """Kitchen with a pantry basket and living room C with a table, joined by a doorway (tasks N, P)."""

    seen = False

    def furnish(self, b: SceneBuilder) -> None:
        b.room("kitchen", ((0.0, 3.5), (0.0, 4.0)), (0.8, 0.78, 0.72, 1.0), doors={"east": [1.2]})
        b.room("living room", ((3.6, 8.1), (0.0, 4.0)), (0.68, 0.6, 0.5, 1.0), walls=("south", "north", "east"))
        f.cabinet(b, "kitchen counter", (1.6, 3.69), 0.0, (2.2, 0.6, 0.9), f.WHITE, drawers=2)
        f.cabinet(b, "fridge", (3.1, 3.64), 0.0, (0.7, 0.7, 1.8), (0.85, 0.87, 0.9, 1.0))
        basket = workspace_phrase("kitchen pantry basket")
        f.basket_shelf(b, basket, (0.39, 1.5), HALF_PI, (0.7, 0.55, 0.35, 1.0), workspace=basket, room="kitchen",
                       style="textured")
        table = workspace_phrase("living room table")
        f.table(b, table, (5.5, 3.61), 0.0, f.LIGHT_WOOD, workspace=table, room="living room", style="uneven",
                size=(1.4, 0.75), height=0.5, clutter=True)
        f.sofa(b, "sofa", (5.5, 0.46), math.pi, (0.4, 0.3, 0.25, 1.0))
        f.plant(b, (7.7, 3.6))
        b.urdf("mug", "objects/mug.urdf", (2.2, 3.69, 0.9), 0.0)
        b.urdf("teddy bear", "teddy_vhacd.urdf", (5.9, 0.5, 0.42), 3.0, scale=2.0)
