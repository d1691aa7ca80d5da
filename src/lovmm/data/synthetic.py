"""A synthetic, learnable pick-and-place dataset: coloured blocks and bowls drawn into heightmaps.

Each sample is a top-down (4, H, W) RGB-D image of a workspace holding ``n_blocks`` coloured
blocks and ``n_bowls`` coloured bowls, with the instruction "put the red block in the blue bowl".
The labels are those of a real demonstration (``lovmm.data.episode`` sample contract):

- ``pick_px``: the centre of the named block; ``pick_yaw``: the block's yaw. Blocks are
  rectangles with a lighter stripe at their +x end, so their yaw is visible modulo 2 pi.
- ``place_px``: the centre of the named bowl. Each bowl has a white notch in its rim at its
  yaw; ``place_yaw`` is the yaw of ``R_place R_pick^-1`` (bowl pose times the inverse of the
  block's yaw: the turn that lines the block's stripe up with the notch and tilts it onto the
  floor, relative to the pick as the transport head sees it); bowl yaw - block yaw when flat.
- ``place_z``: the height of the bowl floor at its centre; ``place_roll``/``place_pitch``: the
  tilt of that floor, as the roll and pitch of the same relative rotation. The floor is drawn into
  the height channel as the plane through the centre with normal ``Rz(bowl yaw) Ry(pitch) Rx(roll)
  e_z`` (the place pose's own rotation), so
  the SE(3) targets can be read from the image. With ``six_dof=False`` floors are flat and low
  (roll = pitch = 0).

The images cover the 1.0 m x 0.5 m workspace of ``lovmm.geometry`` at whatever ``image_size``
is asked for (object sizes are in metres, so they scale). ``cross_workspace=True`` puts the
blocks on the pick image and the bowls on a separate place image (two workspaces); otherwise
one image holds both and ``place_img`` is ``pick_img``.

Every sample is a pure function of (seed, split, index), so train and val never share a scene
and runs are reproducible. The dataset stays as a test fixture after the simulator lands.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from lovmm import geometry
from lovmm.data.augment import AugmentationSpec, build_augmentation

# Named colours (RGB in [0, 1]); CLIPort's seen colours plus a few.
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (0.85, 0.15, 0.15),
    "green": (0.20, 0.70, 0.25),
    "blue": (0.18, 0.35, 0.88),
    "yellow": (0.95, 0.85, 0.15),
    "purple": (0.55, 0.25, 0.75),
    "orange": (0.98, 0.55, 0.10),
    "pink": (0.98, 0.55, 0.75),
    "cyan": (0.15, 0.80, 0.85),
    "brown": (0.55, 0.35, 0.18),
    "gray": (0.55, 0.55, 0.55),
}
TABLE_COLOR = (0.42, 0.40, 0.36)
SPLIT_CODES = {"train": 0, "val": 1, "test": 2}


class SyntheticPickPlaceDataset(Dataset):
    """Blocks-and-bowls samples generated deterministically from (seed, split, index)."""

    def __init__(
        self,
        n_samples: int = 1000,
        image_size: tuple[int, int] = geometry.IMAGE_SHAPE,
        n_blocks: int = 2,
        n_bowls: int = 2,
        colors: Sequence[str] | None = None,
        block_size: tuple[float, float] = (0.08, 0.05),
        block_height: float = 0.04,
        bowl_radius: float = 0.075,
        six_dof: bool = True,
        max_tilt: float = math.pi / 6,
        z_range: tuple[float, float] = (0.03, 0.12),
        yaw_range: float = math.pi,
        cross_workspace: bool = False,
        split: str = "train",
        seed: int = 0,
        augmentations: AugmentationSpec = None,
        task: str = "synthetic-put-block-in-bowl",
    ) -> None:
        """Sizes in metres; ``image_size`` = (rows, cols) over the 1.0 m x 0.5 m workspace.

        ``yaw_range``: block and bowl yaws are uniform in [-yaw_range, yaw_range] (0: all axis-aligned,
        which makes roll and pitch readable from the floor gradient alone).
        """
        colors = list(COLORS) if colors is None else list(colors)
        unknown = [c for c in colors if c not in COLORS]
        if unknown:
            raise ValueError(f"unknown colour(s) {unknown}; known colours: {', '.join(COLORS)}")
        if n_blocks < 1 or n_bowls < 1:
            raise ValueError(f"need at least one block and one bowl, got n_blocks={n_blocks}, n_bowls={n_bowls}")
        if len(colors) < max(n_blocks, n_bowls):
            raise ValueError(f"{len(colors)} colours cannot tell {max(n_blocks, n_bowls)} objects apart")
        if split not in SPLIT_CODES:
            raise ValueError(f"unknown split '{split}'; known splits: {', '.join(SPLIT_CODES)}")
        if len(image_size) != 2 or min(image_size) < 8:
            raise ValueError(f"image_size must be (rows, cols) of at least 8 pixels, got {image_size!r}")
        self.n_samples = int(n_samples)
        self.image_size = (int(image_size[0]), int(image_size[1]))
        self.pixel_size = geometry.WORKSPACE_SIZE[0] / self.image_size[0]
        self.n_blocks, self.n_bowls = int(n_blocks), int(n_bowls)
        self.colors = colors
        self.block_size = (float(block_size[0]), float(block_size[1]))
        self.block_height = float(block_height)
        self.bowl_radius = float(bowl_radius)
        self.six_dof = bool(six_dof)
        self.max_tilt = float(max_tilt)
        self.z_range = (float(z_range[0]), float(z_range[1]))
        self.yaw_range = float(yaw_range)
        self.cross_workspace = bool(cross_workspace)
        self.split = split
        self.seed = int(seed)
        self.augment = build_augmentation(augmentations)
        self.task = task
        rows, cols = np.mgrid[0 : self.image_size[0], 0 : self.image_size[1]]
        self._grid = (rows + 0.5, cols + 0.5)  # pixel centres

    def __len__(self) -> int:
        return self.n_samples

    def __getitem__(self, index: int) -> dict[str, Any]:
        if not 0 <= index < self.n_samples:
            raise IndexError(f"sample {index} out of range for {self.n_samples} samples")
        sample = self.make_sample(index)
        # A fresh draw from torch's RNG per access: epochs differ, and seed_everything (or the
        # DataLoader's per-worker seeding) makes the augmented stream reproducible.
        rng = np.random.default_rng([self.seed, int(torch.randint(0, 2**62, ()).item())])
        return self.augment(sample, rng)

    # -- scene generation -----------------------------------------------------------------
    def _centres(self, rng: np.random.Generator, n: int, radius_px: float, taken: list) -> list[np.ndarray]:
        """``n`` object centres (pixels) inside the image and apart from each other and ``taken``."""
        h, w = self.image_size
        lo = radius_px + 1
        for _ in range(200):
            found: list[np.ndarray] = []
            for _ in range(n * 50):
                c = rng.uniform([lo, lo], [h - lo, w - lo])
                if all(np.linalg.norm(c - o) > radius_px + r + 1 for o, r in taken + [(f, radius_px) for f in found]):
                    found.append(c)
                    if len(found) == n:
                        return found
        raise ValueError(
            f"cannot place {n} objects of radius {radius_px:.1f} px in a {h}x{w} image; "
            "use fewer objects, smaller ones or a larger image"
        )

    def make_sample(self, index: int) -> dict[str, Any]:
        """The un-augmented sample ``index`` (a pure function of seed, split and index)."""
        rng = np.random.default_rng([self.seed, SPLIT_CODES[self.split], int(index)])
        h, w = self.image_size
        px = self.pixel_size
        block_r = 0.5 * math.hypot(*self.block_size) / px
        bowl_r = self.bowl_radius / px

        colours = list(rng.permutation(self.colors))
        block_colours = colours[: self.n_blocks]
        bowl_colours = list(rng.permutation(self.colors))[: self.n_bowls]

        pick_img = self._background(rng)
        place_img = self._background(rng) if self.cross_workspace else pick_img

        block_centres = self._centres(rng, self.n_blocks, block_r, [])
        taken = [] if self.cross_workspace else [(c, block_r) for c in block_centres]
        bowl_centres = self._centres(rng, self.n_bowls, bowl_r, taken)

        block_yaws = rng.uniform(-self.yaw_range, self.yaw_range, size=self.n_blocks)
        bowl_yaws = rng.uniform(-self.yaw_range, self.yaw_range, size=self.n_bowls)
        if self.six_dof:
            tilts = rng.uniform(-self.max_tilt, self.max_tilt, size=(self.n_bowls, 2))
            floors = rng.uniform(*self.z_range, size=self.n_bowls)
        else:
            tilts = np.zeros((self.n_bowls, 2))
            floors = np.full(self.n_bowls, self.z_range[0])

        for c, yaw, name in zip(block_centres, block_yaws, block_colours):
            self._draw_block(pick_img, c, yaw, COLORS[name])
        for c, yaw, (roll, pitch), z, name in zip(bowl_centres, bowl_yaws, tilts, floors, bowl_colours):
            self._draw_bowl(place_img, c, yaw, roll, pitch, z, COLORS[name])

        i_block = int(rng.integers(self.n_blocks))
        i_bowl = int(rng.integers(self.n_bowls))
        pick_px = np.floor(block_centres[i_block]).astype(np.int64)
        place_px = np.floor(bowl_centres[i_bowl]).astype(np.int64)
        lang = f"put the {block_colours[i_block]} block in the {bowl_colours[i_bowl]} bowl"
        # the block is picked at its yaw and placed at the bowl's pose; the labels are the turn between
        # them (lovmm.data.episode: R_place R_pick^-1), as a model that picks with no yaw outputs it
        rel = geometry.relative_rotation(
            geometry.quat_from_euler(float(tilts[i_bowl, 0]), float(tilts[i_bowl, 1]), float(bowl_yaws[i_bowl])),
            geometry.quat_from_euler(0.0, 0.0, float(block_yaws[i_block])),
        )
        return {
            "pick_img": pick_img,
            "place_img": place_img,
            "lang": lang,
            "pick_px": pick_px,
            "pick_yaw": np.float32(block_yaws[i_block]),
            "place_px": place_px,
            "place_yaw": np.float32(rel[2] % (2 * math.pi)),
            "place_roll": np.float32(rel[0]),
            "place_pitch": np.float32(rel[1]),
            "place_z": np.float32(floors[i_bowl]),
            "task": self.task,
        }

    def _background(self, rng: np.random.Generator) -> np.ndarray:
        img = np.zeros((4, *self.image_size), dtype=np.float32)
        tone = np.asarray(TABLE_COLOR) * rng.uniform(0.85, 1.15)
        img[:3] = tone[:, None, None] + rng.normal(0, 0.015, size=(3, *self.image_size))
        np.clip(img[:3], 0, 1, out=img[:3])
        return img

    def _local(self, centre: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-grid offsets (metres) in the frame of an object at ``centre`` turned by ``yaw``."""
        dr = (self._grid[0] - centre[0]) * self.pixel_size  # along workspace x
        dc = (self._grid[1] - centre[1]) * self.pixel_size  # along workspace y
        c, s = math.cos(yaw), math.sin(yaw)
        return c * dr + s * dc, -s * dr + c * dc

    def _draw_block(self, img: np.ndarray, centre: np.ndarray, yaw: float, rgb: tuple) -> None:
        u, v = self._local(centre, yaw)
        half_l, half_w = self.block_size[0] / 2, self.block_size[1] / 2
        body = (np.abs(u) <= half_l) & (np.abs(v) <= half_w)
        stripe = body & (u >= half_l / 3)
        colour = np.asarray(rgb, dtype=np.float32)
        img[:3, body] = colour[:, None]
        img[:3, stripe] = (0.45 * colour + 0.55)[:, None]
        img[3, body] = self.block_height

    def _draw_bowl(
        self, img: np.ndarray, centre: np.ndarray, yaw: float, roll: float, pitch: float, z: float, rgb: tuple
    ) -> None:
        dr = (self._grid[0] - centre[0]) * self.pixel_size
        dc = (self._grid[1] - centre[1]) * self.pixel_size
        dist = np.hypot(dr, dc)
        inside = dist <= self.bowl_radius
        rim = inside & (dist >= 0.75 * self.bowl_radius)
        floor = inside & ~rim
        # floor plane through (centre, z) with normal Rz(yaw) Ry(pitch) Rx(roll) e_z
        rot = geometry.quat_to_matrix(geometry.quat_from_euler(roll, pitch, yaw))
        n = rot[:, 2]
        plane = z - (n[0] * dr + n[1] * dc) / n[2]
        colour = np.asarray(rgb, dtype=np.float32)
        img[:3, inside] = colour[:, None]
        img[:3, floor] = (0.7 * colour)[:, None]
        top = float(np.max(plane[inside])) + 0.02
        img[3, floor] = np.clip(plane[floor], 0.0, geometry.HEIGHT_RANGE)
        img[3, rim] = min(top, geometry.HEIGHT_RANGE)
        # the notch: a white wedge of the rim at the bowl's yaw, so its orientation is visible
        ang = np.arctan2(dc, dr)
        notch = rim & (np.abs(geometry.wrap_angle(ang - yaw)) < 0.35)
        img[:3, notch] = 1.0


