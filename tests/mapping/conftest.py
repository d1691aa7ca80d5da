"""Fixtures: the mapping test room in its own PyBullet client and a map built from it once."""

from __future__ import annotations

import pybullet as p
import pytest
import torch

from lovmm.mapping import build_map, build_test_room


@pytest.fixture(scope="session", autouse=True)
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture(scope="session")
def room():
    scene = build_test_room()
    yield scene
    p.disconnect(scene.client)


@pytest.fixture(scope="session")
def room_map(room):
    return build_map(room, spacing=0.7, scene_name="test-room")
