"""lovmm.eval.studies.oracle_household: one task, one seed, through lovmm eval's OVMM episode; labels and resume."""

from __future__ import annotations

import json

from lovmm.eval.studies import oracle_household as mod


def test_writes_the_labelled_table_and_resumes(tmp_path, capsys):
    out = tmp_path / "oracle"
    assert mod.main(["--tasks", "M", "--seeds", "1", "--embedder", "semantic", "--out", str(out)]) == 0
    doc = json.loads(out.with_suffix(".json").read_text())
    row = doc["tasks"]["M"]
    assert row["task"] == "bedroom-ground-drawer-sort-toys" and row["episodes"] + row["unbuildable_seeds"] == 1
    assert row["success_rate"] == 1.0 and row["localized_rate"] == 1.0 and row["meets_goal"]
    assert doc["labels"]["observation frame"].startswith("robot view")
    assert doc["labels"]["navigation"].startswith("map") and doc["labels"]["manipulation"].startswith("oracle")
    assert "ground-truth" in doc["labels"]["map embedder"]  # semantic is an oracle, and says so
    md = out.with_suffix(".md").read_text()
    assert "| M | bedroom-ground-drawer-sort-toys | 1 | 100.0 |" in md and "Labels: observation frame: robot view" in md
    before = out.with_suffix(".json").stat().st_mtime_ns
    assert mod.main(["--tasks", "M", "--seeds", "1", "--embedder", "semantic", "--out", str(out)]) == 0  # kept
    assert json.loads(out.with_suffix(".json").read_text())["tasks"]["M"] == row
    assert out.with_suffix(".json").stat().st_mtime_ns >= before
    assert "Command: `python -m lovmm.eval.studies.oracle_household --tasks M" in md
    doc = json.loads(out.with_suffix(".json").read_text())  # a row of an earlier run of another command
    doc["tasks"]["A"] = {**row, "letter": "A", "command": "python -m lovmm.eval.studies.oracle_household --tasks A"}
    lines = mod.markdown(doc)
    assert "- A: `python -m lovmm.eval.studies.oracle_household --tasks A`" in lines
    assert "- M: `python -m lovmm.eval.studies.oracle_household --tasks M --seeds 1" in lines
    del doc["tasks"]["A"]["command"]
    assert "- A: an earlier run of this script, command not recorded" in mod.markdown(doc)
    assert mod.main(["--tasks", "Z", "--out", str(out)]) == 2
    assert "tasks must be letters A-P" in capsys.readouterr().err
