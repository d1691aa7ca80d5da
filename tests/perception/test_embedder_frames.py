"""Training frames of the pixel embedder: seen scenes only, generic labels, the network's inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lovmm.mapping.camera import PinholeCamera, camera_pose, render_frame
from lovmm.mapping.vocabulary import load_vocabulary
from lovmm.perception.data import PerceptionDataError, render_frames, seen_tasks
from lovmm.perception.model import IN_CHANNELS, frame_inputs


def test_unseen_tasks_are_refused_with_one_line():
    with pytest.raises(PerceptionDataError, match="seen scenes only .* task I in the unseen scene guest-room") as info:
        render_frames(["guestroom-bed-table-organize-bottles"], seeds=[0], frames_per_episode=1)
    assert "\n" not in str(info.value)
    with pytest.raises(PerceptionDataError, match="unknown OVMM task"):
        render_frames(["no-such-task"], seeds=[0], frames_per_episode=1)
    assert {t[:7] for t in seen_tasks()} == {"bedroom", "livingr"}


def test_frames_carry_generic_labels_and_extra_furniture_adds_categories():
    v = load_vocabulary()
    plain = render_frames(["bedroom-sofa-pack-boxes"], seeds=[0], frames_per_episode=6, recolor=0.0)
    assert plain.rgb.shape == (6, 120, 160, 3) and plain.labels.shape == (6, 120, 160)
    assert set(plain.scenes) == {"bedroom-a"} and plain.names == v.names
    counts = plain.label_counts()
    present = {v.names[i] for i in np.nonzero(counts)[0]}
    assert {"floor", "wall"} <= present and present & {"sofa", "chair", "bed", "wardrobe"}
    assert not present & {"bedroom sofa", "bedroom chair"}  # never the workspace phrase itself
    furnished = render_frames(["bedroom-sofa-pack-boxes"], seeds=[0], frames_per_episode=6, recolor=0.0,
                              extra_furniture=4)
    more = {v.names[i] for i in np.nonzero(furnished.label_counts())[0]}
    assert more - {"sofa", "chair", "bed", "wardrobe", "floor", "wall", "box", "block", "other"}
    again = render_frames(["bedroom-sofa-pack-boxes"], seeds=[0], frames_per_episode=6, recolor=0.0,
                          extra_furniture=4)
    np.testing.assert_array_equal(again.labels, furnished.labels)  # a function of the seeds


def test_frame_inputs_measure_height_and_horizontal_surfaces():
    import pybullet as p

    from lovmm.mapping import build_test_room

    room = build_test_room()
    cam = PinholeCamera()
    # looking down at the floor in front of the sofa, then along the floor at the partition
    fr = render_frame(room.client, camera_pose(np.array([1.0, 1.5, 1.0]), 0.0, math.radians(60)), cam)
    x = frame_inputs(fr.rgb, fr.depth, fr.pose, cam.intrinsics)
    assert x.shape == (IN_CHANNELS, 60, 80) and x.dtype == np.float32
    floor = (x[3] < 0.02) & (x[6] > 0.99)
    assert floor.mean() > 0.3 and np.median(x[5][floor]) > 0.95  # the floor: height 0, normal up
    assert np.median(x[4][floor]) < 0.4  # the low-height channel: the floor is near its bottom
    fr = render_frame(room.client, camera_pose(np.array([1.0, 1.2, 1.0]), 0.0, 0.0), cam)
    x = frame_inputs(fr.rgb, fr.depth, fr.pose, cam.intrinsics)
    p.disconnect(room.client)
    centre = x[:, 25:35, 35:45]  # the partition ahead at camera height: a wall, ~1 m up
    assert np.median(centre[5]) < 0.1 and 0.5 < np.median(centre[3]) < 1.5 and np.median(centre[4]) == 1.0
