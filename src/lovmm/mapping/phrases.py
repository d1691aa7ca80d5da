"""Workspace phrases taken apart: a room, a relation with its anchor, and the thing or place named.

``parse_phrase("the rug in the living room")`` gives ``PhraseParts(room="living room", thing="rug")``;
``referent_category`` maps the thing's words to a category of the generic vocabulary. Used by
``lovmm.mapping.query.localize`` (paper §3.2); nothing here reads a map.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from lovmm.mapping.vocabulary import Vocabulary, load_vocabulary

RELATIONS = ("in front of", "next to", "beside", "near", "by")
# the words before a room name that are not its modifiers ("in the bedroom", "of the office")
_PREPOSITIONS = "the|a|an|in|on|at|of|from|to|into|onto|inside|by|near|beside|and|or|this|that|my|our|your"
PLACE_WORDS = {"floor": "floor", "ground": "floor", "corner": "corner"}
_STOP = {"the", "a", "an", "on", "in", "at", "to", "from", "into", "onto", "of", "inside", "top", "over", "its", "this",
         "that", "area", "spot", "place", "space", "surface",
         # possessives and adverbs of place say nothing about which thing ("the desk in my study",
         # "the daybed out on the balcony")
         "my", "our", "your", "his", "her", "their", "out", "outside", "there", "here"}


@dataclass(frozen=True)
class PhraseParts:
    """A workspace phrase taken apart (see ``parse_phrase``)."""

    room: str | None  # canonical room name, or None
    thing: str  # the words naming the thing ("pantry basket"), "" for a place
    place: str | None  # "floor" or "corner" when the phrase names a place
    relation: str | None  # "in front of", "beside", ...
    anchor: str  # the words after the relation ("drawer dresser"), "" without one


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9]+", text.lower())


def _keep_names(vocabulary: Vocabulary | None) -> list[list[str]]:
    """The vocabulary's names with a stop word in them ("chest of drawers"), longest first, as word lists."""
    if vocabulary is None:
        return []
    names = {*vocabulary.categories, *vocabulary.aliases, *vocabulary.synonyms}
    out = [w for w in (_words(n) for n in names) if len(w) > 1 and any(x in _STOP for x in w)]
    return sorted(out, key=len, reverse=True)


def _content(text: str, keep: Sequence[Sequence[str]] = ()) -> str:
    """The words of ``text`` without stop words, except inside the names ``keep`` lists ("chest of drawers")."""
    words, out, i = _words(text), [], 0
    while i < len(words):
        name = next((k for k in keep if words[i:i + len(k)] == list(k)), None)
        if name is not None:
            out.extend(name)
            i += len(name)
            continue
        if words[i] not in _STOP:
            out.append(words[i])
        i += 1
    return " ".join(out)


def parse_phrase(phrase: str, rooms: Sequence[str] = (), vocabulary: Vocabulary | None = None) -> PhraseParts:
    """Room, thing, place, relation and anchor of a workspace phrase.

    ``rooms``: room names the map knows (matched besides those of ``lovmm.lang.vocabulary``).
    ``vocabulary`` (default: the household one): its names with a stop word in them ("chest of
    drawers") keep their stop words.
    """
    from lovmm.lang.vocabulary import ROOMS, normalize_rooms

    keep = _keep_names(vocabulary or load_vocabulary())
    text = normalize_rooms(phrase)
    room = None
    for name in sorted(set(ROOMS) | {r.lower() for r in rooms}, key=len, reverse=True):
        # a modifier word before the room ("the small bathroom") and a repeated "room" after it
        # ("the study room" -> "office room room") belong to the room phrase, not to the thing
        m = re.search(rf"(?:\b(?!(?:{_PREPOSITIONS})\b)(?P<mod>[a-z]+)\s+)?\b{re.escape(name)}\b(?:\s+room\b)?", text)
        if m:
            room = name
            text = (text[: m.start()] + " " + text[m.end():]).strip()
            break
    if room is None:  # a room the vocabulary does not know ("in the front room"): not part of the thing
        text = re.sub(rf"\b((?:{_PREPOSITIONS})\s+)(?:the\s+)?(?:[a-z]+\s+)?room\b", " ", text).strip()
    relation, anchor = None, ""
    for rel in RELATIONS:
        m = re.search(rf"\b{rel}\b", text)
        if m:
            relation, anchor = rel, _content(text[m.end():], keep)
            text = text[: m.start()]
            break
    if relation is not None and not anchor and room is not None:
        # the room was the relation's anchor ("the bed by the balcony", "near the kitchen"): the
        # thing is taken in that room (the query has no nearness to a room's extent)
        relation = None
    thing = _content(text, keep)
    place = None
    words = thing.split()
    if words and words[-1] in PLACE_WORDS:
        place = PLACE_WORDS[words[-1]]
        thing = ""
    elif not words and relation is None:
        place = "floor"  # a room alone ("in the laundry room"): its floor
    return PhraseParts(room, thing, place, relation, anchor)


def referent_category(text: str, vocabulary: Vocabulary, embed: Callable[[list[str]], np.ndarray] | None = None,
                      synonym_similarity: float = 0.6) -> str | None:
    """The vocabulary category ``text`` names: itself, an alias or synonym (``Vocabulary.lookup``, which also
    takes plurals and closed compounds: "daybed" -> "bed"), that of its head noun ("pantry basket" ->
    "basket"), or its nearest name by text similarity (when ``embed`` is given and that is at least
    ``synonym_similarity``)."""
    norm = " ".join(_words(text))
    if not norm:
        return None
    content = _content(norm, _keep_names(vocabulary)) or norm
    for name in dict.fromkeys((norm, content)):
        direct = vocabulary.lookup(name)
        if direct is not None:
            return direct
    words = content.split()
    for n in range(len(words) - 1, 0, -1):  # the head noun: "pantry basket" -> "basket", "wooden daybed" -> "bed"
        tail = vocabulary.lookup(" ".join(words[-n:]))
        if tail is not None:
            return tail
    if embed is None:
        return None
    cats = list(vocabulary.categories)
    e = embed([norm] + cats)
    sims = e[1:] @ e[0]
    best = int(np.argmax(sims))
    return cats[best] if sims[best] >= synonym_similarity else None


