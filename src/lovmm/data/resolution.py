"""Showing a model observations and demonstrations at a lower resolution than they were rendered.

The simulator renders the contract's 320 x 160 pixels; the tiny CPU config runs at 64 x 32.
A model built for ``image_shape`` (h, w) accepts anything of (f h, f w) pixels for an integer
``f`` (one factor for both axes: pixels are square): each f x f block becomes one pixel, colour
averaged and height max-pooled (so thin object tops survive).

Labels stay exact through a change of frame: the contract maps positions to pixels at the fixed
3.125 mm pixel (``lovmm.geometry``), so a reduced observation expresses x and y in the workspace
frame scaled by 1/f about its origin, bounds and poses alike. Every position then lands on the
block that holds it; heights, z and all angles are unchanged. ``LOVMMModule.act`` maps its
answer back by scaling x and y by f (and names the block's centre pixel at full resolution);
``DemoDataModule(image_shape=...)`` reduces demos as it loads them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from lovmm.core.observation import Observation, Step


def block_factor(src: Sequence[int], dst: Sequence[int], what: str = "observation") -> int:
    """The integer f with ``src == (f * dst[0], f * dst[1])``; a ValueError line otherwise."""
    (sr, sc), (dr, dc) = (int(src[0]), int(src[1])), (int(dst[0]), int(dst[1]))
    f = sr // dr if dr > 0 else 0
    if f < 1 or (sr, sc) != (f * dr, f * dc):
        raise ValueError(
            f"{what} is {sr}x{sc} pixels but the model's image_shape is {dr}x{dc}: it needs {dr}x{dc} pixels "
            f"or an integer multiple of both sides by the same factor ({2 * dr}x{2 * dc}, {5 * dr}x{5 * dc}, ...)"
        )
    return f


def _reduce_color(color: np.ndarray, f: int) -> np.ndarray:
    """(..., H, W, 3) uint8 colours averaged over f x f blocks."""
    *lead, h, w, ch = color.shape
    blocks = np.asarray(color, dtype=np.float64).reshape(*lead, h // f, f, w // f, f, ch)
    return blocks.mean(axis=(-4, -2)).round().astype(np.uint8)


def _reduce_height(height: np.ndarray, f: int) -> np.ndarray:
    """(..., H, W) heights max-pooled over f x f blocks."""
    *lead, h, w = height.shape
    return np.asarray(height).reshape(*lead, h // f, f, w // f, f).max(axis=(-3, -1)).astype(np.float32)


def _scale_pose(pose: np.ndarray, scale: float) -> np.ndarray:
    """A copy of poses (..., 7) with x and y scaled."""
    out = np.array(pose, dtype=np.float64)
    out[..., :2] *= scale
    return out


def _scale_bounds(bounds: np.ndarray, scale: float) -> np.ndarray:
    """A copy of bounds (..., 3, 2) with the x and y rows scaled."""
    out = np.array(bounds, dtype=np.float64)
    out[..., :2, :] *= scale
    return out


def reduce_observation(obs: Observation, f: int) -> Observation:
    """``obs`` block-reduced by ``f`` in the frame scaled by 1/f (see the module docstring); f = 1: ``obs``."""
    if f == 1:
        return obs
    return Observation(_reduce_color(obs.color, f), _reduce_height(obs.height, f), _scale_bounds(obs.bounds, 1.0 / f))


def pose_to_full_frame(pose: np.ndarray, f: int) -> np.ndarray:
    """A pose of a reduced observation's frame in the frame of the observation it was reduced from."""
    return _scale_pose(pose, float(f))


def pixel_to_full(pixel: Sequence[int], f: int) -> tuple[int, int]:
    """A reduced observation's pixel as the centre pixel of its block at full resolution."""
    return int(pixel[0]) * f + f // 2, int(pixel[1]) * f + f // 2


def reduce_steps(steps: Sequence[Step], shape: Sequence[int]) -> list[Step]:
    """Demonstration steps at a model's ``image_shape`` (their labels in the scaled frame)."""
    out = []
    for s in steps:
        f = block_factor(s.pick_obs.color.shape[:2], shape, "a demonstration's pick image")
        g = block_factor(s.place_obs.color.shape[:2], shape, "a demonstration's place image")
        out.append(Step(reduce_observation(s.pick_obs, f), reduce_observation(s.place_obs, g),
                        _scale_pose(s.pick_pose, 1.0 / f), _scale_pose(s.place_pose, 1.0 / g), s.lang))
    return out


def fine_place_images(data: Mapping[str, np.ndarray], shape: Sequence[int], source: Any = "demo") -> dict[str, np.ndarray]:
    """A loaded episode's place images at ``shape`` (an SE(3) head's ``fine_shape``), as
    ``place_fine_color`` / ``place_fine_height``; block-reduced like the model's input."""
    f = block_factor(data["place_color"].shape[1:3], shape, f"{source} (place images, for the SE(3) head's fine_shape)")
    if f == 1:
        return {"place_fine_color": data["place_color"], "place_fine_height": data["place_height"]}
    return {"place_fine_color": _reduce_color(data["place_color"], f), "place_fine_height": _reduce_height(data["place_height"], f)}


def reduce_episode(data: Mapping[str, np.ndarray], shape: Sequence[int], source: Any = "demo") -> dict[str, np.ndarray]:
    """A loaded episode (``lovmm.data.episode.load_episode``) at a model's ``image_shape``."""
    out = dict(data)
    for ws in ("pick", "place"):
        f = block_factor(data[f"{ws}_color"].shape[1:3], shape, f"{source} ({ws} images)")
        if f == 1:
            continue
        out[f"{ws}_color"] = _reduce_color(data[f"{ws}_color"], f)
        out[f"{ws}_height"] = _reduce_height(data[f"{ws}_height"], f)
        out[f"{ws}_bounds"] = _scale_bounds(data[f"{ws}_bounds"], 1.0 / f)
        out[f"{ws}_pose"] = _scale_pose(data[f"{ws}_pose"], 1.0 / f)
    return out


__all__ = [
    "block_factor",
    "fine_place_images",
    "pixel_to_full",
    "pose_to_full_frame",
    "reduce_episode",
    "reduce_observation",
    "reduce_steps",
]
