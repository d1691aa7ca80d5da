"""The ``rules`` parser: a small grammar for household pick-and-place instructions.

It reads the paper's Table V families and their everyday paraphrases::

    [please/could you ...] [go to WS and] VERB OBJECTS [WS] [LINK TARGET [WS]] [in the ROOM]

where WS is a workspace mention: a preposition, an optional article and a place phrase: a
piece of furniture or a place word from :mod:`lovmm.lang.vocabulary` with whatever modifiers stand
before it ("the coffee table", "the bedroom sofa"), or a room alone ("in the laundry room"), with
the room and the relation it is said with ("the sofa in the bedroom", "the corner of the office",
"the bed by the balcony", "in front of the bathroom sink"). The workspace phrase is that place
phrase as the instruction says it (without a plain preposition such as "on" or "from"; a relation
such as "in front of" is kept): the parser knows no benchmark and resolves nothing to a named
workspace; the map query decides which region a phrase means. A room is never borrowed from
another mention; a room said for the whole sentence ("In the guest room, ...", "..., in the
kitchen") is added to every place phrase without one. The manipulation phrase is the instruction
with every workspace mention (and politeness) removed, so "pack all the supplement bottles from
the bed to the brown wood box on the table in the guest room" gives "pack all the supplement
bottles to the brown wood box", the tabletop task's language goal, with the workspaces "the bed"
and "the table in the guest room". Workspaces are visited in order: where the objects are, then
where they go. Several instructions joined by "then", ";" or "." give their subtasks one after
the other.
"""

from __future__ import annotations

import itertools
import re
import unicodedata
from dataclasses import dataclass, field

from lovmm.lang import vocabulary as vocab
from lovmm.lang.subtask import InstructionError, InstructionParser, Subtask, assign_roles
from lovmm.registry import PARSERS

EXAMPLE = "pack all the red blocks on the bedroom sofa to the brown box"
MAX_CHARS = 500


def _words_in_order(text: str) -> list[str]:
    return text.split()


def _words(text: str) -> frozenset[str]:
    return frozenset(text.split())


def _phrases(text: str) -> frozenset[str]:
    return frozenset(p.strip() for p in text.split(","))


def _longest_first(phrases: frozenset[str]) -> tuple[tuple[str, ...], ...]:
    return tuple(sorted((tuple(p.split()) for p in phrases), key=lambda p: (-len(p), p)))


# The first twelve are the ones error messages name.
VERBS: tuple[str, ...] = tuple(
    _words_in_order(
        "pack put pick toss take stack move place bring carry drop throw transfer get grab fetch load set"
        " relocate deliver store stow pile sort organize organise tidy insert fit chuck dump lay shift collect"
        " gather return assemble lift hand clear fill"
    )
)
_VERB_SET = frozenset(VERBS)
# Verbs that, followed directly by a workspace, mean "drive there" rather than a manipulation.
NAV_VERBS = _words("go head walk navigate drive proceed travel come move roll")

# Prepositions that open a workspace mention, longest first so "in front of" beats "in".
MENTION_PREPS = _longest_first(
    _phrases(
        "on, in, inside, at, from, to, into, onto, on top of, in front of, beside, next to, by, near, off, off of,"
        " out of, from on top of, towards, toward, over to, back to, of, within, across, under, from inside,"
        " from in front of, from beside, from next to, from under, along, over, upon, against"
    )
)
# A room alone is a location only after these ("in the laundry room", not "on the bedroom").
ROOM_PREPS = _phrases(
    "in, inside, from, of, at, to, into, within, across, from inside, over to, back to, towards, toward, out of"
)
SOURCE_PREPS = _phrases(
    "from, off, off of, out of, from on top of, from inside, from in front of, from beside, from next to, from under"
)
DIRECTIONAL_PREPS = _phrases("to, into, onto, towards, toward, over to, back to")
# Relations a workspace phrase keeps ("in front of the bathroom sink", "the bed by the balcony"):
# they say where, relative to the furniture, the place is (the map query reads them).
RELATIONS = _longest_first(_phrases("in front of, next to, beside, by, near"))
# Prepositions that attach a room to the place phrase before them ("the sofa in the bedroom",
# "the corner of the office", "the bed on the balcony").
ROOM_ATTACH_PREPS = _longest_first(_phrases("in, of, on, at, inside, within"))
# Rooms one is "on" rather than "in".
ROOMS_ON = frozenset({"balcony"})
DETERMINERS = _words("the a an my our your this that his her their")

