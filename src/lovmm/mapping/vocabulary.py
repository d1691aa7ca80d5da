"""The fixed, generic household vocabulary a map query competes against (a file in the package).

``household_vocabulary.json`` lists generic category names ("sofa", "rug", "table", "sink", ...)
with a kind each (what a workspace phrase naming it means, see ``about`` in the file), and two
label tables: the simulator's category of a body -> its generic name (``generic_label``), and a
task object's kind -> its generic name (``object_label``). Those tables label the learned
embedder's training frames and the ``semantic`` oracle's pixels; a query ("the couch", "the rug in
the living room") then competes against ``names`` (the categories plus "other"), not against the
scene's own labels, so finding a workspace is not a lookup of its name.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

KINDS = ("surface", "walkable", "fixture", "floor", "structure", "object")
DEFAULT_FILE = "household_vocabulary.json"


class VocabularyError(ValueError):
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

    def generic_label(self, scene_category: str) -> str:
        """The generic name of a simulator category ("bedroom sofa" -> "sofa"); unknown names stay as they are."""
        return self.labels.get(scene_category, scene_category)

    def object_label(self, kind: str) -> str:
        """The generic name of a task object's kind ("box" -> "box"; kinds not listed -> "other")."""
        return self.object_kinds.get(kind, self.other)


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
    return Vocabulary(tuple(cats), cats, tables["labels"], tables["object_kinds"], tables["aliases"], other, source)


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
