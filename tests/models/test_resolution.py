"""Models act on and train from observations at an integer multiple of their image_shape (block-reduced)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from model_fixtures import TINY_MODEL, TINY_SE3, TINY_STREAM

from lovmm import geometry
from lovmm.core.observation import Observation, Step
from lovmm.data.episode import load_episode, save_episode, step_to_sample
from lovmm.data.resolution import block_factor, reduce_episode, reduce_observation, reduce_steps
from lovmm.models import LOVMMModule

FULL = (320, 160)


def _obs(seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    color = rng.integers(0, 60, (*FULL, 3), dtype=np.uint8)
    height = (rng.random(FULL) * 0.01).astype(np.float32)
    color[100:110, 50:60] = (255, 0, 0)
    height[100:110, 50:60] = 0.04
    height[103, 55] = 0.05  # a thin top must survive the reduction
    return Observation(color, height, geometry.default_bounds())


def test_reduce_observation_keeps_tops_and_colours_and_scales_the_frame():
    obs = _obs()
    small = reduce_observation(obs, 5)
    assert small.color.shape == (64, 32, 3) and small.height.shape == (64, 32) and small.color.dtype == np.uint8
    assert small.height[20, 11] == pytest.approx(0.05) and small.height[21, 11] == pytest.approx(0.04)
    assert small.color[20, 10].tolist() == [255, 0, 0]
    assert small.color[0, 0].tolist() == obs.color[:5, :5].reshape(-1, 3).mean(0).round().tolist()
    assert np.allclose(small.bounds[:2], obs.bounds[:2] / 5) and np.allclose(small.bounds[2], obs.bounds[2])
    assert reduce_observation(obs, 1) is obs


@pytest.mark.parametrize("src, dst", [((60, 32), (64, 32)), ((70, 30), (10, 10)), ((320, 160), (64, 48)), ((321, 160), (64, 32))])
def test_sizes_of_no_common_integer_factor_are_one_error_line(src, dst):
    with pytest.raises(ValueError, match=rf"^x is {src[0]}x{src[1]} pixels but the model's image_shape is {dst[0]}x{dst[1]}") as info:
        block_factor(src, dst, "x")
    assert "\n" not in str(info.value)
    assert block_factor((320, 160), (64, 32)) == 5 and block_factor((64, 32), (64, 32)) == 1


def _step() -> Step:
    obs = _obs()
    pick = np.r_[geometry.pixel_to_xyz((104, 57), obs.height, obs.bounds), 0, 0, 0, 1]
    place = np.r_[geometry.pixel_to_xyz((300, 10), 0.03, obs.bounds), geometry.quat_from_euler(0.1, -0.2, 1.0)]
    return Step(obs, _obs(1), pick, place, "put the red block in the bowl")


def test_reduced_labels_land_on_the_block_that_holds_them():
    step = _step()
    (small,) = reduce_steps([step], (64, 32))
    assert geometry.xyz_to_pixel(small.pick_pose[:3], small.pick_obs.bounds) == (104 // 5, 57 // 5)
    assert geometry.xyz_to_pixel(small.place_pose[:3], small.place_obs.bounds) == (300 // 5, 10 // 5)
    assert small.place_pose[2] == pytest.approx(step.place_pose[2])  # heights and angles unchanged
    assert np.allclose(small.place_pose[3:], step.place_pose[3:])


def test_a_loaded_episode_reduces_like_its_steps(tmp_path):
    step = _step()
    save_episode(tmp_path / "ep.npz", [step], {"task": "t"})
    data = reduce_episode(load_episode(tmp_path / "ep.npz"), (64, 32))
    (small,) = reduce_steps([step], (64, 32))
    assert np.array_equal(data["pick_color"][0], small.pick_obs.color)
    assert np.array_equal(data["place_height"][0], small.place_obs.height)
    assert np.allclose(data["place_bounds"][0], small.place_obs.bounds) and np.allclose(data["pick_pose"][0], small.pick_pose)
    sample = step_to_sample(data, 0)
    assert sample["pick_img"].shape == (4, 64, 32)
    assert sample["pick_px"].tolist() == [20, 11] and sample["place_px"].tolist() == [60, 2]
    assert sample["place_z"] == pytest.approx(0.03)
    with pytest.raises(ValueError, match="demo .pick images. is 320x160 pixels"):
        reduce_episode(load_episode(tmp_path / "ep.npz"), (60, 32))


def _tiny(se3=TINY_SE3) -> LOVMMModule:
    torch.manual_seed(0)
    return LOVMMModule(stream=TINY_STREAM, **TINY_MODEL, se3=se3)


@pytest.mark.parametrize("cross_workspace", [False, True])
def test_acting_on_full_resolution_is_acting_on_the_reduced_observation(cross_workspace):
    model = _tiny()
    pick, place = _obs(0), (_obs(1) if cross_workspace else None)
    full = model.act(pick, place, "put the red block in the bowl")
    small_pick = reduce_observation(pick, 5)
    small_place = None if place is None else reduce_observation(place, 5)
    small = model.act(small_pick, small_place, "put the red block in the bowl")
    assert np.allclose(full["pick_heatmap"], small["pick_heatmap"]) and full["place_rot"] == small["place_rot"]
    assert full["model_image_shape"] == (64, 32) and full["pick_heatmap"].shape == (64, 32)
    for key in ("pick", "place"):
        r, c = small[f"{key}_px"]
        assert full[f"{key}_px"] == (5 * r + 2, 5 * c + 2)  # the block's centre pixel
        assert np.allclose(full[f"{key}_pose"][:2], small[f"{key}_pose"][:2] * 5)  # back from the scaled frame
        assert np.allclose(full[f"{key}_pose"][2:], small[f"{key}_pose"][2:])
        obs = pick if key == "pick" or place is None else place
        assert geometry.xyz_to_pixel(full[f"{key}_pose"][:3], obs.bounds) == full[f"{key}_px"]


def test_poses_land_at_the_chosen_blocks_workspace_position(monkeypatch):
    """With the model's choice fixed (block (20, 11) for the pick), the poses are known in advance."""
    model = _tiny(se3=None)
    k = model.n_rotations

    def fixed_choice(pick_img, place_img, lang):
        assert tuple(pick_img.shape[-2:]) == (64, 32)
        pick_logits = torch.zeros(1, 64, 32)
        pick_logits[0, 20, 11] = 50.0
        place_logits = torch.zeros(1, k, 64, 32)
        place_logits[0, 3, 60, 2] = 50.0
        return {"pick_logits": pick_logits, "place_logits": place_logits, "pick_px": torch.tensor([[20, 11]]),
                "place_px": torch.tensor([[60, 2]]), "place_rot": torch.tensor([3])}

    monkeypatch.setattr(model, "predict_batch", fixed_choice)
    obs = _obs()
    out = model.act(obs, None, "x")
    assert out["pick_px"] == (102, 57) and out["place_px"] == (302, 12)
    x0, y0 = obs.bounds[0, 0], obs.bounds[1, 0]
    ps = geometry.PIXEL_SIZE
    assert out["pick_pose"][:2] == pytest.approx([x0 + 20.5 * 5 * ps, y0 + 11.5 * 5 * ps])
    assert out["pick_pose"][2] == pytest.approx(0.05)  # the highest point of the block (rows 100-104, cols 55-59)
    assert out["place_pose"][:2] == pytest.approx([x0 + 60.5 * 5 * ps, y0 + 2.5 * 5 * ps])
    # SE(2) place: the place surface under the block plus the height the object was picked at
    place_top = float(obs.height[300:305, 10:15].max())
    assert out["place_pose"][2] == pytest.approx(place_top + 0.05)
    assert geometry.euler_from_quat(out["place_pose"][3:])[2] == pytest.approx(geometry.bin_to_yaw(3, k))
