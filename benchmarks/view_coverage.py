"""How much of each workspace does the robot see where the map sends it? Coverage of the map's standing poses, as JSON.

The agent drives to the standing pose its map query returns and observes the 1.0 x 0.5 m area at
the calibrated offset in front of it (the robot's own view). At the workspace's canonical
standing pose that view is the whole region; a pose a few centimetres off cuts part of it, and
an object there cannot be seen, so neither a learned model nor a person could pick it from that
image. This reads the navigation records of OVMM episodes (``lovmm eval`` folders) and reports,
per scene workspace, the goals the map gave, their offset from the canonical pose and the share of
the region inside the view from there (``SceneWorkspace.view_coverage``)::

    python benchmarks/view_coverage.py runs/table1_v2/eval/seen/lovmm-se3fine/seed-0 \\
        --out benchmarks/results/view_coverage_lseg_tiny.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np


def coverage(folders: list[str]) -> dict[str, Any]:
    """Per (scene, workspace): the map's goals (counted), their offset from the canonical standing pose
    (cm along and across the robot's heading, degrees of yaw) and the view's coverage of the region."""
    from lovmm.eval.tables import collect_all
    from lovmm.geometry import wrap_angle
    from lovmm.sim.household_env import OvmmEnv

    goals: dict[tuple[str, str], dict[tuple[float, ...], int]] = defaultdict(lambda: defaultdict(int))
    envs: dict[str, Any] = {}  # scene -> an episode env of it (for its layout)
    for rec in collect_all(folders):
        if rec.get("kind") != "ovmm":
            continue
        if str(rec["scene"]) not in envs:
            env = OvmmEnv(str(rec["task"]), str(rec.get("split", "test")), int(rec["seed"]))
            env.reset()
            envs[str(rec["scene"])] = env
        for nav in rec.get("navigation") or []:
            if nav.get("goal") is None or not nav.get("workspace"):
                continue
            goals[(str(rec["scene"]), str(nav["truth"] or nav["workspace"]))][tuple(round(float(v), 4) for v in nav["goal"])] += 1
    out: dict[str, Any] = {}
    for (scene, ws_name), seen in sorted(goals.items()):
        ws = envs[scene].layout.workspace(ws_name)
        canon = ws.standing_pose
        c, s = math.cos(canon[2]), math.sin(canon[2])
        rows = []
        for goal, count in sorted(seen.items(), key=lambda kv: -kv[1]):
            g = np.asarray(goal, dtype=np.float64)
            d = g[:2] - canon[:2]
            yaw = math.degrees(float(wrap_angle(g[2] - canon[2])))
            rows.append({"goal": list(goal), "navigations": count, "along_cm": round(100 * float(d @ (c, s)), 1),
                         "across_cm": round(100 * float(d @ (-s, c)), 1), "yaw_deg": round(yaw, 1),
                         "coverage": round(float(ws.view_coverage(g)), 3)})
        n = sum(r["navigations"] for r in rows)
        out[f"{scene}: {ws_name}"] = {
            "canonical": [round(float(v), 4) for v in canon], "navigations": n,
            "mean_coverage": round(sum(r["coverage"] * r["navigations"] for r in rows) / n, 3), "goals": rows}
    for env in envs.values():
        env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="+", help="lovmm eval output folders (their episodes/ records are read)")
    ap.add_argument("--out", help="write the JSON here (else stdout)")
    args = ap.parse_args(argv)
    missing = [f for f in args.folders if not Path(f).is_dir()]
    if missing:
        raise SystemExit(f"view_coverage: no such folder {', '.join(missing)}; give `lovmm eval --out` folders")
    report = {"command": "python benchmarks/view_coverage.py " + " ".join(argv if argv is not None else sys.argv[1:]),
              "what": ("share of each workspace's region inside the robot's calibrated view from the standing poses the "
                       "map query gave (1.0 at the canonical pose), and their offset from it"),
              "workspaces": coverage(args.folders)}
    if args.out:
        from lovmm.data.episode import atomic_write_json

        atomic_write_json(args.out, report)
    for name, row in report["workspaces"].items():
        print(f"{name}: coverage {row['mean_coverage']:.3f} over {row['navigations']} navigations", file=sys.stderr)
    if not args.out:
        print(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
