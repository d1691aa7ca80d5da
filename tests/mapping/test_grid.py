"""The map file: exact round trip, atomic write, compact size, clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm.core.grid import GridMap, MapFileError


def test_round_trip_is_exact(room_map, tmp_path):
    path = room_map.save(tmp_path / "m.npz")
    back = GridMap.load(path)
    assert back.equals(room_map)
    assert back.embeddings.dtype == np.float16
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]  # no temp file left behind
    # saving the loaded map again gives the same content
    again = GridMap.load(back.save(tmp_path / "m2.npz"))
    assert again.equals(room_map)


def test_map_is_much_smaller_than_dense_float32(room_map, tmp_path):
    size = room_map.save(tmp_path / "m.npz").stat().st_size
    assert size * 10 <= room_map.dense_float32_bytes()


def test_file_holds_no_pickles(room_map, tmp_path):
    path = room_map.save(tmp_path / "m.npz")
    with np.load(path, allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)


def test_missing_and_bad_files(tmp_path):
    with pytest.raises(MapFileError, match="does not exist"):
        GridMap.load(tmp_path / "none.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(3))
    with pytest.raises(MapFileError, match="cannot read|not a lovmm"):
        GridMap.load(bad)
    with pytest.raises(MapFileError, match=r"\.npz"):
        GridMap(origin=np.zeros(2), cell_size=0.1, shape=(1, 1), observed=np.zeros(0, np.int64),
                embeddings=np.zeros((0, 2), np.float16), obstacle=np.zeros((1, 1), bool), floor=np.zeros((1, 1), bool),
                color=np.zeros((1, 1, 3), np.uint8), height=np.zeros((1, 1), np.float32)).save(tmp_path / "m.png")


def test_blocked_inflates_by_radius():
    shape = (21, 21)
    obstacle = np.zeros(shape, bool)
    obstacle[10, 10] = True
    grid = GridMap(origin=np.zeros(2), cell_size=0.05, shape=shape, observed=np.zeros(0, np.int64),
                   embeddings=np.zeros((0, 2), np.float16), obstacle=obstacle, floor=np.ones(shape, bool),
                   color=np.zeros((*shape, 3), np.uint8), height=np.zeros(shape, np.float32))
    blocked = grid.blocked(0.2)
    assert blocked[10, 14] and blocked[14, 10] and not blocked[10, 15]
    assert not blocked[13, 13]  # 0.21 m away diagonally
    assert grid.blocked(0.0).sum() == 1
    # unknown cells are blocked unless told otherwise
    grid.floor[0, 0] = False
    assert grid.blocked(0.0)[0, 0] and not grid.blocked(0.0, unknown_is_blocked=False)[0, 0]


def test_world_cell_conversions(room_map):
    cell = room_map.world_to_cell((1.03, 2.51))
    assert cell == (20, 50)
    np.testing.assert_allclose(room_map.cell_to_world(cell), [1.025, 2.525])
