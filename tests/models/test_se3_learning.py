"""The SE(3) heads learn roll, pitch and z from data where they are visible in the heightmap."""

from __future__ import annotations

import numpy as np
import torch

from lovmm.geometry import PIXEL_SIZE
from lovmm.models import SE3Module

SHAPE = (32, 32)


def tilted_target_batch(n: int, rng: np.random.Generator) -> dict:
    """Pick a block; place onto a disc tilted by (roll, pitch) and raised to z at a random pixel."""
    h, w = SHAPE
    rows, cols = np.mgrid[0:h, 0:w]
    pick_img = np.zeros((n, 4, h, w), np.float32)
    place_img = np.zeros((n, 4, h, w), np.float32)
    pick_px = rng.integers(6, [h - 6, w - 6], size=(n, 2))
    place_px = rng.integers(8, [h - 8, w - 8], size=(n, 2))
    roll = rng.uniform(-0.5, 0.5, n)
    pitch = rng.uniform(-0.5, 0.5, n)
    z = rng.uniform(0.0, 0.1, n)
    for i in range(n):
        block = (abs(rows - pick_px[i, 0]) <= 2) & (abs(cols - pick_px[i, 1]) <= 2)
        pick_img[i, 0][block] = 1.0
        pick_img[i, 3][block] = 0.03
        dx, dy = (rows - place_px[i, 0]) * PIXEL_SIZE, (cols - place_px[i, 1]) * PIXEL_SIZE
        disc = dx**2 + dy**2 <= (6 * PIXEL_SIZE) ** 2
        # a plane through (place, z): pitch (about y) raises it along x, roll (about x) along -y
        height = z[i] + np.tan(pitch[i]) * dx * 4 - np.tan(roll[i]) * dy * 4  # x4: steeper, easier to see
        place_img[i, 2][disc] = 0.8
        place_img[i, 3][disc] = np.clip(height[disc], 0, 0.28)
    f = lambda a: torch.from_numpy(np.asarray(a))
    return {
        "pick_img": f(pick_img), "place_img": f(place_img), "lang": ["place it on the tilted disc"] * n,
        "pick_px": f(pick_px).long(), "place_px": f(place_px).long(), "place_yaw": torch.zeros(n),
        "place_roll": f(roll).float(), "place_pitch": f(pitch).float(), "place_z": f(z).float(),
    }


STREAM = {"spatial": {"name": "transporter-resnet", "widths": [8, 8, 8, 8], "bottleneck": False, "mid_ratio": 1.0}}


def error_ratio(make_batch, k: int, se3: dict, steps: int, test_bins=None) -> list[float]:
    """Train an SE3Module for ``steps`` batches of 16 from ``make_batch(n, rng)``; its roll / pitch / z
    error on 128 held-out samples over that of always predicting the mean."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    model = SE3Module(stream=STREAM, n_rotations=k, crop_size=8, se3=se3, image_shape=SHAPE, lr=3e-3)
    model.log = lambda *a, **kw: None  # plain loop, no trainer
    opt = model.configure_optimizers()
    test = make_batch(128, np.random.default_rng(99))
    target = torch.stack([test["place_roll"], test["place_pitch"], test["place_z"]], 1)
    baseline = (target - target.mean(0)).abs().mean(0)  # error of always predicting the mean
    for step in range(steps):
        batch = make_batch(16, rng)
        opt.zero_grad()
        model.training_step(batch, step).backward()
        opt.step()
    model.eval()
    bins = torch.zeros(128, dtype=torch.long) if test_bins is None else test_bins(test)
    with torch.no_grad():
        lang = model.text(test["lang"])
        out = model.place(test["pick_img"], test["place_img"], lang, test["pick_px"], test["place_px"], bins)
    return ((out["se3"] - target).abs().mean(0) / baseline).tolist()


def test_se3_heads_learn_roll_pitch_z() -> None:
    ratio = error_ratio(tilted_target_batch, 4, {"window": 5, "hidden": 64}, 400)
    assert all(r < 0.5 for r in ratio), f"roll/pitch/z error vs predict-the-mean baseline: {ratio}"


def tilted_plane_batch(n: int, rng: np.random.Generator, k: int) -> dict:
    """Place onto a disc whose normal is the tool axis Rz(yaw) Ry(pitch) Rx(roll) e_z, at true scale.

    The yaw is one of k bins, so the head's labels (roll, pitch at the bin's yaw) are the Euler
    angles themselves; the heights are the plane's, h = -(vx dx + vy dy) / vz (x along rows).
    """
    h, w = SHAPE
    rows, cols = np.mgrid[0:h, 0:w]
    batch = tilted_target_batch(n, rng)
    place_px = batch["place_px"].numpy()
    roll, pitch = rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n)
    bins = rng.integers(0, k, n)
    yaw = bins * (2 * np.pi / k)
    z = batch["place_z"].numpy()
    img = np.zeros((n, 4, h, w), np.float32)
    for i in range(n):
        ax = np.array([np.cos(roll[i]) * np.sin(pitch[i]), -np.sin(roll[i]), np.cos(roll[i]) * np.cos(pitch[i])])
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        v = np.array([c * ax[0] - s * ax[1], s * ax[0] + c * ax[1], ax[2]])
        dx, dy = (rows - place_px[i, 0]) * PIXEL_SIZE, (cols - place_px[i, 1]) * PIXEL_SIZE
        disc = dx**2 + dy**2 <= (6 * PIXEL_SIZE) ** 2
        height = z[i] - (v[0] * dx + v[1] * dy) / v[2]
        img[i, 2][disc] = 0.8
        img[i, 3][disc] = np.clip(height[disc], 0, 0.28)
    batch.update(place_img=torch.from_numpy(img), place_yaw=torch.from_numpy(yaw).float(),
                 place_roll=torch.from_numpy(roll).float(), place_pitch=torch.from_numpy(pitch).float())
    return batch


def test_se3_local_head_learns_true_scale_tilt_in_every_bin() -> None:
    """se3-local reads the heights and turns its tool axis into the bin's frame: one network for all bins."""
    k = 4
    ratio = error_ratio(lambda n, rng: tilted_plane_batch(n, rng, k), k, {"name": "se3-local", "size": 9, "hidden": 32}, 300,
                        test_bins=lambda t: torch.round(t["place_yaw"] / (2 * np.pi / k)).long() % k)
    assert all(r < 0.3 for r in ratio), f"roll/pitch/z error vs predict-the-mean baseline: {ratio}"
