"""Where episodes fail: phases of hand-made episode records, their breakdown, the tables' captions and chart."""

from __future__ import annotations

import json

import pytest

from lovmm.core.atomic import atomic_write_json
from lovmm.eval.labels import caption_line, make_labels, run_labels
from lovmm.eval.phases import PHASES, breakdown, episode_phases, step_failed_phase, step_outcome
from lovmm.eval.tables import build_tables, write_tables

TASK_F = "livingroom-carpet-bed-put-block-in-bowl"


def nav(ws="living room carpet", localised=True, arrived=True, observes=None):
    return {"workspace": ws, "truth": ws, "goal": None if localised is None else [1.0, 2.0, 0.0],
            "localised": bool(localised), "arrived": arrived, "observes": ws if observes is None else observes}


def ovmm(tsr=0.0, parse=True, navigation=None, steps=None, **extra):
    rec = {"task": TASK_F, "kind": "ovmm", "tsr": tsr, "parse": {"ok": parse},
           "navigation": [nav()] if navigation is None else navigation, "steps": [] if steps is None else steps}
    rec.update(extra)
    return rec


PICKED_PLACED = {"kind": "cross", "ok": True, "reason": "placed", "pick_ok": True, "place_ok": True}
PICK_FAILED = {"kind": "cross", "ok": False, "reason": "nothing attached: the suction touched the carpet",
               "pick_ok": False, "place_ok": None}
PLACE_FAILED = {"kind": "cross", "ok": False, "reason": "place pose is out of the arm's reach", "pick_ok": True,
                "place_ok": False}

CASES = [
    ("parse", ovmm(parse=False, navigation=[])),
    ("localise", ovmm(navigation=[{**nav(), "goal": None, "localised": False, "arrived": False}])),
    ("localise", ovmm(navigation=[nav(localised=False, observes="balcony bed")])),
    ("navigate", ovmm(navigation=[nav(arrived=False, observes="nothing")])),
    ("navigate", ovmm(navigation=[nav(), nav("balcony bed", arrived=True, observes="sofa")], steps=[PICKED_PLACED])),
    ("pick", ovmm(steps=[PICK_FAILED, PICK_FAILED])),
    ("place", ovmm(steps=[PICK_FAILED, PLACE_FAILED])),
    ("success", ovmm(tsr=0.5, steps=[PICKED_PLACED, PICK_FAILED])),
    (None, ovmm(tsr=1.0, steps=[PICK_FAILED, PICKED_PLACED])),
]


@pytest.mark.parametrize("failed, record", CASES, ids=[f"{i}-{c[0]}" for i, c in enumerate(CASES)])
def test_the_first_phase_not_got_past_is_the_failed_phase(failed, record):
    ph = episode_phases(record)
    assert ph["failed_phase"] == failed
    cut = PHASES.index(failed) if failed else len(PHASES)
    assert [ph[p] for p in PHASES] == [True] * cut + [False] * (len(PHASES) - cut)


def test_tabletop_episodes_have_no_navigation_phases_and_old_records_are_read():
    tab = {"task": "carpet-bed-put-block-in-bowl", "kind": "tabletop", "tsr": 0.0,
           "steps": [{"ok": False, "reason": "place position [1, 2, 3] is outside the bed workspace"}]}
    ph = episode_phases(tab)
    assert [ph[p] for p in PHASES] == [None, None, None, True, False, False] and ph["failed_phase"] == "place"
    # a record without the agent's fields: pick/place from ok and reason, the rest not recorded
    old = {"task": TASK_F, "kind": "ovmm", "tsr": 1.0, "steps": [{"ok": True, "reason": ""}]}
    ph = episode_phases(old)
    assert [ph[p] for p in PHASES] == [None, None, None, True, True, True] and ph["failed_phase"] is None
    assert step_outcome({"ok": False, "reason": "object dropped during the lift"}) == (False, None)
    assert step_outcome({"ok": False, "reason": "place pose is out of the arm's reach"}) == (True, False)
    assert step_failed_phase({"pick_ok": True, "place_ok": False}) == "place"
    assert step_failed_phase({"ok": True}) is None


