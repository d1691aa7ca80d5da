"""Task-M ground-drawer-sort-toys (and Task-O, its 6-DoF variant).

Toys of several kinds and distractor objects lie on the bedroom ground; three different
storage containers stand beside the drawer dresser. "pick the toy car and the toy robot to the
blue plastic bin" (verb pick, pack or take): the specified toys go into the specified
container; the other toys and containers are distractors. TSR: volume of the specified toys
inside the specified container over their total volume.

Task-O fixes the target container at a random roll and pitch within +-pi/4, raised by up to
10 cm, so the oracle places with roll, pitch and height (what trains the SE(3) heads). Its target
container is made to measure: each target toy has its own slot, ``SNUG_CLEARANCE`` wider than the
toy at the heading it has on the ground, so a toy that does not come in at the container's tilt
jams on the walls instead of sliding in. A toy counts only when it is seated in the container
(flush on its floor and aligned with it, ``Task.seated``): TSR = volume of the seated target
toys over the total volume of the target toys.
"""

from __future__ import annotations

import math

import numpy as np

from lovmm import geometry
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.base import TaskResetError
from lovmm.sim.tasks.bed_table_organize_bottles import (
    PLACE_CLEARANCE,
    ContainerPackingTask,
    spawn_distractors,
)
from lovmm.sim.world import SimObject

VERBS_TOYS = ("pick", "pack", "take")
# Toy kinds by split: train/val see four kinds, test adds two never shown.
SEEN_TOY_KINDS = ("toy car", "toy robot", "toy airplane", "toy train")
UNSEEN_TOY_KINDS = uo.TOY_KINDS
TOY_HALF_XY = (0.07, 0.07)
TOY_HEIGHT = 0.075
CONTAINER_INNER = (0.22, 0.22, 0.07)
CONTAINER_WALL = 0.01
CONTAINER_FLOOR = 0.008
SNUG_CLEARANCE = 0.0025  # m, between a target toy and the walls (and the next toy) of Task-O's container
SQUARE_JITTER = math.radians(2)  # Task-O's toys lie square to the ground's axes within this
TOY_TILT = math.radians(6)  # Task-O: a seated toy's tilt relative to its compartment's floor
ROLLING_TOYS = ("toy airplane", "toy rocket")
ROLLING_TILT = math.radians(12)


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
        b = self.place_ws.bounds
        row_step = (b[0, 1] - b[0, 0]) / 3
        spots = []
        for i in range(3):
            # Three in a row beside the dresser, each jittered: random spots rarely fit three 24 cm boxes.
            x = float(b[0, 0] + (i + 0.5) * row_step + rng.uniform(-0.03, 0.03))
            y = float((b[1, 0] + b[1, 1]) / 2 + rng.uniform(-0.06, 0.06))
            spots.append((x, y, float(rng.uniform(-0.25, 0.25) + rng.integers(0, 4) * math.pi / 2)))
        self.containers = [
            uo.storage_container(self.world, self.place_on(self.place_ws, x, y, CONTAINER_FLOOR + 0.0005, yaw), name,
                                 CONTAINER_INNER) if i != target_index else None
            for i, (name, (x, y, yaw)) in enumerate(zip(chosen, spots))
        ]
        kinds = list(objects.pick_split(self.split, SEEN_TOY_KINDS, UNSEEN_TOY_KINDS, self.unseen))
        order = [kinds[int(i)] for i in rng.permutation(len(kinds))]
        n_targets = int(rng.integers(1, 3))
        toys = [self.spawn(rng, uo.toy, TOY_HALF_XY, TOY_HEIGHT, kind=kind) for kind in order[:n_targets]]
        # The target container is built once its toys exist (Task-O sizes it to them).
        self.target = self.build_target_container(rng, chosen[target_index], spots[target_index], toys)
        self.containers[target_index] = self.target
        wanted = [kind for kind, obj in zip(order, toys) if self.add_target(obj, self.target)]
        for kind in order[n_targets : n_targets + int(rng.integers(1, 3))]:
            self.spawn(rng, uo.toy, TOY_HALF_XY, TOY_HEIGHT, kind=kind)
        spawn_distractors(self, rng, int(rng.integers(1, 3)), ("bottle", "food box"))
        what = " and the ".join(wanted)
        self.steps_lang = [f"{rng.choice(VERBS_TOYS)} the {what} to the {self.target.name}"]

    def build_target_container(self, rng: np.random.Generator, name: str, spot: tuple[float, float, float],
                         toys: list[SimObject]) -> SimObject:
        """The target container at its spot in the row (level, ``CONTAINER_INNER``)."""
        x, y, yaw = spot
        return uo.storage_container(self.world, self.place_on(self.place_ws, x, y, CONTAINER_FLOOR + 0.0005, yaw),
                                    name, CONTAINER_INNER)


