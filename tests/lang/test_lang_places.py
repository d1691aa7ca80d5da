"""Issue 22: a place phrase stays what the instruction says; the parser knows no benchmark.

The two failures of the held-out everyday instructions tried with the learned map: the bed "by the
balcony" borrowed the room of the earlier mention ("living room bed", which the map does not have)
and left "by the balcony" in the manipulation phrase; "the coffee table" was dropped (an unknown
compound) and the place became the room's floor.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from lovmm.lang.places import could_name, could_name_all, place_words
from lovmm.lang.rules import RulesParser

sys.path.insert(0, str(Path(__file__).parent))
from paraphrases import HELD_OUT_22


def _parse(text: str) -> list[tuple[str, str]]:
    return [(s.workspace, s.manipulation) for s in RulesParser().parse(text)]


def test_the_bed_by_the_balcony_keeps_its_relation_and_borrows_no_room() -> None:
    assert _parse("put the pentagon from the rug in the living room into the brown box on the bed by the balcony") == [
        ("the rug in the living room", "put the pentagon into the brown box"),
        ("the bed by the balcony", "put the pentagon into the brown box"),
    ]


def test_an_unknown_compound_furniture_noun_is_kept() -> None:
    text = "take the red towel from the kitchen pantry basket and put it on the blue plate on the coffee table in the living room"
    assert _parse(text) == [
        ("the kitchen pantry basket", "take the red towel and put it on the blue plate"),
        ("the coffee table in the living room", "take the red towel and put it on the blue plate"),
    ]
    assert _parse("move the books from the night stand to the shelf") == [
        ("the night stand", "move the books"), ("the shelf", "move the books"),
    ]


def test_the_map_query_reads_both_phrases() -> None:
    from lovmm.mapping.query import parse_phrase

    parts = parse_phrase("the bed by the balcony")  # a room as the anchor: the bed in (at) the balcony
    assert (parts.room, parts.thing, parts.relation) == ("balcony", "bed", None)
    parts = parse_phrase("the coffee table in the living room")
    assert (parts.room, parts.thing, parts.place) == ("living room", "coffee table", None)
    parts = parse_phrase("the shelf by the window")  # a thing as the anchor stays a relation
    assert (parts.room, parts.thing, parts.relation, parts.anchor) == (None, "shelf", "by", "window")


@pytest.mark.parametrize(
    "text,expected",
    [
        # no room from a neighbouring mention, in either direction
        ("move the cups from the sofa in the living room to the table", ["the sofa in the living room", "the table"]),
        ("pack the mug on the sofa into the box on the bedroom chair", ["the sofa", "the bedroom chair"]),
        ("toss the cans on the office desk into the bin in the corner", ["the office room desk", "the corner"]),
        # the benchmark's only sofa is in a bedroom: a sofa is still just a sofa
        ("pack all the red blocks on the sofa to the brown box", ["the sofa"]),
        # a room said for the whole sentence goes with every place that names none
        ("In the kitchen, move the cups from the counter to the bowl on the shelf",
         ["the counter in the kitchen", "the shelf in the kitchen"]),
        ("move the cups from the counter to the bowl on the shelf, in the kitchen",
         ["the counter in the kitchen", "the shelf in the kitchen"]),
        # a fronted room and no other source: it is where the objects are
        ("In the laundry room, pack the boots into the black basket in front of the sink",
         ["the laundry room", "in front of the sink"]),
        # a room alone is said as a room (the map takes its floor), the balcony too
        ("put the cushions on the balcony into the basket on the sofa", ["the balcony", "the sofa"]),
        # rooms are spelled as the map names them; the words stay
        ("put the blanket from the settee in the lounge onto the armchair in the study",
         ["the settee in the living room", "the armchair in the office room"]),
        # a room and a relation, in either order, belong to the place
        ("put the mug from the table next to the bed in the guest room into the box on the desk",
         ["the table next to the bed in the guest room", "the desk"]),
        ("put the mug from the bed out on the balcony into the box on the desk", ["the bed out on the balcony", "the desk"]),
        # an object named like furniture is no place
        ("put the mug on the table lamp into the box on the desk", ["the desk"]),
    ],
)
def test_place_phrases_are_what_the_instruction_says(text: str, expected: list[str]) -> None:
    assert [w for w, _ in _parse(text)] == expected


def test_relations_of_a_workspace_leave_the_manipulation_phrase() -> None:
    got = _parse("put the blanket from the couch on the armchair by the fireplace")
    assert got == [("the couch", "put the blanket"), ("the armchair by the fireplace", "put the blanket")]
    # a relation to an object is the manipulation's target, not a place
    got = _parse("put the red block on the sofa next to the brown box")
    assert got == [("the sofa", "put the red block next to the brown box")]


def test_a_target_object_located_by_a_room_alone_is_its_own_place() -> None:
    assert _parse("pack the bottles from the bed to the box in the guest room") == [
        ("the bed", "pack the bottles to the box"), ("the box in the guest room", "pack the bottles to the box"),
    ]


def test_issue_22_held_out_instructions_parse_above_a_floor() -> None:
    # measured, not tuned: 8/10 when the set was written (misses: a room the vocabulary does not
    # know, "the kids room"; a place said by a relation to a part of the house alone, "by the front door")
    right = sum(_parse(text) == expected for text, expected in HELD_OUT_22)
    assert right / len(HELD_OUT_22) >= 0.7, f"{right}/{len(HELD_OUT_22)}"


@pytest.mark.parametrize(
    "phrase,name,fits",
    [
        ("the bed", "guest room bed", True),
        ("the bed", "guest room table", False),
        ("the bed by the balcony", "balcony bed", True),
        ("the bed by the balcony", "guest room bed", False),
        ("the couch in the lounge", "living room sofa", True),
        ("the sofa in the bedroom", "living room sofa", False),
        ("the coffee table in the living room", "living room table", True),
        ("the laundry room", "laundry room floor", True),
        ("the laundry room", "bathroom sink", False),
        ("in front of the bathroom sink", "bathroom sink", True),
        ("beside the chest of drawers", "drawer dresser", True),
        ("the corner", "office room corner", True),
        ("the box in the guest room", "guest room table", True),  # an object: any workspace of its room
        ("the box in the guest room", "bedroom sofa", False),
    ],
)
def test_could_name_compares_rooms_and_furniture_kinds(phrase: str, name: str, fits: bool) -> None:
    assert could_name(phrase, name) is fits


def test_could_name_all_needs_one_phrase_per_name_in_order() -> None:
    phrases = [w for w, _ in _parse("pack the bottles from the bed to the brown wood box on the table in the guest room")]
    assert could_name_all(phrases, ["guest room bed", "guest room table"])
    assert not could_name_all(phrases, ["guest room table", "guest room bed"])
    assert not could_name_all(phrases[:1], ["guest room bed", "guest room table"])
    assert place_words("the floor next to the bed").kinds == {"floor"}


def test_no_container_of_the_tasks_is_taken_for_a_place() -> None:
    """A target container named like furniture would leave the manipulation phrase ("the orange tub"
    was a bathtub word once: the localisation benchmark's parser phrasing caught it on Task-O)."""
    uo = pytest.importorskip("lovmm.sim.unseen_objects")
    for name, _, _ in uo.STORAGE_CONTAINERS:
        got = _parse(f"pick the toy car on the bedroom ground to the {name} beside the drawer dresser")
        assert got == [
            ("the bedroom ground", f"pick the toy car to the {name}"),
            ("beside the drawer dresser", f"pick the toy car to the {name}"),
        ], name


def test_the_llm_is_shown_the_rules_parsers_own_answers() -> None:
    """The openai parser's few-shot answers are what the rules grammar gives for the same text (one
    convention for place phrases, whichever parser runs)."""
    from lovmm.lang.openai_compat import FEW_SHOT

    shown = [(text, answer) for text, answer in FEW_SHOT if answer["subtasks"]]
    assert len(shown) >= 4
    for text, answer in shown:
        assert _parse(text) == [(s["workspace"], s["manipulation"]) for s in answer["subtasks"]], text
