"""The canonical workspace vocabulary the parsers and the household scenes share."""

from __future__ import annotations

import pytest

from lovmm.lang import vocabulary as vocab
from lovmm.lang.families import FAMILIES


@pytest.mark.parametrize(
    "phrase,name",
    [
        ("the bedroom sofa", "bedroom sofa"),
        ("on the bedroom couch", "bedroom sofa"),
        ("the bed in the guestroom", "guest room bed"),
        ("the table in the guest-room", "guest room table"),
        ("in front of the bathroom sink", "bathroom sink"),
        ("the sink in the bathroom", "bathroom sink"),
        ("the bedroom ground", "bedroom floor"),
        ("beside the drawer dresser", "drawer dresser"),
        ("from the kitchen pantry basket", "kitchen pantry basket"),
        ("the livingroom table", "living room table"),
        ("the officeroom desk", "office room desk"),
        ("in the laundry room", "laundry room floor"),
        ("the bed on the balcony", "balcony bed"),
        ("the living room's corner", "living room corner"),
        ("the office desk", "office room desk"),
    ],
)
def test_canonical_workspace(phrase: str, name: str) -> None:
    assert vocab.canonical_workspace(phrase) == name


def test_canonical_workspace_refuses_a_phrase_without_a_place() -> None:
    with pytest.raises(ValueError, match="no room or furniture"):
        vocab.canonical_workspace("the brown box")


def test_every_family_visits_named_workspaces() -> None:
    for fam in FAMILIES.values():
        assert set(fam.workspaces) <= set(vocab.WORKSPACE_NAMES), fam.letter


def test_scene_workspaces_cover_the_spec_table() -> None:
    assert vocab.SCENE_WORKSPACES["bedroom-a"] == ("bedroom sofa", "bedroom chair")
    assert vocab.SCENE_WORKSPACES["living-room-b"] == ("living room carpet", "living room corner")
    assert vocab.SCENE_WORKSPACES["kitchen-living-room-c"] == ("kitchen pantry basket", "living room table")
    assert sum(len(v) for v in vocab.SCENE_WORKSPACES.values()) == 16  # 4 seen + 12 unseen workspaces


def test_normalize_rooms_spells_synonyms_canonically() -> None:
    assert vocab.normalize_rooms("The GuestRoom and the LivingRoom and the officeroom") == (
        "the guest room and the living room and the office room"
    )


def test_workspace_name_resolves_unique_furniture_only() -> None:
    assert vocab.workspace_name(None, "sofa") == "bedroom sofa"
    assert vocab.workspace_name(None, "bed") == "bed"
    assert vocab.workspace_name("bedroom", "drawer dresser") == "drawer dresser"
    assert vocab.room_of("drawer dresser") == "bedroom"
    assert vocab.room_of("kitchen counter") == "kitchen"
