"""The OVMM oracle table (slow): 20 seeds per task, with navigation.

For every OVMM task and seed:

- **oracle (GT nav)**: the oracle with the scene's ground-truth standing poses solves the task;
- **localization (map)**: the full agent on a ``semantic`` map of the scene (built once per
  scene, then queried from each seed's random start) localises every workspace phrase so that
  the standing pose it drives to observes that workspace;
- **agent (map nav + oracle)**: that agent, manipulating with the oracle, solves the task.

Run: ``python -m pytest tests/household/test_oracle_table.py -m slow -s`` (prints the table).
"""

from __future__ import annotations

import pytest

from lovmm.agent import OvmmAgent
from lovmm.registry import SCENES, TASKS
from lovmm.sim.household_env import OvmmEnv
from lovmm.sim.household_oracle import run_oracle
from lovmm.task_table import TASK_TABLE as OVMM_TASKS

N_SEEDS = 20
_MAPS: dict[str, object] = {}


def _scene_map(scene: str):
    if scene not in _MAPS:
        from lovmm.mapping.builder import build_map
        from lovmm.sim.world import World

        with World() as world:
            layout = SCENES.build(scene).load(world.cid)
            _MAPS[scene] = build_map(layout, scene_name=scene)
    return _MAPS[scene]


def _row(spec) -> dict:
    """Counts over the first N_SEEDS seeds whose layout is valid (a seed the task cannot lay out is
    skipped and counted, as demonstration generation skips it)."""
    from lovmm.sim.tasks.base import TaskResetError

    oracle = localized = agent_ok = n = skipped = 0
    failures = []
    seed = -1
    while n < N_SEEDS:
        seed += 1
        with OvmmEnv(spec.name, "test", seed) as env:
            try:
                env.reset()
            except TaskResetError:
                skipped += 1
                continue
            ep = run_oracle(env)
            oracle += ep.tsr >= 1 - 1e-6
        n += 1
        with OvmmEnv(spec.name, "test", seed) as env:
            env.reset()
            run = OvmmAgent(nav="map").run(env, grid=_scene_map(spec.scene))
            ok_loc = len(run.localized) == len(spec.workspaces) and all(run.localized.values())
            localized += ok_loc
            agent_ok += run.tsr >= 1 - 1e-6
            if run.failures:
                failures.append(f"seed {seed}: {run.failures[0]}")
    return {"oracle": oracle / n, "localized": localized / n, "agent": agent_ok / n, "skipped": skipped,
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
                  f"agent {r['agent']:.2f}  skipped {r['skipped']}  {'; '.join(r['failures'][:2])}", flush=True)
    bad = {n: r for n, r in rows.items() if r["oracle"] < 0.95 or r["localized"] < 0.95}
    assert not bad, bad
