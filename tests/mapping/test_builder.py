"""Frames back-project to the right places; the layers show the room; both accumulators agree."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from lovmm.mapping.builder import MapBuilder, MapBuildError, build_map
from lovmm.mapping.camera import PinholeCamera, backproject, camera_pose, render_frame
from lovmm.mapping.embedders import PixelEmbedding
from lovmm.registry import MAP_EMBEDDERS


def body_aabb(room, name):
    (uid,) = room.bodies_of(name)
    return [np.array(v) for v in p.getAABB(uid, physicsClientId=room.client)]


def test_backprojected_points_lie_on_the_surfaces(room):
    cam = PinholeCamera()
    frame = render_frame(room.client, camera_pose(np.array([1.2, 0.7, 1.0]), math.pi, math.radians(30)), cam)
    pts, flat = backproject(frame)
    seg = frame.segmentation.reshape(-1)[flat]
    floor = pts[seg == room.floor_ids[0]]
    assert len(floor) > 100 and np.abs(floor[:, 2]).max() < 0.03
    lo, hi = body_aabb(room, "sofa")
    (sofa_uid,) = room.bodies_of("sofa")
    sofa = pts[seg == sofa_uid]
    assert len(sofa) > 100
    assert np.all(sofa >= lo - 0.03) and np.all(sofa <= hi + 0.03)


def test_layers_show_the_room(room, room_map):
    m = room_map
    # the partition (x = 2.0, y in [0, 1.8]) is an obstacle, open floor in front of it is not
    assert m.obstacle[m.world_to_cell((2.0, 0.9))]
    assert not m.obstacle[m.world_to_cell((1.2, 1.5))] and m.floor[m.world_to_cell((1.2, 1.5))]
    # the sofa top is 0.44 m high and drawn in its colour
    c = m.world_to_cell((0.35, 0.7))
    assert abs(float(m.height[c]) - 0.44) < 0.03
    np.testing.assert_allclose(m.color[c], [140, 69, 51], atol=25)
    assert m.meta["n_frames"] > 0 and m.meta["embedder"]["name"] == "semantic"
    assert len(m.observed) > 0.8 * m.shape[0] * m.shape[1]


def test_dense_and_code_accumulators_agree(room):
    """Features given as dense per-pixel vectors give the same running means as category codes."""
    emb = MAP_EMBEDDERS.build("semantic")
    emb.prepare(room.categories)
    cam = PinholeCamera(80, 60)
    poses = [camera_pose(np.array([1.2, y, 1.0]), yaw, math.radians(30)) for y, yaw in ((0.7, math.pi), (2.0, 0.0))]
    by_codes = MapBuilder(room.floor_bounds, emb, cell_size=0.1)
    by_dense = MapBuilder(room.floor_bounds, emb, cell_size=0.1)
    for pose in poses:
        frame = render_frame(room.client, pose, cam)
        codes = emb.embed(frame)
        dense = np.where(codes.codes[..., None] >= 0, codes.codebook[np.maximum(codes.codes, 0)], 0.0)
        by_codes.add_frame(frame, codes)
        by_dense.add_frame(frame, PixelEmbedding(dense=dense.astype(np.float32)))
    a, b = by_codes.finalize(), by_dense.finalize()
    assert np.array_equal(a.observed, b.observed)
    np.testing.assert_allclose(a.embeddings.astype(np.float32), b.embeddings.astype(np.float32), atol=2e-3)
    assert np.array_equal(a.obstacle, b.obstacle) and np.array_equal(a.color, b.color)


def test_running_mean_of_mixed_cells(room):
    """A cell seen as 3 sofa points and 1 floor point holds (3 e_sofa + e_floor) / 4."""
    emb = MAP_EMBEDDERS.build("semantic")
    emb.prepare(room.categories)
    builder = MapBuilder(room.floor_bounds, emb, cell_size=0.5)
    k = len(emb.names)
    sofa, floor = emb.names.index("sofa"), emb.names.index("floor")
    builder._add_codes(np.array([0, 0, 0, 0]), np.array([sofa, sofa, sofa, floor]), emb.codebook)
    m = builder.finalize()
    expected = (3 * emb.codebook[sofa] + emb.codebook[floor]) / 4
    np.testing.assert_allclose(m.embeddings[0].astype(np.float32), expected, atol=2e-3)
    assert k == emb.codebook.shape[0]


def test_bad_parameters(room):
    emb = MAP_EMBEDDERS.build("semantic")
    with pytest.raises(MapBuildError, match="cell size"):
        MapBuilder(room.floor_bounds, emb, cell_size=0.0)
    with pytest.raises(MapBuildError, match="no camera poses"):
        build_map(room, camera_poses=[])


def test_map_from_a_given_path(room):
    """A caller's path (x, y) gives camera poses looking along it; the map sees what is ahead."""
    from lovmm.mapping.camera import poses_along_path

    path = np.array([[1.2, 2.6], [0.8, 2.0], [0.9, 1.4]])  # driving toward the sofa (x ~ 0.35, y ~ 0.7)
    poses = poses_along_path(path, n_yaws=1)
    assert len(poses) == 3
    fwd = np.asarray(p.getMatrixFromQuaternion(poses[0][3:].tolist())).reshape(3, 3)[:, 2]
    d = (path[1] - path[0]) / np.linalg.norm(path[1] - path[0])
    np.testing.assert_allclose(fwd[:2] / np.linalg.norm(fwd[:2]), d, atol=1e-6)
    grid = build_map(room, camera_poses=poses, cell_size=0.1)
    assert grid.meta["n_frames"] == 3
    assert grid.observed_mask[grid.world_to_cell((0.4, 0.9))]  # the sofa, ahead of the path
    assert not grid.observed_mask[grid.world_to_cell((3.5, 2.5))]  # behind the partition, never looked at
    with pytest.raises(ValueError, match="camera path"):
        poses_along_path(np.zeros((0, 2)))


def test_clip_dense_map_builds_and_round_trips(room, tmp_path):
    """The dense-feature path end to end with the clip-dense embedder (random weights, tiny input)."""
    from lovmm.core.grid import GridMap
    from lovmm.mapping.query import embedder_from_map

    spec = {"name": "clip-dense", "pretrained": None, "input_size": (64, 64)}
    poses = [camera_pose(np.array([1.2, 1.5, 1.0]), yaw, math.radians(30)) for yaw in (0.0, math.pi)]
    grid = build_map(room, embedder=spec, camera_poses=poses, cell_size=0.1, camera=PinholeCamera(40, 30))
    assert grid.dim == 1024 and len(grid.observed) > 50
    assert np.isfinite(grid.embeddings.astype(np.float32)).all()
    back = GridMap.load(grid.save(tmp_path / "clip.npz"))
    assert back.equals(grid) and back.meta["embedder"]["name"] == "clip-dense"
    text = embedder_from_map(back).embed_text(["sofa"])
    assert text.shape == (1, grid.dim)
