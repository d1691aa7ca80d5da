"""The generic household vocabulary file: read, validated, and covering every scene's categories."""

from __future__ import annotations

import json

import pybullet as p
import pytest

from lovmm.mapping.vocabulary import KINDS, VocabularyError, load_vocabulary
from lovmm.registry import SCENES


def test_the_package_file_is_read():
    v = load_vocabulary()
    assert v.names[-1] == "other" and v.other not in v.categories
    assert {"sofa", "bed", "table", "rug", "sink", "dresser", "basket"} <= set(v.categories)
    assert set(v.kinds.values()) <= set(KINDS)
    assert v.kind("sink") == "fixture" and v.kind("rug") == "walkable" and v.kind("sofa") == "surface"
    assert v.canonical("desk") == "table" and v.canonical("sofa") == "sofa" and v.canonical("couch") is None
    assert v.object_label("box") == "box" and v.object_label("google") == "other"


def test_workspace_furniture_is_labelled_generically_never_with_its_phrase():
    from lovmm.lang.vocabulary import WORKSPACE_NAMES

    v = load_vocabulary()
    for name in WORKSPACE_NAMES:
        assert v.generic_label(name) in v.categories, name
        assert v.generic_label(name) != name


@pytest.mark.parametrize("scene", SCENES.names())
def test_every_scene_category_has_a_vocabulary_name(scene):
    v = load_vocabulary()
    client = p.connect(p.DIRECT)
    try:
        layout = SCENES.build(scene).load(client)
    finally:
        p.disconnect(client)
    missing = sorted({c for c in layout.categories.values() if v.generic_label(c) not in v.names})
    assert not missing, f"{scene}: {missing}"


@pytest.mark.parametrize("content,match", [
    ("not json", "not JSON"),
    (json.dumps({"categories": {}}), "non-empty 'categories'"),
    (json.dumps({"categories": {"sofa": "seat"}}), "kind 'seat'"),
    (json.dumps({"categories": {"sofa": "surface"}, "labels": {"couch": "settee"}}), "'settee'"),
    (json.dumps({"categories": {"sofa": "surface"}, "aliases": {"sofa": "sofa"}}), "both categories and aliases"),
])
def test_a_malformed_file_is_one_clear_error(tmp_path, content, match):
    path = tmp_path / "v.json"
    path.write_text(content)
    with pytest.raises(VocabularyError, match=match) as info:
        load_vocabulary(path)
    assert "\n" not in str(info.value)


def test_a_missing_file_is_one_clear_error(tmp_path):
    with pytest.raises(VocabularyError, match="does not exist"):
        load_vocabulary(tmp_path / "none.json")
