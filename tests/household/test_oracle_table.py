"""The OVMM oracle table (slow): 20 seeds per task, with navigation.

For every OVMM task and test seed 0-19 whose layout can be built (a seed whose layout cannot be
built is counted and left out, as ``lovmm eval`` does, through the same functions):

All with the robot's own view. ``lovmm.eval.studies.oracle_household`` writes the same agent column as
a results table (JSON + Markdown), with the learned embedder or any other.

- **oracle (GT nav)**: the oracle with the scene's canonical standing poses solves the task;
- **localization (map)**: the full agent on a ``semantic`` map of the scene (built once per
  scene, then queried from each seed's random start) localises every workspace phrase so that
  the standing pose it drives to observes that workspace;
- **agent (map nav + oracle)**: that agent, manipulating with the oracle, solves the task
  (``lovmm eval``'s OVMM episode with the oracle policy and the scene's map).

Run: ``python -m pytest tests/household/test_oracle_table.py -m slow -s`` (prints the table).
"""

from __future__ import annotations

import pytest

from lovmm.demos.oracle import run_oracle
from lovmm.eval.episodes import OraclePolicy, is_unbuildable, reset_or_reason
from lovmm.eval.ovmm import run_ovmm_episode
from lovmm.registry import TASKS
from lovmm.sim.household_env import OvmmEnv
from lovmm.task_table import TASK_TABLE as OVMM_TASKS

N_SEEDS = 20
_MAPS: dict[str, object] = {}


def _scene_map(scene: str):
    if scene not in _MAPS:
        from lovmm.demos.household import scene_map

        _MAPS[scene] = scene_map(scene, "semantic")
    return _MAPS[scene]


def _row(spec) -> dict:
    """Rates over the seeds whose layout can be built; ``unbuildable`` counts the others."""
    oracle = localized = agent_ok = n = unbuildable = 0
    failures = []
    for seed in range(N_SEEDS):
        with OvmmEnv(spec.name, "test", seed) as env:
            if reset_or_reason(env) is not None:
                unbuildable += 1
                continue
            oracle += run_oracle(env).tsr >= 1 - 1e-6
        rec, _ = run_ovmm_episode(spec.name, "test", seed, OraclePolicy(), nav="map", grid=_scene_map(spec.scene),
                                  embedder="semantic", view="robot")
        assert not is_unbuildable(rec), f"seed {seed} of {spec.name} was buildable once and not the second time"
        n += 1
        localized += len(rec["localized"]) == len(spec.workspaces) and all(rec["localized"].values())
        agent_ok += rec["solved"]
        if rec["failure_reasons"]:
            failures.append(f"seed {seed}: {rec['failure_reasons'][0]}")
    n = max(n, 1)
    return {"oracle": oracle / n, "localized": localized / n, "agent": agent_ok / n, "unbuildable": unbuildable,
            "failures": failures}


@pytest.mark.slow
@pytest.mark.timeout(7200)
def test_ovmm_oracle_and_localization_table(capsys) -> None:
    rows = {}
    for spec in OVMM_TASKS:
        if spec.tabletop not in TASKS:
            pytest.fail(f"tabletop task {spec.tabletop} of {spec.name} is not registered")
        rows[spec.name] = _row(spec)
        with capsys.disabled():
            r = rows[spec.name]
            print(f"{spec.letter} {spec.name:<48} oracle {r['oracle']:.2f}  localized {r['localized']:.2f}  "
                  f"agent {r['agent']:.2f}  unbuildable {r['unbuildable']}  {'; '.join(r['failures'][:2])}", flush=True)
    # a task whose layouts often cannot be built is a bug of its own, not a smaller table
    bad = {n: r for n, r in rows.items()
           if r["oracle"] < 0.95 or r["localized"] < 0.95 or r["unbuildable"] > N_SEEDS // 10}
    assert not bad, bad
