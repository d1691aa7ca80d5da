"""Queries find the named object's region and a free standing pose facing it."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from lovmm.mapping.query import QueryError, localize, referent_category


@pytest.mark.parametrize("phrase,name", [("sofa", "sofa"), ("table", "table"), ("the couch", "sofa")])
def test_query_finds_the_object_and_a_standing_pose(room, room_map, phrase, name):
    (uid,) = room.bodies_of(name)
    lo, hi = (np.array(v) for v in p.getAABB(uid, physicsClientId=room.client))
    q = localize(room_map, phrase, start_xy=(1.2, 1.5))
    assert q.referent == name
    np.testing.assert_allclose(q.center[:2], (lo[:2] + hi[:2]) / 2, atol=0.1)
    assert abs(q.center[2] - hi[2]) < 0.05
    # the region covers the object's footprint and little else
    rows, cols = np.nonzero(q.mask)
    xy = room_map.cell_to_world(np.stack([rows, cols], axis=1))
    inside = np.all((xy >= lo[:2] - 0.06) & (xy <= hi[:2] + 0.06), axis=1)
    assert inside.mean() > 0.95
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    assert q.n_cells * room_map.cell_size**2 > 0.7 * area
    # standing pose: free for the robot, at the standoff, facing the centre
    x, y, yaw = q.standing_xy_yaw
    assert not room_map.blocked(0.3)[room_map.world_to_cell((x, y))]
    gap = max(lo[0] - x, x - hi[0], lo[1] - y, y - hi[1])
    assert 0.3 <= gap <= 0.9
    bearing = math.atan2(q.center[1] - y, q.center[0] - x)
    assert abs(math.remainder(bearing - yaw, 2 * math.pi)) < 1e-6
    np.testing.assert_allclose(q.standing_pose[:3], [x, y, 0.0])
    assert q.score > 0.5 and q.labels[0] == phrase


def test_standing_pose_is_reachable_from_the_start(room_map):
    q = localize(room_map, "table", start_xy=(1.0, 0.7))
    assert q.standing_xy_yaw[0] > 2.1  # beyond the partition, on the table's side


def test_phrase_not_in_the_scene_is_an_error(room_map):
    with pytest.raises(QueryError, match="refrigerator"):
        localize(room_map, "refrigerator")
    with pytest.raises(QueryError, match="empty"):
        localize(room_map, "   ")


def test_referent_rules():
    cats = ["sofa", "bedroom chair", "floor", "wall"]
    assert referent_category("bedroom sofa", cats) == "sofa"
    assert referent_category("Bedroom  Chair", cats) == "bedroom chair"
    assert referent_category("kitchen", cats) is None
