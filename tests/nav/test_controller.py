"""The base drives around an obstacle without touching it, stops at the goal, and refuses bad goals."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from lovmm.mapping.query import localize
from lovmm.nav import NoPathError, navigate, plan_path
from lovmm.sim.drive import BaseController


def independent_collision(room, x, y, radius=0.3, height=1.0):
    """Bodies a cylinder at (x, y) touches, checked with a fresh body (not the controller's)."""
    shape = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=room.client)
    body = p.createMultiBody(0, shape, -1, [x, y, 0.02 + height / 2], physicsClientId=room.client)
    try:
        return [b for b in room.categories if b not in room.floor_ids
                and p.getClosestPoints(body, b, 0.0, physicsClientId=room.client)]
    finally:
        p.removeBody(body, physicsClientId=room.client)


def test_drives_around_the_partition_to_the_table(nav_room, nav_map):
    start = (1.0, 0.7, 0.0)
    goal = localize(nav_map, "table", start_xy=start[:2]).standing_xy_yaw
    moved = []
    ctl = BaseController(nav_room.client, start, ignore=nav_room.floor_ids, categories=nav_room.categories,
                         footprint=0.3, set_base_pose=moved.append)
    result = navigate(ctl, nav_map, goal, planner="astar")
    assert result.ok, result.reason
    np.testing.assert_allclose(result.final[:2], goal[:2], atol=0.011)
    assert abs(math.remainder(result.final[2] - goal[2], 2 * math.pi)) < 2e-3
    # it went around the partition (which spans y in [0, 1.8] at x = 2), so through y > 1.8
    crossing = result.trajectory[np.abs(result.trajectory[:, 0] - 2.0) < 0.05]
    assert len(crossing) and crossing[:, 1].min() > 1.8
    for x, y, _ in result.trajectory[::5]:
        assert not independent_collision(nav_room, x, y)
    assert len(moved) == len(result.trajectory) - 1 and moved[-1].shape == (7,)
    straight = math.hypot(goal[0] - start[0], goal[1] - start[1])
    assert straight < result.distance < 3 * straight
    assert p.getNumBodies(physicsClientId=nav_room.client) == len(nav_room.categories)  # footprint removed


def test_stops_before_an_obstacle_in_the_way(nav_room):
    ctl = BaseController(nav_room.client, (1.0, 0.7, 0.0), ignore=nav_room.floor_ids, categories=nav_room.categories,
                         footprint=0.3)
    result = ctl.follow(np.array([[3.0, 0.7]]))
    assert not result.ok and "partition" in result.reason and result.collided_with
    assert 1.55 < result.final[0] < 1.7  # the footprint (0.3 m) stopped just short of x = 1.96
    assert not independent_collision(nav_room, *result.final[:2])


@pytest.mark.parametrize("planner", ["astar", "theta-star"])
def test_unreachable_goal_is_reported(nav_room, nav_map, planner):
    ctl = BaseController(nav_room.client, (1.0, 0.7, 0.0), ignore=nav_room.floor_ids)
    result = navigate(ctl, nav_map, (0.35, 0.7, 0.0), planner=planner)  # inside the sofa
    assert not result.ok and "no path" in result.reason and "goal" in result.reason
    assert result.distance == 0.0
    with pytest.raises(NoPathError, match="outside the map"):
        plan_path(nav_map, (1.0, 0.7), (9.0, 9.0))


def test_start_inside_the_margin_is_snapped(nav_map):
    path = plan_path(nav_map, (1.0, 0.2), (1.2, 2.5))  # 0.2 m from the wall: inside the 0.36 m margin
    assert np.allclose(path[0], (1.0, 0.2)) and np.allclose(path[-1], (1.2, 2.5))
    blocked = nav_map.blocked(0.36)
    assert all(not blocked[nav_map.world_to_cell(q)] for q in path[1:])


def test_box_footprint_and_pose_start(nav_room):
    """A (7,) start pose and the default box footprint (the simulated base) turning near a wall."""
    from lovmm.geometry import planar_pose

    start = planar_pose(1.0, 0.3, 0.0)  # 0.3 m from the wall at y = 0
    ctl = BaseController(nav_room.client, start, ignore=nav_room.floor_ids, categories=nav_room.categories)
    assert ctl.yaw == pytest.approx(0.0)
    turned = ctl.follow(np.zeros((0, 2)), final_yaw=math.pi / 2)  # the long side swings toward the wall
    assert not turned.ok and "wall" in turned.reason
    assert 0.0 < turned.final[2] < math.pi / 2
