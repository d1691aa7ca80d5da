"""Turning the (4, H, W) sample image into what the encoders read.

The sample image (``lovmm.data.episode``) is RGB in [0, 1] plus height in metres. The spatial
stream reads 6 channels: RGB normalised and the height repeated 3x, normalised (the Ravens /
CLIPort statistics of tabletop heightmaps). Semantic encoders read the raw RGB in [0, 1] and
normalise it themselves, because each pretrained trunk expects its own statistics.
"""

from __future__ import annotations

import torch

# Ravens/CLIPort statistics of top-down colour heightmaps and heights (metres).
COLOR_MEAN = 0.18877631
COLOR_STD = 0.07276466
HEIGHT_MEAN = 0.00509261
HEIGHT_STD = 0.00903967

# OpenAI CLIP's image statistics (open_clip's RN50 'openai' preprocessing config).
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


def check_image(img: torch.Tensor, what: str = "image") -> None:
    """Raise one clear ValueError unless ``img`` is a (B, 4, H, W) float tensor."""
    if img.ndim != 4 or img.shape[1] != 4:
        raise ValueError(
            f"{what} must be (B, 4, H, W) = RGB in [0, 1] + height in metres, got shape {tuple(img.shape)}"
        )
    if not img.is_floating_point():
        raise ValueError(f"{what} must be a float tensor, got {img.dtype}")


def spatial_input(img: torch.Tensor) -> torch.Tensor:
    """(B, 4, H, W) RGB-D image -> (B, 6, H, W): normalised RGB and height repeated 3x."""
    rgb = (img[:, :3] - COLOR_MEAN) / COLOR_STD
    height = (img[:, 3:4] - HEIGHT_MEAN) / HEIGHT_STD
    return torch.cat([rgb, height.expand(-1, 3, -1, -1)], dim=1)


def rgb_input(img: torch.Tensor) -> torch.Tensor:
    """(B, 4, H, W) RGB-D image -> (B, 3, H, W) RGB in [0, 1] for a semantic encoder."""
    return img[:, :3]


def clip_normalize(rgb: torch.Tensor) -> torch.Tensor:
    """Normalise RGB in [0, 1] with CLIP's mean and standard deviation."""
    mean = torch.tensor(CLIP_MEAN, dtype=rgb.dtype, device=rgb.device).view(1, 3, 1, 1)
    std = torch.tensor(CLIP_STD, dtype=rgb.dtype, device=rgb.device).view(1, 3, 1, 1)
    return (rgb - mean) / std
