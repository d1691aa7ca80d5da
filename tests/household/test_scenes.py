"""Every registered household scene builds, exposes its workspaces and lets the robot observe them."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from lovmm.lang.vocabulary import WORKSPACE_NAMES
from lovmm.registry import SCENES, RegistryError
from lovmm.sim.scenes import HouseholdScene, SceneError, SceneLayout
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import World

ROBOT_RADIUS = 0.3


@pytest.fixture(params=SCENES.names())
def layout(request) -> SceneLayout:
    world = World(renderer="tiny")
    lay = SCENES.build(request.param, seed=3).load(world.cid)
    lay.world = world  # kept alive for the test
    yield lay
    world.close()


def test_ten_rooms_in_eight_scenes() -> None:
    names = SCENES.names()
    for expected in ("bedroom-a", "living-room-a", "guest-room", "laundry-bathroom", "office-room",
                     "living-room-b", "bedroom-b", "kitchen-living-room-c"):
        assert expected in names
    rooms = set()
    for n in names:
        c = p.connect(p.DIRECT)
        try:
            lay = SCENES.build(n).load(c)
            rooms |= {(n, r.name) for r in lay.rooms}
        finally:
            p.disconnect(c)
    assert len(rooms) >= 10


def test_layout_exposes_what_mapping_needs(layout: SceneLayout) -> None:
    cats = set(layout.categories.values())
    assert {"wall", "floor"} <= cats
    assert all(isinstance(b, int) for b in layout.categories)
    assert layout.floor_bounds.shape == (2, 2) and np.all(layout.floor_bounds[:, 1] > layout.floor_bounds[:, 0])
    assert set(layout.workspace_categories) <= cats
    assert layout.floor_ids and all(layout.categories[b] != "wall" for b in layout.floor_ids)
    for name, ws in layout.workspaces.items():
        assert name in WORKSPACE_NAMES, name
        assert ws.category == name  # the furniture carries the workspace phrase the parser outputs
        assert isinstance(ws.as_workspace(), Workspace)
        assert ws.bounds.shape == (3, 2)
        assert np.allclose(ws.bounds[:2, 1] - ws.bounds[:2, 0], (1.0, 0.5))


def test_workspace_region_lies_on_its_furniture(layout: SceneLayout) -> None:
    cid = layout.client
    for ws in layout.workspaces.values():
        # rays down through a grid of the region hit the carrying body at the surface height
        pts = [ws.to_world(np.array([x, y, 0.0])) for x in (-0.4, 0.0, 0.4) for y in (-0.2, 0.0, 0.2)]
        starts = [[q[0], q[1], q[2] + 0.5] for q in pts]
        ends = [[q[0], q[1], q[2] - 0.2] for q in pts]
        for hit in p.rayTestBatch(starts, ends, physicsClientId=cid):
            body, z = hit[0], hit[3][2]
            assert layout.categories.get(body) == ws.category, (ws.name, layout.categories.get(body))
            assert abs(z - ws.pose[2]) < 0.012, (ws.name, z, ws.pose[2])


def test_standing_pose_is_free_and_observes(layout: SceneLayout) -> None:
    cid = layout.client
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=ROBOT_RADIUS, height=0.5, physicsClientId=cid)
    probe = p.createMultiBody(0, col, basePosition=[0, 0, -5], physicsClientId=cid)
    for ws in layout.workspaces.values():
        assert ws.observed_from(ws.standing_pose)
        assert layout.observed_workspace(ws.standing_pose) is ws
        x, y, _ = ws.standing_pose
        p.resetBasePositionAndOrientation(probe, [x, y, 0.3], [0, 0, 0, 1], physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        touching = {c[2] for c in p.getContactPoints(bodyA=probe, physicsClientId=cid)}
        near = {c[2] for b in layout.obstacle_ids for c in p.getClosestPoints(probe, b, 0.0, physicsClientId=cid)}
        assert not (touching | near) & layout.obstacle_ids, (ws.name, [layout.categories[b] for b in near])
        # turned away, the robot does not observe it
        assert not ws.observed_from(np.array([x, y, ws.standing_pose[2] + np.pi]))


def test_the_canonical_view_is_the_workspace(layout: SceneLayout) -> None:
    """From the canonical standing pose the robot's calibrated view is the region in its own frame."""
    for ws in layout.workspaces.values():
        assert ws.view_coverage(ws.standing_pose) == 1.0
        obs, seg, frame = layout.world.render_view(ws.standing_pose)
        gt, gt_seg = layout.world.render_workspace(ws.as_workspace())
        assert np.allclose(frame.pose[:2], ws.pose[:2]) and np.allclose(np.abs(frame.pose[3:] @ ws.pose[3:]), 1.0)
        # the same pixels (tile seams on a pixel row may rasterise either way: the two cameras differ in depth range)
        assert (seg == gt_seg).mean() > 0.99 and (obs.color == gt.color).all(axis=2).mean() > 0.99, ws.name
        assert abs(frame.pose[2] - ws.pose[2]) < 0.01  # the surface height found in the depth
        # 20 cm back from the mark the view sees 60 % of the region; turned 15 degrees, less than all of it
        back = ws.standing_pose - np.array([0.2 * np.cos(ws.standing_pose[2]), 0.2 * np.sin(ws.standing_pose[2]), 0])
        assert ws.view_coverage(back) == pytest.approx(0.6, abs=0.03)
        assert 0.5 < ws.view_coverage(ws.standing_pose + np.array([0, 0, np.radians(15)])) < 0.95


def test_seen_scenes_are_flat_and_unseen_are_messy(layout: SceneLayout) -> None:
    world = layout.world
    for ws in layout.workspaces.values():
        obs, _seg = world.render_workspace(ws.as_workspace())
        assert obs.color.shape == (320, 160, 3)
        inner = obs.height[20:-20, 20:-20]
        colours = len(np.unique(obs.color[20:-20, 20:-20].reshape(-1, 3), axis=0))
        if layout.seen:  # clean and flat; a patterned carpet (tasks E-H) is flat but many-coloured
            assert float(inner.max()) < 0.01 and ws.surface == "flat", ws.name
            assert (colours > 4) == (ws.texture is not None), (ws.name, colours)
        else:
            assert ws.surface in ("textured", "uneven") and colours > 4, ws.name


def test_unknown_workspace_and_scene_fail_clearly() -> None:
    c = p.connect(p.DIRECT)
    try:
        lay = SCENES.build("bedroom-a").load(c)
        with pytest.raises(SceneError, match="bedroom sofa"):
            lay.workspace("kitchen sink")
    finally:
        p.disconnect(c)
    with pytest.raises(RegistryError, match="known scenes: .*bedroom-a"):
        SCENES.build("castle")


def test_a_user_can_register_a_home() -> None:
    from lovmm.sim.scenes import furniture as f

    class Studio(HouseholdScene):
        def furnish(self, b) -> None:
            b.room("studio", ((0.0, 3.0), (0.0, 3.0)), (0.7, 0.7, 0.7, 1.0), doors={"south": [1.5]})
            f.sofa(b, "bedroom sofa", (1.5, 2.54), 0.0, (0.5, 0.5, 0.8, 1.0), workspace="bedroom sofa", room="studio")

    SCENES.add("test-studio", Studio)
    try:
        c = p.connect(p.DIRECT)
        lay = SCENES.build("test-studio").load(c)
        p.disconnect(c)
        assert lay.name == "test-studio" and lay.workspace_names == ("bedroom sofa",)
    finally:
        SCENES._items.pop("test-studio", None)
