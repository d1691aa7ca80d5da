"""`lovmm eval --review`: each failed episode in one failure class, per method and task, and strips
of failed episodes run again from their records (and said to reproduce only when they do)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from lovmm.core.atomic import atomic_write_json
from lovmm.eval import cli
from lovmm.eval.review import (
    ReviewError,
    base_method,
    choose_strips,
    classify,
    markdown,
    review,
    summarise_failures,
)
from lovmm.eval.runner import evaluate

ROOT = Path(__file__).resolve().parents[2]
TABLETOP = "carpet-bed-put-block-in-bowl"
F, H = "livingroom-carpet-bed-put-block-in-bowl", "livingroom-carpet-bed-put-block-in-bowl-6dof"

MISS_FLOOR = {"ok": False, "pick_ok": False, "place_ok": None, "reason": "nothing attached: the suction touched a fixed surface"}
MISS_BOWL = {"ok": False, "pick_ok": False, "place_ok": None, "reason": "nothing attached: the suction touched brown bowl"}
PLACED = {"ok": True, "pick_ok": True, "place_ok": True, "reason": "placed"}
NAV_OK = [{"goal": [0, 0, 0], "localised": True, "arrived": True, "observes": "bed", "truth": "bed"}]


def rec(task=F, tsr=0.0, steps=(PLACED,), seed=0, method="lovmm-seed0", **over):
    r = {"task": task, "kind": "ovmm", "seed": seed, "method": method, "nav": "map", "tsr": tsr,
         "parse": {"ok": True}, "navigation": NAV_OK, "steps": [dict(s) for s in steps],
         "failure_reasons": [s["reason"] for s in steps if not s["ok"]]}
    return {**r, **over}


def test_each_failure_class():
    assert classify(rec(tsr=1.0)) is None and classify(rec(tsr=None)) is None  # solved, unbuildable
    lost = rec(navigation=[{**NAV_OK[0], "arrived": False}], failure_reasons=["navigation to 'the bed': no path"])
    assert classify(lost)["class"] == "navigate" and classify(lost)["reason"] == "navigation to 'the bed': no path"
    never = classify(rec(steps=(MISS_BOWL, MISS_FLOOR, MISS_BOWL)))
    assert never["class"] == "never picked" and never["missed"] == 3 and never["reason"] == "the suction touched brown bowl"
    assert classify(rec(task=H, tsr=0.0, tsr_planar=1.0))["class"] == "not seated"
    assert classify(rec(task=F, tsr=0.0, tsr_planar=1.0))["class"] == "nothing matched"  # F is no 6-DoF task
    part = classify(rec(tsr=0.5, steps=(PLACED, MISS_FLOOR, PLACED)))
    assert part["class"] == "partial" and part["missed"] == 1 and part["touched"] == ["a fixed surface"]
    assert classify(rec(tsr=0.0))["class"] == "nothing matched"


def test_the_summary_pools_seeds_and_keeps_last_apart():
    assert base_method("lovmm-se3fine-seed2") == "lovmm-se3fine"
    assert base_method("lovmm-se3fine-seed2@last") == "lovmm-se3fine@last"
    records = [rec(tsr=1.0, seed=0), rec(tsr=0.5, seed=1, method="lovmm-seed1", steps=(PLACED, MISS_BOWL)),
               rec(tsr=0.0, seed=2, steps=(MISS_FLOOR,)), rec(tsr=0.0, seed=3, method="lovmm-seed0@last")]
    s = summarise_failures(records)
    assert set(s) == {"lovmm", "lovmm@last"}
    f = s["lovmm"]["F"]
    assert f["episodes"] == 3 and f["failed"] == 2
    assert f["classes"]["partial"] == 1 and f["classes"]["never picked"] == 1 and f["classes"]["nothing matched"] == 0
    assert f["missed_picks"] == 2 and f["failed_steps"] == 3 and f["missed_pick_share"] == pytest.approx(2 / 3, abs=1e-4)
    by_n = summarise_failures([rec(n=1), rec(n=100), rec(n=100, nav="fnr")])
    assert set(by_n) == {"lovmm n=1", "lovmm n=100", "FNR+lovmm n=100"}  # demo counts and routes apart
    md = markdown(s, [])
    assert "| F | 3 | 66.7 | – | – | – | 33.3 | – | 33.3 | – | 67 | brown bowl (1), a fixed surface (1) |" in md


def test_strips_take_one_of_each_class_first():
    records = [rec(tsr=0.0, seed=s) for s in range(3)] + [rec(tsr=0.5, seed=7)] + [rec(tsr=1.0, seed=8)]
    chosen = choose_strips(records, 2)
    assert [(r["seed"], r["tsr"]) for r in chosen] == [(0, 0.0), (7, 0.5)]
    assert [r["seed"] for r in choose_strips(records, 3)] == [0, 7, 1]


def test_review_reruns_a_failed_episode_and_draws_its_strip(tmp_path, capsys):
    torch.set_num_threads(1)
    folder = tmp_path / "untrained"
    (record,) = evaluate(f"untrained:{ROOT / 'configs' / 'tiny.yaml'}", [TABLETOP], 1, folder, max_steps=2, progress=False)
    assert record["tsr"] < 1.0  # an untrained model fails this episode
    out = tmp_path / "review"
    assert cli.main(["--review", str(folder), "--strips", "1", "--out", str(out), "--no-progress"]) == 0
    result = json.loads((out / "review.json").read_text())
    (strip,) = result["strips"]
    assert strip["reproduced"] and strip["seed"] == record["seed"] and strip["letter"] == "F"
    assert (out / strip["png"]).read_bytes()[:4] == b"\x89PNG"
    md = (out / "review.md").read_text()
    assert f"]({strip['png']})" in md and f"Command: `lovmm eval --review {folder} --strips 1" in md
    assert "pick lifted (the evaluator's record of the rerun): not recorded for this kind of episode" in md  # tabletop
    assert "manipulation = untrained" in md and result["labels"][0]["manipulation"] == "untrained"
    # an episode record that the code no longer gives is drawn and said not to reproduce
    path = next(folder.rglob("episodes/*/*.json"))
    changed = json.loads(path.read_text())
    changed["steps"][0]["pick_pose"] = [v + 1e-8 for v in changed["steps"][0]["pick_pose"]]  # float noise: the same
    atomic_write_json(path, changed)
    assert review([folder], tmp_path / "noise", strips=1, progress=False)["strips"][0]["reproduced"]
    changed["steps"][0]["pick_pose"] = [9.0] * 7
    atomic_write_json(path, changed)
    stale = tmp_path / "again" / "strips" / "old" / "A-seed9.png"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"an earlier review's strip")
    result = review([folder], tmp_path / "again", strips=1, progress=False)
    assert not stale.exists()  # the folder holds only this review's strips
    assert result["strips"][0]["reproduced"] is False
    assert "did not reproduce" in (tmp_path / "again" / "review.md").read_text()


def test_bad_review_input_is_one_line(tmp_path, capsys):
    assert cli.main(["--review", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not exist" in err[0]
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ReviewError, match="no scored episode"):
        review([empty], tmp_path / "o", progress=False)
    gone = tmp_path / "gone"
    atomic_write_json(gone / "run.json", {"method": "lovmm", "checkpoint": str(tmp_path / "x.ckpt")})
    atomic_write_json(gone / "episodes" / F / "000000.json", {**rec(), "checkpoint": str(tmp_path / "x.ckpt")})
    with pytest.raises(ReviewError, match="does not exist here"):
        review([gone], tmp_path / "o", strips=1, progress=False)