@TASKS.register("ground-drawer-sort-toys-6dof")
class GroundDrawerSortToys6Dof(GroundDrawerSortToys):
    """As ground-drawer-sort-toys, with a divided target container fixed at a random tilt (+-pi/4) and raise (10 cm)."""

    tilt_range = math.pi / 4
    raise_range = 0.10

    def spawn(self, rng: np.random.Generator, make, half_xy: tuple[float, float], height: float, **kw) -> SimObject:
        """As ``ContainerPackingTask.spawn``; toys lie square to the ground's axes (within ``SQUARE_JITTER``),
        so each fits a compartment square to it while the tool keeps the container's roll and pitch."""
        if make is not uo.toy:
            return super().spawn(rng, make, half_xy, height, **kw)
        heading = float(rng.integers(0, 4) * math.pi / 2 + rng.uniform(-SQUARE_JITTER, SQUARE_JITTER))
        x, y, yaw = self.pick_layout.sample(rng, *half_xy, yaw=heading)
        obj = make(self.world, rng, self.place_on(self.pick_ws, x, y, height / 2 + 0.001, yaw), **kw)
        self.world.set_pose(obj.body, self.place_on(self.pick_ws, x, y, obj.bottom + 0.001, yaw))
        return obj

    def _heading(self, obj: SimObject) -> float:
        """The toy's yaw on the pick workspace (the yaw it keeps in its compartment)."""
        return float(geometry.euler_from_quat(self.pick_ws.to_local(self.world.pose(obj.body))[3:])[2])

    def build_target_container(self, rng: np.random.Generator, name: str, spot: tuple[float, float, float],
                               toys: list[SimObject]) -> SimObject:
        """One compartment per toy, ``SNUG_CLEARANCE`` wider than the toy's footprint on each side,
        side by side along the container's x axis, which runs along the place workspace's y (the
        row of containers leaves room that way); all tilted and raised as one. The first
        compartment is ``self.target``; ``self.compartment`` maps each toy to its own."""
        ext = []
        for obj in toys:
            hx, hy, yaw = float(obj.size[0] / 2), float(obj.size[1] / 2), self._heading(obj)
            ext.append((abs(hx * math.cos(yaw)) + abs(hy * math.sin(yaw)) + SNUG_CLEARANCE,
                        abs(hx * math.sin(yaw)) + abs(hy * math.cos(yaw)) + SNUG_CLEARANCE))
        length = sum(2 * (ex + CONTAINER_WALL) for ex, _ in ext)
        half = np.array([length / 2, max(ey for _, ey in ext) + CONTAINER_WALL, CONTAINER_INNER[2]])
        x, y, _ = spot
        yaw = float(rng.uniform(-0.25, 0.25) + math.pi / 2)
        room = (self.place_ws.bounds[0, 1] - self.place_ws.bounds[0, 0]) / 6
        if abs(half[0] * math.cos(yaw)) + abs(half[1] * math.sin(yaw)) > room:
            raise TaskResetError(f"{self.name}: the target toys need a container wider than its place in the row")
        pose = self.tilted_pose(rng, self.place_ws, x, y, half, yaw, -CONTAINER_FLOOR)
        self.compartment: dict[int, SimObject] = {}
        x0 = -length / 2
        for obj, (ex, ey) in zip(toys, ext):
            centre = poses.multiply(pose, poses.make_pose([x0 + ex + CONTAINER_WALL, 0.0, 0.0]))
            self.compartment[obj.body] = uo.storage_container(self.world, centre, name, (2 * ex, 2 * ey, CONTAINER_INNER[2]))
            x0 += 2 * (ex + CONTAINER_WALL)
        return self.compartment[toys[0].body]

    def add_target(self, obj: SimObject, container: SimObject) -> bool:
        """Each toy goes to its own compartment, in its middle."""
        self.targets.append(obj)
        self.target_container.append(self.compartment[obj.body])
        self.slots.append((0.0, 0.0, 0.0, 0))
        return True

    def slot_pose(self, obj: SimObject, container: SimObject, slot: tuple[float, float, float, int]) -> np.ndarray:
        """The middle of the toy's compartment, at the heading it has on the ground: the tool then has
        the container's roll and pitch."""
        local = poses.make_pose([slot[0], slot[1], obj.bottom + PLACE_CLEARANCE], poses.yaw_quat(self._heading(obj)))
        return poses.multiply(self.world.pose(container.body), local)

    def tsr(self) -> float:
        """Volume of the target toys seated in their compartments (``Task.seated``) over their total volume.

        A toy on a round fuselage (``ROLLING_TOYS``) settles on a wing or fin, rolled by up to
        ``ROLLING_TILT``, however well it is put down; the others must sit within ``TOY_TILT``
        (they lean on the snug walls by a few degrees on a steep floor).
        """
        total = sum(o.volume for o in self.targets)
        seated = [
            o for o, c in zip(self.targets, self.target_container)
            if self.seated(o, c, tilt_tol=ROLLING_TILT if o.attrs.get("subkind") in ROLLING_TOYS else TOY_TILT)
        ]
        return float(sum(o.volume for o in seated) / total)
