"""Tiny model configs, batches and observations for the model tests (64 x 32 images, k = 8, crop 16)."""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import Dataset

from lovmm.core.observation import Observation
from lovmm.geometry import HEIGHT_RANGE, PIXEL_SIZE

TINY_SHAPE = (64, 32)
TINY_STREAM = {
    "spatial": {"name": "transporter-resnet", "widths": [8, 8, 16, 16]},
    "semantic": {"name": "small-semantic", "widths": [8, 8, 16, 16]},
    "text": {"name": "hashed-bow", "dim": 16},
}
TINY_IMAGE_ONLY = {"spatial": {"name": "transporter-resnet", "widths": [8, 8, 16, 16], "bottleneck": False}}
TINY_MODEL = {"n_rotations": 8, "crop_size": 16, "image_shape": TINY_SHAPE}
TINY_SE3 = {"window": 3, "hidden": 16}


def tiny_bounds(shape: tuple[int, int] = TINY_SHAPE) -> np.ndarray:
    """Workspace bounds matching an image of ``shape`` at the standard pixel size."""
    return np.array([[0.2, 0.2 + shape[0] * PIXEL_SIZE], [-0.05, -0.05 + shape[1] * PIXEL_SIZE], [0.0, HEIGHT_RANGE]])


def random_batch(b: int = 2, shape: tuple[int, int] = TINY_SHAPE, seed: int = 0) -> dict:
    """A batch shaped like the default collate of lovmm.data.episode samples."""
    g = torch.Generator().manual_seed(seed)
    h, w = shape
    img = torch.rand(b, 4, h, w, generator=g)
    img[:, 3] *= 0.05
    return {
        "pick_img": img,
        "place_img": torch.rand(b, 4, h, w, generator=g) * torch.tensor([1, 1, 1, 0.05]).view(1, 4, 1, 1),
        "lang": [f"put the block {i} in the bowl" for i in range(b)],
        "pick_px": torch.stack([torch.randint(0, h, (b,), generator=g), torch.randint(0, w, (b,), generator=g)], 1),
        "place_px": torch.stack([torch.randint(0, h, (b,), generator=g), torch.randint(0, w, (b,), generator=g)], 1),
        "pick_yaw": torch.zeros(b),
        "place_yaw": torch.rand(b, generator=g) * 2 * np.pi,
        "place_roll": (torch.rand(b, generator=g) - 0.5) * 0.6,
        "place_pitch": (torch.rand(b, generator=g) - 0.5) * 0.6,
        "place_z": torch.rand(b, generator=g) * 0.1,
        "task": ["synthetic"] * b,
    }


def random_observation(shape: tuple[int, int] = TINY_SHAPE, seed: int = 0) -> Observation:
    """A random colour heightmap observation of ``shape``."""
    rng = np.random.default_rng(seed)
    return Observation(
        color=rng.integers(0, 256, (*shape, 3), dtype=np.uint8),
        height=(rng.random(shape) * 0.05).astype(np.float32),
        bounds=tiny_bounds(shape),
    )


class RandomSamples(Dataset):
    """``n`` samples of :func:`random_batch`, one at a time (a DataLoader re-batches them)."""

    def __init__(self, n: int) -> None:
        self.batch = random_batch(n)

    def __len__(self) -> int:
        return len(self.batch["lang"])

    def __getitem__(self, i: int) -> dict:
        return {k: v[i] for k, v in self.batch.items()}
