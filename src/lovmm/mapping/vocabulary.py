"""The fixed, generic household vocabulary a map query competes against (a file in the package).

``household_vocabulary.json`` lists generic category names ("sofa", "rug", "table", "sink", ...)
with a kind each (what a workspace phrase naming it means, see ``about`` in the file), and two
label tables: the simulator's category of a body -> its generic name (``generic_label``), and a
task object's kind -> its generic name (``object_label``). ``synonyms`` lists other English names
of each category and the kinds of it a household names ("couch", "daybed", "chest of drawers",
"washbasin"), and ``compounds`` the heads of closed compounds ("daybed" is a bed): ``lookup``
gives the category a query's words name by either (the query side only: labels never use them). Those tables label the learned
embedder's training frames and the ``semantic`` oracle's pixels; a query ("the couch", "the rug in
the living room") then competes against ``names`` (the categories plus "other"), not against the
scene's own labels, so finding a workspace is not a lookup of its name.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from lovmm.errors import LovmmError

KINDS = ("surface", "walkable", "fixture", "floor", "structure", "object")
DEFAULT_FILE = "household_vocabulary.json"


class VocabularyError(LovmmError, ValueError):
    """A vocabulary file that is missing or malformed (one line saying what is wrong)."""


@dataclass(frozen=True)
class Vocabulary:
    """Generic category names, their kinds, and the label tables (see the module docstring)."""

    categories: tuple[str, ...]  # generic names, file order
    kinds: dict[str, str]  # name -> kind
    labels: dict[str, str]  # simulator category -> generic name
    object_kinds: dict[str, str]  # task object kind -> generic name
    aliases: dict[str, str]  # another name of a category -> the category ("desk" -> "table")
    other: str = "other"
    source: str = DEFAULT_FILE
    synonyms: dict[str, str] = field(default_factory=dict)  # a synonym or hyponym -> its category ("couch" -> "sofa")
    compound_heads: dict[str, str] = field(default_factory=dict)  # head of closed compounds -> category ("bed")
    not_compounds: frozenset[str] = frozenset()  # words ending in a head that are not that thing ("seabed")
    min_compound_prefix: int = 3

    @property
    def names(self) -> list[str]:
        """The labels a query competes against: every category, then "other"."""
        return [*self.categories, self.other]

    def kind(self, name: str) -> str | None:
        """The kind of a generic category (None for names outside the vocabulary)."""
        return self.kinds.get(name)

    def of_kind(self, kind: str) -> list[str]:
        """The categories of one kind."""
        return [c for c in self.categories if self.kinds[c] == kind]

    def canonical(self, name: str) -> str | None:
        """The category ``name`` is, or is an alias of (None when it is neither)."""
        if name in self.kinds:
            return name
        return self.aliases.get(name)

    def lookup(self, name: str) -> str | None:
        """The category ``name`` (lowercase words joined by single spaces) names: itself, an alias, a synonym
        ("couch", "chest of drawers"), its singular ("sofas", "shelves"), or, for one word, the head of the closed
        compound it is ("daybed" -> "bed", "footstool" -> "chair"); None when none of these."""
        for form in _singulars(name):
            found = self.canonical(form) or self.synonyms.get(form)
            if found is not None:
                return found
        if " " in name or name in self.not_compounds:
            return None
        for head in sorted(self.compound_heads, key=len, reverse=True):  # the longest head: "drier" before "rug"
            if name.endswith(head) and len(name) - len(head) >= self.min_compound_prefix:
                return self.compound_heads[head]
        return None

    def generic_label(self, scene_category: str) -> str:
        """The generic name of a simulator category ("bedroom sofa" -> "sofa"); unknown names stay as they are."""
        return self.labels.get(scene_category, scene_category)

    def object_label(self, kind: str) -> str:
        """The generic name of a task object's kind ("box" -> "box"; kinds not listed -> "other")."""
        return self.object_kinds.get(kind, self.other)


def _singulars(name: str) -> list[str]:
    """``name`` and the singulars its last word may have ("shelves" -> "shelves", "shelve", "shelf")."""
    head, _, last = name.rpartition(" ")
    pre = head + " " if head else ""
    out = [name]
    if len(last) > 3 and last.endswith("s") and not last.endswith("ss"):
        out.append(pre + last[:-1])
        if last.endswith("es"):
            out.append(pre + last[:-2])
        if last.endswith("ves"):
            out.append(pre + last[:-3] + "f")
    return out


