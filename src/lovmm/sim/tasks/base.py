"""The Task base class: what every tabletop/OVMM manipulation task provides.

A task is built onto *workspace frames* handed to it, so the same task runs on the tabletop
platforms of ``TabletopEnv`` or on household furniture (``lovmm.sim.scenes``):

    task = TASKS.get("sofa-pack-boxes")()
    task.reset(world, pick_ws, place_ws, rng, split)   # build objects, goals, language
    task.lang                                            # instruction of the current step
    task.oracle(pick_obs, pick_seg)                      # (pick_pose, place_pose) or None
    ...robot.pick_and_place(...)...
    task.tsr()                                           # task success rate in [0, 1]
    task.done()                                          # all goals met

Subclasses set the class attributes and implement ``build(rng)`` and ``plan()``:

- ``name``: the registry name; ``pick_surface`` / ``place_surface``: the tabletop surfaces
  (``place_surface = None``: a single workspace, ``place_ws is pick_ws``); ``unseen``: draws
  unseen attributes at test time; ``tilt_range`` / ``raise_range``: the 6-DoF target pose range.
- ``build(rng)`` creates the objects with ``lovmm.sim.objects`` relative to ``self.pick_ws`` /
  ``self.place_ws`` (``self.place_on`` / ``self.free_spot`` help), and fills ``self.steps_lang``
  or overrides ``lang``; it raises ``TaskResetError`` when a layout does not fit (``reset`` then
  removes what it built and calls it again, up to ``layout_attempts`` times).
- ``plan()`` returns the next oracle move as ``(body, target world pose of that body)`` or None
  when nothing is left; the base class turns it into poses: pick at the centre of the body's
  segmentation mask (suction pointing down), place at the target composed with the object's
  pose in the suction frame, both in their workspace frames.
- ``tsr()``: volume-based (``volume_tsr``) for packing tasks, count-based for matching tasks.
- ``max_steps``: the step budget (number of targets plus ``extra_steps``).

Metrics: ``in_container`` (zone test in the container's frame), ``seated`` (the 6-DoF tasks'
test: inside, flush on the container's floor and aligned with it within a few degrees) and
``pose_match`` (within 1 cm and 15 deg yaw, symmetry-aware).

``tsr_planar()`` is the same state's TSR with ``seated`` asking only that the object's centre lie
over the container's interior (no tilt, no gap): the kind of check CLIPort's benchmark makes
(``Task.is_match`` compares x-y and yaw, its zone test x-y, nothing out of the plane), for a
like-for-like comparison with the paper's 6-DoF cells. ``tsr()`` stays lovmm's headline.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import pybullet as p
from scipy import ndimage

from lovmm import geometry
from lovmm.core.observation import Observation
from lovmm.protocol import SOLVED_TSR
from lovmm.sim import poses
from lovmm.sim.robot import suction_contact
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import SimObject, World

POS_TOLERANCE = 0.01  # m
YAW_TOLERANCE = math.radians(15)
SEAT_TILT_TOLERANCE = math.radians(3)  # roll/pitch of a seated object relative to its container's floor
SEAT_GAP_TOLERANCE = 0.005  # m, between a seated object's bottom and the container's floor


class TaskResetError(RuntimeError):
    """A seed produced no valid layout (the episode is skipped, never half-built)."""


class Task:
    """Base class of manipulation tasks; see the module docstring for the API."""

    name: ClassVar[str] = ""
    pick_surface: ClassVar[str] = "sofa"
    place_surface: ClassVar[str | None] = None
    unseen: ClassVar[bool] = False
    tilt_range: ClassVar[float] = 0.0  # max |roll|, |pitch| of tilted targets (rad)
    raise_range: ClassVar[float] = 0.0  # max raise of tilted targets (m)
    extra_steps: ClassVar[int] = 2
    layout_attempts: ClassVar[int] = 10  # redraws of a layout that did not fit before giving up

    def __init__(self) -> None:
        self.world: World | None = None
        self.pick_ws: Workspace | None = None
        self.place_ws: Workspace | None = None
        self.split = "train"
        self.steps_lang: list[str] = []
        self.n_targets = 0
        self._footprints: dict[str, list[tuple[float, float, float]]] = {}

    # -- lifecycle ------------------------------------------------------------------
    def reset(self, world: World, pick_ws: Workspace, place_ws: Workspace, rng: np.random.Generator, split: str) -> None:
        """Build the task's objects onto the two workspaces from ``rng`` and settle them."""
        self.world, self.pick_ws, self.place_ws, self.split = world, pick_ws, place_ws, split
        before = {p.getBodyUniqueId(i, physicsClientId=world.cid) for i in range(p.getNumBodies(physicsClientId=world.cid))}
        for attempt in range(self.layout_attempts):
            self._footprints = {}
            try:
                self.build(rng)
                break
            except TaskResetError:
                if attempt == self.layout_attempts - 1:
                    raise
                # Crowded layout: remove what this attempt built and draw again from the same stream.
                for i in reversed(range(p.getNumBodies(physicsClientId=world.cid))):
                    body = p.getBodyUniqueId(i, physicsClientId=world.cid)
                    if body not in before:
                        p.removeBody(body, physicsClientId=world.cid)
                        world.objects.pop(body, None)
        world.settle(min_steps=12, max_steps=360)

    def build(self, rng: np.random.Generator) -> None:
        """Create objects, goals and language (subclasses)."""
        raise NotImplementedError

    def plan(self) -> tuple[int, np.ndarray] | None:
        """The next oracle move: (body, target world pose of the body), or None (subclasses)."""
        raise NotImplementedError

    def tsr(self) -> float:
        """Task success rate in [0, 1] (subclasses)."""
        raise NotImplementedError

    def tsr_planar(self) -> float:
        """``tsr()`` of the current state with ``seated`` reduced to its planar part (see the module
        docstring): equal to ``tsr()`` for a task that never asks for a seated object."""
        self._planar_only = True
        try:
            return float(self.tsr())
        finally:
            self._planar_only = False

    @property
    def lang(self) -> str:
        """The instruction of the current step."""
        return self.steps_lang[0] if self.steps_lang else ""

    @property
    def max_steps(self) -> int:
        """The step budget."""
        return self.n_targets + self.extra_steps

    def done(self) -> bool:
        """All goals met."""
        return self.tsr() >= SOLVED_TSR

    # -- oracle ---------------------------------------------------------------------
    def oracle(self, pick_obs: Observation, pick_seg: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Expert (pick_pose, place_pose) in the pick and place workspace frames, or None."""
        move = self.plan()
        if move is None:
            return None
        body, target_world = move
        mask = pick_seg == body
        if not mask.any():
            return None
        # The pixel deepest inside the object's mask: the safest suction point.
        dist = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
        px = np.unravel_index(int(np.argmax(dist)), dist.shape)
        pick_local = poses.make_pose(geometry.pixel_to_xyz(px, pick_obs.height, pick_obs.bounds))
        # The suction stops where it first touches (a mug's rim, not the floor seen through it).
        _, hit_body, hit = suction_contact(self.world, self.pick_ws, pick_local)
        if hit_body != body:
            return None
        pick_local = poses.make_pose(self.pick_ws.point_to_local(hit))
        pick_world = self.pick_ws.to_world(pick_local)
        obj_in_tool = poses.multiply(poses.invert(pick_world), self.world.pose(body))
        place_world = poses.multiply(target_world, poses.invert(obj_in_tool))
        return pick_local, self.place_ws.to_local(place_world)

    # -- layout helpers ---------------------------------------------------------------
    def free_spot(
        self, rng: np.random.Generator, ws: Workspace, radius: float, margin: float = 0.02, tries: int = 200
    ) -> tuple[float, float]:
        """A random (x, y) in ``ws`` whose disc of ``radius`` overlaps nothing placed there so far."""
        b = ws.bounds
        taken = self._footprints.setdefault(ws.name, [])
        lo_x, hi_x = b[0, 0] + radius + margin, b[0, 1] - radius - margin
        lo_y, hi_y = b[1, 0] + radius + margin, b[1, 1] - radius - margin
        if lo_x > hi_x or lo_y > hi_y:
            raise TaskResetError(f"an object of radius {radius:.3f} m does not fit the {ws.name} workspace")
        for _ in range(tries):
            x, y = float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y))
            if all((x - tx) ** 2 + (y - ty) ** 2 > (radius + tr + 0.01) ** 2 for tx, ty, tr in taken):
                taken.append((x, y, radius))
                return x, y
        raise TaskResetError(f"no free spot of radius {radius:.3f} m left on the {ws.name} workspace")

    def place_on(self, ws: Workspace, x: float, y: float, z: float, yaw: float = 0.0) -> np.ndarray:
        """World pose of a point (x, y) of ``ws`` at height ``z`` above its surface with a yaw."""
        return ws.to_world(poses.make_pose([x, y, ws.surface_z + z], poses.yaw_quat(yaw)))

    def tilted_pose(self, rng: np.random.Generator, ws: Workspace, x: float, y: float, half_extents: np.ndarray,
                    yaw: float, base_z: float = 0.0) -> np.ndarray:
        """World pose of a fixed target at (x, y): random roll/pitch within ``tilt_range`` and a raise
        within ``raise_range``, lifted so that no corner of its ``half_extents`` box dips below the raise."""
        roll = float(rng.uniform(-self.tilt_range, self.tilt_range))
        pitch = float(rng.uniform(-self.tilt_range, self.tilt_range))
        lift = float(rng.uniform(0.0, self.raise_range))
        q = geometry.quat_from_euler(roll, pitch, yaw)
        hx, hy, hz = (float(v) for v in half_extents)
        corners = np.array([[sx * hx, sy * hy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (base_z, hz)])
        low = float(np.min((geometry.quat_to_matrix(q) @ corners.T)[2]))
        return ws.to_world(poses.make_pose([x, y, ws.surface_z + lift - low + 0.002], q))

    # -- metrics --------------------------------------------------------------------
    def in_container(self, obj: SimObject, container: SimObject, slack: float = 0.0) -> bool:
        """Whether ``obj``'s centre lies inside ``container``'s interior (in the container's frame)."""
        local = poses.multiply(poses.invert(self.world.pose(container.body)), self.world.pose(obj.body))[:3]
        hx, hy, hz = container.inner
        if container.kind in ("bowl", "cup", "bin", "basket_round", "plate"):
            inside = math.hypot(local[0], local[1]) <= hx + slack
        else:
            inside = abs(local[0]) <= hx + slack and abs(local[1]) <= hy + slack
        return bool(inside and -0.02 <= local[2] <= hz + 0.06)

    def seated(self, obj: SimObject, container: SimObject, tilt_tol: float = SEAT_TILT_TOLERANCE,
               gap_tol: float = SEAT_GAP_TOLERANCE) -> bool:
        """Whether ``obj`` really is in place in ``container``, all in the container's frame.

        Its centre lies over the interior's floor, its up axis (either way up: the task objects
        are symmetric top to bottom or rest on either face) is within ``tilt_tol`` of the floor's
        normal, and its centre is within ``gap_tol`` of ``obj.bottom`` above the floor (the
        container's origin): it rests flush on the floor. An object leaning on a wall, resting on
        a rim or jammed half-way in does not count.
        """
        local = poses.multiply(poses.invert(self.world.pose(container.body)), self.world.pose(obj.body))
        hx, hy, _ = (float(v) for v in container.inner)
        if container.kind in ("bowl", "cup", "bin", "basket_round", "plate") or container.attrs.get("round"):
            inside = math.hypot(local[0], local[1]) <= hx
        else:
            inside = abs(local[0]) <= hx and abs(local[1]) <= hy
        if getattr(self, "_planar_only", False):  # tsr_planar(): the plane only
            return bool(inside)
        up_z = abs(float(poses.rotate(local[3:], np.array([0.0, 0.0, 1.0]))[2]))
        tilt = math.acos(min(1.0, up_z))
        return bool(inside and tilt <= tilt_tol and abs(float(local[2]) - obj.bottom) <= gap_tol)

    def pose_match(self, obj: SimObject, target_world: np.ndarray, symmetry: float | None = None) -> bool:
        """Within 1 cm (xy in the target frame, 2 cm in z) and 15 deg yaw, modulo the object's symmetry."""
        pose = self.world.pose(obj.body)
        local = poses.multiply(poses.invert(target_world), pose)
        if math.hypot(local[0], local[1]) > POS_TOLERANCE or abs(local[2]) > 0.02:
            return False
        sym = obj.symmetry if symmetry is None else symmetry
        return poses.yaw_error(local[3:], poses.IDENTITY_QUAT, sym) <= YAW_TOLERANCE

    def volume_tsr(self, targets: list[SimObject], container: SimObject) -> float:
        """Volume of the ``targets`` inside ``container`` over their total volume."""
        total = sum(o.volume for o in targets)
        inside = sum(o.volume for o in targets if self.in_container(o, container))
        return float(inside / total) if total > 0 else 0.0
