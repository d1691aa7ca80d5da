"""The synthetic blocks-and-bowls data: labels sit on the named objects, SE(3) targets are visible."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lovmm.data.synthetic import COLORS, SyntheticDataModule, SyntheticPickPlaceDataset, chance_pixel_error


def colour_of(word: str) -> np.ndarray:
    return np.asarray(COLORS[word], dtype=np.float32)


@pytest.mark.parametrize("cross", [False, True])
def test_labels_sit_on_the_named_block_and_bowl(cross):
    ds = SyntheticPickPlaceDataset(20, image_size=(96, 48), cross_workspace=cross, seed=3)
    for i in range(len(ds)):
        s = ds.make_sample(i)
        words = s["lang"].split()
        block_word, bowl_word = words[2], words[6]
        assert s["lang"] == f"put the {block_word} block in the {bowl_word} bowl"
        r, c = s["pick_px"]
        assert s["pick_img"][3, r, c] == pytest.approx(ds.block_height)
        # the block centre carries its colour (the stripe is at the +x end, not the centre)
        np.testing.assert_allclose(s["pick_img"][:3, r, c], colour_of(block_word), atol=1e-6)
        r, c = s["place_px"]
        np.testing.assert_allclose(s["place_img"][:3, r, c], 0.7 * colour_of(bowl_word), atol=1e-6)
        # floor height at the centre is place_z (one pixel off the exact centre: the plane's slope)
        assert s["place_img"][3, r, c] == pytest.approx(float(s["place_z"]), abs=0.02)
        assert 0 <= s["place_yaw"] < 2 * math.pi
        # the floor's roll and pitch are within +-30 degrees, so its normal is within their combined tilt
        axis_z = math.cos(float(s["place_roll"])) * math.cos(float(s["place_pitch"]))
        assert axis_z >= math.cos(math.pi / 6) ** 2 - 1e-6
        assert (s["place_img"] is s["pick_img"]) == (not cross)


def test_tilt_shows_in_the_height_channel():
    tilted = SyntheticPickPlaceDataset(30, image_size=(160, 80), six_dof=True, seed=1)
    flat = SyntheticPickPlaceDataset(30, image_size=(160, 80), six_dof=False, seed=1)
    spread_tilted, spread_flat = [], []
    for i in range(30):
        for ds, spread in ((tilted, spread_tilted), (flat, spread_flat)):
            s = ds.make_sample(i)
            r, c = s["place_px"]
            patch = s["place_img"][3, r - 5 : r + 6, c - 5 : c + 6]
            spread.append(float(patch.max() - patch.min()))
            if ds is flat:
                assert s["place_roll"] == 0 and s["place_pitch"] == 0
    # steeper tilts give steeper floors; flat floors are flat
    tilt = [math.hypot(tilted.make_sample(i)["place_roll"], tilted.make_sample(i)["place_pitch"]) for i in range(30)]
    assert max(spread_flat) < 1e-6
    assert np.corrcoef(tilt, spread_tilted)[0, 1] > 0.8


def test_samples_are_deterministic_and_splits_differ():
    a = SyntheticPickPlaceDataset(5, image_size=(64, 32), seed=7).make_sample(2)
    b = SyntheticPickPlaceDataset(5, image_size=(64, 32), seed=7).make_sample(2)
    c = SyntheticPickPlaceDataset(5, image_size=(64, 32), seed=7, split="val").make_sample(2)
    np.testing.assert_array_equal(a["pick_img"], b["pick_img"])
    assert a["lang"] == b["lang"]
    assert not np.array_equal(a["pick_img"], c["pick_img"])


def test_bad_settings_fail_clearly():
    with pytest.raises(ValueError, match="unknown colour"):
        SyntheticPickPlaceDataset(colors=["red", "ultraviolet"])
    with pytest.raises(ValueError, match="cannot place"):
        SyntheticPickPlaceDataset(n_blocks=8, n_bowls=8, image_size=(16, 8)).make_sample(0)


def test_datamodule_batches_follow_the_sample_contract():
    dm = SyntheticDataModule(n_train=6, n_val=4, image_size=(64, 32), batch_size=3, augmentations=["se2", "photometric"])
    batch = next(iter(dm.train_dataloader()))
    assert batch["pick_img"].shape == (3, 4, 64, 32) and batch["place_img"].shape == (3, 4, 64, 32)
    assert batch["pick_px"].dtype.is_floating_point is False and batch["pick_px"].shape == (3, 2)
    assert isinstance(batch["lang"], list) and isinstance(batch["lang"][0], str)
    assert batch["place_yaw"].shape == (3,)
    val = next(iter(dm.val_dataloader()))
    assert val["pick_img"].shape[0] == 3
    assert chance_pixel_error((64, 32)) > 20


def test_roll_and_pitch_can_be_read_back_from_the_floor():
    # axis-aligned bowls: the floor plane's slopes are dz/dx = -tan(pitch), dz/dy = tan(roll) / cos(pitch)
    ds = SyntheticPickPlaceDataset(10, image_size=(320, 160), yaw_range=0.0, n_blocks=1, n_bowls=1, seed=4)
    px = ds.pixel_size
    for i in range(10):
        s = ds.make_sample(i)
        assert float(s["pick_yaw"]) == 0 and abs(math.remainder(float(s["place_yaw"]), 2 * math.pi)) < 1e-6
        r0, c0 = s["place_px"]
        rad = int(0.5 * ds.bowl_radius / px)
        rows, cols = np.mgrid[r0 - rad : r0 + rad + 1, c0 - rad : c0 + rad + 1]
        z = s["place_img"][3, rows, cols]
        ok = (z > 0) & (z < 0.28)
        a = np.c_[rows[ok] * px, cols[ok] * px, np.ones(ok.sum())]
        (gx, gy, _), *_ = np.linalg.lstsq(a, z[ok], rcond=None)
        pitch = math.atan(-gx)
        roll = math.atan(gy * math.cos(pitch))
        assert pitch == pytest.approx(float(s["place_pitch"]), abs=0.03)
        assert roll == pytest.approx(float(s["place_roll"]), abs=0.03)
