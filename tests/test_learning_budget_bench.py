"""benchmarks/learning_budget.py: the paired comparison of two methods over the same test episodes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "learning_budget.py"


def _bench():
    spec = importlib.util.spec_from_file_location("learning_budget", PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rec(method, task, seed, tsr):
    return {"method": method, "task": task, "seed": seed, "tsr": tsr}


def test_paired_difference_uses_only_shared_episodes():
    lb = _bench()
    recs = [_rec("a", "t", s, 1.0) for s in range(20)] + [_rec("b", "t", s, 0.5 if s % 2 else 1.0) for s in range(20)]
    recs.append(_rec("a", "t", 99, 0.0))  # no partner in b: ignored
    p = lb.paired_difference(recs, "a", "b")
    assert p["episodes"] == 20 and p["mean"] == 25.0
    assert p["a_better"] == 10 and p["b_better"] == 0
    assert p["ci95"][0] <= 25.0 <= p["ci95"][1] and p["ci95"][0] > 0


def test_paired_difference_without_shared_episodes_is_none():
    lb = _bench()
    assert lb.paired_difference([_rec("a", "t", 0, 1.0), _rec("b", "u", 0, 1.0)], "a", "b") is None


def test_dry_run_prints_every_phase(tmp_path, capsys):
    lb = _bench()
    assert lb.main(["--dry-run", "--out", str(tmp_path / "lb")]) == 0
    out = capsys.readouterr().out
    for phrase in ("lovmm demos", "lovmm fit", "lovmm eval --select", "--split val", "--episodes 100 --split test",
                   "--checkpoint.save_top_k=-1", "untrained:configs/tiny.yaml"):
        assert phrase in out, phrase
