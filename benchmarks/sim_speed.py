"""Simulator speed: seconds per oracle episode, per step and per rendered observation, by task.

    python benchmarks/sim_speed.py [--tasks a,b] [--episodes 5] [--workers 2]

Prints one JSON document: for each task the median seconds per episode, the mean seconds per
step and per rendered observation with one worker, and the throughput (episodes per second)
with 1 and W worker processes, plus the speed-up over CLIPort's reference simulator (9.4 s per
put-block-in-bowl episode, 25 s per packing-boxes-pairs episode, on this kind of 2-core CPU).
Worker start-up (imports) is excluded: each pool is warmed up with one episode per worker first.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from lovmm.protocol import SOLVED_TSR

SEEN_TASKS = (
    "sofa-pack-boxes", "sofa-pack-google-group", "sofa-chair-pack-google-seq", "sofa-chair-assemble-kits",
    "carpet-bed-pack-shapes", "carpet-bed-put-block-in-bowl", "carpet-bed-pack-shapes-6dof",
    "carpet-bed-put-block-in-bowl-6dof",
)
REFERENCE_S_PER_EPISODE = {"carpet-bed-put-block-in-bowl": 9.4, "sofa-pack-boxes": 25.0}


def timed_episode(args: tuple[str, int]) -> dict:
    """Run one oracle episode; its wall time, steps, renders and render time."""
    from lovmm.sim.env import TabletopEnv

    task, seed = args
    t0 = time.perf_counter()
    env = TabletopEnv(task, "test", seed)
    env.reset()
    steps = 0
    while not env.done:
        env.observe("pick")
        if not env.same_workspace:
            env.observe("place")
        env.step(*env.oracle_act())
        steps += 1
    renders, render_s, tsr = env.world.n_renders, env.world.render_seconds, env.tsr
    env.close()
    return {"seconds": time.perf_counter() - t0, "steps": steps, "renders": renders, "render_seconds": render_s, "tsr": tsr}


def throughput(task: str, seeds: list[int], workers: int) -> float:
    """Episodes per second with a warmed-up pool of ``workers`` processes."""
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        list(pool.map(timed_episode, [(task, 10_000 + k) for k in range(workers)]))  # warm-up
        t0 = time.perf_counter()
        list(pool.map(timed_episode, [(task, s) for s in seeds]))
        return len(seeds) / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", default=",".join(SEEN_TASKS))
    ap.add_argument("--episodes", type=int, default=5, help="episodes per task and setting")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the parallel run")
    args = ap.parse_args(argv)
    from lovmm.sim.env import tabletop_task_names

    tasks = [t for t in args.tasks.split(",") if t]
    unknown = [t for t in tasks if t not in tabletop_task_names()]
    if unknown:
        print(f"sim_speed: error: unknown task(s) {', '.join(unknown)}; known: {', '.join(tabletop_task_names())}", file=sys.stderr)
        return 2
    from lovmm.sim.world import World

    with World() as w:
        renderer = w.renderer_name
    report: dict = {"renderer": renderer, "episodes_per_setting": args.episodes, "workers": args.workers, "tasks": {}}
    for task in tasks:
        timed_episode((task, 99_999))  # warm-up: imports, mesh caches
        seeds = [3 * i + 2 for i in range(args.episodes)]
        runs = [timed_episode((task, s)) for s in seeds]
        secs = [r["seconds"] for r in runs]
        steps = sum(r["steps"] for r in runs)
        renders = sum(r["renders"] for r in runs)
        one = len(runs) / sum(secs)
        many = throughput(task, [3 * i + 2 for i in range(args.episodes * args.workers)], args.workers)
        entry = {
            "s_per_episode_median": round(statistics.median(secs), 4),
            "s_per_step": round(sum(secs) / max(steps, 1), 4),
            "s_per_render": round(sum(r["render_seconds"] for r in runs) / max(renders, 1), 4),
            "renders_per_step": round(renders / max(steps, 1), 2),
            "render_share": round(sum(r["render_seconds"] for r in runs) / sum(secs), 3),
            "oracle_success": sum(r["tsr"] >= SOLVED_TSR for r in runs) / len(runs),
            "episodes_per_s_1_worker": round(one, 3),
            f"episodes_per_s_{args.workers}_workers": round(many, 3),
            "parallel_scaling": round(many / one, 2),
        }
        if task in REFERENCE_S_PER_EPISODE:
            entry["reference_s_per_episode"] = REFERENCE_S_PER_EPISODE[task]
            entry["speedup_vs_reference"] = round(REFERENCE_S_PER_EPISODE[task] / entry["s_per_episode_median"], 1)
        report["tasks"][task] = entry
        print(f"sim_speed: {task} done", file=sys.stderr, flush=True)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
