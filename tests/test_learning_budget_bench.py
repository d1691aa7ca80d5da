"""benchmarks/learning_budget.py: the paired comparison of two methods over the same test episodes."""

from __future__ import annotations


def _rec(method, task, seed, tsr):
    return {"method": method, "task": task, "seed": seed, "tsr": tsr}


def test_paired_difference_uses_only_shared_episodes(load_benchmark):
    lb = load_benchmark("learning_budget")
    recs = [_rec("a", "t", s, 1.0) for s in range(20)] + [_rec("b", "t", s, 0.5 if s % 2 else 1.0) for s in range(20)]
    recs.append(_rec("a", "t", 99, 0.0))  # no partner in b: ignored
    p = lb.paired_difference(recs, "a", "b")
    assert p["episodes"] == 20 and p["mean"] == 25.0
    assert p["a_better"] == 10 and p["b_better"] == 0
    assert p["ci95"][0] <= 25.0 <= p["ci95"][1] and p["ci95"][0] > 0


def test_paired_difference_without_shared_episodes_is_none(load_benchmark):
    lb = load_benchmark("learning_budget")
    assert lb.paired_difference([_rec("a", "t", 0, 1.0), _rec("b", "u", 0, 1.0)], "a", "b") is None


def test_dry_run_prints_every_phase(load_benchmark, tmp_path, capsys):
    lb = load_benchmark("learning_budget")
    assert lb.main(["--dry-run", "--out", str(tmp_path / "lb")]) == 0
    out = capsys.readouterr().out
    for phrase in ("lovmm demos", "lovmm fit", "lovmm eval --select", "--split val", "--episodes 100 --split test",
                   "--checkpoint.save_top_k=-1", "untrained:configs/tiny.yaml"):
        assert phrase in out, phrase
