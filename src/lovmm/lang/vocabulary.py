"""The canonical workspace vocabulary: rooms, furniture, and the workspace names scenes use.

A workspace name is "<room> <furniture>" ("bedroom sofa", "guest room table"), with the few
names the paper writes differently kept as the paper writes them ("drawer dresser",
"bathroom sink"). The household scenes name their workspaces with :data:`WORKSPACES` and the
instruction parsers resolve every phrase ("the bed in the guestroom", "in front of the sink in
the bathroom", "the bedroom ground") to one of these names through :func:`canonical_workspace`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

# Spelling variants -> canonical room. Keys are matched as whole words after lowercasing.
ROOM_SYNONYMS: dict[str, str] = {
    "bedroom": "bedroom",
    "bed room": "bedroom",
    "master bedroom": "bedroom",
    "main bedroom": "bedroom",
    "guest room": "guest room",
    "guestroom": "guest room",
    "guest-room": "guest room",
    "guest bedroom": "guest room",
    "spare room": "guest room",
    "living room": "living room",
    "livingroom": "living room",
    "living-room": "living room",
    "lounge": "living room",
    "sitting room": "living room",
    "family room": "living room",
    "office room": "office room",
    "officeroom": "office room",
    "office-room": "office room",
    "office": "office room",
    "home office": "office room",
    "study": "office room",
    "laundry room": "laundry room",
    "laundryroom": "laundry room",
    "laundry-room": "laundry room",
    "utility room": "laundry room",
    "bathroom": "bathroom",
    "bath room": "bathroom",
    "washroom": "bathroom",
    "restroom": "bathroom",
    "kitchen": "kitchen",
    "balcony": "balcony",
    "dining room": "dining room",
    "diningroom": "dining room",
    "hallway": "hallway",
    "hall": "hallway",
}

# Spelling variants -> canonical furniture (the part of a workspace name after the room).
FURNITURE_SYNONYMS: dict[str, str] = {
    "sofa": "sofa",
    "couch": "sofa",
    "settee": "sofa",
    "chair": "chair",
    "armchair": "chair",
    "carpet": "carpet",
    "rug": "carpet",
    "bed": "bed",
    "table": "table",
    "desk": "desk",
    "floor": "floor",
    "ground": "floor",
    "corner": "corner",
    "sink": "sink",
    "washbasin": "sink",
    "wash basin": "sink",
    "pantry basket": "pantry basket",
    "pantry": "pantry basket",
    "drawer dresser": "drawer dresser",
    "dresser": "drawer dresser",
    "chest of drawers": "drawer dresser",
    "drawers": "drawer dresser",
    "shelf": "shelf",
    "counter": "counter",
    "nightstand": "nightstand",
    "cabinet": "cabinet",
}

# Furniture words a phrase may put between the article and the furniture ("the far corner").
FURNITURE_ADJECTIVES: frozenset[str] = frozenset(
    {"left", "right", "far", "near", "back", "front", "empty", "big", "small", "little"}
)


@dataclass(frozen=True)
class WorkspaceName:
    """One named workspace of the household scenes: its name, room and furniture."""

    name: str
    room: str
    furniture: str
    scenes: tuple[str, ...]


# The workspaces of the household scenes (SPEC.md section 4, paper appendix), with the names
# the scenes are registered under in lovmm.sim.scenes.
WORKSPACES: tuple[WorkspaceName, ...] = (
    WorkspaceName("bedroom sofa", "bedroom", "sofa", ("bedroom-a",)),
    WorkspaceName("bedroom chair", "bedroom", "chair", ("bedroom-a",)),
    WorkspaceName("living room carpet", "living room", "carpet", ("living-room-a", "living-room-b")),
    WorkspaceName("balcony bed", "balcony", "bed", ("living-room-a",)),
    WorkspaceName("guest room bed", "guest room", "bed", ("guest-room",)),
    WorkspaceName("guest room table", "guest room", "table", ("guest-room",)),
    WorkspaceName("laundry room floor", "laundry room", "floor", ("laundry-bathroom",)),
    WorkspaceName("bathroom sink", "bathroom", "sink", ("laundry-bathroom",)),
    WorkspaceName("office room desk", "office room", "desk", ("office-room",)),
    WorkspaceName("office room corner", "office room", "corner", ("office-room",)),
    WorkspaceName("living room corner", "living room", "corner", ("living-room-b",)),
    WorkspaceName("bedroom floor", "bedroom", "floor", ("bedroom-b",)),
    WorkspaceName("drawer dresser", "bedroom", "drawer dresser", ("bedroom-b",)),
    WorkspaceName("kitchen pantry basket", "kitchen", "pantry basket", ("kitchen-living-room-c",)),
    WorkspaceName("living room table", "living room", "table", ("kitchen-living-room-c",)),
)

WORKSPACE_NAMES: tuple[str, ...] = tuple(dict.fromkeys(w.name for w in WORKSPACES))

# Scene key -> its workspace names, in the order the SPEC table lists them.
SCENE_WORKSPACES: dict[str, tuple[str, ...]] = {}
for _w in WORKSPACES:
    for _s in _w.scenes:
        SCENE_WORKSPACES.setdefault(_s, ())
        if _w.name not in SCENE_WORKSPACES[_s]:
            SCENE_WORKSPACES[_s] = SCENE_WORKSPACES[_s] + (_w.name,)

# What a room alone means as a workspace ("the shoes in the laundry room" -> its floor).
ROOM_DEFAULT_FURNITURE: dict[str, str] = {room: "floor" for room in set(ROOM_SYNONYMS.values())}
ROOM_DEFAULT_FURNITURE["balcony"] = "bed"

ROOMS: tuple[str, ...] = tuple(sorted(set(ROOM_SYNONYMS.values())))
FURNITURE: tuple[str, ...] = tuple(sorted(set(FURNITURE_SYNONYMS.values())))

_BY_ROOM_FURNITURE: dict[tuple[str, str], str] = {(w.room, w.furniture): w.name for w in WORKSPACES}


def workspace_name(room: str | None, furniture: str) -> str:
    """The canonical name of ``furniture`` in ``room`` (both canonical; room may be unknown).

    Without a room, furniture that exists in exactly one named workspace resolves to it
    ("sofa" -> "bedroom sofa"); ambiguous furniture ("bed", "table") stays as it is.
    """
    if room is not None:
        return _BY_ROOM_FURNITURE.get((room, furniture), f"{room} {furniture}")
    matches = [w.name for w in WORKSPACES if w.furniture == furniture]
    unique = list(dict.fromkeys(matches))
    return unique[0] if len(unique) == 1 else furniture


def room_of(name: str) -> str | None:
    """The room of a canonical workspace name, or None when it has none."""
    for w in WORKSPACES:
        if w.name == name:
            return w.room
    for room in sorted(ROOMS, key=len, reverse=True):
        if name.startswith(room + " "):
            return room
    return None


def _alternation(words: list[str]) -> str:
    return "|".join(re.escape(w) for w in sorted(words, key=len, reverse=True))


ROOM_PATTERN = re.compile(rf"\b(?:{_alternation(list(ROOM_SYNONYMS))})\b")
FURNITURE_PATTERN = re.compile(rf"\b(?:{_alternation(list(FURNITURE_SYNONYMS))})\b")
_CANONICAL_ROOM_PATTERN = re.compile(rf"\b(?:{_alternation(list(ROOMS))})\b")


# Words that name a room only after a preposition and at the end of their noun phrase ("in the
# laundry", "from the laundry to ..."); elsewhere they are modifiers ("the laundry basket"). ("the
# pantry" is not one: in these homes it is the kitchen's pantry basket, FURNITURE_SYNONYMS.)
ROOMS_AFTER_PREPOSITION: dict[str, str] = {"laundry": "laundry room"}
_AFTER_PREPOSITION = re.compile(
    rf"\b(in|of|on|at|inside|into|from|to)\s+(the\s+)?({_alternation(list(ROOMS_AFTER_PREPOSITION))})\b"
    r"(?=\s*(?:$|[.,;:!?)]|(?:and|or|then|to|in|on|at|of|with|by|near|next|beside|from|into|onto)\b))")


# A room's own word used as a noun modifier names the room: "the guest bed" is the guest room's bed,
# "the utility sink" the laundry room's. (Not "living" or "laundry": "the laundry basket" holds
# laundry, ROOMS_AFTER_PREPOSITION handles "in the laundry"; not "dining": a dining table stands in
# kitchens and living rooms too.)
ROOM_MODIFIERS: dict[str, str] = {"guest": "guest room", "utility": "laundry room"}
_MODIFIER = re.compile(rf"\b({_alternation(list(ROOM_MODIFIERS))})\s+(?!room\b)(?=[a-z])")


def normalize_rooms(text: str) -> str:
    """Lower-case ``text`` and spell every room variant canonically ("guestroom" -> "guest room",
    "in the laundry" -> "in the laundry room", "the guest bed" -> "the guest room bed")."""
    text = text.lower().replace("\u2019", "'")
    text = re.sub(r"'s\b", "", text)
    text = _AFTER_PREPOSITION.sub(lambda m: f"{m.group(1)} {m.group(2) or ''}{ROOMS_AFTER_PREPOSITION[m.group(3)]}", text)
    text = ROOM_PATTERN.sub(lambda m: ROOM_SYNONYMS[m.group(0)], text)
    text = _MODIFIER.sub(lambda m: ROOM_MODIFIERS[m.group(1)] + " ", text)
    return re.sub(r"\s+", " ", text).strip()


def rooms_in(text: str) -> set[str]:
    """The canonical rooms ``text`` names, by any synonym ("the guestroom" -> {"guest room"})."""
    return set(_CANONICAL_ROOM_PATTERN.findall(normalize_rooms(text)))


def furniture_in(text: str) -> set[str]:
    """The canonical furniture ``text`` names, by any synonym ("the couch and the rug" -> {"sofa", "carpet"})."""
    return {FURNITURE_SYNONYMS[m] for m in FURNITURE_PATTERN.findall(normalize_rooms(text))}


def canonical_workspace(phrase: str) -> str:
    """The canonical workspace name a phrase refers to ("in front of the bathroom sink" -> "bathroom sink").

    Raises ``ValueError`` when the phrase names neither a room nor a piece of furniture.
    """
    text = normalize_rooms(phrase)
    if text in WORKSPACE_NAMES:
        return text
    # the first furniture word is the head noun: "the table in the guest room", "the bed on the balcony"
    furniture_match = FURNITURE_PATTERN.search(text)
    room_match = _CANONICAL_ROOM_PATTERN.search(text)
    room = room_match.group(0) if room_match else None
    if furniture_match is None:
        if room is None:
            raise ValueError(f"no room or furniture found in workspace phrase {phrase!r}")
        return workspace_name(room, ROOM_DEFAULT_FURNITURE[room])
    furniture = FURNITURE_SYNONYMS[furniture_match.group(0)]
    return workspace_name(room, furniture)
