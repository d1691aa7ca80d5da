"""Oracle demonstrations: ``generate_episode``, ``split_seed`` and the ``lovmm demos`` verb.

``lovmm demos --task NAME --split train|val|test --n N --out DIR [--workers W] [--preview]``
writes ``DIR/<task>/<split>/<seed:06d>.npz`` (``lovmm.data.episode.save_episode``) for the
first N seeds of the split whose oracle episode succeeds, and ``index.json`` beside them
(rewritten atomically after every episode). Running it again resumes: valid files are kept,
corrupt ones are reported by name and regenerated, leftovers of a killed run are removed.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from lovmm import geometry
from lovmm.data.episode import (
    EpisodeFileError,
    Step,
    atomic_write_bytes,
    atomic_write_json,
    load_episode,
    save_episode,
)

SPLITS = ("train", "val", "test")
_SPLIT_OFFSET = {"train": 0, "val": 1, "test": 2}
SUCCESS_TSR = 1.0 - 1e-6


class DemoError(ValueError):
    """Bad arguments or an unusable demo folder."""


def split_seed(split: str, i: int) -> int:
    """The seed of the ``i``-th episode of a split; seeds never repeat across splits."""
    if split not in _SPLIT_OFFSET:
        raise DemoError(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
    if int(i) < 0:
        raise DemoError(f"episode index must be >= 0; got {i}")
    return 3 * int(i) + _SPLIT_OFFSET[split]


def run_episode(task: str, split: str, seed: int, renderer: str | None = None) -> tuple[list[Step], dict[str, Any]]:
    """Roll out the oracle for (task, split, seed); returns the steps and meta whatever the outcome."""
    from lovmm.data.episode import Observation
    from lovmm.sim.env import TabletopEnv
    from lovmm.sim.tasks.base import TaskResetError

    env = TabletopEnv(task, split, seed, renderer=renderer)
    steps: list[Step] = []
    failure = ""
    try:
        try:
            env.reset()
        except TaskResetError as exc:
            return [], {"task": task, "split": split, "seed": int(seed), "tsr": 0.0, "lang": "", "failure": str(exc)}
        lang0 = env.lang
        while not env.done:
            pick_obs = env.observe("pick")
            place_obs = pick_obs if env.same_workspace else env.observe("place")
            lang = env.lang
            try:
                pick_pose, place_pose = env.oracle_act()
            except TaskResetError as exc:
                failure = str(exc)
                break
            steps.append(Step(
                Observation(pick_obs.color.copy(), pick_obs.height.copy(), pick_obs.bounds.copy()),
                Observation(place_obs.color.copy(), place_obs.height.copy(), place_obs.bounds.copy()),
                pick_pose, place_pose, lang,
            ))
            res = env.step(pick_pose, place_pose)
            if not res.ok:
                failure = res.reason
                break
        meta = {"task": task, "split": split, "seed": int(seed), "tsr": float(env.tsr), "lang": lang0}
        if failure:
            meta["failure"] = failure
        return steps, meta
    finally:
        env.close()


def generate_episode(task: str, split: str, seed: int) -> tuple[list[Step], dict[str, Any]] | None:
    """The oracle episode of (task, split, seed), or None when the oracle did not succeed."""
    steps, meta = run_episode(task, split, seed)
    if not steps or meta["tsr"] < SUCCESS_TSR:
        return None
    return steps, meta


# --- the demos verb ------------------------------------------------------------------
def _episode_job(args: tuple[str, str, int, str, bool]) -> dict[str, Any]:
    """Worker: generate and save one episode; returns its index entry (or a failure record)."""
    task, split, seed, folder, preview = args
    steps, meta = run_episode(task, split, seed)
    if not steps or meta["tsr"] < SUCCESS_TSR:
        return {"seed": seed, "ok": False, "why": meta.get("failure", f"tsr {meta['tsr']:.3f}")}
    path = Path(folder) / f"{seed:06d}.npz"
    save_episode(path, steps, meta)
    if preview:
        write_preview(Path(folder) / "preview", seed, steps)
    return {"seed": seed, "ok": True, "file": path.name, "lang": meta["lang"], "tsr": meta["tsr"], "n_steps": len(steps)}


def _mark(img: np.ndarray, px: tuple[int, int], color: tuple[int, int, int]) -> None:
    r, c = px
    h, w = img.shape[:2]
    for d in range(-6, 7):
        for rr, cc in ((r + d, c), (r, c + d), (r + d, c + d), (r + d, c - d)):
            if 0 <= rr < h and 0 <= cc < w and (abs(d) > 1 or (rr, cc) == (r, c)):
                img[rr, cc] = color


def write_preview(folder: Path, seed: int, steps: list[Step]) -> list[Path]:
    """PNGs of each step's pick and place observations with the oracle's pick (red) and place (green)."""
    import io

    import imageio.v3 as iio

    out = []
    for t, s in enumerate(steps):
        pick = s.pick_obs.color.copy()
        place = s.place_obs.color.copy()
        pick_px = geometry.xyz_to_pixel(s.pick_pose[:3], s.pick_obs.bounds)
        place_px = geometry.xyz_to_pixel(s.place_pose[:3], s.place_obs.bounds)
        _mark(pick, pick_px, (255, 0, 0))
        _mark(place, place_px, (0, 255, 0))
        gap = np.full((pick.shape[0], 4, 3), 255, np.uint8)
        height = (np.clip(s.place_obs.height / geometry.HEIGHT_RANGE, 0, 1) * 255).astype(np.uint8)
        img = np.concatenate([pick, gap, place, gap, np.repeat(height[..., None], 3, axis=2)], axis=1)
        buf = io.BytesIO()
        iio.imwrite(buf, img, extension=".png")
        path = folder / f"{seed:06d}_{t:02d}.png"
        atomic_write_bytes(path, buf.getvalue())
        out.append(path)
    return out


def _read_index(path: Path, task: str, split: str) -> dict[str, Any]:
    empty = {"task": task, "split": split, "episodes": [], "failed_seeds": []}
    if not path.is_file():
        return empty
    try:
        data = json.loads(path.read_text())
        if data.get("task") != task or data.get("split") != split or not isinstance(data.get("episodes"), list):
            raise ValueError("it belongs to another task or split")
    except (ValueError, OSError) as exc:
        print(f"lovmm demos: warning: index {path} is unreadable ({exc}); rebuilding it", file=sys.stderr)
        return empty
    data.setdefault("failed_seeds", [])
    return data


def _candidates(split: str, skip: set[int]) -> Iterator[int]:
    i = 0
    while True:
        s = split_seed(split, i)
        if s not in skip:
            yield s
        i += 1


def make_demos(task: str, split: str, n: int, out: str | os.PathLike, workers: int = 1, preview: bool = False,
               progress: bool = True, max_tries_factor: int = 5) -> dict[str, Any]:
    """Generate (or complete) ``n`` successful demos; returns the index written."""
    from tqdm import tqdm

    from lovmm.sim.env import tabletop_task_names

    known = tabletop_task_names()
    if task not in known:
        raise DemoError(f"unknown task '{task}'; known tasks: {', '.join(known)}")
    if split not in SPLITS:
        raise DemoError(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
    if n < 0 or workers < 1:
        raise DemoError(f"--n must be >= 0 and --workers >= 1; got n={n}, workers={workers}")
    folder = Path(out) / task / split
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*.tmp"):  # left by a run killed mid-write
        stale.unlink()
    index_path = folder / "index.json"
    index = _read_index(index_path, task, split)
    failed = {int(s) for s in index.get("failed_seeds", [])}
    entries: dict[int, dict[str, Any]] = {}
    known = {int(e["seed"]): e for e in index["episodes"] if "seed" in e}
    for path in sorted(folder.glob("[0-9]*.npz")):
        try:
            seed = int(path.stem)
            data = load_episode(path)
            meta = json.loads(str(data["meta_json"]))
            if meta.get("task") != task or meta.get("split") != split:
                raise EpisodeFileError(f"demo file {path} belongs to {meta.get('task')}/{meta.get('split')}")
        except (EpisodeFileError, ValueError) as exc:
            print(f"lovmm demos: corrupt demo file {path}: {exc}; regenerating it", file=sys.stderr)
            path.unlink()
            continue
        entries[seed] = known.get(seed) or {
            "seed": seed, "file": path.name, "lang": meta.get("lang", str(data["lang"][0])),
            "tsr": float(meta.get("tsr", 1.0)), "n_steps": len(data["lang"]),
        }

    def write_index() -> dict[str, Any]:
        chosen = sorted(entries)[: max(n, 0)] if len(entries) > n else sorted(entries)
        doc = {"task": task, "split": split, "episodes": [entries[s] for s in chosen], "failed_seeds": sorted(failed)}
        atomic_write_json(index_path, doc)
        return doc

    doc = write_index()
    bar = tqdm(total=n, initial=min(len(entries), n), desc=f"{task}/{split}", unit="ep", disable=not progress,
               dynamic_ncols=True, file=sys.stderr)
    seeds = _candidates(split, set(entries) | failed)
    budget = max_tries_factor * max(n, 1) + 10
    tried = 0
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) if workers > 1 else None
    try:
        while len(entries) < n and tried < budget:
            batch = [next(seeds) for _ in range(min(workers * 2, budget - tried, max(n - len(entries), 1) + workers - 1))]
            tried += len(batch)
            jobs = [(task, split, s, str(folder), preview) for s in batch]
            results = pool.map(_episode_job, jobs) if pool else map(_episode_job, jobs)
            for res in results:
                if res.pop("ok"):
                    res.pop("why", None)
                    entries[res["seed"]] = res
                    bar.update(1)
                else:
                    failed.add(res["seed"])
                    bar.write(f"lovmm demos: seed {res['seed']} skipped (oracle failed: {res['why']})", file=sys.stderr)
                doc = write_index()
    finally:
        bar.close()
        if pool:
            pool.shutdown(cancel_futures=True)
    # Extra successes beyond n (a batch finishing together) stay on disk but outside the index.
    doc = write_index()
    if len(doc["episodes"]) < n:
        raise DemoError(f"only {len(doc['episodes'])} of {n} {task}/{split} episodes succeeded after {tried} seeds")
    return doc


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="lovmm demos", description="Generate oracle demonstrations for a task.")
    ap.add_argument("--task", required=True, help="task name (see `lovmm plugins`)")
    ap.add_argument("--split", required=True, choices=SPLITS)
    ap.add_argument("--n", type=int, required=True, help="number of successful episodes")
    ap.add_argument("--out", required=True, help="output folder (DIR/<task>/<split>/...)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--preview", action="store_true", help="also write PNG previews with pick/place marked")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _terminate(signum: int, frame: Any) -> None:  # turn SIGTERM into an exception so temp files get removed
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    """The ``lovmm demos`` verb."""
    args = _parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        doc = make_demos(args.task, args.split, args.n, args.out, args.workers, args.preview, progress=not args.quiet)
    except (DemoError, EpisodeFileError, OSError) as exc:
        print(f"lovmm demos: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lovmm demos: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    folder = Path(args.out) / args.task / args.split
    print(f"{len(doc['episodes'])} episodes in {folder} ({len(doc['failed_seeds'])} seeds skipped: oracle failed)")
    return 0
