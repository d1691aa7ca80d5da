"""The OVMM oracle with map navigation and the robot's own view: per-task success over N seeds.

    python -m lovmm.eval.studies.oracle_household [--tasks all|A,F,...] [--seeds 20] [--embedder NAME[:CKPT]]
        [--workers 1] [--out benchmarks/results/oracle_household_20seeds]

Every episode is ``lovmm eval``'s OVMM episode (``lovmm.eval.ovmm.run_ovmm_episode``) with the
oracle policy: the agent parses the household instruction (rules parser), localises each
workspace phrase on the map of the scene (built once per scene with ``--embedder``; default the
agent's), drives to the standing pose the map query gives with the base controller, observes
with the robot's own view (``OvmmEnv(view="robot")``) and manipulates with the simulator's
oracle (its pick moved onto what the robot sees, its place in the frame of the robot's view),
with the paper's additional pick-and-place step on. Seeds are ``lovmm eval``'s test seeds.

Writes ``<out>.json`` (per task: episodes, solved, mean TSR, localised, unbuildable seeds and the
first failures, with the labels) and ``<out>.md``; rerunning keeps the tasks already in the JSON
(delete it to start over). Labels: observation frame = robot view; map embedder = the name;
navigation = map; manipulation = oracle.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from lovmm.eval.studies import command

GOAL = 0.95
_MAPS: dict[tuple[str, str], Any] = {}


def labels(embedder: str) -> dict[str, str]:
    """What was oracle or ground truth in this table."""
    semantic = embedder.split(":")[0] == "semantic"
    return {"observation frame": "robot view (camera-to-robot calibration)",
            "map embedder": embedder + (" (ground-truth semantic labels: an oracle)" if semantic else " (learned)"),
            "navigation": "map (the map query's standing poses, base controller)",
            "manipulation": "oracle (simulator expert)", "parser": "rules (no benchmark workspace list)",
            "rooms": ("the scene's floor plan (oracle)" if os.environ.get("LOVMM_MAP_ROOMS") == "floor-plan"
                      else "the map's own (segmented and named on the map)"),
            "extra step": "on (the oracle's extra pick-and-place after each cross-workspace place)",
            "episode end": "the benchmark's (success check and step budget)"}


def run_task(args: tuple[str, int, str]) -> dict[str, Any]:
    """All seeds of one task; returns its row."""
    from lovmm.demos.household import scene_map
    from lovmm.eval.episodes import OraclePolicy, is_unbuildable
    from lovmm.eval.ovmm import run_ovmm_episode
    from lovmm.eval.runner import eval_seeds
    from lovmm.task_table import BY_LETTER

    letter, n_seeds, embedder = args
    spec = BY_LETTER[letter]
    key = (spec.scene, embedder)
    t0 = time.perf_counter()
    if key not in _MAPS:
        _MAPS[key] = scene_map(spec.scene, embedder)
    map_s = time.perf_counter() - t0
    solved = localized = n = unbuildable = 0
    tsrs, walls, failures = [], [], []
    for seed in eval_seeds("test", n_seeds):
        rec, _ = run_ovmm_episode(spec.name, "test", seed, OraclePolicy(), nav="map", grid=_MAPS[key],
                                  embedder=embedder, view="robot")
        if is_unbuildable(rec):
            unbuildable += 1
            continue
        n += 1
        solved += bool(rec["solved"])
        tsrs.append(float(rec["tsr"]))
        walls.append(float(rec["wall_s"]))
        loc = rec.get("localized") or {}
        localized += bool(loc) and all(loc.values())
        if not rec["solved"]:
            failures.append(f"seed {seed}: {(rec.get('failure_reasons') or ['TSR below 1'])[0]}")
    n1 = max(n, 1)
    return {"letter": letter, "task": spec.name, "scene": spec.scene, "episodes": n, "solved": solved,
            "success_rate": round(solved / n1, 4), "mean_tsr": round(sum(tsrs) / n1, 4),
            "localized_rate": round(localized / n1, 4), "unbuildable_seeds": unbuildable,
            "meets_goal": solved / n1 >= GOAL, "failures": failures[:5],
            "median_episode_s": round(statistics.median(walls), 2) if walls else None, "map_build_s": round(map_s, 1)}


def markdown(doc: dict[str, Any]) -> str:
    """The table as Markdown, with its labels in the caption."""
    lab = "; ".join(f"{k}: {v}" for k, v in doc["labels"].items())
    lines = [f"### OVMM oracle with map navigation and the robot's own view ({doc['seeds']} test seeds per task)", "",
             f"Labels: {lab}.", "", *_command_lines(doc), "",
             "| task | name | episodes | solved % | mean TSR % | localised % | unbuildable | first failure |",
             "|---|---|---:|---:|---:|---:|---:|---|"]
    for row in sorted(doc["tasks"].values(), key=lambda r: r["letter"]):
        fail = row["failures"][0].replace("|", "/") if row["failures"] else ""
        lines.append(f"| {row['letter']} | {row['task']} | {row['episodes']} | {100 * row['success_rate']:.1f} | "
                     f"{100 * row['mean_tsr']:.1f} | {100 * row['localized_rate']:.1f} | {row['unbuildable_seeds']} | "
                     f"{fail} |")
    rows = list(doc["tasks"].values())
    if rows:
        lines += ["", (f"Tasks at or above {GOAL:.0%}: {sum(r['meets_goal'] for r in rows)} of {len(rows)}; "
                       f"mean success {100 * sum(r['success_rate'] for r in rows) / len(rows):.1f} %.")]
    if doc.get("note"):
        lines += ["", doc["note"]]
    return "\n".join(lines) + "\n"


def _command_lines(doc: dict[str, Any]) -> list[str]:
    """Which command produced which rows: a resumed table can hold rows of several runs."""
    by_cmd: dict[str, list[str]] = {}
    for row in sorted(doc["tasks"].values(), key=lambda r: r["letter"]):
        by_cmd.setdefault(row.get("command") or "", []).append(row["letter"])
    if len(by_cmd) <= 1:
        return [f"Command: `{next(iter(by_cmd), '') or doc['command']}`"]
    return ["Commands (the table was resumed; each run kept the rows before it):"] + [
        f"- {','.join(ls)}: " + (f"`{cmd}`" if cmd else "an earlier run of this script, command not recorded")
        for cmd, ls in by_cmd.items()]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default="all", help="letters A-P, comma-separated, or 'all'")
    ap.add_argument("--seeds", type=int, default=20, help="test seeds per task (lovmm eval's)")
    ap.add_argument("--embedder", default=None, help="map embedder spec NAME[:CKPT] (default: the agent's)")
    ap.add_argument("--workers", type=int, default=1, help="tasks run side by side (one process each)")
    ap.add_argument("--out", default="benchmarks/results/oracle_household_20seeds", help="output path without suffix")
    args = ap.parse_args(argv)
    from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
    from lovmm.demos.household import default_embedder, embedder_label
    from lovmm.task_table import BY_LETTER

    letters = list(BY_LETTER) if args.tasks == "all" else [t.strip().upper() for t in args.tasks.split(",") if t.strip()]
    bad = [t for t in letters if t not in BY_LETTER]
    if bad or args.seeds < 1 or args.workers < 1:
        print(f"oracle_household: error: tasks must be letters A-P (got {', '.join(bad) or 'none bad'}), "
              f"--seeds and --workers at least 1", file=sys.stderr)
        return 2
    embedder = args.embedder or embedder_label(default_embedder())
    out = Path(args.out)
    json_path, md_path = out.with_suffix(".json"), out.with_suffix(".md")
    doc: dict[str, Any] = {"seeds": args.seeds, "embedder": embedder, "labels": labels(embedder), "tasks": {},
                           "command": command("oracle_household", argv or sys.argv[1:]),
                           "machine": {"cpu": _cpu(), "python": platform.python_version()}}
    if json_path.is_file():
        old = json.loads(json_path.read_text())
        if old.get("seeds") == args.seeds and old.get("embedder") == embedder:
            doc["tasks"] = old.get("tasks", {})
    todo = [t for t in letters if t not in doc["tasks"]]
    jobs = [(t, args.seeds, embedder) for t in todo]
    pool = ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) if args.workers > 1 else None
    try:
        for row in (pool.map(run_task, jobs) if pool else map(run_task, jobs)):
            doc["tasks"][row["letter"]] = {**row, "command": doc["command"]}
            atomic_write_json(json_path, doc)
            atomic_write_bytes(md_path, markdown(doc).encode())
            print(f"{row['letter']} {row['task']}: solved {row['solved']}/{row['episodes']}, "
                  f"localised {100 * row['localized_rate']:.0f} %", flush=True)
    finally:
        if pool:
            pool.shutdown(cancel_futures=True)
    atomic_write_json(json_path, doc)
    atomic_write_bytes(md_path, markdown(doc).encode())
    return 0


def _cpu() -> str:
    """The CPU's name with its family and model (``cpu_label``: "AMD EPYC" alone is Zen 3 or Zen 5 here)."""
    from lovmm.models.precision import cpu_label

    return cpu_label()


if __name__ == "__main__":
    sys.exit(main())
