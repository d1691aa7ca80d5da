"""How much do the simulator's 6-DoF tasks punish a 3-DoF placement? The oracle against the oracle
with roll and pitch of every place pose zeroed (yaw and height kept), as JSON.

A 3-DoF method such as CLIPort can at best do what the yaw-only oracle does, so a task on which
the two score alike does not tell 6-DoF methods from 3-DoF ones::

    python benchmarks/oracle_3dof.py --tasks carpet-bed-pack-shapes-6dof,basket-table-put-towels-6dof --seeds 20
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

DEFAULT_TASKS = ("carpet-bed-put-block-in-bowl-6dof,carpet-bed-pack-shapes-6dof,"
                 "ground-drawer-sort-toys-6dof,basket-table-put-towels-6dof")


def yaw_only(quat_xyzw: np.ndarray) -> np.ndarray:
    """The quaternion (x, y, z, w) with its roll and pitch removed: a pure rotation about z by its yaw."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=DEFAULT_TASKS)
    ap.add_argument("--seeds", type=int, default=20, help="test seeds per task")
    args = ap.parse_args(argv)
    from lovmm.eval.episodes import OraclePolicy, run_episode

    class YawOnlyOracle(OraclePolicy):
        name = "oracle-3dof"

        def act(self, env, pick_obs, place_obs, lang):
            out = super().act(env, pick_obs, place_obs, lang)
            place = np.array(out["place_pose"], dtype=np.float64)
            place[3:] = yaw_only(place[3:])
            out["place_pose"] = place
            return out

    results = {}
    for task in [t.strip() for t in args.tasks.split(",") if t.strip()]:
        row = {}
        for policy in (OraclePolicy(), YawOnlyOracle()):
            tsr = [run_episode(task, "test", seed, policy, nav="map")[0]["tsr"] for seed in range(args.seeds)]
            row[policy.name] = round(100 * float(np.mean(tsr)), 1)
        results[task] = row
        print(f"{task}: oracle {row['oracle']} %, yaw-only oracle {row['oracle-3dof']} %", file=sys.stderr, flush=True)
    print(json.dumps({"seeds": args.seeds, "tsr_percent": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