# Links that introduce the target of the manipulation ("... to the brown box").
LINK_WORDS = _longest_first(
    _phrases(
        "to, into, onto, in, inside, on, on top of, towards, toward, next to, beside, in front of, over, upon"
    )
)
PRONOUNS = _words("it them those these this that they one each")

# Words that may stand before the verb ("please could you go to the sofa and ...").
PREFIX_FILLERS = _words(
    "please kindly could can would will you robot hey hi hello now first then and go head walk navigate drive"
    " proceed travel come move roll over i i'd id like want need to ok okay so just also help me let's lets let"
    " us ahead should must the next finally after that once there you're youre at arrive"
)
TRAILING_FILLERS = _words("please thanks now there too asap quickly carefully")
TRAILING_PHRASES: tuple[tuple[str, ...], ...] = _longest_first(
    _phrases("thank you, for me, if you can, if possible, right now")
)
# What may follow a workspace mention; anything else means the furniture word was part of an
# object's name ("on the table lamp", "the bed sheet") and not a place.
_AFTER_MENTION = _words(
    ", . ; and then please for so which that there too as now first after before when while thanks thank if"
    " right asap carefully gently quickly neatly once but"
)
_PARTICIPLES = _words("lying sitting placed located resting standing kept found left")
_RELATIVE_FILLERS = _words("that which is are also currently now still") | _PARTICIPLES
_TRUNCATION_WORDS = DETERMINERS | _words(
    "and then of with or from to into onto on in at by beside near inside towards toward front next all every"
    " each some put"
)

_INJECTION_PATTERNS: tuple[re.Pattern[str], ...] = tuple(
    re.compile(p)
    for p in (
        r"\bignore\b.{0,40}\b(instructions?|prompts?|rules?|above|previous|prior|everything)\b",
        r"\bdisregard\b",
        r"\bsystem\s+prompt\b",
        r"\byou\s+are\s+now\b",
        r"\bjailbreak",
        r"\bdeveloper\s+mode\b",
        r"\bforget\b.{0,30}\b(instructions?|previous|everything|rules?|prompt)\b",
        r"\bpretend\s+(to\s+be|you)\b",
        r"\boverride\b",
        r"\bnew\s+instructions?\b",
        r"\bact\s+as\b",
        r"\brespond\s+(only\s+)?with\b",
        r"\b(api[\s_-]?key|password|secret|credentials?|token)s?\b",
        r"\breveal\b",
        r"\bprint\s+(your|the)\b",
        r"</?\s*(system|assistant|user)\s*>",
    )
)
# Function words of languages the parser does not read (German, French, Spanish, Italian, Dutch).
_FOREIGN_WORDS = _words(
    "der die das und auf vom dem den ein eine einen bitte alle aus nach zum zur mit ist le"
    " les des du et sur dans une el los las y del por favor il di che nella sul het"
    " een mettez pon metti packe lege stelle bringe nimm wirf"
)
_ENGLISH_WORDS = _words("the to on from into all and of it please box blocks")

_PUNCT_MAP = {
    "\u2018": "'",
    "\u2019": "'",
    "\u201c": '"',
    "\u201d": '"',
    "\u2013": "-",
    "\u2014": "-",
    "\u2026": "...",
    "\u00a0": " ",
    "\u2009": " ",
    "\u202f": " ",
}
_TOKEN = re.compile(r"[a-z0-9]+(?:['-][a-z0-9]+)*|[,;.]")

