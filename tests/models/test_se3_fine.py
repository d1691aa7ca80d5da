"""se3-local with ``fine_shape`` (the place heights at a finer resolution) and ``symmetrize``."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lovmm.core.observation import Observation
from lovmm.data.augment import se2_transform
from lovmm.models import LOVMMModule
from lovmm.models.heads import SE3LocalHead

STREAM = {"spatial": {"name": "transporter-resnet", "widths": [4, 4, 4, 4], "bottleneck": False, "mid_ratio": 1.0}}


def head(**kw) -> SE3LocalHead:
    torch.manual_seed(0)
    return SE3LocalHead(in_channels=3, n_rotations=4, size=7, widths=(4, 8), hidden=8, **kw).eval()


def test_symmetrized_head_turns_its_axis_with_the_window() -> None:
    """Turning the scene a quarter turn about the place pixel turns the predicted tool axis with it:
    offset (row, col) -> (-col, row) (torch.rot90), and a mirrored scene mirrors b."""
    img = torch.rand(3, 4, 15, 15)
    px = torch.full((3, 2), 7, dtype=torch.long)  # the centre: fixed by the turn and the mirror
    for sym in (True, False):
        h = head(symmetrize=sym)
        with torch.no_grad():
            a, b, z = h.axis(img, px)
            a1, b1, z1 = h.axis(torch.rot90(img, 1, dims=(2, 3)), px)
            a2, b2, _ = h.axis(torch.flip(img, dims=[3]), px)
        turned = torch.allclose(a1, -b, atol=1e-5) and torch.allclose(b1, a, atol=1e-5) and torch.allclose(z1, z, atol=1e-5)
        mirrored = torch.allclose(a2, a, atol=1e-5) and torch.allclose(b2, -b, atol=1e-5)
        # by construction with symmetrize; an untrained plain CNN is not equivariant
        assert (turned and mirrored) == sym


def test_fine_window_is_centred_under_the_model_pixel() -> None:
    """At 2.5x, model pixel p's centre is fine pixel floor((p + 0.5) 2.5); the window reads there."""
    h = head(fine_shape=(40, 20))
    image = torch.zeros(1, 4, 16, 8)
    fine = torch.zeros(1, 4, 40, 20)
    for p, expected in (((0, 0), (1, 1)), ((5, 3), (13, 8)), ((15, 7), (38, 18))):
        fine.zero_()
        fine[0, 3, expected[0], expected[1]] = 0.05
        win = h.fine_window(image, torch.tensor([p]), fine)
        # channels: colour - 0.5, height relative to the centre's, absolute height, both / 0.05 m
        assert float(win[0, 4, 3, 3]) == pytest.approx(1.0) and float(win[0, 4].sum()) == pytest.approx(1.0)
        assert float(win[0, 3, 3, 3]) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="needs the place image at that resolution"):
        h.fine_window(image, torch.tensor([[1, 1]]), None)
    with pytest.raises(ValueError, match=r"\(32, 16\) pixels but this se3-local head reads \(40, 20\)"):
        h.fine_window(image, torch.tensor([[1, 1]]), torch.zeros(1, 4, 32, 16))


