"""Task-N basket-table-put-towels (and Task-P, its 6-DoF variant).

Folded towels of different sizes and colours lie in the kitchen pantry basket; plates of
different sizes and colours stand on the living-room table. Each step names one pair: "take the
red towel and put it on the blue plate" (verb take, put or pick). TSR: volume of the specified
towels lying on their specified plates over the total volume of the specified towels.

Task-P fixes each target plate at a random roll and pitch within +-pi/4, raised by up to 10 cm,
so the oracle places with roll, pitch and height; towels and plates grip (friction 1.5 each),
so a towel stays where it is laid. There a towel counts only when it lies flat on its plate's
floor (``Task.seated``: aligned with the plate within a few degrees, not perched on the rim).
"""

from __future__ import annotations

import math

import numpy as np

from lovmm import geometry
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.base import Task
from lovmm.sim.world import SimObject

VERBS_TOWELS = ("take", "put", "pick")
PLACE_CLEARANCE = 0.004
PLATE_RADIUS = (0.085, 0.1)
SNUG_CLEARANCE = 0.004  # m, between a target towel's corners and its plate's rim in Task-P
PLATE_RIM = 0.006  # m, the rim thickness of ``uo.plate`` (its interior radius is the radius less this)
BASKET_WALL = 0.03
TOWEL_PALETTE_EXCLUDE = (
    "brown",
)  # vanishes against the wicker basket and the wood table  # the pantry basket's rim runs this far inside the observed region


@TASKS.register("basket-table-put-towels")
class BasketTablePutTowels(Task):
    """Take the {color} towel and put it on the {color} plate (kitchen pantry basket -> living-room table)."""

    pick_surface = "basket"
    place_surface = "table"
    unseen = True
    place_clearance = PLACE_CLEARANCE  # the oracle lets a towel go this far above its plate

    def build(self, rng: np.random.Generator) -> None:
        uo.decorate_surface(self.world, self.pick_ws.pose, self.pick_ws.bounds, "wicker", rng)
        uo.decorate_surface(self.world, self.place_ws.pose, self.place_ws.bounds, "wood", rng)
        inside = self.pick_ws.bounds.copy()
        inside[:2, 0] += BASKET_WALL
        inside[:2, 1] -= BASKET_WALL
        uo.pantry_basket_rim(self.world, self.pick_ws.pose, inside)
        pick_layout = uo.Layout(inside, margin=0.01)
        place_layout = uo.Layout(self.place_ws.bounds, margin=0.015, clearance=0.02)
        split_colors = objects.pick_split(self.split, objects.SEEN_COLORS, objects.UNSEEN_COLORS, self.unseen)
        palette = [c for c in split_colors if c not in TOWEL_PALETTE_EXCLUDE]
        n_pairs = int(rng.integers(1, 3))
        n_plates = int(rng.integers(max(2, n_pairs), 4))
        n_towels = int(rng.integers(n_pairs + 1, 5))
        plate_colors = [str(c) for c in rng.choice(palette, size=n_plates, replace=False)]
        # A target towel never matches its target plate's colour, so it stays visible on it.
        towel_palette = [c for c in palette if c not in plate_colors[:n_pairs]]
        towel_colors = [str(c) for c in rng.choice(towel_palette, size=n_towels, replace=False)]
        tilted = self.tilt_range > 0
        self.plates: list[SimObject] = []
        for i, color in enumerate(plate_colors):
            radius = self.plate_radius(rng, i, n_pairs)
            x, y, _ = place_layout.sample(
                rng, radius, radius, yaw=0.0
            )  # round: an upright square footprint packs best
            yaw = float(rng.uniform(0, 2 * math.pi))
            if tilted and i < n_pairs:
                pose = self.tilted_pose(
                    rng, self.place_ws, x, y, np.array([radius, radius, 0.012]), yaw, -0.006
                )
            else:
                pose = self.place_on(self.place_ws, x, y, 0.0065, yaw)
            self.plates.append(uo.plate(self.world, pose, color, radius))
        self.towels: list[SimObject] = []
        for i, color in enumerate(towel_colors):
            size = self.towel_size(rng, i)
            hx, hy, hz = uo.TOWEL_SIZES[size]
            x, y, yaw = pick_layout.sample(rng, hx, hy)
            self.towels.append(
                uo.towel(self.world, rng, self.place_on(self.pick_ws, x, y, hz + 0.001, yaw), color, size)
            )
        # Pairs: the first n_pairs towels onto the first n_pairs plates (the tilted ones in Task-P).
        self.pairs: list[tuple[SimObject, SimObject]] = list(
            zip(self.towels[:n_pairs], self.plates[:n_pairs])
        )
        self.pair_lang = [
            f"{rng.choice(VERBS_TOWELS)} the {t.color} towel and put it on the {pl.color} plate"
            for t, pl in self.pairs
        ]
        self.steps_lang = list(self.pair_lang)
        self.n_targets = n_pairs

    def plate_radius(self, rng: np.random.Generator, i: int, n_pairs: int) -> float:
        """Radius of plate ``i`` (the first ``n_pairs`` are the target plates, in pair order)."""
        return float(rng.uniform(*PLATE_RADIUS))

    def towel_size(self, rng: np.random.Generator, i: int) -> str:
        """Size of towel ``i`` (the first towels are the target towels, in pair order)."""
        return str(rng.choice(sorted(uo.TOWEL_SIZES)))

    def on_plate(self, towel: SimObject, plate: SimObject) -> bool:
        """Whether the towel's centre lies over the plate's floor, resting on it."""
        return uo.object_in_container(self.world, towel, plate, z_margin=0.03)

    def _next_pair(self) -> int | None:
        for i, (towel, plate) in enumerate(self.pairs):
            if not self.on_plate(towel, plate):
                return i
        return None

    @property
    def lang(self) -> str:
        """The instruction of the pair the robot works on now (the last one once all are done)."""
        i = self._next_pair()
        return self.pair_lang[-1 if i is None else i]

    def plan(self) -> tuple[int, np.ndarray] | None:
        i = self._next_pair()
        if i is None:
            return None
        towel, plate = self.pairs[i]
        # Keep the towel's heading from the pick frame: the tool then has exactly the plate's
        # roll and pitch (within the tilt range), and a round plate does not care about yaw.
        heading = float(geometry.euler_from_quat(self.pick_ws.to_local(self.world.pose(towel.body))[3:])[2])
        local = poses.make_pose([0, 0, towel.bottom + self.place_clearance], poses.yaw_quat(heading))
        target = poses.multiply(self.world.pose(plate.body), local)
        return towel.body, target

    def placed(self, towel: SimObject, plate: SimObject) -> bool:
        """Whether a towel counts for the TSR: lying on its plate (``on_plate``)."""
        return self.on_plate(towel, plate)

    def tsr(self) -> float:
        total = sum(t.volume for t, _ in self.pairs)
        return float(sum(t.volume for t, pl in self.pairs if self.placed(t, pl)) / total)


