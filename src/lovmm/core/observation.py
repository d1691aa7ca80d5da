"""What a camera gives the policy: a workspace observation, and one demonstrated step.

``Observation`` is a top-down orthographic RGB-D heightmap of one workspace (its colour, height
above the surface and workspace-frame bounds); ``Step`` is one pick-and-place of a
demonstration (the two observations, the two poses and the instruction). The simulator makes
them, the demo files (``lovmm.data.episode``) store them and the models consume them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Observation:
    """A top-down orthographic RGB-D heightmap of one workspace."""

    color: np.ndarray  # uint8 (H, W, 3)
    height: np.ndarray  # float32 (H, W), metres above the surface
    bounds: np.ndarray  # (3, 2) workspace-frame bounds

    def to_image(self) -> np.ndarray:
        """(4, H, W) float32: RGB in [0, 1] and height in metres."""
        return observation_to_image(self.color, self.height)


def observation_to_image(color: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Stack a colour image and a heightmap into the model's (4, H, W) float32 input."""
    rgb = np.asarray(color, dtype=np.float32).transpose(2, 0, 1) / 255.0
    h = np.asarray(height, dtype=np.float32)[None]
    return np.concatenate([rgb, h], axis=0)


@dataclass
class Step:
    """One pick-and-place step of a demonstration."""

    pick_obs: Observation
    place_obs: Observation
    pick_pose: np.ndarray  # (7,)
    place_pose: np.ndarray  # (7,)
    lang: str
