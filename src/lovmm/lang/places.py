"""Could a place phrase mean a named workspace? A text-only check, for callers with named workspaces.

A parser's workspace phrase is the place as the instruction says it ("the bed", "the coffee table in
the living room", "in front of the bathroom sink"); the map decides which region it means. A caller
that must pick, without a map, which of a few named workspaces ("<room> <furniture>", e.g. a task
table's "guest room bed") an instruction visits can ask :func:`could_name`: the phrase's rooms and
furniture must not contradict the name's. It compares generic kinds ("couch" and "sofa", "desk" and
"table" are one kind), knows no benchmark, and is no substitute for localising the phrase on the map.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from lovmm.lang import vocabulary as vocab

_RELATION = re.compile(r"\b(?:in front of|next to|beside|by|near)\b")
PLACE_KINDS = frozenset({"floor", "corner"})


@dataclass(frozen=True)
class PlaceWords:
    """What a place phrase names: its rooms, its head's furniture kinds, and a relation's anchor kinds."""

    rooms: frozenset[str]
    kinds: frozenset[str]  # the furniture kinds before any relation ("the floor next to the bed": floor)
    anchor_kinds: frozenset[str]  # the kinds after the relation (bed)


def place_words(phrase: str) -> PlaceWords:
    """Rooms and furniture kinds of ``phrase`` ("the couch in the lounge" -> living room, sofa)."""
    text = vocab.normalize_rooms(phrase)
    rooms = frozenset(vocab.rooms_in(text))
    m = _RELATION.search(text)
    head, anchor = (text[: m.start()], text[m.end() :]) if m else (text, "")
    return PlaceWords(rooms, frozenset(vocab.furniture_in(head)), frozenset(vocab.furniture_in(anchor)))


def could_name(phrase: str, name: str) -> bool:
    """Whether the place phrase ``phrase`` may mean the workspace called ``name``.

    The rooms must agree where both say one; the phrase's furniture kind must be the name's (a
    relation's anchor counts when the phrase names only a place or nothing before it: "in front
    of the sink" may be the sink's workspace). A room alone ("the laundry room") means its floor;
    a phrase naming no furniture and no room (an object: "the box") may be any workspace, one
    naming a room only through an object ("the box in the guest room") any workspace of that room.
    """
    p, n = place_words(phrase), place_words(name)
    if p.rooms and n.rooms and not (p.rooms & n.rooms):
        return False
    n_kinds = n.kinds or n.anchor_kinds
    if not n_kinds:
        return True  # a name without furniture: only the room can disagree
    if p.kinds - PLACE_KINDS:
        return bool(p.kinds & n_kinds)
    allowed = set(p.kinds) | set(p.anchor_kinds)
    if not allowed:
        # a room alone is its floor; an object (with or without a room) may stand on anything
        return "floor" in n_kinds or not _names_a_room_alone(phrase, p)
    return bool(allowed & n_kinds)


def _names_a_room_alone(phrase: str, p: PlaceWords) -> bool:
    words = [w for w in re.findall(r"[a-z]+", vocab.normalize_rooms(phrase)) if w not in ("the", "a", "an", "my", "our")]
    room_words = {w for r in p.rooms for w in r.split()}
    return bool(p.rooms) and all(w in room_words or w in ("in", "of", "at", "on") for w in words)


def could_name_all(phrases: Sequence[str], names: Sequence[str]) -> bool:
    """Whether ``phrases`` (a parse's workspaces, in order) may mean ``names`` one by one."""
    return len(phrases) == len(names) and all(could_name(p, n) for p, n in zip(phrases, names))