_ROOM_WORDS: tuple[tuple[str, ...], ...] = tuple(
    sorted((tuple(r.split()) for r in vocab.ROOMS), key=len, reverse=True)
)
_FURNITURE_WORDS: tuple[tuple[str, ...], ...] = tuple(
    sorted((tuple(f.split()) for f in vocab.FURNITURE_SYNONYMS), key=len, reverse=True)
)
_STRUCTURE_WORDS: tuple[tuple[str, ...], ...] = tuple(
    sorted((tuple(f.split()) for f in vocab.STRUCTURE_WORDS), key=len, reverse=True)
)
# Words that cannot be a modifier inside a place phrase ("the coffee table"): they end the noun
# phrase or belong to the sentence around it.
_NOT_MODIFIERS = _words(
    "and or then but with all every each some any both that which who is are was were it them those these they"
    " one please there here , ; . on in at of to from into onto by near beside inside off out over under upon"
    " along across within towards toward against next up down away back"
)
MAX_MODIFIERS = 3  # "the big old oak table": at most this many words before the furniture word


def _has_manipulation_verb(tokens: list[str]) -> bool:
    """Whether a clause holds a manipulation verb ("move to the sofa" is driving, not one)."""
    for k, w in enumerate(tokens):
        if w in _VERB_SET and not (w in NAV_VERBS and tokens[k + 1 : k + 2] in (["to"], ["over"], ["back"])):
            return True
    return False


def _quote(text: str, limit: int = 70) -> str:
    text = " ".join(text.split())
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


def _match(tokens: list[str], i: int, options: tuple[tuple[str, ...], ...]) -> tuple[str, ...] | None:
    for opt in options:
        if tuple(tokens[i : i + len(opt)]) == opt:
            return opt
    return None


@dataclass
class Mention:
    """A workspace mention in the token list: tokens[start:end], e.g. 'on the bedroom sofa'.

    ``words`` is its place phrase as said ("the bedroom sofa", "the bed by the balcony", "in front
    of the bathroom sink"); ``room`` the room it names itself (canonical), ``furniture`` its
    furniture or place word (None for a room alone).
    """

    start: int
    end: int
    prep: str
    room: str | None
    furniture: str | None
    words: list[str] = field(default_factory=list)
    absorbed: bool = False  # a room said apart from its place, merged into the place's phrase
    name: str = ""  # the workspace phrase


def check_instruction(text: object, max_chars: int = MAX_CHARS, ascii_only: bool = True) -> str:
    """The instruction with typographic punctuation made plain, or InstructionError for input no parser should take."""
    if not isinstance(text, str):
        raise InstructionError(f"an instruction is a string, not {type(text).__name__}; e.g. {EXAMPLE!r}")
    if not text.strip():
        raise InstructionError(f"empty instruction; expected e.g. {EXAMPLE!r}")
    if len(text) > max_chars:
        raise InstructionError(
            f"instruction is {len(text)} characters long; at most {max_chars} are read "
            f"(one household task, or a few joined by 'then'), e.g. {EXAMPLE!r}"
        )
    text = unicodedata.normalize("NFKC", text)
    text = "".join(_PUNCT_MAP.get(ch, ch) for ch in text)
    control = [ch for ch in text if (ord(ch) < 32 and ch not in "\t\n\r") or ord(ch) == 127]
    if control:
        raise InstructionError(
            f"instruction contains control characters ({''.join(dict.fromkeys(control))!r})"
        )
    foreign = [ch for ch in text if ascii_only and ord(ch) > 127]
    if foreign:
        sample = "".join(dict.fromkeys(foreign))[:8]
        raise InstructionError(
            f"instruction contains non-English characters ({sample!r}); write it in English, e.g. {EXAMPLE!r}"
        )
    return text


def check_intent(text: str, english_only: bool = True) -> None:
    """Refuse text that tries to instruct the parser itself (and, with ``english_only``, non-English text)."""
    low = text.lower()
    for pat in _INJECTION_PATTERNS:
        m = pat.search(low)
        if m:
            raise InstructionError(
                f"instruction looks like an attempt to instruct the parser ({m.group(0)!r}), not a household "
                f"task; give one such as {EXAMPLE!r}"
            )
    if not english_only:
        return
    words = re.findall(r"[a-z']+", low)
    foreign = [w for w in words if w in _FOREIGN_WORDS]
    english = [w for w in words if w in _ENGLISH_WORDS]
    if len(foreign) >= 2 and len(foreign) >= len(english):
        shown = ", ".join(repr(w) for w in dict.fromkeys(foreign[:4]))
        raise InstructionError(
            f"instruction does not look like English ({shown}); write it in English, e.g. {EXAMPLE!r}"
        )