def test_breakdown_counts_the_share_past_each_phase():
    records = [rec for _, rec in CASES]
    b = breakdown(records)
    assert b["episodes"] == len(CASES) == 9
    # past parse: all but the first; past localise: all but the first three; ...
    assert b["passed"] == {"parse": 8, "localise": 6, "navigate": 4, "pick": 3, "place": 2, "success": 1}
    assert b["share"]["success"] == pytest.approx(1 / 9)
    assert b["failed_at"] == {"parse": 1, "localise": 2, "navigate": 2, "pick": 1, "place": 1, "success": 1}
    tab = breakdown([{"task": "x", "kind": "tabletop", "tsr": 1.0, "steps": [{"ok": True}]}])
    assert tab["share"]["parse"] is None and tab["share"]["success"] == 1.0


def test_in_a_mix_of_household_and_tabletop_episodes_navigation_phases_count_the_household_ones():
    """A tabletop episode has no parse, localise or navigate: those shares are over the household
    episodes only, while pick, place and success are over all."""
    tab = {"task": "x", "kind": "tabletop", "tsr": 0.0, "steps": [{"ok": False, "reason": "nothing attached"}]}
    b = breakdown([ovmm(tsr=1.0, steps=[PICKED_PLACED]), ovmm(parse=False, navigation=[]), tab, tab])
    assert b["episodes"] == 4
    assert b["share"]["parse"] == pytest.approx(1 / 2) and b["share"]["navigate"] == pytest.approx(1 / 2)
    assert b["share"]["pick"] == pytest.approx(1 / 4) and b["share"]["success"] == pytest.approx(1 / 4)


def _write(run, method, records, nav_mode="map"):
    atomic_write_json(run / "run.json", {"method": method, "n": 10, "nav": nav_mode, "split": "test", "checkpoint": method})
    for seed, rec in enumerate(records):
        atomic_write_json(run / "episodes" / rec["task"] / f"{seed:06d}.json", {**rec, "seed": seed})


def test_tables_carry_the_labels_and_a_phase_breakdown(tmp_path):
    learned = make_labels("robot", "lseg-tiny:/w.safetensors", "map", "checkpoint")
    oracle = make_labels("robot", "semantic", "map", "oracle")
    _write(tmp_path / "lovmm", "lovmm", [{**rec, "labels": learned} for _, rec in CASES])
    _write(tmp_path / "oracle", "oracle", [{**ovmm(tsr=1.0, steps=[PICKED_PLACED]), "labels": oracle}] * 2)
    tables = {t.name: t for t in build_tables([tmp_path / "lovmm", tmp_path / "oracle"])}
    caption = tables["table1_seen_ovmm"].caption
    assert caption.startswith("Mean task success rate")
    assert ("observation = the robot's own view (from where it stopped); embedder = LOVMM (n=10): "
            "lseg-tiny:/w.safetensors, Oracle (n=10): semantic (ground-truth segmentation)") in caption
    assert "manipulation = LOVMM (n=10): model checkpoint, Oracle (n=10): the simulator's oracle (ground truth)" in caption
    written = write_tables([tmp_path / "lovmm", tmp_path / "oracle"], tmp_path / "tables")
    assert {"phases.md", "phases.json"} <= {p.name for p in written}
    phases = json.loads((tmp_path / "tables" / "phases.json").read_text())
    rows = phases["table1_seen_ovmm"]["rows"]
    assert list(rows) == ["LOVMM (n=10)", "Oracle (n=10)"]
    assert rows["LOVMM (n=10)"]["passed"]["navigate"] == 4 and rows["Oracle (n=10)"]["share"]["success"] == 1.0
    assert rows["LOVMM (n=10)"]["tasks"][TASK_F]["episodes"] == 9
    md = (tmp_path / "tables" / "tables.md").read_text()
    assert md.index("### Table I") < md.index("### Where episodes fail: Table I") < md.index("### Task success rate by task")
    assert "| LOVMM (n=10) | 9 | 88.9 | 66.7 | 44.4 | 33.3 | 22.2 | 11.1 |" in md
    from lovmm.eval.plots import plot_phases

    png = plot_phases(phases, tmp_path / "phases.png")
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_caption_line_says_shared_labels_once_and_names_missing_ones():
    a = make_labels("workspace-gt", "semantic", "fnr", "oracle")
    assert a["embedder"] == "none"  # no map with fixed routes
    line = caption_line([("Oracle", a), ("Old run", None)])
    assert "observation = Oracle: the workspace's ground-truth frame (oracle), Old run: not recorded" in line
    assert caption_line([("A", a), ("B", a)]).count("fixed routes (ground-truth standing poses)") == 1
    assert run_labels([{"labels": a}, {"labels": {**a, "manipulation": "checkpoint"}}])["manipulation"] == "oracle / checkpoint"
    assert run_labels([{"task": "x"}]) is None
