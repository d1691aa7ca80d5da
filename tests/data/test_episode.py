"""The episode file contract: atomic, deterministic, pickle-free, clear errors, correct labels."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from lovmm import geometry as g
from lovmm.core.observation import Observation, Step
from lovmm.data.episode import EpisodeFileError, load_episode, save_episode, step_to_sample


def make_steps(n: int = 2, seed: int = 0) -> list[Step]:
    rng = np.random.default_rng(seed)
    b = g.default_bounds((0.5, 0.0), z0=0.1)
    steps = []
    for _ in range(n):
        obs = Observation(
            color=rng.integers(0, 255, (*g.IMAGE_SHAPE, 3), dtype=np.uint8),
            height=rng.random(g.IMAGE_SHAPE, dtype=np.float32) * 0.1,
            bounds=b,
        )
        pick = np.r_[g.pixel_to_xyz((40, 30), 0.02, b), g.quat_from_euler(0, 0, 0.5)]
        place = np.r_[g.pixel_to_xyz((200, 120), 0.07, b), g.quat_from_euler(0.1, -0.2, 0.5 + np.pi / 2)]
        steps.append(Step(obs, obs, pick, place, "put the red block in the blue bowl"))
    return steps


def test_save_is_deterministic_and_loads_back(tmp_path):
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    save_episode(a, make_steps(), {"task": "t", "seed": 3})
    save_episode(b, make_steps(), {"task": "t", "seed": 3})
    assert hashlib.sha256(a.read_bytes()).digest() == hashlib.sha256(b.read_bytes()).digest()
    data = load_episode(a)
    assert data["pick_color"].shape == (2, *g.IMAGE_SHAPE, 3)
    assert list(tmp_path.iterdir()) == [a, b] or sorted(tmp_path.iterdir()) == [a, b]  # no temp files left


def test_sample_labels(tmp_path):
    path = tmp_path / "e.npz"
    save_episode(path, make_steps(1), {"task": "t"})
    s = step_to_sample(load_episode(path), 0)
    assert s["pick_img"].shape == (4, *g.IMAGE_SHAPE) and s["pick_img"].dtype == np.float32
    assert tuple(s["pick_px"]) == (40, 30) and tuple(s["place_px"]) == (200, 120)
    # the labels are R_place R_pick^-1: a model that picks with no yaw and places at
    # quat_from_euler(roll, pitch, yaw) leaves the object as the demonstration did
    labels = g.quat_to_matrix(g.quat_from_euler(float(s["place_roll"]), float(s["place_pitch"]), float(s["place_yaw"])))
    place = g.quat_to_matrix(g.quat_from_euler(0.1, -0.2, 0.5 + np.pi / 2))
    pick = g.quat_to_matrix(g.quat_from_euler(0, 0, 0.5))
    np.testing.assert_allclose(labels, place @ pick.T, atol=1e-5)
    # not the place's own roll and pitch with the yaw difference (right only without pick yaw or tilt)
    assert abs(float(s["place_roll"]) - 0.1) > 0.02 or abs(float(s["place_pitch"]) + 0.2) > 0.02
    assert s["place_z"] == pytest.approx(0.07, abs=1e-6)
    assert s["task"] == "t"


def test_sample_labels_of_an_untilted_place_are_the_yaw_difference(tmp_path):
    b = g.default_bounds((0.5, 0.0), z0=0.1)
    obs = Observation(color=np.zeros((*g.IMAGE_SHAPE, 3), np.uint8), height=np.zeros(g.IMAGE_SHAPE, np.float32), bounds=b)
    pick = np.r_[g.pixel_to_xyz((40, 30), 0.02, b), g.quat_from_euler(0, 0, 0.5)]
    place = np.r_[g.pixel_to_xyz((200, 120), 0.07, b), g.quat_from_euler(0, 0, 0.5 + np.pi / 2)]
    path = tmp_path / "e.npz"
    save_episode(path, [Step(obs, obs, pick, place, "x")], {"task": "t"})
    s = step_to_sample(load_episode(path), 0)
    assert s["place_yaw"] == pytest.approx(np.pi / 2, abs=1e-5)
    assert s["place_roll"] == pytest.approx(0.0, abs=1e-6) and s["place_pitch"] == pytest.approx(0.0, abs=1e-6)


def test_missing_corrupt_and_foreign_files(tmp_path):
    with pytest.raises(EpisodeFileError, match="does not exist"):
        load_episode(tmp_path / "nope.npz")
    path = tmp_path / "e.npz"
    save_episode(path, make_steps(1), {"task": "t"})
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(EpisodeFileError, match="corrupt or truncated") as info:
        load_episode(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(EpisodeFileError, match="not a lovmm episode"):
        load_episode(other)