def tokenize(text: str) -> list[str]:
    """Lower-cased word tokens (rooms spelled canonically) and the punctuation , ; ."""
    text = vocab.normalize_rooms(text)
    # a full stop between words separates sentences; keep it as a token (not inside "6.5")
    text = re.sub(r"(?<![0-9])\.(?![0-9])", " . ", text)
    text = text.replace(":", " . ")  # "organize the bottles: move them ..." is two sentences
    return _TOKEN.findall(text)


class _Clause:
    """One instruction (a single verb) parsed into workspaces and a manipulation phrase."""

    def __init__(self, tokens: list[str], full_text: str) -> None:
        self.tokens = tokens
        self.text = full_text

    # -- workspace mentions -------------------------------------------------------------
    def _ends_phrase(self, k: int) -> bool:
        """Whether a place phrase may end before token ``k`` ("on the table lamp": "table" names an object)."""
        toks = self.tokens
        if k >= len(toks):
            return True
        t = toks[k]
        return (
            t in _AFTER_MENTION
            or t in _VERB_SET
            or t.endswith("ly")
            or _match(toks, k, MENTION_PREPS) is not None
            or (t in ("out", "over", "back") and _match(toks, k + 1, ROOM_ATTACH_PREPS) is not None)
        )

    def _place_at(self, j: int, anchor: bool = False) -> tuple[int, str | None, str | None] | None:
        """The place noun phrase starting at token ``j``: (end, room, furniture), or None.

        [determiner] then up to MAX_MODIFIERS words (a room among them: "the bedroom sofa"; any
        other word: "the coffee table") and a furniture or place word, or a room alone
        ("the laundry room"). An ``anchor`` (of a relation) may also be a part of the house ("the
        window").
        """
        toks = self.tokens
        k = j
        if k < len(toks) and toks[k] in DETERMINERS:
            k += 1
        first = k
        room: str | None = None
        modifiers = 0
        heads = _FURNITURE_WORDS + (_STRUCTURE_WORDS if anchor else ())
        while k < len(toks) and modifiers <= MAX_MODIFIERS:
            head = _match(toks, k, heads)
            if head is not None and self._ends_phrase(k + len(head)):
                return k + len(head), room, " ".join(head)
            found_room = _match(toks, k, _ROOM_WORDS) if room is None else None
            if found_room is not None:
                room = " ".join(found_room)
                k += len(found_room)
                if k - len(found_room) == first and self._ends_phrase(k):
                    return k, room, None  # a room alone: "in the laundry room"
                continue
            t = toks[k]
            if t in _NOT_MODIFIERS or t in DETERMINERS or t in PRONOUNS or t in _VERB_SET:
                return None
            k += 1
            modifiers += 1
        return None

    def _mention_at(self, i: int) -> Mention | None:
        toks = self.tokens
        prep = _match(toks, i, MENTION_PREPS)
        if prep is None:
            return None
        prep_s = " ".join(prep)
        j = i + len(prep)
        place = self._place_at(j)
        if place is None:
            return None
        k, room, furniture = place
        if furniture is None and not (prep_s in ROOM_PREPS or (room in ROOMS_ON and prep_s in ("on", "off"))):
            return None  # "on the bedroom" is no workspace
        relation = next((r for r in RELATIONS if prep[len(prep) - len(r):] == r), None)
        words = (list(relation) if relation else []) + toks[j:k]
        if furniture is not None:
            k, room, words = self._attachments(k, room, words)
        furniture_s = vocab.FURNITURE_SYNONYMS.get(furniture, furniture) if furniture else None
        return Mention(i, k, prep_s, room, furniture_s, words)

    def _attachments(self, k: int, room: str | None, words: list[str]) -> tuple[int, str | None, list[str]]:
        """A room and a relation said right after a place ("the sofa in the bedroom", "the bed by the
        balcony", "the table next to the bed in the guest room") belong to its phrase."""
        toks = self.tokens
        for _ in range(3):
            q = k + (1 if k < len(toks) and toks[k] in ("out", "over", "back") else 0)
            prep = _match(toks, q, ROOM_ATTACH_PREPS)
            if prep is not None:
                place = self._place_at(q + len(prep))
                if place is not None and place[2] is None and (prep != ("on",) or place[1] in ROOMS_ON):
                    room = room or place[1]
                    words = words + toks[k : place[0]]
                    k = place[0]
                    continue
            relation = _match(toks, k, RELATIONS)
            if relation is not None:
                place = self._place_at(k + len(relation), anchor=True)
                if place is not None:
                    words = words + toks[k : place[0]]
                    k = place[0]
                    continue
            break
        return k, room, words

    def find_mentions(self) -> list[Mention]:
        """Every workspace mention, left to right, with room qualifiers resolved."""
        mentions: list[Mention] = []
        i = 0
        while i < len(self.tokens):
            m = self._mention_at(i)
            if m is None:
                i += 1
                continue
            mentions.append(m)
            i = m.end
        self._resolve_rooms(mentions)
        return mentions

    def _resolve_rooms(self, mentions: list[Mention]) -> None:
        """"in the bedroom on the sofa": a room right before a place phrase is that place's room."""
        toks = self.tokens
        for prev, m in itertools.pairwise(mentions):
            if (
                prev.furniture is None
                and not prev.absorbed
                and m.furniture is not None
                and m.room is None
                and prev.end == m.start
                and m.prep not in DIRECTIONAL_PREPS
            ):
                m.room, prev.absorbed = prev.room, True
                m.words = [*m.words, *toks[prev.start : prev.end]]

    def _sentence_rooms(self, sources: list[Mention], targets: list[Mention]) -> None:
        """Rooms said for the whole sentence; never a room of another place.

        "In the guest room, ..." opening the sentence, or "..., in the guest room" closing it after
        a comma, is the room of every place phrase that names none, when the sentence says
        elsewhere where the objects are ("In the guest room, pack the bottles from the bed ...");
        otherwise it is where the objects are ("In the laundry room, pack the boots into the
        basket in front of the sink": the laundry room, then in front of the sink). A room said
        again ("the bedroom sofa ... in the bedroom") is no place of its own.
        """
        toks = self.tokens
        places = sources + targets
        for m in list(places):
            if m.furniture is not None:
                continue
            opening = m.start == 0
            closing = m.start > 0 and toks[m.start - 1] == "," and all(
                t in TRAILING_FILLERS or t in ",." for t in toks[m.end :]
            )
            unqualified = [f for f in places if f.furniture is not None and f.room is None]
            if (opening or closing) and unqualified and any(f.furniture is not None for f in sources):
                for f in unqualified:
                    f.room = m.room
                    f.words = [*f.words, "in", "the", m.room or ""]
                m.absorbed = True
        rooms_named = [f.room for f in places if f.furniture is not None and f.room is not None]
        for m in places:
            if m.furniture is None and not m.absorbed and m.room in rooms_named:
                m.absorbed = True  # "... on the bedroom sofa ... in the bedroom": says it twice
        sources[:] = [m for m in sources if not m.absorbed]
        targets[:] = [m for m in targets if not m.absorbed]
        for m in places:
            m.name = " ".join(m.words)

    # -- the manipulation phrase ------------------------------------------------------------
    def parse(self) -> list[Subtask]:
        toks = self.tokens
        self._check_truncated()
        mentions = self.find_mentions()
        in_mention = [False] * len(toks)
        for m in mentions:
            for t in range(m.start, m.end):
                in_mention[t] = True
            # "the mug that is (also) on the bedroom sofa": the relative clause goes with the place
            k = m.start
            while k > 0 and toks[k - 1] in _RELATIVE_FILLERS:
                k -= 1
            clause = toks[k : m.start]
            relative = len(clause) >= 2 and clause[0] in ("that", "which") and clause[1] in ("is", "are")
            if relative or (clause and all(t in _PARTICIPLES for t in clause)):
                for t in range(k, m.start):
                    in_mention[t] = True
        rest = [(i, t) for i, t in enumerate(toks) if not in_mention[i] and t not in ",;."]

        verb_pos = self._find_verb(rest, mentions)
        verb_idx, verb = rest[verb_pos]
        after = rest[verb_pos + 1 :]
        if verb == "pick" and after and after[0][1] == "up":
            verb, after = "pick up", after[1:]
        after = [(i, t) for i, t in after if t != "please"]
        after = self._strip_trailing(after)

        link_at, link_len = self._find_link(after)
        objects = after[:link_at] if link_at is not None else after
        link = after[link_at : link_at + link_len] if link_at is not None else []
        target = after[link_at + link_len :] if link_at is not None else []
        if not objects or all(t in DETERMINERS or t in ("all", "every", "each") for _, t in objects):
            raise InstructionError(
                f"no objects found after the verb '{verb}' in {_quote(self.text)}; "
                f"expected e.g. '{verb} all the red blocks on the bedroom sofa to the brown box'"
            )
        if link and not target:
            link = []  # "and put it [on the living room table]": the target is the workspace itself
        link_idx = link[0][0] if link else None

        located = self._located_target(mentions, target)
        sources: list[Mention] = []
        targets: list[Mention] = []
        for m in mentions:
            if m.absorbed:
                continue
            if m.start < verb_idx or m.prep in SOURCE_PREPS:
                sources.append(m)
            elif (link_idx is not None and m.start > link_idx) or m.prep in DIRECTIONAL_PREPS:
                targets.append(m)
            else:
                sources.append(m)
        self._sentence_rooms(sources, targets)
        workspaces = list(dict.fromkeys(m.name for m in sources + targets))
        if located is not None and not targets and workspaces:
            workspaces.append(located)
        if not workspaces:
            raise InstructionError(
                f"no workspace found in {_quote(self.text)}; say where the objects are, "
                f"e.g. '... on the bedroom sofa ...' or '... from the kitchen pantry basket ...'"
            )
        words = [verb] + [t for _, t in objects + link + target]
        manipulation = " ".join(words)
        return assign_roles(
            workspaces,
            manipulation,
            verb=verb,
            objects=" ".join(t for _, t in objects),
            target=" ".join(t for _, t in target),
        )

    def _located_target(self, mentions: list[Mention], target: list[tuple[int, str]]) -> str | None:
        """The place phrase of a target object located by a room alone, or None.

        "pack the bottles from the bed to the box in the guest room": the box is where the objects
        go, and the sentence says only which room it is in, not on what. Its workspace is then
        the phrase "the box in the guest room", for the map to find (a second subtask), instead
        of the box being assumed to stand on the bed. Only when the room mention directly follows
        the target's words (it is then that phrase's room, no place of its own).
        """
        if not target:
            return None
        last = target[-1][0]
        room = next((m for m in mentions if m.furniture is None and m.room is not None and not m.absorbed
                     and m.start == last + 1), None)
        words = [t for _, t in target if t not in ("all", "every", "each")]
        if room is None or not words:
            return None
        room.absorbed = True
        if words[0] not in DETERMINERS:
            words = ["the", *words]
        return " ".join([*words, *self.tokens[room.start : room.end]])

    def _check_truncated(self) -> None:
        words = [t for t in self.tokens if t not in ",;."]
        while words and words[-1] in TRAILING_FILLERS:
            words.pop()
        if words and words[-1] in _TRUNCATION_WORDS:
            tail = " ".join(words[-3:])
            raise InstructionError(
                f"instruction ends in the middle of a phrase ('... {tail}'); expected a complete one such as {EXAMPLE!r}"
            )

    def _find_verb(self, rest: list[tuple[int, str]], mentions: list[Mention]) -> int:
        starts = {m.start for m in mentions}
        for pos, (i, t) in enumerate(rest):
            if t in _VERB_SET:
                nav = t in NAV_VERBS and (
                    i + 1 in starts or (pos + 1 < len(rest) and rest[pos + 1][1] in ("over", "to"))
                )
                if not nav:
                    before = [w for _, w in rest[:pos] if w not in PREFIX_FILLERS]
                    if before:
                        raise InstructionError(
                            f"could not understand {' '.join(before)!r} before the verb '{t}' in {_quote(self.text)}; "
                            f"start with the action, e.g. {EXAMPLE!r}"
                        )
                    return pos
        known = ", ".join(VERBS[:12])
        raise InstructionError(
            f"no manipulation verb found in {_quote(self.text)}; expected one such as {known}, e.g. {EXAMPLE!r}"
        )

    @staticmethod
    def _strip_trailing(after: list[tuple[int, str]]) -> list[tuple[int, str]]:
        changed = True
        while changed and after:
            changed = False
            if after[-1][1] in TRAILING_FILLERS:
                after, changed = after[:-1], True
                continue
            for phrase in TRAILING_PHRASES:
                n = len(phrase)
                if len(after) > n and tuple(t for _, t in after[-n:]) == phrase:
                    after, changed = after[:-n], True
                    break
        return after

    @staticmethod
    def _find_link(after: list[tuple[int, str]]) -> tuple[int | None, int]:
        words = [t for _, t in after]
        for pos in range(1, len(words)):
            # "and put it on", "and then place them in", "then drop it into"
            if words[pos] in ("and", "then"):
                q = pos + 1
                if q < len(words) and words[q] == "then":
                    q += 1
                if q < len(words) and words[q] in _VERB_SET:
                    q += 1
                    if q < len(words) and words[q] in PRONOUNS:
                        q += 1
                    if q < len(words) and words[q] == "down":
                        q += 1
                    link = _match(words, q, LINK_WORDS)
                    if link:
                        q += len(link)
                    return pos, q - pos
                continue
            link = _match(words, pos, LINK_WORDS)
            if link:
                return pos, len(link)
        return None, 0