class SyntheticDataModule(L.LightningDataModule):
    """Train/val DataLoaders over ``SyntheticPickPlaceDataset`` (blocks and bowls, learnable)."""

    def __init__(
        self,
        n_train: int = 1000,
        n_val: int = 100,
        image_size: tuple[int, int] = (320, 160),
        n_blocks: int = 2,
        n_bowls: int = 2,
        colors: list[str] | None = None,
        block_size: tuple[float, float] = (0.08, 0.05),
        bowl_radius: float = 0.075,
        six_dof: bool = True,
        max_tilt: float = math.pi / 6,
        z_range: tuple[float, float] = (0.03, 0.12),
        yaw_range: float = math.pi,
        cross_workspace: bool = False,
        augmentations: list[str | dict[str, Any]] | None = None,
        batch_size: int = 8,
        num_workers: int = 0,
        seed: int = 0,
    ) -> None:
        """Scene sizes in metres; ``augmentations`` (names or {name: ...}) apply to train only."""
        super().__init__()
        self.save_hyperparameters()
        common = dict(
            image_size=tuple(image_size),
            n_blocks=n_blocks,
            n_bowls=n_bowls,
            colors=colors,
            block_size=tuple(block_size),
            bowl_radius=bowl_radius,
            six_dof=six_dof,
            max_tilt=max_tilt,
            z_range=tuple(z_range),
            yaw_range=yaw_range,
            cross_workspace=cross_workspace,
            seed=seed,
        )
        self.train_set = SyntheticPickPlaceDataset(n_train, split="train", augmentations=augmentations, **common)
        self.val_set = SyntheticPickPlaceDataset(n_val, split="val", **common)
        self.test_set = SyntheticPickPlaceDataset(n_val, split="test", **common)
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)

    def _loader(self, dataset: Dataset, shuffle: bool) -> DataLoader:
        return DataLoader(
            dataset,
            batch_size=self.batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            persistent_workers=self.num_workers > 0,
            drop_last=False,
        )

    def train_dataloader(self) -> DataLoader:
        return self._loader(self.train_set, shuffle=True)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.val_set, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        return self._loader(self.test_set, shuffle=False)

    def predict_dataloader(self) -> DataLoader:
        return self._loader(self.test_set, shuffle=False)


def chance_pixel_error(image_size: tuple[int, int], n: int = 20000, seed: int = 0) -> float:
    """Mean pixel distance between two uniform random pixels: the error of guessing."""
    rng = np.random.default_rng(seed)
    a = rng.uniform([0, 0], image_size, size=(n, 2))
    b = rng.uniform([0, 0], image_size, size=(n, 2))
    return float(np.linalg.norm(a - b, axis=1).mean())


def sample_summary(sample: Mapping[str, Any]) -> str:
    """One line describing a sample's labels (for logs and debugging)."""
    return (
        f"{sample['lang']!r}: pick {tuple(int(v) for v in sample['pick_px'])}, "
        f"place {tuple(int(v) for v in sample['place_px'])} yaw {float(sample['place_yaw']):.2f} "
        f"roll {float(sample['place_roll']):.2f} pitch {float(sample['place_pitch']):.2f} "
        f"z {float(sample['place_z']):.3f}"
    )