def _synonyms(data: Any, cats: dict[str, str], aliases: dict[str, str], source: str) -> dict[str, str]:
    table = data.get("synonyms", {})
    if not isinstance(table, dict) or not all(isinstance(v, list) for v in table.values()):
        raise VocabularyError(f"vocabulary {source}: 'synonyms' must be an object of category -> list of names")
    out: dict[str, str] = {}
    for cat, names in table.items():
        if cat not in cats:
            raise VocabularyError(f"vocabulary {source}: 'synonyms' lists names for {cat!r}, which is not a category")
        for name in names:
            name = " ".join(str(name).lower().split())
            if name in cats or name in aliases:
                raise VocabularyError(f"vocabulary {source}: synonym {name!r} of {cat!r} is a category or alias itself")
            if out.get(name, cat) != cat:
                raise VocabularyError(f"vocabulary {source}: synonym {name!r} is listed for both {out[name]!r} and {cat!r}")
            out[name] = cat
    return out


def _compounds(data: Any, vocab: Vocabulary, source: str) -> Vocabulary:
    spec = data.get("compounds", {})
    if not isinstance(spec, dict):
        raise VocabularyError(f"vocabulary {source}: 'compounds' must be an object with 'heads' and 'not_compounds'")
    heads = {}
    for head in spec.get("heads", []):
        cat = vocab.lookup(str(head))
        if cat is None:
            raise VocabularyError(f"vocabulary {source}: compound head {head!r} is no category or synonym")
        heads[str(head)] = cat
    return replace(vocab, compound_heads=heads, not_compounds=frozenset(map(str, spec.get("not_compounds", []))),
                   min_compound_prefix=int(spec.get("min_prefix", 3)))


def _parse(data: Any, source: str) -> Vocabulary:
    if not isinstance(data, dict) or not isinstance(data.get("categories"), dict) or not data["categories"]:
        raise VocabularyError(f"vocabulary {source}: needs a non-empty 'categories' object of name -> kind")
    cats: dict[str, str] = {}
    for name, kind in data["categories"].items():
        if kind not in KINDS:
            raise VocabularyError(f"vocabulary {source}: category '{name}' has kind {kind!r}; kinds are {', '.join(KINDS)}")
        cats[str(name)] = str(kind)
    other = str(data.get("other", "other"))
    if other in cats:
        raise VocabularyError(f"vocabulary {source}: '{other}' is the catch-all label, not a category")
    tables = {}
    for key in ("labels", "object_kinds", "aliases"):
        table = data.get(key, {})
        if not isinstance(table, dict):
            raise VocabularyError(f"vocabulary {source}: '{key}' must be an object of name -> generic name")
        bad = sorted(v for v in table.values() if v not in cats and v != other)
        if bad:
            raise VocabularyError(f"vocabulary {source}: '{key}' maps to {', '.join(map(repr, bad))}, which are not categories")
        tables[key] = {str(k): str(v) for k, v in table.items()}
    clash = sorted(set(tables["aliases"]) & set(cats))
    if clash:
        raise VocabularyError(f"vocabulary {source}: {', '.join(map(repr, clash))} are both categories and aliases")
    synonyms = _synonyms(data, cats, tables["aliases"], source)
    vocab = Vocabulary(tuple(cats), cats, tables["labels"], tables["object_kinds"], tables["aliases"], other, source,
                       synonyms)
    return _compounds(data, vocab, source)


@functools.lru_cache(maxsize=8)
def _load(path: str | None) -> Vocabulary:
    if path is None:
        text = resources.files("lovmm.mapping").joinpath(DEFAULT_FILE).read_text(encoding="utf-8")
        source = DEFAULT_FILE
    else:
        p = Path(path)
        if not p.is_file():
            raise VocabularyError(f"vocabulary file {path} does not exist; give a JSON file like lovmm/mapping/{DEFAULT_FILE}")
        text, source = p.read_text(encoding="utf-8"), str(p)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise VocabularyError(f"vocabulary {source} is not JSON ({exc.msg} at line {exc.lineno})") from None
    return _parse(data, source)


def load_vocabulary(path: str | os.PathLike | None = None) -> Vocabulary:
    """The household vocabulary (the package's file, or a JSON file of the same form)."""
    return _load(None if path is None else str(path))
