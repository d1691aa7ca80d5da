"""The map's own rooms: free space cut at doorways and narrow passages, named by their furniture, used by queries."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lovmm.core.grid import GridMap
from lovmm.mapping import build_map
from lovmm.mapping.builder import MapBuildError
from lovmm.mapping.query import localize, map_rooms
from lovmm.mapping.rooms import (
    doorways,
    find_rooms,
    load_room_vocabulary,
    room_scores,
    room_type,
    rooms_of_map,
    segment_rooms,
)
from lovmm.mapping.text import encode_texts
from lovmm.mapping.vocabulary import load_vocabulary

CELL = 0.05


def _map(size: tuple[float, float], walls, things, meta=None) -> GridMap:
    """A synthetic map ``size`` metres, outer walls at its edge; ``walls``: (x0, x1, y0, y1) boxes;
    ``things``: (label, x0, x1, y0, y1, obstacle). Cells carry the semantic (text) embedding of their label."""
    shape = (round(size[0] / CELL), round(size[1] / CELL))
    xs, ys = (np.arange(shape[0]) + 0.5) * CELL, (np.arange(shape[1]) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    names = ["floor", "wall"] + sorted({t[0] for t in things})
    label = np.zeros(shape, dtype=np.int64)
    obstacle = np.zeros(shape, dtype=bool)
    wall = (X < 0.1) | (X > size[0] - 0.1) | (Y < 0.1) | (Y > size[1] - 0.1)
    for x0, x1, y0, y1 in walls:
        wall |= (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
    for name, x0, x1, y0, y1, obst in things:
        m = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
        label[m], obstacle[m] = names.index(name), obst
    label[wall], obstacle[wall] = 1, True
    text = encode_texts(names).astype(np.float16)
    return GridMap(origin=np.zeros(2), cell_size=CELL, shape=shape, observed=np.arange(label.size),
                   embeddings=text[label.reshape(-1)], obstacle=obstacle, floor=~obstacle,
                   color=np.zeros((*shape, 3), dtype=np.uint8), height=np.where(obstacle, 0.8, 0.0).astype(np.float32),
                   meta={"embedder": {"name": "semantic"}, **(meta or {})})


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def _xmask(grid: GridMap, x0: float, x1: float) -> np.ndarray:
    xs = (np.arange(grid.shape[0]) + 0.5) * CELL
    return np.broadcast_to(((xs >= x0) & (xs < x1))[:, None], grid.shape)


# a bedroom (x < 4) and a living room (x > 4.1) joined by a 1 m doorway in the wall between them
DOOR_WALL = [(4.0, 4.1, 0.0, 1.5), (4.0, 4.1, 2.5, 4.0)]
TWO_ROOMS = [
    ("bed", 0.5, 2.5, 2.6, 3.8, True),
    ("rug", 1.0, 2.0, 1.0, 1.8, False),  # the bedroom's rug, the smaller one
    ("sofa", 5.0, 6.5, 3.1, 3.9, True),
    ("rug", 4.8, 7.2, 0.6, 2.4, False),
]


@pytest.fixture(scope="module")
def two_rooms() -> GridMap:
    return _map((8.0, 4.0), DOOR_WALL, TWO_ROOMS)


def test_two_rooms_joined_by_a_doorway_are_two_rooms(two_rooms):
    labels = segment_rooms(two_rooms)
    assert labels.max() == 2
    left, right = _xmask(two_rooms, 0.0, 4.05), _xmask(two_rooms, 4.05, 8.0)
    ious = sorted(max(_iou(labels == k, t) for k in (1, 2)) for t in (left, right))
    assert ious[0] >= 0.95
    door = doorways(two_rooms)
    rr, _ = np.nonzero(door)
    assert door.any() and np.all(np.abs((rr + 0.5) * CELL - 4.05) < 0.1)  # the doorway, nothing in the rooms
    assert np.array_equal(labels, segment_rooms(two_rooms))  # deterministic


def test_a_strip_behind_a_door_narrower_than_the_door_is_a_room():
    # a balcony 1.1 m deep behind a 1.3 m door: its clearance never exceeds the doorway's
    grid = _map((6.3, 4.0), [(5.0, 5.1, 0.0, 1.35), (5.0, 5.1, 2.65, 4.0)], [("sofa", 1.0, 2.5, 3.1, 3.9, True)])
    labels = segment_rooms(grid)
    assert labels.max() == 2
    strip = _xmask(grid, 5.05, 6.3)
    assert max(_iou(labels == k, strip) for k in (1, 2)) >= 0.9


def test_a_narrow_passage_between_thick_blocks_splits_but_furniture_does_not():
    # two 4 m halls joined by a 1 m gap through a 1 m thick block: no thin wall, a narrow passage
    halls = _map((9.0, 4.0), [(4.0, 5.0, 0.0, 1.5), (4.0, 5.0, 2.5, 4.0)], [])
    labels = segment_rooms(halls)
    assert labels.max() == 2
    left, right = _xmask(halls, 0.0, 4.5), _xmask(halls, 4.5, 9.0)
    assert min(max(_iou(labels == k, t) for k in (1, 2)) for t in (left, right)) >= 0.9
    # one room with a table in its middle and a sofa by the wall stays one room
    room = _map((5.0, 4.5), [], [("table", 2.0, 3.2, 1.8, 2.6, True), ("sofa", 1.5, 3.0, 3.6, 4.4, True)])
    assert segment_rooms(room).max() == 1


@pytest.mark.parametrize("furniture,expected", [
    ([("bed", 0.5, 2.5, 2.0, 3.4, True), ("dresser", 3.0, 3.8, 0.2, 0.7, True)], "bedroom"),
    ([("table", 0.5, 2.1, 2.8, 3.6, True), ("bookshelf", 3.3, 3.8, 1.0, 2.0, True)], "office"),
    ([("washing machine", 0.3, 0.9, 3.1, 3.7, True), ("dryer", 1.0, 1.6, 3.1, 3.7, True)], "laundry room"),
    ([("sink", 3.2, 3.7, 1.5, 2.4, True), ("toilet", 0.3, 0.8, 0.3, 0.9, True)], "bathroom"),
    ([("sofa", 0.8, 2.3, 2.9, 3.7, True), ("tv stand", 0.9, 2.3, 0.2, 0.6, True)], "living room"),
])
def test_a_room_is_named_by_its_furniture(furniture, expected):
    rooms = find_rooms(_map((4.0, 4.0), [], furniture))
    assert [r.type for r in rooms] == [expected] and rooms[0].name == expected
    assert rooms[0].scores[expected] == max(rooms[0].scores.values())


def test_rooms_of_the_two_room_map_are_named_and_queries_use_them(two_rooms):
    rooms = map_rooms(two_rooms)
    assert sorted(rooms) == ["bedroom", "living room"]
    assert rooms["bedroom"].evidence.get("bed", 0) > 1.5 and "sofa" not in rooms["bedroom"].evidence
    # "guest room" means a bedroom: the bedroom's rug, though the living room's is larger
    q = localize(two_rooms, "the rug in the guest room")
    assert q.room_matches == ["bedroom"]
    np.testing.assert_allclose(q.center[:2], [1.5, 1.4], atol=0.1)
    q = localize(two_rooms, "the rug in the lounge")
    assert q.room_matches == ["living room"] and q.center[0] > 4.1
    q = localize(two_rooms, "the rug")  # no room: the largest
    assert q.room_matches == [] and q.center[0] > 4.1


def test_a_floor_plan_is_used_only_when_labelled_the_oracle():
    # a (wrong) floor plan calling the right half the guest room
    plan = [{"name": "guest room", "extent": [[4.1, 8.0], [0.0, 4.0]]}]
    unlabelled = _map((8.0, 4.0), DOOR_WALL, TWO_ROOMS, {"rooms": plan})
    q = localize(unlabelled, "the rug in the guest room")  # the map's own rooms: the bed's room
    assert q.center[0] < 4.0 and q.room_matches == ["bedroom"]
    oracle = _map((8.0, 4.0), DOOR_WALL, TWO_ROOMS, {"rooms": plan, "rooms_source": "floor-plan"})
    q = localize(oracle, "the rug in the guest room")
    assert q.center[0] > 4.1 and q.room_matches == ["guest room"]
    assert [r.source for r in rooms_of_map(oracle)] == ["floor-plan"]


def test_room_words_mean_room_types():
    assert room_type("guest room") == room_type("master bedroom") == room_type("spare room") == "bedroom"
    assert room_type("study") == room_type("office room") == room_type("Home Office") == "office"
    assert room_type("lounge") == "living room" and room_type("washroom") == "bathroom"
    assert room_type("bedroom 2") == "bedroom"  # a numbered map room
    assert room_type("attic") is None and room_type(None) is None
    from lovmm.lang.vocabulary import ROOM_SYNONYMS

    untyped = sorted({c for c in ROOM_SYNONYMS.values() if room_type(c) is None})
    assert not untyped, f"canonical rooms of lovmm.lang.vocabulary without a room type: {untyped}"


def test_the_room_vocabulary_names_household_categories():
    rv, hv = load_room_vocabulary(), load_vocabulary()
    for t in rv.types:
        assert set(rv.indicators[t]) <= set(hv.categories), t
    assert set(rv.footprints) <= set(hv.categories)
    # a few stray cells say nothing; a whole bed says bedroom
    assert room_scores({"bed": 0.02})["bedroom"] == 0.0
    assert room_scores({"bed": 2.5})["bedroom"] == pytest.approx(1.0)


def test_build_map_finds_rooms_and_labels_the_floor_plan_oracle(room, room_map, tmp_path, monkeypatch):
    assert room_map.meta["rooms_source"] == "map" and room_map.meta["rooms_oracle"] is False
    assert room_map.meta["rooms"] and all("cells" in r and "type" in r for r in room_map.meta["rooms"])
    back = GridMap.load(room_map.save(tmp_path / "m.npz"))  # stored rooms round-trip
    assert back.equals(room_map)
    for a, b in zip(rooms_of_map(back), rooms_of_map(room_map)):
        assert a.name == b.name and np.array_equal(a.mask, b.mask)
    planned = dataclasses.replace(room, rooms=(("living room", np.array([[0.0, 4.0], [0.0, 3.0]])),))
    grid = build_map(planned, rooms="floor-plan", spacing=1.5, n_yaws=4, cell_size=0.1)
    assert grid.meta["rooms_source"] == "floor-plan" and grid.meta["rooms_oracle"] is True
    assert [(r["name"], r["type"]) for r in grid.meta["rooms"]] == [("living room", "living room")]
    monkeypatch.setenv("LOVMM_MAP_ROOMS", "floor-plan")
    assert build_map(planned, spacing=1.5, n_yaws=4, cell_size=0.1).meta["rooms_source"] == "floor-plan"
    with pytest.raises(MapBuildError, match="floor-plan"):
        build_map(planned, rooms="ground-truth", spacing=1.5, n_yaws=4, cell_size=0.1)
