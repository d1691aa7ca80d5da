"""Augmentations: labels follow the SE(2) transform, rejection works, photometric leaves height alone."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lovmm import geometry
from lovmm.data.augment import (
    PhotometricJitter,
    SE2Perturbation,
    build_augmentation,
    same_workspace,
    se2_transform,
    transform_pixel,
)
from lovmm.registry import AUGMENTATIONS, RegistryError

H, W = 64, 32


def marked_sample(pick_px=(20, 10), place_px=(45, 22), same=True, seed=0) -> dict:
    """Dark images with a bright 3x3 blob (and a tall height blob) at each label."""
    rng = np.random.default_rng(seed)
    pick = (rng.random((4, H, W)) * 0.1).astype(np.float32)
    pick[3] = 0.0
    place = pick if same else (rng.random((4, H, W)) * 0.1).astype(np.float32)
    if not same:
        place[3] = 0.0
    for img, (r, c) in ((pick, pick_px), (place, place_px)):
        img[:3, r - 1 : r + 2, c - 1 : c + 2] = 1.0
        img[3, r - 1 : r + 2, c - 1 : c + 2] = 0.1
    return {
        "pick_img": pick,
        "place_img": place,
        "lang": "put the red block in the blue bowl",
        "pick_px": np.array(pick_px, dtype=np.int64),
        "pick_yaw": np.float32(0.3),
        "place_px": np.array(place_px, dtype=np.int64),
        "place_yaw": np.float32(1.0),
        "place_roll": np.float32(0.1),
        "place_pitch": np.float32(-0.2),
        "place_z": np.float32(0.05),
        "task": "t",
    }


def test_rotation_by_a_quarter_turn_moves_x_toward_y():
    # yaw is counter-clockwise from +x (rows) toward +y (cols): +x offset becomes +y offset
    centre = (H // 2, W // 2)
    moved = transform_pixel((centre[0] + 10, centre[1]), math.pi / 2, (0, 0), (H, W))
    assert moved[0] == pytest.approx(centre[0], abs=1) and moved[1] == pytest.approx(centre[1] + 10, abs=1)


@pytest.mark.parametrize("same", [True, False])
@pytest.mark.parametrize("seed", range(6))
def test_se2_labels_follow_the_image(same, seed):
    sample = marked_sample(same=same, seed=seed)
    out = SE2Perturbation(max_rotation=math.pi, translation_std=0.1)(sample, np.random.default_rng(seed))
    for img_key, px_key in (("pick_img", "pick_px"), ("place_img", "place_px")):
        r, c = out[px_key]
        assert 0 <= r < H and 0 <= c < W
        img = out[img_key]
        assert img[:3, r, c].min() > 0.5, f"{px_key} does not sit on the transformed blob"
        assert img[3, r, c] == pytest.approx(0.1)  # height stays physical (nearest neighbour)
    # the bright blob moved (the transform is not the identity)
    assert not np.array_equal(out["pick_px"], sample["pick_px"])
    assert out["place_z"] == sample["place_z"]
    assert same_workspace(out) == same


def _matrix(sample) -> np.ndarray:
    return geometry.quat_to_matrix(geometry.quat_from_euler(
        float(sample["place_roll"]), float(sample["place_pitch"]), float(sample["place_yaw"])))


def _rz(a: float) -> np.ndarray:
    return geometry.quat_to_matrix(geometry.quat_from_euler(0.0, 0.0, a))


@pytest.mark.parametrize("same", [True, False])
def test_se2_turns_a_tilted_place_rotation_as_the_images_turn(same):
    # labels are R = R_place R_pick^-1: the object starts turned by a0 and must end turned by a1, so
    # R becomes Rz(a1) R Rz(-a0) and the tool axis (the tilt's direction) turns with the place image
    sample = marked_sample(same=same)
    sample["place_roll"], sample["place_pitch"] = np.float32(0.4), np.float32(-0.3)
    a0, a1 = 1.1, (1.1 if same else -0.6)
    out = se2_transform(sample, (a0, (0.0, 0.0)), None if same else (a1, (0.0, 0.0)))
    assert out is not None
    np.testing.assert_allclose(_matrix(out), _rz(a1) @ _matrix(sample) @ _rz(-a0), atol=1e-5)
    np.testing.assert_allclose(_matrix(out)[:, 2], _rz(a1) @ _matrix(sample)[:, 2], atol=1e-5)
    # keeping roll and pitch (a plain yaw shift) would point the tilt elsewhere
    shifted = geometry.quat_to_matrix(geometry.quat_from_euler(0.4, -0.3, 1.0 + a1 - a0))
    assert np.abs(shifted[:, 2] - _matrix(out)[:, 2]).max() > 0.1


def test_se2_yaw_labels():
    sample = marked_sample(same=True)
    sample["place_roll"], sample["place_pitch"] = np.float32(0.0), np.float32(0.0)  # flat: yaw only
    phi = 0.7
    out = se2_transform(sample, (phi, (0.0, 0.0)))
    assert out is not None
    assert float(out["pick_yaw"]) == pytest.approx(0.3 + phi, abs=1e-5)
    assert float(out["place_yaw"]) == pytest.approx(1.0, abs=1e-5)  # relative: both images turned alike
    cross = marked_sample(same=False)
    cross["place_roll"], cross["place_pitch"] = np.float32(0.0), np.float32(0.0)
    out = se2_transform(cross, (phi, (0.0, 0.0)), (0.2, (1.0, -1.0)))
    assert out is not None
    assert float(out["place_yaw"]) == pytest.approx((1.0 + 0.2 - phi) % (2 * math.pi), abs=1e-5)


def test_se2_rejects_transforms_that_push_labels_out():
    sample = marked_sample(pick_px=(2, 2), place_px=(60, 29))
    assert se2_transform(sample, (0.0, (-10.0, 0.0))) is None  # pick would leave through the top
    assert se2_transform(sample, (0.0, (0.0, 0.0))) is not None
    aug = SE2Perturbation(max_rotation=math.pi, translation_std=0.5, margin=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        out = aug(sample, rng)
        for key in ("pick_px", "place_px"):
            r, c = out[key]
            assert 1 <= r < H - 1 and 1 <= c < W - 1
    assert aug.rejected > 0


def test_se2_gives_up_with_the_sample_unchanged():
    sample = marked_sample(pick_px=(1, 1), place_px=(62, 30))
    aug = SE2Perturbation(translation_std=5.0, margin=1, max_tries=3)
    out = aug(sample, np.random.default_rng(0))
    assert out is sample and aug.gave_up == 1


def test_se2_is_deterministic_given_the_generator():
    sample = marked_sample()
    a = SE2Perturbation()(sample, np.random.default_rng(5))
    b = SE2Perturbation()(sample, np.random.default_rng(5))
    np.testing.assert_array_equal(a["pick_img"], b["pick_img"])
    np.testing.assert_array_equal(a["place_px"], b["place_px"])


def test_se2_on_torch_tensors_keeps_types():
    sample = {k: (torch.as_tensor(v) if isinstance(v, np.ndarray) else v) for k, v in marked_sample().items()}
    sample["place_img"] = sample["pick_img"]
    out = SE2Perturbation()(sample, np.random.default_rng(1))
    assert isinstance(out["pick_img"], torch.Tensor) and out["pick_img"].dtype == torch.float32
    assert out["pick_px"].dtype == torch.int64
    r, c = out["pick_px"].tolist()
    assert out["pick_img"][0, r, c] > 0.5


def test_photometric_changes_rgb_only():
    sample = marked_sample(same=False)
    out = PhotometricJitter(blur_prob=1.0)(sample, np.random.default_rng(0))
    for key in ("pick_img", "place_img"):
        np.testing.assert_array_equal(out[key][3], sample[key][3])
        assert not np.allclose(out[key][:3], sample[key][:3])
        assert out[key][:3].min() >= 0 and out[key][:3].max() <= 1
    same = marked_sample(same=True)
    out = PhotometricJitter()(same, np.random.default_rng(0))
    assert same_workspace(out)


def test_photometric_rejects_bad_settings():
    with pytest.raises(ValueError, match="blur_sigma"):
        PhotometricJitter(blur_sigma=(2.0, 1.0))


@pytest.mark.parametrize("name", AUGMENTATIONS.names())
def test_every_registered_augmentation_builds_and_runs(name):
    aug = AUGMENTATIONS.build(name)
    sample = marked_sample(same=False)
    out = aug(sample, np.random.default_rng(0))
    assert set(out) == set(sample)
    assert out["pick_img"].shape == (4, H, W) and out["place_img"].dtype == np.float32
    assert 0 <= out["pick_px"][0] < H and 0 <= out["place_px"][1] < W


def test_compose_from_a_list():
    aug = build_augmentation(["se2", {"name": "photometric", "noise_std": 0.0}])
    out = aug(marked_sample(), np.random.default_rng(2))
    r, c = out["pick_px"]
    assert out["pick_img"][3, r, c] == pytest.approx(0.1)
    assert type(build_augmentation(None)).__name__ == "NoAugmentation"
    with pytest.raises(RegistryError, match="known augmentations"):
        build_augmentation(["se2", "sparkles"])
