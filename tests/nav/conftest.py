"""Fixtures: the mapping test room and its map, for planning and driving tests."""

from __future__ import annotations

import pybullet as p
import pytest

from lovmm.mapping import build_map, build_test_room


@pytest.fixture(scope="session")
def nav_room():
    scene = build_test_room()
    yield scene
    p.disconnect(scene.client)


@pytest.fixture(scope="session")
def nav_map(nav_room):
    return build_map(nav_room, spacing=0.7, scene_name="test-room")
