"""Task-I bed-table-organize-bottles, and ``ContainerPackingTask``, the base of the unseen packing tasks.

Task-I: supplement bottles of several kinds and distractor objects lie on the bed; a brown wood
box stands on the table. "pack all the supplement bottles to the brown wood box" (verb pack,
put or pick): the phrase names the group, never each bottle. TSR: volume of the bottles inside
the box over the total bottle volume.

``ContainerPackingTask`` is shared by Task-I, J, K, M and O: the subclass's ``build_scene``
creates the containers on the place workspace and adds each target with ``add_target``, which
keeps a target only if every target assigned to that container still fits (packed in rows,
in layers where the container allows). The oracle moves the first target not yet inside its
container to its slot: on a level container at the height of whatever lies under the slot
(measured by rays); in a tilted container, where earlier objects have slid downhill, at the
lowest free spot of its floor (``tilted_slot_pose``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks.base import Task, TaskResetError
from lovmm.sim.world import SimObject, World

PLACE_CLEARANCE = 0.004  # target pose sits this far above its support, then settles
VERBS_PACK = ("pack", "put", "pick")

# Bottle kinds by split: train/val see three kinds, test adds two never shown.
SEEN_BOTTLE_KINDS = ("vitamin bottle", "fish oil bottle", "protein jar")
UNSEEN_BOTTLE_KINDS = tuple(uo.SUPPLEMENT_BOTTLE_KINDS)


class ContainerPackingTask(Task):
    """Targets on the pick workspace go into assigned containers on the place workspace (see module docstring)."""

    unseen = True
    max_layers: ClassVar[int] = 1
    surface_styles: ClassVar[tuple[str, str]] = ("concrete", "wood")  # pick, place backgrounds

    def build(self, rng: np.random.Generator) -> None:
        self.pick_layout = uo.Layout(self.pick_ws.bounds)
        self.place_layout = uo.Layout(self.place_ws.bounds, margin=0.015)
        uo.decorate_surface(self.world, self.pick_ws.pose, self.pick_ws.bounds, self.surface_styles[0], rng)
        uo.decorate_surface(self.world, self.place_ws.pose, self.place_ws.bounds, self.surface_styles[1], rng)
        self.targets: list[SimObject] = []
        self.target_container: list[SimObject] = []
        self.slots: list[tuple[float, float, float, int]] = []
        self.build_scene(rng)
        if not self.targets:
            raise TaskResetError(f"{self.name}: no target fits its container")
        self.n_targets = len(self.targets)

    def build_scene(self, rng: np.random.Generator) -> None:
        """Create containers, targets (``add_target``), distractors and ``steps_lang`` (subclasses)."""
        raise NotImplementedError

    # -- layout helpers -------------------------------------------------------------
    def spawn(
        self,
        rng: np.random.Generator,
        make: Callable[..., SimObject],
        half_xy: tuple[float, float],
        height: float,
        **kw: Any,
    ) -> SimObject:
        """Create an object with ``make(world, rng, pose, **kw)`` at a free spot of the pick workspace."""
        x, y, yaw = self.pick_layout.sample(rng, *half_xy)
        pose = self.place_on(self.pick_ws, x, y, height / 2 + 0.001, yaw)
        obj = make(self.world, rng, pose, **kw)
        # The generator decides the exact size: re-seat the body on the surface.
        self.world.set_pose(obj.body, self.place_on(self.pick_ws, x, y, obj.bottom + 0.001, yaw))
        return obj

    def remove(self, obj: SimObject) -> None:
        """Delete a body that does not belong in the episode after all."""
        p.removeBody(obj.body, physicsClientId=self.world.cid)
        self.world.objects.pop(obj.body, None)

    def pack_inner(self, container: SimObject) -> tuple[float, float]:
        """Half extents of the rectangle the packer fills (a round interior holds its inscribed square)."""
        ix, iy = float(container.inner[0]), float(container.inner[1])
        if container.attrs.get("round"):
            return ix / math.sqrt(2), ix / math.sqrt(2)
        return ix, iy

    def add_target(self, obj: SimObject, container: SimObject) -> bool:
        """Make ``obj`` a target of ``container`` if all of that container's targets still fit; else remove it."""
        mine = [o for o, c in zip(self.targets, self.target_container) if c is container] + [obj]
        packed = uo.layered_pack(
            *self.pack_inner(container),
            [(float(o.size[0] / 2), float(o.size[1] / 2)) for o in mine],
            self.max_layers,
        )
        if packed is None:
            self.remove(obj)
            return False
        self.targets.append(obj)
        self.target_container.append(container)
        self.slots.append(packed[-1])
        it = iter(packed)
        for i, c in enumerate(self.target_container):
            if c is container:
                self.slots[i] = next(it)
        return True

    def container_spot(
        self, rng: np.random.Generator, container_half: tuple[float, float]
    ) -> tuple[float, float, float]:
        """A free (x, y, yaw) for a container on the place workspace."""
        return self.place_layout.sample(rng, *container_half)

    # -- oracle -----------------------------------------------------------------------
    def is_level(self, container: SimObject) -> bool:
        """Whether a container stands upright (its floor is horizontal)."""
        up = poses.rotate(self.world.pose(container.body)[3:], np.array([0.0, 0.0, 1.0]))
        return bool(up[2] > math.cos(math.radians(3)))

    def slot_pose(
        self, obj: SimObject, container: SimObject, slot: tuple[float, float, float, int]
    ) -> np.ndarray:
        """World target pose of ``obj`` in its slot of ``container``."""
        x, y, yaw, _ = slot
        cpose = self.world.pose(container.body)
        if not self.is_level(container):
            return self.tilted_slot_pose(obj, container, (x, y, yaw))
        local = poses.make_pose([x, y, obj.bottom + PLACE_CLEARANCE], poses.yaw_quat(yaw))
        target = poses.multiply(cpose, local)
        # Level container: rest on whatever is under the slot (the floor or a lower layer).
        hx, hy = float(obj.size[0] / 2) * 0.8, float(obj.size[1] / 2) * 0.8
        probes = [
            poses.multiply(target, poses.make_pose([sx * hx, sy * hy, 0]))[:3]
            for sx, sy in ((0, 0), (1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (-1, 0), (0, 1), (0, -1))
        ]
        floor_z = poses.multiply(cpose, poses.make_pose([x, y, 0.0]))[2]
        top = floor_z
        starts = [[q[0], q[1], floor_z + 0.5] for q in probes]
        ends = [[q[0], q[1], floor_z - 0.01] for q in probes]
        for hit in p.rayTestBatch(starts, ends, physicsClientId=self.world.cid):
            if hit[0] >= 0 and hit[0] != obj.body:
                top = max(top, float(hit[3][2]))
        target[2] = top + obj.bottom + PLACE_CLEARANCE
        return target

    def tilted_slot_pose(
        self, obj: SimObject, container: SimObject, fallback: tuple[float, float, float]
    ) -> np.ndarray:
        """Target pose in a tilted container: the lowest free spot, keeping the object's heading if it fits.

        What is already inside has slid downhill, away from its packing slot, so the slot is
        chosen against where things are now. Keeping the object's yaw (relative to the pick
        frame) makes the tool's roll and pitch those of the container, within the tilt range.
        """
        current = float(geometry.euler_from_quat(self.pick_ws.to_local(self.world.pose(obj.body))[3:])[2])
        occupants = [
            o
            for o in self.world.objects.values()
            if o.graspable and o.body != obj.body and uo.object_in_container(self.world, o, container)
        ]
        yaws = [current + k * math.pi / 2 for k in range(4)] + [fallback[2]]
        half = (float(obj.size[0] / 2), float(obj.size[1] / 2))
        spot = uo.free_slot_in_container(self.world, container, half, yaws, occupants) or fallback
        x, y, yaw = spot
        local = poses.make_pose([x, y, obj.bottom + PLACE_CLEARANCE], poses.yaw_quat(yaw))
        return poses.multiply(self.world.pose(container.body), local)

    def plan(self) -> tuple[int, np.ndarray] | None:
        for obj, container, slot in zip(self.targets, self.target_container, self.slots):
            if not uo.object_in_container(self.world, obj, container):
                return obj.body, self.slot_pose(obj, container, slot)
        return None

    def tsr(self) -> float:
        total = sum(o.volume for o in self.targets)
        inside = sum(
            o.volume
            for o, c in zip(self.targets, self.target_container)
            if uo.object_in_container(self.world, o, c)
        )
        return float(inside / total) if total > 0 else 0.0


def distractor(world: World, rng: np.random.Generator, pose: np.ndarray, kinds: tuple[str, ...]) -> SimObject:
    """One distractor object of a random kind among ``kinds`` (bottle, toy, food box, towel, shoe)."""
    kind = str(rng.choice(kinds))
    if kind == "bottle":
        return uo.supplement_bottle(world, rng, pose)
    if kind == "toy":
        return uo.toy(world, rng, pose)
    if kind == "food box":
        return uo.food_box(world, rng, pose)
    if kind == "towel":
        return uo.towel(world, rng, pose, str(rng.choice(("white", "pink", "yellow", "cyan"))))
    if kind == "shoe":
        return uo.shoe(world, rng, pose)
    raise ValueError(f"unknown distractor kind {kind!r}; expected bottle, toy, food box, towel or shoe")


# Upper bounds of each distractor kind's footprint (half x, half y) and height, for spot sampling.
DISTRACTOR_EXTENTS = {
    "bottle": ((0.037, 0.037), 0.1),
    "toy": ((0.07, 0.07), 0.07),
    "food box": ((0.08, 0.05), 0.06),
    "towel": ((0.06, 0.042), 0.025),
    "shoe": ((0.095, 0.036), 0.12),
}


def spawn_distractors(
    task: ContainerPackingTask, rng: np.random.Generator, n: int, kinds: tuple[str, ...]
) -> list[SimObject]:
    """``n`` distractors of ``kinds`` at free spots of the pick workspace."""
    out = []
    for _ in range(n):
        kind = str(rng.choice(kinds))
        half, h = DISTRACTOR_EXTENTS[kind]
        out.append(task.spawn(rng, lambda w, r, pose, k=kind: distractor(w, r, pose, (k,)), half, h))
    return out


@TASKS.register("bed-table-organize-bottles")
class BedTableOrganizeBottles(ContainerPackingTask):
    """Pack all the supplement bottles to the brown wood box (bed -> table)."""

    pick_surface = "bed"
    place_surface = "table"
    surface_styles = ("bedsheet", "wood")

    def build_scene(self, rng: np.random.Generator) -> None:
        inner = (float(rng.uniform(0.2, 0.25)), float(rng.uniform(0.17, 0.21)), 0.05)
        x, y, yaw = self.container_spot(rng, (inner[0] / 2 + 0.012, inner[1] / 2 + 0.012))
        self.box = uo.brown_wood_box(
            self.world, self.place_on(self.place_ws, x, y, 0.008 + 0.0005, yaw), inner
        )
        kinds = objects.pick_split(self.split, SEEN_BOTTLE_KINDS, UNSEEN_BOTTLE_KINDS, self.unseen)
        for _ in range(int(rng.integers(3, 7))):
            kind = str(rng.choice(kinds))
            bottle = self.spawn(rng, uo.supplement_bottle, (0.037, 0.037), 0.1, kind=kind)
            if not self.add_target(bottle, self.box):
                break
        spawn_distractors(self, rng, int(rng.integers(2, 4)), ("toy", "food box", "towel"))
        self.steps_lang = [f"{rng.choice(VERBS_PACK)} all the supplement bottles to the brown wood box"]
