"""Workspace frames: a named surface patch the robot observes top-down and manipulates on.

A ``Workspace`` has a world ``pose`` (7,) of its frame and ``bounds`` (3, 2) in that frame
(``geometry.default_bounds``: x along image rows, y along columns, z up from the surface).
Tasks place their objects relative to workspace frames; the household scenes define them
(``lovmm.sim.scenes``), and the robot's own view is one too (``World.render_view``: the
calibrated area in front of the base), so poses chosen on an image are in its frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lovmm import geometry
from lovmm.sim import poses


@dataclass
class Workspace:
    """A workspace frame: ``pose`` is its world pose, ``bounds`` the (3, 2) box in its frame."""

    name: str
    pose: np.ndarray
    bounds: np.ndarray = field(default_factory=lambda: geometry.default_bounds((0.0, 0.0), 0.0))

    def __post_init__(self) -> None:
        self.pose = poses.check_pose(self.pose, f"workspace '{self.name}' pose")
        self.bounds = np.asarray(self.bounds, dtype=np.float64)
        if self.bounds.shape != (3, 2):
            raise ValueError(f"workspace '{self.name}' bounds must be (3, 2); got {self.bounds.shape}")

    def to_world(self, local_pose: np.ndarray) -> np.ndarray:
        """World pose of a pose given in this workspace's frame."""
        return poses.multiply(self.pose, local_pose)

    def to_local(self, world_pose: np.ndarray) -> np.ndarray:
        """This workspace's frame pose of a world pose."""
        return poses.multiply(poses.invert(self.pose), world_pose)

    def point_to_world(self, xyz: np.ndarray) -> np.ndarray:
        """World position of a point in this frame."""
        return self.pose[:3] + poses.rotate(self.pose[3:], xyz)

    def point_to_local(self, xyz: np.ndarray) -> np.ndarray:
        """This frame's position of a world point."""
        return poses.rotate(geometry.quat_inverse(self.pose[3:]), np.asarray(xyz, dtype=np.float64) - self.pose[:3])

    def contains_xy(self, local_xyz: np.ndarray, margin: float = 0.0) -> bool:
        """Whether a local position lies within the bounds in x and y (shrunk by ``margin``)."""
        b = self.bounds
        return bool(
            b[0, 0] + margin <= local_xyz[0] <= b[0, 1] - margin and b[1, 0] + margin <= local_xyz[1] <= b[1, 1] - margin
        )

    @property
    def surface_z(self) -> float:
        """Height of the surface in the workspace frame (bounds z0)."""
        return float(self.bounds[2, 0])
