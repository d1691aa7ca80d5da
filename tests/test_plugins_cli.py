"""`lovmm plugins` lists every kind and its names."""

from __future__ import annotations

import json

from lovmm.cli import main
from lovmm.registry import REGISTRIES


def test_plugins_json_lists_every_kind(capsys):
    assert main(["plugins", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert set(table) == set(REGISTRIES)
    for kind, names in table.items():
        assert names, f"no {kind} plugins registered"
        assert names == REGISTRIES[kind].names()


def test_plugins_text_and_one_kind(capsys):
    assert main(["plugins", "planner"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("planner (") and "astar" in out


def test_unknown_verb_and_kind(capsys):
    assert main(["fly"]) == 2
    assert "unknown verb 'fly'" in capsys.readouterr().err
    try:
        main(["plugins", "gizmo"])
    except SystemExit as exc:
        assert exc.code == 2
    assert "unknown plugin kind 'gizmo'" in capsys.readouterr().err
