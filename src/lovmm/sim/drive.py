"""Following a planned path with the mobile base in PyBullet, without collisions (planning: ``lovmm.nav``).

The base is driven kinematically like a differential drive: turn on the spot towards the next
waypoint, drive straight to it at ``speed``, and at the end turn to the goal heading. Every
step moves a collision *footprint* (a cylinder or a box around the base, created by the
controller, invisible to cameras because it exists only while driving) and checks it with
``getClosestPoints`` against every body but the floor, the robot and what it carries. A step
that would collide is not taken: the drive stops there with ``ok=False`` and the reason.

``set_base_pose`` moves the real robot along (e.g. ``MobileSuctionRobot.move_base``); without
it the controller only moves the footprint, which is what planners and tests need.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p

from lovmm.geometry import planar_pose, quat_from_euler

# half extents (x, y) of the simulated robot's base box (lovmm.sim.robot: 0.55 m x 0.45 m) plus 5 mm
DEFAULT_FOOTPRINT = (0.28, 0.23)


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class DriveResult:
    """What a drive did: ``ok`` False with a ``reason`` when it stopped early."""

    ok: bool
    reason: str
    final: np.ndarray  # (3,) x, y, yaw where the base ended
    trajectory: np.ndarray  # (n, 3) every x, y, yaw the base passed through
    distance: float  # metres driven
    collided_with: str | None = None
    path: np.ndarray | None = None  # (k, 2) planned waypoints, when planned here
    info: dict[str, Any] = field(default_factory=dict)


class BaseController:
    """Drives a footprint (and optionally the robot) along waypoints with collision checks.

    ``footprint`` is a radius (a cylinder) or the (x, y) half extents of a box turning with the
    base; ``start`` is (x, y[, yaw]) or a (7,) pose; ``ignore`` lists bodies the base may touch
    (the floor, carpets, what it carries); ``clearance`` is the distance below which a body
    counts as touched.
    """

    def __init__(
        self,
        client: int,
        start: Sequence[float],
        footprint: float | tuple[float, float] = DEFAULT_FOOTPRINT,
        footprint_height: float = 1.0,
        ignore: Iterable[int] = (),
        categories: Mapping[Any, str] | None = None,
        set_base_pose: Callable[[np.ndarray], None] | None = None,
        speed: float = 0.5,
        turn_rate: float = 1.5,
        dt: float = 0.05,
        clearance: float = 0.0,
        ground_z: float = 0.02,
    ) -> None:
        if speed <= 0 or turn_rate <= 0 or dt <= 0:
            raise ValueError(f"speed, turn_rate and dt must be positive, got {speed}, {turn_rate}, {dt}")
        self.client = client
        start = np.asarray(start, dtype=np.float64).reshape(-1)
        if len(start) == 7:  # a pose: position + quaternion
            x, y, z, w = start[3:]
            start = np.array([start[0], start[1], math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))])
        self.x, self.y = float(start[0]), float(start[1])
        self.yaw = float(start[2]) if len(start) > 2 else 0.0
        self.footprint = footprint
        self.footprint_height = float(footprint_height)
        self.ignore = {int(b) for b in ignore}
        self.categories = dict(categories or {})
        self.set_base_pose = set_base_pose
        self.speed, self.turn_rate, self.dt = float(speed), float(turn_rate), float(dt)
        self.clearance = float(clearance)
        # the footprint floats just above the floor so resting on it is not a collision
        self.ground_z = float(ground_z)
        self._ghost: int | None = None

    # -- the collision footprint ------------------------------------------------------
    def _make_ghost(self) -> int:
        h = self.footprint_height
        if isinstance(self.footprint, (tuple, list)):
            hx, hy = (float(v) for v in self.footprint)
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[hx, hy, h / 2], physicsClientId=self.client)
        else:
            shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=float(self.footprint), height=h,
                                           physicsClientId=self.client)
        ghost = p.createMultiBody(0, shape, -1, basePosition=[self.x, self.y, -100.0], physicsClientId=self.client)
        p.setCollisionFilterGroupMask(ghost, -1, 0, 0, physicsClientId=self.client)  # touches nothing physically
        return ghost

    def _place_ghost(self, x: float, y: float, yaw: float) -> None:
        z = self.ground_z + self.footprint_height / 2
        p.resetBasePositionAndOrientation(self._ghost, [x, y, z], quat_from_euler(0, 0, yaw).tolist(),
                                          physicsClientId=self.client)

    def collision_at(self, x: float, y: float, yaw: float) -> int | None:
        """The first body the footprint at (x, y, yaw) touches (within ``clearance``), or None."""
        own = self._ghost is None
        if own:
            self._ghost = self._make_ghost()
        try:
            self._place_ghost(x, y, yaw)
            lo, hi = p.getAABB(self._ghost, physicsClientId=self.client)
            m = self.clearance + 1e-3
            near = p.getOverlappingObjects([v - m for v in lo], [v + m for v in hi], physicsClientId=self.client) or []
            for body in sorted({b for b, _ in near}):
                if body == self._ghost or body in self.ignore:
                    continue
                if p.getClosestPoints(self._ghost, body, self.clearance, physicsClientId=self.client):
                    return int(body)
            return None
        finally:
            if own:
                p.removeBody(self._ghost, physicsClientId=self.client)
                self._ghost = None

    def _name(self, body: int) -> str:
        return f"body {body} ('{self.categories[body]}')" if body in self.categories else f"body {body}"

    # -- driving -------------------------------------------------------------------------
    def follow(self, waypoints: np.ndarray, final_yaw: float | None = None, position_tol: float = 0.01) -> DriveResult:
        """Drive through ``waypoints`` (n, 2) world xy, then turn to ``final_yaw``.

        Each waypoint is reached exactly (the last ``position_tol`` metres are one settling step
        without turning) and the final heading too, so a base sent to a standing pose stands on it.
        """
        pts = np.asarray(waypoints, dtype=np.float64).reshape(-1, 2)
        traj = [(self.x, self.y, self.yaw)]
        dist = 0.0
        self._ghost = self._make_ghost()
        try:
            hit = self.collision_at(self.x, self.y, self.yaw)
            if hit is not None:
                return self._result(False, f"the base already touches {self._name(hit)} at the start", traj, dist, hit)
            targets = [("goto", (float(q[0]), float(q[1]))) for q in pts]
            if final_yaw is not None:
                targets.append(("turn", float(final_yaw)))
            for kind, target in targets:
                while True:
                    if kind == "goto":
                        dx, dy = target[0] - self.x, target[1] - self.y
                        remaining = math.hypot(dx, dy)
                        if remaining <= 1e-9:
                            break
                        err = wrap_angle(math.atan2(dy, dx) - self.yaw)
                        if remaining <= position_tol:  # the last millimetres: settle onto the point, no turn
                            yaw, nx, ny = self.yaw, target[0], target[1]
                        elif abs(err) > 1e-3:  # turn on the spot first
                            yaw = self.yaw + math.copysign(min(abs(err), self.turn_rate * self.dt), err)
                            nx, ny = self.x, self.y
                        else:
                            step = min(remaining, self.speed * self.dt)
                            yaw = math.atan2(dy, dx)
                            nx, ny = self.x + step * math.cos(yaw), self.y + step * math.sin(yaw)
                    else:
                        err = wrap_angle(target - self.yaw)
                        if abs(err) <= 1e-12:
                            break
                        yaw = self.yaw + math.copysign(min(abs(err), self.turn_rate * self.dt), err)
                        nx, ny = self.x, self.y
                    hit = self.collision_at(nx, ny, yaw)
                    if hit is not None:
                        return self._result(
                            False, f"stopped at ({self.x:.2f}, {self.y:.2f}): the next step would touch {self._name(hit)}",
                            traj, dist, hit,
                        )
                    dist += math.hypot(nx - self.x, ny - self.y)
                    self.x, self.y, self.yaw = nx, ny, wrap_angle(yaw)
                    traj.append((self.x, self.y, self.yaw))
                    if self.set_base_pose is not None:
                        self.set_base_pose(planar_pose(self.x, self.y, self.yaw))
            return self._result(True, "arrived", traj, dist, None)
        finally:
            p.removeBody(self._ghost, physicsClientId=self.client)
            self._ghost = None

    def _result(self, ok: bool, reason: str, traj: list, dist: float, hit: int | None) -> DriveResult:
        return DriveResult(
            ok=ok, reason=reason, final=np.array([self.x, self.y, self.yaw]), trajectory=np.asarray(traj),
            distance=dist, collided_with=None if hit is None else self._name(hit),
        )

