"""How much of each workspace does the robot see where the map sends it? Coverage of the map's standing poses, as JSON.

The agent drives to the standing pose its map query returns and observes the 1.0 x 0.5 m area at
the calibrated offset in front of it (the robot's own view). At the workspace's canonical
standing pose that view is the whole region; a pose a few centimetres off cuts part of it, and
an object there cannot be seen, so neither a learned model nor a person could pick it from that
image. This reads the navigation records of OVMM episodes (``lovmm eval`` folders) and reports,
per scene workspace, the goals the map gave, their offset from the canonical pose and the share of
the region inside the view from there (``SceneWorkspace.view_coverage``)::

    python -m lovmm.eval.studies.view_coverage runs/table1_v2/eval/seen/lovmm-se3fine/seed-0 \\
        --out benchmarks/results/view_coverage_lseg_tiny.json

``--queries`` needs no episodes: it builds each scene's map (``--embedder``, default the agent's),
queries every workspace by its own phrase, with the aimed standing pose and with the best free
cell (``localize(aim=False)``, the pose before the aim), and reports both::

    python -m lovmm.eval.studies.view_coverage --queries --out benchmarks/results/view_coverage_queries_lseg_tiny.json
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

from lovmm.eval.studies import command as study_command


def offset(ws: Any, goal: Any) -> dict[str, float]:
    """A base pose's offset from the workspace's canonical standing pose (cm along and across the
    robot's heading, degrees of yaw) and the share of the region inside its view."""
    from lovmm.geometry import wrap_angle

    canon = ws.standing_pose
    c, s = math.cos(canon[2]), math.sin(canon[2])
    g = np.asarray(goal, dtype=np.float64)
    d = g[:2] - canon[:2]
    return {"along_cm": round(100 * float(d @ (c, s)), 1), "across_cm": round(100 * float(d @ (-s, c)), 1),
            "yaw_deg": round(math.degrees(float(wrap_angle(g[2] - canon[2]))), 1),
            "coverage": round(float(ws.view_coverage(g)), 3)}


def query_coverage(scenes: list[str], embedder: str | None = None) -> dict[str, Any]:
    """Per (scene, workspace): the map query's standing pose for the workspace's own phrase, aimed and
    as the best free cell, its offset from the canonical pose and the view's coverage."""
    from lovmm.demos.household import default_embedder
    from lovmm.mapping.builder import build_map
    from lovmm.mapping.query import localize
    from lovmm.registry import SCENES
    from lovmm.sim.world import World

    out: dict[str, Any] = {}
    for scene in scenes:
        with World() as world:
            layout = SCENES.build(scene).load(world.cid)
            grid = build_map(layout, embedder=default_embedder() if embedder is None else embedder, scene_name=scene)
            for ws in layout.workspaces.values():
                row: dict[str, Any] = {"canonical": [round(float(v), 4) for v in ws.standing_pose]}
                for key, aim in (("aimed", True), ("cell", False)):
                    q = localize(grid, ws.name, aim=aim)
                    row[key] = {"goal": [round(float(v), 4) for v in q.standing_xy_yaw], "aimed": bool(q.aimed),
                                **offset(ws, q.standing_xy_yaw)}
                out[f"{scene}: {ws.name}"] = row
    return out


def coverage(folders: list[str]) -> dict[str, Any]:
    """Per (scene, workspace): the map's goals (counted), their offset from the canonical standing pose
    (cm along and across the robot's heading, degrees of yaw) and the view's coverage of the region."""
    from lovmm.eval.tables import collect_all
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
        rows = [{"goal": list(goal), "navigations": count, **offset(ws, goal)}
                for goal, count in sorted(seen.items(), key=lambda kv: -kv[1])]
        n = sum(r["navigations"] for r in rows)
        out[f"{scene}: {ws_name}"] = {
            "canonical": [round(float(v), 4) for v in ws.standing_pose], "navigations": n,
            "mean_coverage": round(sum(r["coverage"] * r["navigations"] for r in rows) / n, 3), "goals": rows}
    for env in envs.values():
        env.close()
    return out


def _summary(rows: list[dict[str, Any]]) -> dict[str, float]:
    cov = [r["coverage"] for r in rows]
    return {"min": min(cov), "mean": round(sum(cov) / len(cov), 3), "max": max(cov)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("folders", nargs="*", help="lovmm eval output folders (their episodes/ records are read)")
    ap.add_argument("--queries", action="store_true",
                    help="no episodes: query each scene's workspaces on its map, aimed and as the best cell")
    ap.add_argument("--scenes", default="all", help="with --queries: scene names, comma-separated, or 'all'")
    ap.add_argument("--embedder", default=None, help="with --queries: the map embedder (default: the agent's)")
    ap.add_argument("--out", help="write the JSON here (else stdout)")
    args = ap.parse_args(argv)
    command = study_command("view_coverage", argv if argv is not None else sys.argv[1:])
    if args.queries == bool(args.folders):
        raise SystemExit("view_coverage: give `lovmm eval --out` folders, or --queries (not both)")
    if args.queries:
        from lovmm.registry import SCENES

        known = SCENES.names()
        scenes = known if args.scenes == "all" else [s.strip() for s in args.scenes.split(",") if s.strip()]
        unknown = [s for s in scenes if s not in known]
        if unknown or not scenes:
            raise SystemExit(f"view_coverage: unknown scene {', '.join(unknown) or '(none given)'}; known: {', '.join(known)}")
        rows = query_coverage(scenes, args.embedder)
        report = {"command": command, "embedder": args.embedder or "the agent's default",
                  "what": ("share of each workspace's region inside the robot's calibrated view from the standing pose the "
                           "map query gives for the workspace's own phrase (1.0 at the canonical pose): aimed (the default) "
                           "and as the best free cell facing the region (aim=False, the pose before the aim)"),
                  "summary": {key: _summary([r[key] for r in rows.values()]) for key in ("aimed", "cell")},
                  "workspaces": rows}
        lines = [f"{name}: coverage {row['cell']['coverage']:.3f} (cell) -> {row['aimed']['coverage']:.3f} (aimed)"
                 for name, row in rows.items()]
    else:
        missing = [f for f in args.folders if not Path(f).is_dir()]
        if missing:
            raise SystemExit(f"view_coverage: no such folder {', '.join(missing)}; give `lovmm eval --out` folders")
        report = {"command": command,
                  "what": ("share of each workspace's region inside the robot's calibrated view from the standing poses the "
                           "map query gave (1.0 at the canonical pose), and their offset from it"),
                  "workspaces": coverage(args.folders)}
        lines = [f"{name}: coverage {row['mean_coverage']:.3f} over {row['navigations']} navigations"
                 for name, row in report["workspaces"].items()]
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, report)
    for line in lines:
        print(line, file=sys.stderr)
    if not args.out:
        print(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
