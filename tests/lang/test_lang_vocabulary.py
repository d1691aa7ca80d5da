"""The generic vocabulary the parsers read: rooms and furniture words, no benchmark workspace."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from lovmm.lang import vocabulary as vocab
from lovmm.lang.families import FAMILIES

LANG = Path(vocab.__file__).parent


def test_normalize_rooms_spells_synonyms_canonically() -> None:
    assert vocab.normalize_rooms("The GuestRoom and the LivingRoom and the officeroom") == (
        "the guest room and the living room and the office room"
    )
    assert vocab.normalize_rooms("the guest bed in the laundry") == "the guest room bed in the laundry room"


def test_furniture_words_name_generic_kinds() -> None:
    assert vocab.furniture_in("the couch and the rug") == {"sofa", "carpet"}
    assert vocab.furniture_in("the coffee table by the night stand") == {"table"}
    assert vocab.furniture_in("the brown box") == set()  # a container is no piece of furniture
    assert vocab.rooms_in("the guestroom and the study") == {"guest room", "office room"}


def test_the_vocabulary_holds_no_benchmark_workspace() -> None:
    # no room-qualified workspace names ("bedroom sofa"), no room a piece of furniture is pinned to
    words = set(vocab.FURNITURE_SYNONYMS) | set(vocab.FURNITURE_SYNONYMS.values())
    assert not any(r in w.split() for w in words for r in ("bedroom", "balcony", "kitchen", "guest"))
    assert vocab.ROOM_DEFAULT_FURNITURE == "floor"  # a room alone is its floor, the balcony too
    for name in ("workspace_name", "canonical_workspace", "room_of"):
        assert not hasattr(vocab, name), name


@pytest.mark.parametrize("module", ["rules", "grounding", "openai_compat", "places", "subtask"])
def test_the_parsers_never_read_the_benchmark_names(module: str) -> None:
    text = (LANG / f"{module}.py").read_text()
    for name in ("scene_names", "WORKSPACES", "WORKSPACE_NAMES", "SCENE_WORKSPACES", "lang.families"):
        assert name not in text, (module, name)


def test_the_parsers_run_with_the_benchmark_names_blocked() -> None:
    code = (
        "import sys; sys.modules['lovmm.lang.scene_names'] = None\n"
        "from lovmm.lang import parse_instruction\n"
        "from lovmm.lang.openai_compat import SYSTEM_PROMPT\n"
        "s = parse_instruction('pack the bottles from the bed to the brown box on the table in the guest room')\n"
        "print([x.workspace for x in s])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "['the bed', 'the table in the guest room']"


def test_callers_outside_lang_still_find_the_moved_table() -> None:
    from lovmm.lang import scene_names

    assert vocab.WORKSPACE_NAMES is scene_names.WORKSPACE_NAMES
    assert scene_names.SCENE_WORKSPACES["bedroom-a"] == ("bedroom sofa", "bedroom chair")
    assert sum(len(v) for v in scene_names.SCENE_WORKSPACES.values()) == 16  # 4 seen + 12 unseen workspaces
    for fam in FAMILIES.values():
        assert set(fam.workspaces) <= set(scene_names.WORKSPACE_NAMES), fam.letter
        assert len(fam.phrases) == len(fam.workspaces), fam.letter
    with pytest.raises(AttributeError):
        vocab.NO_SUCH_NAME  # noqa: B018
