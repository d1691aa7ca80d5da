"""The vocabulary's synonyms, closed compounds and names with a stop word resolve a query's words to a category.

The first three cases are the held-out phrasings that failed for every embedder before the
vocabulary listed synonyms (benchmarks/results/archive/localisation_lseg_tiny.json): 'daybed',
'washbasin' and 'chest of drawers' (its 'of' used to be dropped as a stop word).
"""

from __future__ import annotations

import json

import pytest

from lovmm.lang.vocabulary import ROOM_SYNONYMS
from lovmm.mapping.query import parse_phrase, referent_category
from lovmm.mapping.text import encode_texts
from lovmm.mapping.vocabulary import VocabularyError, load_vocabulary


@pytest.mark.parametrize("phrase,category", [
    ("the daybed on the balcony", "bed"),
    ("in front of the washbasin in the washroom", "sink"),
    ("next to the chest of drawers", "dresser"),
    ("the couch in the bedroom", "sofa"),
    ("the bedside table in the guest bedroom", "table"),
    ("beside the nightstand", "table"),  # text similarity alone would say 'bed'
    ("the bar stool", "chair"),  # text similarity alone would say 'toilet'
    ("the doormat in the hallway", "rug"),
    ("the wooden daybed", "bed"),  # a synonym as the head noun
    ("the two bookcases", "bookshelf"),  # a plural
])
def test_phrases_name_their_category_without_text_similarity(phrase, category):
    v = load_vocabulary()
    parts = parse_phrase(phrase)
    words = parts.thing or parts.anchor
    assert referent_category(words, v) == category
    assert referent_category(words, v, encode_texts) == category


def test_a_name_with_a_stop_word_keeps_it():
    parts = parse_phrase("next to the chest of drawers")
    assert (parts.relation, parts.anchor, parts.thing) == ("next to", "chest of drawers", "")
    assert parse_phrase("the chest of drawers in the bedroom").thing == "chest of drawers"
    assert parse_phrase("the floor of the utility room").place == "floor"  # other stop words still go
    assert parse_phrase("the corner of the study").place == "corner"


@pytest.mark.parametrize("word,category", [
    ("daybed", "bed"), ("sunbed", "bed"), ("waterbed", "bed"), ("footstool", "chair"), ("wheelchair", "chair"),
    ("doormat", "rug"), ("handbasin", "sink"), ("toolbox", "box"), ("breadbasket", "basket"),
    ("seabed", None), ("flowerbed", None), ("vegetable", None), ("comfortable", None), ("portable", None),
    ("timetable", None), ("format", None), ("dishwasher", None), ("toadstool", None), ("eggplant", None),
    ("bedroom", None), ("bathroom", None), ("inbox", None),  # a prefix of fewer than 3 letters is no compound
])
def test_closed_compounds_name_their_head_where_safe(word, category):
    assert load_vocabulary().lookup(word) == category


@pytest.mark.parametrize("phrase,room", [
    ("the bedroom", "bedroom"), ("the guest bedroom", "guest room"), ("the bathroom", "bathroom"),
    ("the washroom", "bathroom"), ("the bed room", "bedroom"), ("the study", "office room"),
])
def test_room_words_are_rooms_never_things(phrase, room):
    parts = parse_phrase(phrase)
    assert (parts.room, parts.thing, parts.place) == (room, "", "floor")
    assert parse_phrase(f"the daybed in {phrase}").thing == "daybed"


@pytest.mark.parametrize("phrase,room,thing,place", [
    # held-out set 3's failures before the fix (lovmm.eval.studies.localisation): the room was missed or
    # left a modifier in the thing, or the place word was not the last word
    ("the tiled floor in the laundry", "laundry room", "", "floor"),
    ("the computer desk in the home office", "office room", "computer desk", None),
    ("the corner of the home office", "office room", "", "corner"),
    ("the floor space in the bedroom", "bedroom", "", "floor"),
    ("the hamper in the pantry", None, "hamper pantry", None),  # "pantry": the pantry basket (a basket synonym)
    ("the chair in the master bedroom", "bedroom", "chair", None),
    ("the area rug in the family room", "living room", "area rug", None),
    # an ambiguous room word that is a modifier or furniture stays one
    ("the laundry basket in the bathroom", "bathroom", "laundry basket", None),
    ("the pantry basket", None, "pantry basket", None),
    ("the box in the pantry", None, "box pantry", None),
    ("the shoes in the laundry room", "laundry room", "shoes", None),
    # held-out set 4's failures before the second fix: a room the vocabulary does not know, a
    # modifier before a room, a repeated "room" after one
    ("the carpet in the front room", None, "carpet", None),
    ("the coffee table in the front room", None, "coffee table", None),
    ("the desk in the study room", "office room", "desk", None),
    ("the chair in the small bathroom", "bathroom", "chair", None),
    ("the bedside table in the spare bedroom", "bedroom", "bedside table", None),  # known gap: a spare bedroom is the guest room
    ("from the living room carpet", "living room", "carpet", None),  # 'the' is no modifier
    ("the box on the guest room table", "guest room", "box table", None),
])
def test_room_names_with_modifiers_and_place_words_inside_the_phrase(phrase, room, thing, place):
    parts = parse_phrase(phrase)
    assert (parts.room, parts.thing, parts.place) == (room, thing, place)


def test_the_pantry_is_the_pantry_basket():
    v = load_vocabulary()
    assert referent_category("hamper pantry", v) == "basket" and referent_category("pantry", v) == "basket"


def test_every_synonym_names_its_category_and_no_room():
    v = load_vocabulary()
    assert set(v.synonyms.values()) == set(v.categories)  # every category has synonyms
    for name, cat in v.synonyms.items():
        assert v.lookup(name) == cat, name
        assert referent_category(name, v) == cat, name
        parts = parse_phrase(f"the {name}")  # no room name in it: rooms are taken out of a phrase first
        assert parts.room is None and parts.thing == name, name
        assert not any(f" {r} " in f" {name} " for r in ROOM_SYNONYMS), name
    assert v.canonical("couch") is None  # labels and aliases do not use synonyms


@pytest.mark.parametrize("content,match", [
    ({"categories": {"sofa": "surface", "chair": "surface"}, "synonyms": {"sofa": ["seat"], "chair": ["seat"]}},
     "both 'sofa' and 'chair'"),
    ({"categories": {"sofa": "surface"}, "synonyms": {"couch": ["settee"]}}, "not a category"),
    ({"categories": {"sofa": "surface"}, "synonyms": {"sofa": ["sofa"]}}, "category or alias itself"),
    ({"categories": {"sofa": "surface"}, "compounds": {"heads": ["bed"]}}, "compound head 'bed'"),
])
def test_malformed_synonyms_are_one_clear_error(tmp_path, content, match):
    path = tmp_path / "v.json"
    path.write_text(json.dumps(content))
    with pytest.raises(VocabularyError, match=match):
        load_vocabulary(path)
