"""Evaluation speed: seconds per household test episode of a learned model, split by part.

    python benchmarks/eval_speed.py --checkpoint runs/quickstart/train/checkpoints/last.ckpt
    python benchmarks/eval_speed.py --checkpoint CKPT --before REV   # REV's code and this one's, one sitting

Runs ``--episodes`` test episodes of each task (default C and F) the way ``lovmm eval`` does
(map navigation, the robot's own view, the learned ``lseg-tiny`` map, the extra step), one torch
thread, and prints one JSON document:

- ``median_s_per_episode`` (and each episode's seconds and TSR, so outcomes can be compared);
- ``split_s_per_episode``: the mean seconds per episode in each part, exclusive (a part's time
  leaves out the parts it calls): ``render`` (``World._render_ortho``), ``physics`` (``World.step``:
  settling and the arm), ``navigation`` (planning and driving, ``plan_and_drive``), ``act`` (the
  model), and ``other`` (the agent, the parser, the map queries, the env's bookkeeping);
- ``map_s_per_scene``: building a scene's map (once per scene and process);
- ``process_start_s``: a fresh interpreter importing the evaluation and loading the checkpoint;
- ``cpu_model``: ratios hold only between runs on the same CPU model.

``--before REV`` also runs this file against the package of git revision ``REV`` (a temporary
worktree on ``PYTHONPATH``) first, in the same sitting, and reports both and the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
TASKS = ("bedroom-sofa-chair-pack-google-seq", "livingroom-carpet-bed-put-block-in-bowl")  # C and F
PARTS = ("render", "physics", "navigation", "act")


class Parts:
    """Exclusive wall time per part: a part's seconds leave out the parts called inside it."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(PARTS, 0.0)
        self._stack: list[list[float]] = []  # [start, child seconds]

    def wrap(self, owner: Any, name: str, part: str) -> None:
        fn = getattr(owner, name)

        def timed(*args: Any, **kwargs: Any) -> Any:
            self._stack.append([time.perf_counter(), 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                start, child = self._stack.pop()
                spent = time.perf_counter() - start
                self.seconds[part] += spent - child
                if self._stack:
                    self._stack[-1][1] += spent

        setattr(owner, name, timed)


def instrument() -> Parts:
    """Wrap the parts' functions (by name, so any revision that has them can be measured)."""
    from lovmm.models.modules import LOVMMModule
    from lovmm.sim.world import World

    parts = Parts()
    parts.wrap(World, "_render_ortho", "render")
    parts.wrap(World, "step", "physics")
    parts.wrap(LOVMMModule, "act", "act")
    try:  # the agent's interface imports it from the module when it drives, so the wrapper is what it calls
        from lovmm.nav import controller

        parts.wrap(controller, "plan_and_drive", "navigation")
    except (ImportError, AttributeError):  # an older layout: the env navigates itself
        from lovmm.sim.household_env import OvmmEnv

        parts.wrap(OvmmEnv, "navigate", "navigation")
    return parts


def measure(checkpoint: str, tasks: list[str], episodes: int) -> dict[str, Any]:
    """Episodes in this process: per-episode seconds and TSR, the split, the map builds."""
    import torch

    torch.set_num_threads(1)
    from lovmm.eval import ovmm
    from lovmm.eval.episodes import build_policy
    from lovmm.eval.ovmm import run_ovmm_episode

    parts = instrument()
    policy = build_policy(checkpoint, "cpu")
    maps: dict[str, float] = {}
    build = ovmm.cached_scene_map

    def timed_map(scene: str, embedder: Any) -> Any:
        fresh = (scene, str(embedder)) not in maps
        t0 = time.perf_counter()
        grid = build(scene, embedder)
        if fresh:
            maps[(scene, str(embedder))] = time.perf_counter() - t0
        return grid

    ovmm.cached_scene_map = timed_map
    for task in tasks:  # build each scene's map before timing episodes (lovmm eval builds it once per process)
        run_ovmm_episode(task, "val", 0, policy, max_steps=1)
    before = dict(parts.seconds)
    rows = []
    for task in tasks:
        for seed in range(episodes):
            t0 = time.perf_counter()
            rec, _ = run_ovmm_episode(task, "test", seed, policy)
            rows.append({"task": task, "seed": seed, "seconds": round(time.perf_counter() - t0, 4),
                         "tsr": rec["tsr"], "n_steps": rec["n_steps"],
                         "steps": [[s.get("pick_pose"), s.get("place_pose"), s.get("ok")] for s in rec["steps"]]})
    total = sum(r["seconds"] for r in rows)
    split = {k: (parts.seconds[k] - before[k]) / len(rows) for k in PARTS}
    split["other"] = total / len(rows) - sum(split.values())
    return {"median_s_per_episode": round(statistics.median(r["seconds"] for r in rows), 4),
            "mean_s_per_episode": round(total / len(rows), 4),
            "split_s_per_episode": {k: round(v, 4) for k, v in split.items()},
            "map_s_per_scene": {k[0]: round(v, 2) for k, v in maps.items()},
            "episodes": rows}


def process_start(checkpoint: str, env: dict[str, str]) -> float:
    """Seconds for a fresh interpreter to import the evaluation and load the checkpoint."""
    code = ("import torch; torch.set_num_threads(1); from lovmm.eval.episodes import build_policy; "
            f"build_policy({checkpoint!r}, 'cpu')")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=REPO, capture_output=True)
    return round(time.perf_counter() - t0, 2)


def run_here(args: argparse.Namespace) -> dict[str, Any]:
    out = measure(args.checkpoint, args.tasks, args.episodes)
    out["process_start_s"] = process_start(args.checkpoint, os.environ.copy())
    return out


def run_at(rev: str, args: argparse.Namespace) -> dict[str, Any]:
    """This file's measurement against the package at git revision ``rev`` (a temporary worktree)."""
    with tempfile.TemporaryDirectory(prefix="eval-speed-") as tmp:
        tree = Path(tmp) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), rev], check=True,
                       capture_output=True)
        try:
            env = {**os.environ, "PYTHONPATH": str(tree / "src")}
            cmd = [sys.executable, __file__, "--checkpoint", args.checkpoint, "--tasks", ",".join(args.tasks),
                   "--episodes", str(args.episodes), "--json-only"]
            done = subprocess.run(cmd, check=True, env=env, cwd=tree, capture_output=True, text=True)
            return json.loads(done.stdout)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], check=False,
                           capture_output=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", required=True, help="a learned checkpoint (e.g. the quickstart's last.ckpt)")
    ap.add_argument("--tasks", default=",".join(TASKS), help="OVMM task names (default: C and F; 'all': A-P)")
    ap.add_argument("--episodes", type=int, default=4, help="test episodes per task (default 4)")
    ap.add_argument("--before", default=None, metavar="REV", help="also measure git revision REV first, same sitting")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("--json-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.tasks == "all":
        from lovmm.sim.ovmm_tasks import TASK_TABLE

        args.tasks = ",".join(spec.name for spec in TASK_TABLE)
    args.tasks = [t for t in args.tasks.split(",") if t]
    if not Path(args.checkpoint).is_file():
        raise SystemExit(f"eval_speed: checkpoint {args.checkpoint} does not exist; `lovmm quickstart` writes one")
    args.checkpoint = str(Path(args.checkpoint).resolve())  # --before runs in another folder
    if args.json_only:
        print(json.dumps(run_here(args)))
        return 0
    from lovmm.models.precision import cpu_info, cpu_label

    report: dict[str, Any] = {"cpu_model": cpu_info()["model"], "cpu": cpu_label(), "cores": os.cpu_count(), "checkpoint": args.checkpoint,
                              "tasks": args.tasks, "episodes_per_task": args.episodes, "torch_threads": 1}
    if args.before:
        report["before"] = {"rev": args.before, **run_at(args.before, args)}
    report["after"] = run_here(args)
    if args.before:
        b, a = report["before"], report["after"]
        report["speedup_median_episode"] = round(b["median_s_per_episode"] / a["median_s_per_episode"], 2)
        # every episode whose record differs: its TSR before and after (a physics change must be counted)
        report["differing_episodes"] = [
            {"task": rb["task"], "seed": rb["seed"], "tsr_before": rb["tsr"], "tsr_after": ra["tsr"]}
            for rb, ra in zip(b["episodes"], a["episodes"]) if (rb["tsr"], rb["steps"]) != (ra["tsr"], ra["steps"])]
        report["same_outcomes"] = len(b["episodes"]) == len(a["episodes"]) and not report["differing_episodes"]
        report["mean_tsr"] = {"before": round(statistics.fmean(r["tsr"] for r in b["episodes"]), 4),
                              "after": round(statistics.fmean(r["tsr"] for r in a["episodes"]), 4)}
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, report)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
