"""lovmm.eval.studies.withheld_localisation: which phrases it asks, and how it scores them."""

from __future__ import annotations

from lovmm.eval.studies import withheld_localisation as bench
from lovmm.mapping.vocabulary import load_vocabulary
from lovmm.perception.data import WITHHELD_UNSEEN
from lovmm.task_table import BY_LETTER


def test_the_phrases_name_only_withheld_workspace_categories():
    v, withheld = load_vocabulary(), set(WITHHELD_UNSEEN)
    by_task = {t: bench.withheld_phrases(BY_LETTER[t], "", withheld, v) for t in "ABIJKLMNOP"}
    assert not by_task["A"] and not by_task["I"] and not by_task["K"] and not by_task["L"]  # no withheld workspace
    j = {p["phrase"]: p for p in by_task["J"]}
    assert j["in front of the bathroom sink"]["phrasing"] == "table_v" and j["the sink in the bathroom"]["category"] == "sink"
    assert {p["workspace"] for p in by_task["J"]} == {"bathroom sink"}  # not the laundry room floor
    assert "the floor by the washing machine" not in j and "the floor of the laundry room" not in j
    m = {p["phrase"] for p in by_task["M"]}
    assert {"beside the drawer dresser", "the dresser", "the chest of drawers"} <= m
    assert {"from the kitchen pantry basket", "the basket"} <= {p["phrase"] for p in by_task["N"]}
    # nothing else named: every phrase's thing or anchor is the workspace's withheld category
    assert all(bench._names_only(p["phrase"], p["category"], v) for ps in by_task.values() for p in ps)
    assert not bench._names_only("the floor by the washing machine", "washing machine", v)
    assert not bench._names_only("the sofa by the sink", "sink", v)


def test_the_summary_rates_per_embedder_category_and_phrasing():
    row = {"task": "J", "seen": False, "seed": 0, "embedder": "e", "kind": "workspace", "phrasing": "table_v",
           "category": "sink"}
    rows = [{**row, "ok": True}, {**row, "ok": False, "phrasing": "plain"}, {**row, "ok": False, "category": "dresser"},
            {**row, "kind": "body", "category": "toilet", "ok": True},
            {**row, "kind": "table_v", "ok": True}, {**row, "kind": "table_v", "ok": False, "seen": True, "task": "A"}]
    s = bench.summary(rows)["e"]
    assert s["withheld_phrases"]["queries"] == 3 and s["withheld_phrases"]["success"] == round(1 / 3, 4)
    assert s["withheld_phrases"]["per_category"] == {"dresser": 0.0, "sink": 0.5}
    assert s["withheld_phrases"]["table_v_only"] == 0.5 and s["withheld_phrases"]["per_phrasing"]["plain"] == 0.0
    assert s["withheld_bodies"]["success"] == 1.0 and s["withheld_all"]["success"] == 0.5
    assert s["table_v"]["unseen_tasks"] == 1.0 and s["table_v"]["seen_tasks"] == 0.0
