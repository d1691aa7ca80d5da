"""Query crops of the place head (registry ``CROPS``).

Interface: ``crop(query_fn, image, lang, pick_px, n_rotations, crop_size) -> (B, k, C, c, c)``,
the query features around each pick pixel rotated into ``k`` yaw bins, where
``query_fn(image, lang) -> (B', C, h, w)`` runs the query network ψ (with its 1x1 projections).

Rotation convention (checked by tests/models/test_geometry.py): bin ``i`` holds the query
template rotated by ``geometry.bin_to_yaw(i, k)`` counter-clockwise from the image row axis
(+x) toward the column axis (+y), so correlating it with the key features peaks at the place
pixel and at the bin of the place yaw relative to the pick (``episode.step_to_sample``).
Kernel pixel ``(i, j)`` sits at offset ``(i - c // 2, j - c // 2)`` from the pick pixel.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from lovmm.registry import CROPS

QueryFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def rotation_grid(
    centers: torch.Tensor, n_rotations: int, size: int, height: int, width: int, dtype: torch.dtype
) -> torch.Tensor:
    """grid_sample grid (B, k * size, size, 2) sampling ``size``^2 windows rotated into k bins."""
    dev = centers.device
    angles = torch.arange(n_rotations, device=dev, dtype=dtype) * (2 * math.pi / n_rotations)
    cos, sin = torch.cos(angles), torch.sin(angles)
    off = torch.arange(size, device=dev, dtype=dtype) - size // 2
    dr, dc = torch.meshgrid(off, off, indexing="ij")  # (c, c) offsets of the kernel pixels
    # The kernel of bin θ at offset δ reads the template at R(-θ) δ (rows = x, cols = y).
    sr = cos[:, None, None] * dr + sin[:, None, None] * dc  # (k, c, c)
    sc = -sin[:, None, None] * dr + cos[:, None, None] * dc
    rows = centers[:, 0].to(dtype)[:, None, None, None] + sr  # (B, k, c, c)
    cols = centers[:, 1].to(dtype)[:, None, None, None] + sc
    x = 2 * cols / max(width - 1, 1) - 1
    y = 2 * rows / max(height - 1, 1) - 1
    grid = torch.stack([x, y], dim=-1)  # (B, k, c, c, 2)
    return grid.reshape(centers.shape[0], n_rotations * size, size, 2)


def rotated_crops(x: torch.Tensor, centers: torch.Tensor, n_rotations: int, size: int) -> torch.Tensor:
    """(B, C, H, W) maps -> (B, k, C, size, size) windows around ``centers`` (B, 2) in k rotations.

    One grid_sample for all B x k windows (bilinear, zeros outside the image); at bin 0 the
    window is an exact copy of the pixels.
    """
    b, ch, h, w = x.shape
    grid = rotation_grid(centers, n_rotations, size, h, w, x.dtype)
    out = F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=True)  # (B, C, k*s, s)
    return out.reshape(b, ch, n_rotations, size, size).transpose(1, 2)


@CROPS.register("feature")
class FeatureCrop(nn.Module):
    """LOVMM: run ψ once on the whole image, crop and rotate its FEATURE map around the pick."""

    def forward(
        self,
        query_fn: QueryFn,
        image: torch.Tensor,
        lang: torch.Tensor,
        pick_px: torch.Tensor,
        n_rotations: int,
        crop_size: int,
    ) -> torch.Tensor:
        feats = query_fn(image, lang)
        return rotated_crops(feats, pick_px, n_rotations, crop_size)


@CROPS.register("input")
class InputCrop(nn.Module):
    """Transporter/CLIPort: crop and rotate the INPUT observation, run ψ on each of the k crops."""

    def forward(
        self,
        query_fn: QueryFn,
        image: torch.Tensor,
        lang: torch.Tensor,
        pick_px: torch.Tensor,
        n_rotations: int,
        crop_size: int,
    ) -> torch.Tensor:
        b = image.shape[0]
        crops = rotated_crops(image, pick_px, n_rotations, crop_size)  # (B, k, 4, c, c)
        crops = crops.reshape(b * n_rotations, *crops.shape[2:])
        feats = query_fn(crops, lang.repeat_interleave(n_rotations, dim=0))  # (B*k, C, c, c)
        return feats.reshape(b, n_rotations, *feats.shape[1:])
