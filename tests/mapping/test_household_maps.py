"""Oracle maps of the household scenes: every workspace name is localised and its standing pose observes it.

The ``semantic`` (ground-truth segmentation) embedder, so this checks the free-text query
(generic labels, the vocabulary, rooms, places and fixtures), not perception; the learned
embedder's rates are ``lovmm.eval.studies.localisation``'s. One scene runs by default; all of them
with ``-m slow``. The check is the scene's own ``observed_from`` (all region corners within
reach, the centre in the field of view), and that the standing pose aims the robot's calibrated
view at the region, so that view holds at least 85 % of it (a 5 cm map cell off costs 5-10 %).
"""

from __future__ import annotations

import pybullet as p
import pytest

from lovmm.registry import SCENES

try:
    ALL_SCENES = SCENES.names()
except ImportError:  # the scenes package is not importable in this checkout
    ALL_SCENES = []
DEFAULT_SCENE = "bedroom-a"
PARAMS = [pytest.param(s, marks=() if s == DEFAULT_SCENE else pytest.mark.slow) for s in ALL_SCENES]


@pytest.mark.skipif(not ALL_SCENES, reason="no household scenes registered")
@pytest.mark.parametrize("scene_name", PARAMS)
def test_every_workspace_is_localised(scene_name):
    from lovmm.mapping import build_map, localize

    client = p.connect(p.DIRECT)
    try:
        layout = SCENES.build(scene_name, seed=0).load(client)
        grid = build_map(layout, embedder="semantic", scene_name=scene_name)
        for ws in layout.workspaces.values():
            q = localize(grid, ws.name)
            assert ws.observed_from(q.standing_xy_yaw), (ws.name, q.standing_xy_yaw, ws.standing_pose)
            # the pose aims the calibrated view at the region: within a map cell or so of the canonical view
            assert q.aimed, ws.name
            assert ws.view_coverage(q.standing_xy_yaw) >= 0.85, (ws.name, q.standing_xy_yaw, ws.standing_pose)
    finally:
        p.disconnect(client)