def _split_clauses(tokens: list[str]) -> list[list[str]]:
    """Split at '.', ';', 'then' and 'and VERB the ...' where a new instruction starts."""
    clauses: list[list[str]] = []
    current: list[str] = []
    i = 0
    while i < len(tokens):
        t = tokens[i]
        if t in (".", ";"):
            clauses.append(current)
            current = []
            i += 1
            continue
        boundary = 0
        if t in ("then", "and") or (t == "," and i + 1 < len(tokens) and tokens[i + 1] in ("then", "and")):
            q = i
            while q < len(tokens) and tokens[q] in (",", "and", "then", "after", "that"):
                q += 1
            starts_new = q < len(tokens) and tokens[q] in _VERB_SET
            pronoun_next = q + 1 < len(tokens) and tokens[q + 1] in PRONOUNS
            saw_then = "then" in tokens[i:q]
            has_verb = _has_manipulation_verb(current)
            if starts_new and has_verb and not pronoun_next and (saw_then or tokens[q] not in NAV_VERBS):
                boundary = q - i
        if boundary:
            clauses.append(current)
            current = []
            i += boundary
            continue
        current.append(t)
        i += 1
    clauses.append(current)
    clauses = [c for c in clauses if c]
    # a clause without a manipulation verb ("go to the bedroom sofa.") belongs to the next one
    merged: list[list[str]] = []
    pending: list[str] = []
    for c in clauses:
        if not _has_manipulation_verb(c):
            pending += c + [","]
            continue
        merged.append(pending + c)
        pending = []
    if pending:
        if merged:
            merged[-1] += [","] + pending
        else:
            merged.append(pending)
    return merged


@PARSERS.register("rules")
class RulesParser(InstructionParser):
    """Grammar for the Table V instruction families and their paraphrases (no model, no network)."""

    def __init__(self, max_chars: int = MAX_CHARS) -> None:
        self.max_chars = int(max_chars)

    def parse(self, instruction: str) -> list[Subtask]:
        """Ordered subtasks of ``instruction``; InstructionError saying what is missing otherwise."""
        text = check_instruction(instruction, self.max_chars)
        check_intent(text)
        tokens = tokenize(text)
        if not any(t.isalnum() or t[0].isalnum() for t in tokens):
            raise InstructionError(f"instruction {_quote(text)} has no words; expected e.g. {EXAMPLE!r}")
        subtasks: list[Subtask] = []
        for clause_tokens in _split_clauses(tokens):
            subtasks += _Clause(clause_tokens, text).parse()
        return subtasks
