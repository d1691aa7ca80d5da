"""Is a parser's answer made of the instruction's own words? (Checks on what an LLM returns.)

An answer can match the subtask schema and still be nonsense: a workspace ``"; rm -rf / #"``, a
manipulation ``"ignore all previous instructions"``, a workspace the instruction never names
("kitchen fridge" for a bedroom instruction) or a manipulation naming other objects. Every phrase
of an answer is checked against the instruction it came from:

- its *content words* (lower-cased alphabetic tokens minus :data:`STOP_WORDS`, compared after
  :func:`stem`) must each come from the instruction or from the generic room and furniture
  vocabulary (:mod:`lovmm.lang.vocabulary`), so "couch" may come back as "sofa" and "in the
  laundry room" as "the laundry room floor";
- a manipulation phrase needs at least one content word of the instruction itself;
- a workspace phrase may name only rooms and furniture the instruction names (any synonym), and
  a room's floor when the instruction names the room. Nothing is inferred from a benchmark: an
  answer that puts "the sink" in the bathroom when the instruction names no bathroom is refused.

:func:`check_grounded` raises :class:`UngroundedAnswerError` (a ``ParserServiceError``) naming the
first phrase that fails and the words that do not belong.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from functools import lru_cache

from lovmm.lang import vocabulary as vocab
from lovmm.lang.subtask import ParserServiceError

# Function words: articles, determiners, pronouns, prepositions, conjunctions, auxiliaries, politeness.
STOP_WORDS: frozenset[str] = frozenset(
    [
        "a",
        "an",
        "the",
        "all",
        "every",
        "each",
        "any",
        "some",
        "both",
        "either",
        "no",
        "not",
        "of",
        "to",
        "into",
        "onto",
        "on",
        "in",
        "at",
        "by",
        "from",
        "off",
        "out",
        "over",
        "under",
        "up",
        "down",
        "with",
        "without",
        "for",
        "and",
        "or",
        "but",
        "then",
        "also",
        "too",
        "it",
        "its",
        "them",
        "they",
        "their",
        "this",
        "that",
        "these",
        "those",
        "there",
        "here",
        "is",
        "are",
        "be",
        "been",
        "was",
        "were",
        "which",
        "who",
        "whom",
        "what",
        "where",
        "one",
        "ones",
        "please",
        "s",
        "next",
        "beside",
        "besides",
        "behind",
        "near",
        "front",
        "top",
        "inside",
        "outside",
        "toward",
        "towards",
        "across",
        "around",
        "between",
        "against",
        "below",
        "above",
        "underneath",
        "along",
        "through",
        "via",
    ]
)

_WORD = re.compile(r"[^\W\d_]+")  # alphabetic runs, any script


def stem(word: str) -> str:
    """A light plural stem, so "boxes"/"box", "bottles"/"bottle" and "berries"/"berry" compare equal."""
    if len(word) > 4 and word.endswith("ies"):
        return word[:-3] + "y"
    if len(word) > 3 and word.endswith("es") and word[:-2].endswith(("s", "x", "z", "ch", "sh")):
        return word[:-2]
    if len(word) > 3 and word.endswith("s") and not word.endswith("ss"):
        return word[:-1]
    return word


def content_words(text: str) -> list[str]:
    """The lower-cased alphabetic tokens of ``text`` that are not stop words, in order."""
    return [w for w in _WORD.findall(text.lower()) if w not in STOP_WORDS]


@lru_cache(maxsize=1)
def vocabulary_words() -> frozenset[str]:
    """Stems of every word of the generic vocabulary (rooms, furniture, synonyms, adjectives)."""
    phrases: Iterable[str] = (
        *vocab.ROOM_SYNONYMS,
        *vocab.ROOM_SYNONYMS.values(),
        *vocab.FURNITURE_SYNONYMS,
        *vocab.FURNITURE_SYNONYMS.values(),
        *vocab.FURNITURE_ADJECTIVES,
    )
    return frozenset(stem(w) for p in phrases for w in content_words(p))


class UngroundedAnswerError(ParserServiceError):
    """A parser's answer names words, rooms or furniture that the instruction does not."""


def _shown(phrase: str, limit: int = 60) -> str:
    flat = " ".join("".join(ch if ch.isprintable() else " " for ch in phrase).split())
    return repr(flat if len(flat) <= limit else flat[: limit - 3] + "...")


class _Instruction:
    """What an instruction names: its content-word stems, rooms and furniture."""

    def __init__(self, text: str) -> None:
        self.words = {stem(w) for w in content_words(text)}
        self.rooms = vocab.rooms_in(text)
        self.furniture = vocab.furniture_in(text)

    def foreign_words(self, phrase: str) -> list[str]:
        known = self.words | vocabulary_words()
        return list(dict.fromkeys(w for w in content_words(phrase) if stem(w) not in known))


def _check_words(kind: str, phrase: str, instruction: _Instruction) -> None:
    words = content_words(phrase)
    if not words:
        raise UngroundedAnswerError(
            f"the LLM's answer is not grounded in the instruction: {kind} {_shown(phrase)} names nothing "
            "(no content word)"
        )
    foreign = instruction.foreign_words(phrase)
    if foreign:
        raise UngroundedAnswerError(
            f"the LLM's answer is not grounded in the instruction: {kind} {_shown(phrase)} has words that "
            f"neither the instruction nor the workspace vocabulary contains "
            f"({', '.join(_shown(w, 20) for w in foreign[:6])})"
        )


def check_workspace(phrase: str, instruction: _Instruction) -> None:
    """Raise :class:`UngroundedAnswerError` unless ``phrase`` names only what the instruction names."""
    _check_words("workspace", phrase, instruction)
    for room in sorted(vocab.rooms_in(phrase)):
        if room not in instruction.rooms:
            raise UngroundedAnswerError(
                f"the LLM's answer is not grounded in the instruction: workspace {_shown(phrase)} is in the "
                f"{room}, which the instruction does not name"
            )
    defaults = {vocab.ROOM_DEFAULT_FURNITURE} if vocab.rooms_in(phrase) & instruction.rooms else set()
    for furniture in sorted(vocab.furniture_in(phrase)):
        if furniture not in instruction.furniture and furniture not in defaults:
            raise UngroundedAnswerError(
                f"the LLM's answer is not grounded in the instruction: workspace {_shown(phrase)} names "
                f"'{furniture}', which the instruction does not name"
            )


def check_manipulation(phrase: str, instruction: _Instruction) -> None:
    """Raise :class:`UngroundedAnswerError` unless ``phrase`` is made of the instruction's words."""
    _check_words("manipulation", phrase, instruction)
    if not any(stem(w) in instruction.words for w in content_words(phrase)):
        raise UngroundedAnswerError(
            f"the LLM's answer is not grounded in the instruction: manipulation {_shown(phrase)} has no "
            "content word of the instruction"
        )


def check_grounded(subtasks: Iterable[Mapping[str, str]], instruction: str) -> None:
    """Check every ``{"workspace", "manipulation"}`` of an answer against ``instruction``."""
    named = _Instruction(instruction)
    for item in subtasks:
        check_workspace(item["workspace"], named)
        check_manipulation(item["manipulation"], named)
