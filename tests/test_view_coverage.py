"""lovmm.eval.studies.view_coverage: the share of a workspace the robot sees from the map's standing poses."""

from __future__ import annotations

import json

import pytest

from lovmm.core.atomic import atomic_write_json
from lovmm.eval.studies import view_coverage as mod

TASK = "livingroom-carpet-bed-put-block-in-bowl"


def _record(goal, ws="living room carpet"):
    return {"task": TASK, "kind": "ovmm", "scene": "living-room-a", "split": "test", "seed": 0, "tsr": 0.0,
            "navigation": [{"workspace": ws, "truth": ws, "goal": goal, "localised": True, "arrived": True}]}


def test_the_canonical_pose_sees_all_and_an_offset_one_less(tmp_path):
    from lovmm.sim.household_env import OvmmEnv

    env = OvmmEnv(TASK, "test", 0)
    env.reset()
    canon = [float(v) for v in env.layout.workspace("living room carpet").standing_pose]
    env.close()
    ahead = [canon[0] + 0.1, canon[1], canon[2]] if abs(canon[2]) < 0.1 else [canon[0], canon[1] + 0.1, canon[2]]
    for i, goal in enumerate([canon, canon, ahead]):
        atomic_write_json(tmp_path / "episodes" / TASK / f"{i:06d}.json", {**_record(goal), "seed": i})
    out = mod.coverage([str(tmp_path)])["living-room-a: living room carpet"]
    assert out["navigations"] == 3 and len(out["goals"]) == 2
    first, second = out["goals"]
    assert first["navigations"] == 2 and first["coverage"] == pytest.approx(1.0)
    assert first["along_cm"] == pytest.approx(0.0) and first["across_cm"] == pytest.approx(0.0)
    assert second["coverage"] < 1.0 and abs(second["along_cm"]) + abs(second["across_cm"]) == pytest.approx(10.0)
    assert out["mean_coverage"] == pytest.approx((2 * 1.0 + second["coverage"]) / 3, abs=1e-3)
    with pytest.raises(SystemExit, match="no such folder"):
        mod.main([str(tmp_path / "missing")])


def test_queries_report_the_aimed_and_the_cell_pose_of_every_workspace(tmp_path):
    out = tmp_path / "q.json"
    assert mod.main(["--queries", "--scenes", "bedroom-a", "--embedder", "semantic", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    rows = report["workspaces"]
    assert set(rows) == {"bedroom-a: bedroom sofa", "bedroom-a: bedroom chair"}
    for row in rows.values():
        assert row["aimed"]["aimed"] and not row["cell"]["aimed"]
        assert 0.85 <= row["aimed"]["coverage"] <= 1.0 and 0.0 < row["cell"]["coverage"] <= 1.0
    assert report["summary"]["aimed"]["min"] == min(r["aimed"]["coverage"] for r in rows.values())
    with pytest.raises(SystemExit, match="unknown scene nowhere"):
        mod.main(["--queries", "--scenes", "nowhere"])
    with pytest.raises(SystemExit, match="not both"):
        mod.main(["--queries", str(tmp_path)])
