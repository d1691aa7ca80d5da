"""Workspace phrases of the household scenes, in the language package's canonical vocabulary.

Scenes name their workspaces (and the semantic category of the furniture carrying them) with
the canonical names of ``lovmm.lang.vocabulary``, so a parsed workspace phrase is exactly a
scene workspace name and the map query looks for the right category.
"""

from __future__ import annotations

from lovmm.lang.vocabulary import WORKSPACE_NAMES


def workspace_phrase(name: str) -> str:
    """``name`` checked against the canonical workspace vocabulary (a typo fails at import)."""
    if name not in WORKSPACE_NAMES:
        raise KeyError(f"'{name}' is not a canonical workspace name; known: {', '.join(WORKSPACE_NAMES)}")
    return name
