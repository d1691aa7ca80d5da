"""Free-text queries: the phrase's thing, room, place or relation picks the region and a standing pose."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from lovmm.core.grid import GridMap
from lovmm.mapping.query import QueryError, localize, parse_phrase, referent_category
from lovmm.mapping.text import encode_texts
from lovmm.mapping.vocabulary import load_vocabulary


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
    assert q.score > 0.5 and q.labels[0] in (name, phrase.split()[-1])
    assert "other" in q.labels and len(q.labels) > 20  # the whole vocabulary competes, not the room's labels


def test_standing_pose_is_reachable_from_the_start(room_map):
    q = localize(room_map, "table", start_xy=(1.0, 0.7))
    assert q.standing_xy_yaw[0] > 2.1  # beyond the partition, on the table's side


def test_phrase_not_in_the_scene_is_an_error(room_map):
    with pytest.raises(QueryError, match="toilet"):
        localize(room_map, "toilet")
    with pytest.raises(QueryError, match="empty"):
        localize(room_map, "   ")


def test_parse_phrase():
    assert parse_phrase("the rug in the living room") == parse_phrase("the rug in the lounge")
    parts = parse_phrase("the rug in the living room")
    assert (parts.room, parts.thing, parts.place, parts.relation) == ("living room", "rug", None, None)
    parts = parse_phrase("in front of the bathroom sink")
    assert (parts.room, parts.thing, parts.relation, parts.anchor) == ("bathroom", "", "in front of", "sink")
    assert parse_phrase("on the bedroom ground").place == "floor"
    assert parse_phrase("in the laundry room").place == "floor"
    parts = parse_phrase("the corner of the study")
    assert (parts.room, parts.thing, parts.place) == ("office room", "", "corner")
    assert parse_phrase("from the kitchen pantry basket").thing == "pantry basket"
    # possessives and adverbs of place are filler: "my" and "out" name nothing
    parts = parse_phrase("the floor of my bedroom")
    assert (parts.room, parts.thing, parts.place) == ("bedroom", "", "floor")
    assert parse_phrase("the desk in my study").thing == "desk"
    assert parse_phrase("the daybed out on the balcony").thing == "daybed"


def test_referent_rules():
    v = load_vocabulary()
    assert referent_category("sofa", v) == "sofa"
    assert referent_category("the writing desk", v) == "table"  # an alias, by its head noun
    assert referent_category("pantry basket", v) == "basket"
    assert referent_category("couch", v) == "sofa"  # a synonym the vocabulary lists
    assert referent_category("sofa-like seat", v) is None  # no name, alias or synonym: text similarity decides
    assert referent_category("sofa-like seat", v, encode_texts) == "sofa"
    assert referent_category("qwerty", v, encode_texts) is None


# -- a synthetic two-room map, its cells labelled by hand --------------------------------------------

CELL = 0.05
BEDROOM, BATHROOM = ((0.0, 4.0), (0.0, 4.0)), ((4.1, 7.0), (0.0, 4.0))
THINGS = [  # label, x range, y range, obstacle, height
    ("sofa", (0.5, 2.0), (3.2, 3.9), True, 0.45),
    ("rug", (1.0, 2.4), (1.5, 2.3), False, 0.01),  # the bedroom floor patch
    ("dresser", (3.5, 3.95), (2.0, 3.2), True, 0.9),
    ("rug", (3.3, 3.95), (0.5, 1.5), False, 0.01),  # beside the dresser, near a corner
    ("sink", (6.5, 6.95), (1.8, 2.6), True, 0.85),
    ("rug", (5.8, 6.4), (1.6, 2.8), False, 0.01),  # in front of the sink
]


@pytest.fixture(scope="module")
def two_rooms() -> GridMap:
    shape = (round(7.0 / CELL), round(4.0 / CELL))
    xs = (np.arange(shape[0]) + 0.5) * CELL
    ys = (np.arange(shape[1]) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    names = ["floor", "wall"] + sorted({t[0] for t in THINGS})
    label = np.zeros(shape, dtype=np.int64)  # floor
    obstacle = np.zeros(shape, dtype=bool)
    height = np.zeros(shape, dtype=np.float32)
    wall = (X < 0.1) | (X > 6.9) | (Y < 0.1) | (Y > 3.9) | ((X > 4.0) & (X < 4.1) & ((Y < 1.5) | (Y > 2.8)))
    for name, (x0, x1), (y0, y1), obst, h in THINGS:
        m = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
        label[m], obstacle[m], height[m] = names.index(name), obst, h
    label[wall], obstacle[wall], height[wall] = 1, True, 2.0
    text = encode_texts(names).astype(np.float16)
    return GridMap(origin=np.zeros(2), cell_size=CELL, shape=shape, observed=np.arange(label.size),
                   embeddings=text[label.reshape(-1)], obstacle=obstacle, floor=~obstacle,
                   color=np.zeros((*shape, 3), dtype=np.uint8), height=height,
                   meta={"embedder": {"name": "semantic"}, "rooms": [
                       {"name": "bedroom", "extent": [list(BEDROOM[0]), list(BEDROOM[1])]},
                       {"name": "bathroom", "extent": [list(BATHROOM[0]), list(BATHROOM[1])]}]})


def _center_of(thing: int) -> np.ndarray:
    _, (x0, x1), (y0, y1), _, _ = THINGS[thing]
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])


@pytest.mark.parametrize("phrase,thing", [
    ("the couch in the bedroom", 0),
    ("the rug in the bathroom", 5),  # the room keeps the bathroom's rug, though the bedroom's is larger
    ("in front of the bathroom sink", 5),
    ("bathroom sink", 5),  # a fixture: the floor patch in front of it
    ("beside the drawer dresser", 3),
    ("drawer dresser", 3),
    ("on the bedroom ground", 1),  # a place: the most likely floor patch of the room
    ("the corner of the bedroom", 3),  # the floor patch nearest a corner of the room
    ("next to the chest of drawers", 3),  # a synonym with a stop word in it
    ("in front of the washbasin in the washroom", 5),  # a synonym of the sink, a room synonym
    ("the settee", 0),
])
def test_phrases_pick_the_region_they_name(two_rooms, phrase, thing):
    q = localize(two_rooms, phrase)
    np.testing.assert_allclose(q.center[:2], _center_of(thing), atol=0.08)
    assert not two_rooms.blocked(0.3)[two_rooms.world_to_cell(q.standing_xy_yaw[:2])]


def test_a_room_the_map_lacks_and_an_anchor_it_lacks_are_one_line_errors(two_rooms):
    # the map's own rooms are named by their furniture (the sofa and dresser room reads as a living room);
    # a room type no room shows any furniture of is not on the map
    with pytest.raises(QueryError, match="laundry room, which this map does not have; its rooms: living room, bathroom"):
        localize(two_rooms, "the sofa in the laundry room")
    with pytest.raises(QueryError, match="no map region in the kitchen matches 'sofa'"):  # a sink: the bathroom may be it
        localize(two_rooms, "the sofa in the kitchen")
    with pytest.raises(QueryError, match="no map region in the bathroom matches 'sofa'"):
        localize(two_rooms, "the sofa in the bathroom")
    with pytest.raises(QueryError, match="fridge"):
        localize(two_rooms, "beside the fridge")


# -- objects and anchors the map has no region of ------------------------------------------------------

@pytest.fixture(scope="module")
def bed_and_table() -> GridMap:
    """One room with a bed and a table; a box on the table is too small to win cells of its own:
    a few table cells lean towards 'box' without their argmax changing."""
    shape = (80, 60)  # 4 m x 3 m
    xs, ys = (np.arange(shape[0]) + 0.5) * CELL, (np.arange(shape[1]) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    names = ["floor", "bed", "table", "box"]
    text = encode_texts(names).astype(np.float32)
    label = np.zeros(shape, dtype=np.int64)
    bed = (X >= 0.5) & (X < 1.9) & (Y >= 0.5) & (Y < 2.5)
    table = (X >= 2.8) & (X < 3.6) & (Y >= 1.0) & (Y < 2.0)
    label[bed], label[table] = 1, 2
    emb = text[label.reshape(-1)].reshape(*shape, -1)
    box = (X >= 3.1) & (X < 3.3) & (Y >= 1.4) & (Y < 1.6)
    lean = text[2] + 0.6 * text[3]
    emb[box] = lean / np.linalg.norm(lean)
    v = emb.reshape(-1, emb.shape[-1])
    assert (np.argmax(v[box.reshape(-1)] @ text.T, axis=1) == 2).all()  # the box cells still read 'table'
    return GridMap(origin=np.zeros(2), cell_size=CELL, shape=shape, observed=np.arange(label.size),
                   embeddings=v.astype(np.float16), obstacle=label > 0, floor=label == 0,
                   color=np.zeros((*shape, 3), dtype=np.uint8), height=np.where(label > 0, 0.5, 0.0).astype(np.float32),
                   meta={"embedder": {"name": "semantic"}, "rooms": [{"name": "guest room", "extent": [[0.0, 4.0], [0.0, 3.0]]}]})


def test_an_object_without_a_region_is_found_on_the_surface_most_likely_holding_it(bed_and_table):
    q = localize(bed_and_table, "the box in the guest room")
    assert q.support_of == "box" and q.labels[0] == "box"
    np.testing.assert_allclose(q.center[:2], [3.2, 1.5], atol=0.1)  # the table's centre
    bed = localize(bed_and_table, "the bed in the guest room")
    assert bed.support_of is None
    # the instruction's other workspace is left out: 'from the table to the box' -> the box is not on the table
    q2 = localize(bed_and_table, "the box in the guest room", exclude=[q.mask])
    assert q2.support_of == "box" and bool(bed.mask[q2.mask].all())
    with pytest.raises(QueryError, match="matches 'box'"):
        localize(bed_and_table, "the box in the guest room", exclude=[q.mask, bed.mask])


def test_a_relation_whose_anchor_the_map_lacks_finds_the_thing_alone(two_rooms):
    q = localize(two_rooms, "the sofa by the bedroom window")
    assert q.anchor_not_found == "window" and q.anchor is None
    np.testing.assert_allclose(q.center[:2], _center_of(0), atol=0.08)
    assert localize(two_rooms, "the sofa").anchor_not_found is None


def test_a_loose_relation_takes_the_nearest_candidate_up_to_nearby(two_rooms):
    # the sofa is 1.5 m from the dresser: not "next to" it by ADJACENT, but the one meant
    q = localize(two_rooms, "the sofa by the dresser")
    assert q.relation_relaxed and q.anchor == "dresser"
    np.testing.assert_allclose(q.center[:2], _center_of(0), atol=0.08)
    # of the bedroom's two rugs, the one nearer the sofa (0.9 m away)
    q = localize(two_rooms, "the rug by the sofa")
    assert q.relation_relaxed
    np.testing.assert_allclose(q.center[:2], _center_of(1), atol=0.08)
    # an adjacent one is not relaxed
    assert not localize(two_rooms, "beside the drawer dresser").relation_relaxed
    # farther than NEARBY from every region of the anchor: still an error, one line
    with pytest.raises(QueryError, match=r"no 'sink' lies within 2.5 m of a 'sofa'"):
        localize(two_rooms, "the sink by the sofa")


def test_a_room_word_as_a_modifier_names_the_room(bed_and_table):
    from lovmm.mapping.query import parse_phrase

    parts = parse_phrase("the table next to the guest bed", ["guest room"])
    assert (parts.room, parts.thing, parts.relation, parts.anchor) == ("guest room", "table", "next to", "bed")
    assert parse_phrase("the guest bed").room == "guest room"
    assert parse_phrase("the dining table").room is None  # a dining table is a kind of table, in any room
    q = localize(bed_and_table, "the table next to the guest bed")  # 0.9 m from the bed
    np.testing.assert_allclose(q.center[:2], [3.2, 1.5], atol=0.1)


def test_a_place_whose_anchor_the_map_lacks_is_the_place_alone(two_rooms):
    q = localize(two_rooms, "the floor next to the bathroom sofa")  # the bathroom has no sofa
    assert q.anchor_not_found == "sofa"
    np.testing.assert_allclose(q.center[:2], _center_of(5), atol=0.08)  # the bathroom's floor patch
    with pytest.raises(QueryError, match="fridge"):  # a relation and nothing else: nothing to fall back on
        localize(two_rooms, "beside the fridge")


# -- the standing pose aims the robot's calibrated view at the region -------------------------------

def _furniture_map(sofa_yaw_deg: float, wall_gap: float | None = None) -> tuple[GridMap, np.ndarray, np.ndarray]:
    """A 5 m x 5 m room with a 1.5 m x 0.9 m sofa at its centre, turned by ``sofa_yaw_deg``; with
    ``wall_gap`` its back is to a wall and its front (local -y) faces another that far away. Returns the map, the sofa's
    front-edge midpoint and its outward front normal."""
    shape = (100, 100)
    xs = (np.arange(shape[0]) + 0.5) * CELL
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    yaw = math.radians(sofa_yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = (X - 2.5) * c + (Y - 2.5) * s, -(X - 2.5) * s + (Y - 2.5) * c  # sofa frame
    # a cell is labelled sofa when any of the sofa lies in it: grow the footprint by the cell's half-diagonal
    # projected on each axis (exact for the axis-aligned case)
    grow_u = CELL / 2 * (abs(c) + abs(s))
    sofa = (np.abs(u) < 0.75 + grow_u) & (np.abs(v) < 0.45 + grow_u)
    wall = (X < 0.1) | (X > 4.9) | (Y < 0.1) | (Y > 4.9)
    normal = np.array([s, -c])  # the front's outward normal (local -y) in the world
    if wall_gap is not None:
        wall |= (-(v + 0.45) > wall_gap) | (v > 0.5)  # a wall wall_gap in front of it, its back to another
    names = ["floor", "wall", "sofa"]
    label = np.zeros(shape, dtype=np.int64)
    label[sofa], label[wall] = 2, 1
    text = encode_texts(names).astype(np.float16)
    grid = GridMap(origin=np.zeros(2), cell_size=CELL, shape=shape, observed=np.arange(label.size),
                   embeddings=text[label.reshape(-1)], obstacle=label > 0, floor=label == 0,
                   color=np.zeros((*shape, 3), dtype=np.uint8),
                   height=np.where(sofa, 0.45, np.where(wall, 2.0, 0.0)).astype(np.float32),
                   meta={"embedder": {"name": "semantic"}, "rooms": [{"name": "bedroom", "extent": [[0, 5], [0, 5]]}]})
    front = np.array([2.5, 2.5]) + 0.45 * normal
    return grid, front, normal


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, -65.0])
def test_the_standing_pose_puts_the_view_on_the_front_of_the_region(yaw_deg):
    from lovmm.geometry import REGION_INSET, VIEW_NEAR, view_frame

    grid, _, _ = _furniture_map(yaw_deg)
    q = localize(grid, "the sofa", start_xy=(0.6, 0.6))
    assert q.aimed
    x, y, yaw = q.standing_xy_yaw
    assert not grid.blocked(0.36)[grid.world_to_cell((x, y))]
    # the robot faces one of the long sides squarely (within 2 degrees)...
    long_axis = math.radians(yaw_deg)
    assert abs(math.remainder(yaw - long_axis - math.pi / 2, math.pi)) < math.radians(2.0)
    # ...standing where the calibrated view's near edge lies REGION_INSET inside that side's edge
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    edge_to_base = float((np.array([2.5, 2.5]) - (x, y)) @ heading) - 0.45  # base to the facing long edge
    # the edge is read off the outermost cell centres: within half a cell along the grid's axes, within
    # half a cell's diagonal on a turned piece (its jagged edge reaches out to the cells' corners)
    tol = CELL / 2 if yaw_deg == 0.0 else CELL / math.sqrt(2)
    assert abs(edge_to_base - (VIEW_NEAR - REGION_INSET)) <= tol + 1e-9
    # ...centred along the side: the view frame's centre lies on the sofa's short axis
    vx, vy, vyaw = view_frame((x, y, yaw))
    along = np.array([math.cos(long_axis), math.sin(long_axis)])
    assert abs(float((np.array([vx, vy]) - (2.5, 2.5)) @ along)) <= tol + 1e-9
    assert abs(math.remainder(vyaw - long_axis, math.pi)) < math.radians(2.0)  # image rows along the sofa


def test_without_aim_the_standing_pose_is_the_best_free_cell_facing_the_centre():
    grid, _, _ = _furniture_map(30.0)
    q = localize(grid, "the sofa", aim=False)
    assert not q.aimed
    x, y, yaw = q.standing_xy_yaw
    np.testing.assert_allclose(grid.cell_to_world(grid.world_to_cell((x, y))), (x, y))  # a cell centre
    assert abs(math.remainder(math.atan2(q.center[1] - y, q.center[0] - x) - yaw, 2 * math.pi)) < 1e-6


def test_an_aimed_pose_the_robot_cannot_stand_at_falls_back_to_the_best_free_cell():
    # the sofa's back is to a wall and its front faces another 0.8 m away: the aimed base (0.52 m from
    # the front, radius 0.36 m) would touch it, a cell 0.4 m from the front does not
    grid, front, normal = _furniture_map(0.0, wall_gap=0.8)
    q = localize(grid, "the sofa")
    x, y, _ = q.standing_xy_yaw
    assert not q.aimed
    assert not grid.blocked(0.36)[grid.world_to_cell((x, y))]
    assert 0.3 < float(((x, y) - front) @ normal) < 0.5


def test_region_rectangle_recovers_a_turned_footprint():
    from lovmm.mapping.standing import region_rectangle

    grid, _, _ = _furniture_map(30.0)
    sofa = grid.obstacle & (grid.height < 1.0)
    center, axes, half = region_rectangle(grid, sofa)
    np.testing.assert_allclose(center, [2.5, 2.5], atol=CELL / 2)
    assert abs(math.remainder(math.atan2(axes[0, 1], axes[0, 0]) - math.radians(30.0), math.pi)) < math.radians(2.0)
    np.testing.assert_allclose(half, [0.75, 0.45], atol=CELL)
    with pytest.raises(QueryError, match="no cells"):
        region_rectangle(grid, np.zeros(grid.shape, dtype=bool))
