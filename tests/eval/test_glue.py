"""Glue for models built for smaller images than the simulator renders (the tiny CPU config)."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm import geometry
from lovmm.data.episode import Observation, Step
from lovmm.eval.episodes import EvalError
from lovmm.eval.glue import ResolutionAdapter, downsample_observation, downsample_steps


def _obs() -> Observation:
    color = np.zeros((320, 160, 3), np.uint8)
    height = np.zeros((320, 160), np.float32)
    color[100:110, 50:60] = (255, 0, 0)
    height[100:110, 50:60] = 0.04
    height[105, 55] = 0.05  # a thin top must survive the reduction
    return Observation(color, height, geometry.default_bounds())


def test_downsample_observation_keeps_tops_and_colours():
    small = downsample_observation(_obs(), (64, 32))
    assert small.color.shape == (64, 32, 3) and small.height.shape == (64, 32)
    assert small.height.max() == pytest.approx(0.05) and small.height[21, 11] == pytest.approx(0.05)
    assert small.color[20, 10].tolist() == [255, 0, 0]
    with pytest.raises(EvalError, match="one integer factor"):
        downsample_observation(_obs(), (60, 32))


def test_downsampled_labels_land_on_the_block_that_holds_them():
    obs = _obs()
    pick_xyz = geometry.pixel_to_xyz((104, 57), obs.height, obs.bounds)
    place_xyz = geometry.pixel_to_xyz((300, 10), obs.height, obs.bounds)
    step = Step(obs, obs, np.r_[pick_xyz, 0, 0, 0, 1], np.r_[place_xyz, geometry.quat_from_euler(0.1, -0.2, 1.0)], "x")
    (small,), f = downsample_steps([step], (64, 32))
    assert f == 5
    assert geometry.xyz_to_pixel(small.pick_pose[:3], small.pick_obs.bounds) == (104 // 5, 57 // 5)
    assert geometry.xyz_to_pixel(small.place_pose[:3], small.place_obs.bounds) == (300 // 5, 10 // 5)
    assert small.place_pose[2] == pytest.approx(place_xyz[2])  # heights and angles unchanged
    assert np.allclose(small.place_pose[3:], step.place_pose[3:])


class _FakeModel:
    image_shape = (64, 32)

    def act(self, pick_obs, place_obs=None, lang=""):
        assert pick_obs.color.shape[:2] == (64, 32)
        px = (20, 11)
        return {"pick_px": px, "place_px": (60, 2), "pick_pose": np.r_[0, 0, 0, 0, 0, 0, 1.0],
                "place_pose": np.r_[0, 0, 0.07, geometry.quat_from_euler(0, 0, 0.5)]}


def test_resolution_adapter_maps_pixels_back_to_the_workspace():
    obs = _obs()
    out = ResolutionAdapter(_FakeModel()).act(obs, None, "x")
    assert out["pick_px"] == (102, 57)  # the block's centre pixel at full resolution
    assert geometry.xyz_to_pixel(out["pick_pose"][:3], obs.bounds) == (102, 57)
    assert out["pick_pose"][2] == pytest.approx(0.04)  # the highest point of the block (rows 100-104)
    assert geometry.xyz_to_pixel(out["place_pose"][:3], obs.bounds) == (302, 12)
    assert out["place_pose"][2] == pytest.approx(0.07)