@TASKS.register("basket-table-put-towels-6dof")
class BasketTablePutTowels6Dof(BasketTablePutTowels):
    """As basket-table-put-towels, with each target plate fixed at a random tilt (+-pi/4) and raise (10 cm)."""

    tilt_range = math.pi / 4
    raise_range = 0.10
    place_clearance = 0.002  # a short drop: a towel dropped 4 mm onto a steep plate slides into the snug rim

    def plate_radius(self, rng: np.random.Generator, i: int, n_pairs: int) -> float:
        """A target plate is made for its towel: the towel fits inside its rim in any heading with
        ``SNUG_CLEARANCE`` to spare (the towel's size is drawn here, ``towel_size`` uses it)."""
        if i == 0:
            self._pair_sizes = [str(rng.choice(sorted(uo.TOWEL_SIZES))) for _ in range(n_pairs)]
        if i >= n_pairs:
            return super().plate_radius(rng, i, n_pairs)
        hl, hw, _ = uo.TOWEL_SIZES[self._pair_sizes[i]]
        return float(math.hypot(hl, hw) + SNUG_CLEARANCE + PLATE_RIM)

    def towel_size(self, rng: np.random.Generator, i: int) -> str:
        """The target towels have the sizes their plates were made for."""
        return self._pair_sizes[i] if i < len(self._pair_sizes) else super().towel_size(rng, i)

    def placed(self, towel: SimObject, plate: SimObject) -> bool:
        """Whether a towel lies flat on its tilted plate: flush on its floor, aligned with it (``Task.seated``),
        not perched on the rim or hanging over it."""
        return self.seated(towel, plate)
