"""Every registered tabletop task resets, observes, speaks and is solved by its oracle."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm import geometry
from lovmm.sim.demos import generate_episode, split_seed
from lovmm.sim.env import TabletopEnv, tabletop_task_names
from lovmm.task_table import TASK_TABLE

TASK_NAMES = tabletop_task_names()


def test_the_paper_tabletop_tasks_are_registered():
    assert {t.tabletop for t in TASK_TABLE} <= set(TASK_NAMES)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_reset_and_observe(task):
    with TabletopEnv(task, "train", split_seed("train", 0)) as env:
        env.reset()
        assert env.lang and isinstance(env.lang, str)
        assert env.max_steps >= 1 and not env.done and 0.0 <= env.tsr < 1.0
        for role in ("pick", "place"):
            obs = env.observe(role)
            assert obs.color.shape == (*geometry.IMAGE_SHAPE, 3) and obs.color.dtype == np.uint8
            assert obs.height.shape == geometry.IMAGE_SHAPE and obs.height.dtype == np.float32
            assert 0.0 <= obs.height.min() and obs.height.max() <= geometry.HEIGHT_RANGE
            assert obs.height.max() > 0.005, "objects must show in the heightmap"
            seg = env.segmentation(role)
            assert seg.shape == geometry.IMAGE_SHAPE and len(np.unique(seg)) >= 2


@pytest.mark.parametrize("task", TASK_NAMES)
def test_oracle_solves(task):
    for i in range(2):
        ep = generate_episode(task, "test", split_seed("test", i))
        assert ep is not None, f"oracle failed on {task} test seed {split_seed('test', i)}"
        steps, meta = ep
        assert meta["tsr"] == pytest.approx(1.0) and meta["task"] == task and meta["lang"]
        for s in steps:
            assert geometry.in_image(geometry.xyz_to_pixel(s.pick_pose[:3], s.pick_obs.bounds))
            assert geometry.in_image(geometry.xyz_to_pixel(s.place_pose[:3], s.place_obs.bounds))


@pytest.mark.parametrize("task", [t.tabletop for t in TASK_TABLE if t.six_dof])
def test_6dof_places_need_roll_pitch_and_height(task):
    tilts, heights = [], []
    for i in range(2):
        steps, _ = generate_episode(task, "train", split_seed("train", i))
        for s in steps:
            rpy = geometry.euler_from_quat(s.place_pose[3:])
            tilts.append(max(abs(rpy[0]), abs(rpy[1])))
            heights.append(s.place_pose[2] - s.place_obs.bounds[2, 0])
    assert max(tilts) > 0.05 and max(tilts) <= np.pi / 4 + 0.2
    assert max(heights) > 0.03


@pytest.mark.slow
@pytest.mark.timeout(3600)
@pytest.mark.parametrize("task", TASK_NAMES)
def test_oracle_success_rate_50_seeds(task):
    ok = sum(generate_episode(task, "test", split_seed("test", i)) is not None for i in range(50))
    assert ok / 50 >= 0.99, f"{task}: oracle solved {ok}/50 test seeds"
