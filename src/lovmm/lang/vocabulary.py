"""Generic household words the parsers read: rooms, furniture and the places around them.

Nothing here is the benchmark's: no workspace names, no scenes. A place phrase keeps the words the
instruction says ("the sofa", "the coffee table in the living room", "the bed by the balcony") and
the map query decides which region it means. This module only says which words are rooms (and how
each is spelled canonically: "guestroom" -> "guest room", for the map's room names), which are
furniture or places objects lie on (so "on the coffee table" is a place and "to the brown box" is
not), and which generic thing each furniture word names ("couch" -> "sofa"), for the checks on an
LLM's answer. The benchmark's workspace names live in :mod:`lovmm.lang.scene_names`.
"""

from __future__ import annotations

import re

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

# Furniture and place words -> the generic thing they name (a phrase keeps its own words; this only
# says "couch" and "sofa" are one kind of thing, for the grounding checks). Generic household
# words, longest-first matched as whole words; multi-word names are kept whole ("chest of drawers").
FURNITURE_SYNONYMS: dict[str, str] = {
    **dict.fromkeys(("sofa", "couch", "settee", "loveseat", "love seat", "sofa bed"), "sofa"),
    **dict.fromkeys(("chair", "armchair", "stool", "footstool", "barstool", "bench", "ottoman", "recliner", "seat",
                     "pouf", "beanbag"), "chair"),
    **dict.fromkeys(("carpet", "rug", "mat", "doormat"), "carpet"),
    **dict.fromkeys(("bed", "daybed", "sunbed", "cot", "crib", "bunk", "bunk bed", "lounger", "sun lounger", "futon",
                     "mattress"), "bed"),
    **dict.fromkeys(("table", "nightstand", "night stand", "stand", "desk", "workbench", "tabletop"), "table"),
    **dict.fromkeys(("floor", "ground", "floorboards"), "floor"),
    "corner": "corner",
    **dict.fromkeys(("sink", "washbasin", "wash basin", "basin"), "sink"),
    **dict.fromkeys(("dresser", "chest of drawers", "drawers", "bureau", "sideboard"), "dresser"),
    **dict.fromkeys(("shelf", "shelves", "bookshelf", "bookcase", "mantelpiece", "mantel", "windowsill",
                     "window sill", "rack"), "shelf"),
    **dict.fromkeys(("counter", "countertop", "worktop", "island", "breakfast bar"), "counter"),
    **dict.fromkeys(("cabinet", "cupboard", "wardrobe", "closet"), "cabinet"),
    **dict.fromkeys(("pantry", "pantry basket"), "pantry"),
    **dict.fromkeys(("bathtub", "shower"), "bathtub"),  # not "tub": a tub is as often a container
    "toilet": "toilet",
    **dict.fromkeys(("fridge", "refrigerator", "freezer"), "fridge"),
    **dict.fromkeys(("stove", "oven", "microwave", "dishwasher"), "stove"),
    **dict.fromkeys(("washing machine", "washer", "dryer", "tumble dryer"), "washing machine"),
}

# Words for parts of a house that anchor a relation ("by the window") but are not places to put
# things themselves.
STRUCTURE_WORDS: frozenset[str] = frozenset(
    {"window", "windows", "door", "doorway", "wall", "stairs", "staircase", "fireplace", "radiator", "entrance",
     "balcony door", "front door"}
)

# Furniture words a phrase may put between the article and the furniture ("the far corner").
FURNITURE_ADJECTIVES: frozenset[str] = frozenset(
    {"left", "right", "far", "near", "back", "front", "empty", "big", "small", "little"}
)

# What a room alone means as a place ("the shoes in the laundry room"): its floor.
ROOM_DEFAULT_FURNITURE = "floor"

ROOMS: tuple[str, ...] = tuple(sorted(set(ROOM_SYNONYMS.values())))
FURNITURE: tuple[str, ...] = tuple(sorted(set(FURNITURE_SYNONYMS.values())))

_MOVED = ("WorkspaceName", "WORKSPACES", "WORKSPACE_NAMES", "SCENE_WORKSPACES")


def __getattr__(name: str) -> object:
    # The benchmark's workspace table moved to lovmm.lang.scene_names (the parsers do not read it);
    # callers that still import it from here (lovmm.sim.scenes.vocabulary,
    # tests/household/test_scenes.py, tests/mapping/test_vocabulary.py) get it from there.
    if name in _MOVED:
        from lovmm.lang import scene_names

        return getattr(scene_names, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _alternation(words: list[str]) -> str:
    return "|".join(re.escape(w) for w in sorted(words, key=len, reverse=True))


ROOM_PATTERN = re.compile(rf"\b(?:{_alternation(list(ROOM_SYNONYMS))})\b")
FURNITURE_PATTERN = re.compile(rf"\b(?:{_alternation(list(FURNITURE_SYNONYMS))})\b")
_CANONICAL_ROOM_PATTERN = re.compile(rf"\b(?:{_alternation(list(ROOMS))})\b")


# Words that name a room only after a preposition and at the end of their noun phrase ("in the
# laundry", "from the laundry to ..."); elsewhere they are modifiers ("the laundry basket"). ("the
# pantry" is not one: it is a place of its own, FURNITURE_SYNONYMS.)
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