def test_se2_augmentation_turns_the_fine_place_image_with_the_place_image() -> None:
    """A bump under the place pixel (fine 2.5x) is still under the augmented place pixel's centre."""
    lo, q = (16, 16), 2.5
    fine_hw = (40, 40)
    place_px = np.array([6, 9])
    centre = np.floor((place_px + 0.5) * q).astype(int)
    rows, cols = np.mgrid[0 : fine_hw[0], 0 : fine_hw[1]]
    fine = np.zeros((4, *fine_hw), np.float32)
    fine[3][(rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 <= 9] = 0.04
    sample = {
        "pick_img": np.random.default_rng(0).random((4, *lo)).astype(np.float32),
        "place_img": np.zeros((4, *lo), np.float32), "place_fine": fine,
        "pick_px": np.array([8, 8]), "place_px": place_px, "place_yaw": np.float32(0.3),
        "place_roll": np.float32(0.2), "place_pitch": np.float32(-0.1),
    }
    out = se2_transform(sample, (0.2, (0.0, 0.0)), (1.1, (1.4, -2.2)))
    assert out is not None and out["place_fine"].shape == fine.shape
    new = np.floor((np.asarray(out["place_px"]) + 0.5) * q).astype(int)
    bump = out["place_fine"][3] > 0.02
    assert out["place_fine"][3][new[0], new[1]] == pytest.approx(0.04)
    mean = np.array([rows[bump].mean(), cols[bump].mean()])
    assert np.abs(mean - new).max() <= 1.5  # the bump's centre, within the rounding of the pixel
    assert bump.sum() == pytest.approx(((rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 <= 9).sum(), rel=0.3)


def model(fine: bool) -> LOVMMModule:
    torch.manual_seed(0)
    se3 = {"name": "se3-local", "size": 7, "widths": [4, 8], "hidden": 8}
    if fine:
        se3.update(fine_shape=[160, 80], symmetrize=True)
    return LOVMMModule(stream=STREAM, n_rotations=4, crop_size=8, se3=se3, image_shape=(64, 32))


def test_act_reads_the_fine_place_image_from_the_render() -> None:
    """act() reduces the 320 x 160 render to 160 x 80 for the head. Two renders whose 64 x 32 images are
    the same (heights max-pooled over 5 x 5 blocks) but whose 160 x 80 ones differ: the coarse head
    answers both alike, the fine head does not."""
    rng = np.random.default_rng(0)
    color = np.repeat(np.repeat(rng.integers(0, 255, (64, 32, 3), dtype=np.uint8), 5, 0), 5, 1)
    bounds = np.array([[0.0, 1.0], [-0.25, 0.25], [0.0, 0.3]])
    flat = Observation(color, np.full((320, 160), 0.02, np.float32), bounds)
    # a ramp inside every 5 x 5 block of the render, each block's max still 0.02
    ramp = np.tile(np.linspace(0.0, 0.02, 5, dtype=np.float32)[:, None], (64, 160))
    sloped = Observation(color, ramp, bounds)
    lang = "put the blocks in the bowl"
    for fine, differs in ((model(False), False), (model(True), True)):
        a, b = fine.act(flat, flat, lang), fine.act(sloped, sloped, lang)
        assert a["place_px"] == b["place_px"] and a["place_rot"] == b["place_rot"]  # the 64 x 32 part: one image
        assert ((a["roll"], a["pitch"]) != (b["roll"], b["pitch"])) == differs
        assert math.isfinite(b["roll"]) and math.isfinite(b["pitch"])
    with pytest.raises(ValueError, match="160x80"):
        model(True).act(Observation(color[::5, ::5], ramp[::5, ::5], bounds), None, lang)


def test_training_without_the_fine_place_image_names_the_fix() -> None:
    m = model(True)
    n = 2
    batch = {
        "pick_img": torch.rand(n, 4, 64, 32), "place_img": torch.rand(n, 4, 64, 32), "lang": ["x"] * n,
        "pick_px": torch.tensor([[10, 10]] * n), "place_px": torch.tensor([[20, 20]] * n),
        "place_yaw": torch.zeros(n), "place_roll": torch.zeros(n), "place_pitch": torch.zeros(n), "place_z": torch.zeros(n),
    }
    m.log = lambda *a, **kw: None
    with pytest.raises(KeyError, match="place_fine_shape"):
        m.training_step(batch, 0)
    batch["place_fine"] = torch.rand(n, 4, 160, 80)
    loss = m.training_step(batch, 0)
    loss.backward()
    assert m.place.se3.cnn[0].weight.grad.abs().sum() > 0


def test_jitter_moves_the_training_window_within_its_range_and_never_at_test() -> None:
    """With ``jitter`` the training window is cut up to that many pixels off the place pixel along each
    axis (each sample its own draw); in eval mode it sits exactly on it, as with no jitter."""
    h = head(fine_shape=(40, 20), jitter=2)
    image = torch.zeros(64, 4, 16, 8)
    fine = torch.zeros(64, 4, 40, 20)
    fine[:, 3, 13, 8] = 0.05  # a bump under model pixel (5, 3)
    px = torch.tensor([[5, 3]] * 64)
    seen = set()
    h.train()
    torch.manual_seed(1)
    win = h.fine_window(image, px, fine)
    for w in win[:, 4]:  # absolute height / 0.05 m: 1 where the bump is
        (r, c), = torch.nonzero(w == w.max()).tolist()
        seen.add((r - 3, c - 3))
    assert seen and all(abs(dr) <= 2 and abs(dc) <= 2 for dr, dc in seen)
    assert len(seen) > 5  # the samples drew different shifts
    h.eval()
    win = h.fine_window(image, px, fine)
    assert torch.all(win[:, 4, 3, 3] == 1.0) and float(win[:, 4].sum()) == pytest.approx(64.0)
    with pytest.raises(ValueError, match="jitter must be a whole number of pixels >= 0"):
        head(jitter=-1)
