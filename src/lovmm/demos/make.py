"""The ``lovmm demos`` verb: ``make_demos`` writes oracle demonstrations of a task to a folder.

``lovmm demos --task NAME --split train|val|test --n N --out DIR [--workers W] [--preview]``
writes ``DIR/<task>/<split>/<seed:06d>.npz`` (``lovmm.data.episode.save_episode``) for the
first N seeds of the split whose oracle episode succeeds, and ``index.json`` beside them
(rewritten atomically after every episode). Running it again resumes: valid files are kept,
corrupt ones are reported by name and regenerated, leftovers of a killed run are removed.

``NAME`` is a tabletop task (the robot at each workspace's canonical standing pose, no
navigation) or an OVMM task, by its name or letter A-P: household demonstrations (the paper's
D_i, ``lovmm.demos.household``). Those start the robot at a random pose, navigate with the
map of the scene (``--nav map``, built once per run with ``--embedder``, the agent's default
unless given; ``--nav gt`` drives to the canonical standing poses: oracle navigation), and
record the oracle's steps with the observations the robot took where it stopped
(``--view robot``, its own view; ``workspace-gt`` is the ground-truth-frame oracle view). Their
folder is ``DIR/<OVMM name>/<split>/``; each episode also gets ``<seed:06d>.json`` with its D_i
record, and the labels ``view``, ``nav`` and ``embedder`` are in every episode's meta and in
``index.json``. A folder holds demos of one setting: resuming with other labels is refused.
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
from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
from lovmm.core.observation import Step
from lovmm.data.episode import EpisodeFileError, load_episode, save_episode
from lovmm.protocol import AGENT_NAV_MODES, SOLVED_TSR, SPLITS, VIEWS
from lovmm.sim.demos import DemoError, resolve_task, run_episode, split_seed

# --- the demos verb ------------------------------------------------------------------
_MAPS: dict[str, Any] = {}  # map file -> GridMap, loaded once per worker process


def _episode(kind: str, task: str, split: str, seed: int, opts: dict[str, Any]) -> tuple[list[Step], dict[str, Any]]:
    if kind == "tabletop":
        return run_episode(task, split, seed, view=opts["view"])
    from lovmm.demos.household import household_episode

    grid = None
    if opts["nav"] == "map":
        from lovmm.core.grid import GridMap

        if opts["map"] not in _MAPS:
            _MAPS[opts["map"]] = GridMap.load(opts["map"])
        grid = _MAPS[opts["map"]]
    return household_episode(task, split, seed, grid=grid, embedder=opts["embedder"], nav=opts["nav"], view=opts["view"])


def _episode_job(args: tuple[str, str, str, int, str, bool, dict[str, Any]]) -> dict[str, Any]:
    """Worker: generate and save one episode; returns its index entry (or a failure record)."""
    kind, task, split, seed, folder, preview, opts = args
    steps, meta = _episode(kind, task, split, seed, opts)
    if not steps or meta["tsr"] < SOLVED_TSR:
        return {"seed": seed, "ok": False, "why": meta.get("failure", f"tsr {meta['tsr']:.3f}")}
    path = Path(folder) / f"{seed:06d}.npz"
    entry = {"seed": seed, "ok": True, "file": path.name, "lang": meta["lang"], "tsr": meta["tsr"], "n_steps": len(steps)}
    if kind == "household":  # the D_i record beside the steps (written first: an npz without it is redone)
        side = Path(folder) / f"{seed:06d}.json"
        atomic_write_json(side, {**meta, "n_steps": len(steps)})
        entry.update(record=side.name, instruction=meta["instruction"])
    save_episode(path, steps, meta)
    if preview:
        write_preview(Path(folder) / "preview", seed, steps)
    return entry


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


def _labels(kind: str, view: str, nav: str | None, embedder: Any) -> dict[str, Any]:
    """What a demo folder's episodes were made with (in every meta and the index)."""
    if kind == "tabletop":
        return {"kind": kind, "view": view}
    from lovmm.demos.household import default_embedder, embedder_label

    return {"kind": kind, "view": view, "nav": nav,
            "embedder": embedder_label(default_embedder() if embedder is None else embedder) if nav == "map" else None}


def make_demos(task: str, split: str, n: int, out: str | os.PathLike, workers: int = 1, preview: bool = False,
               progress: bool = True, max_tries_factor: int = 5, view: str = "robot", nav: str | None = None,
               embedder: Any = None) -> dict[str, Any]:
    """Generate (or complete) ``n`` successful demos; returns the index written.

    ``task`` is a tabletop task or an OVMM task (name, alias or letter: household demos, with
    ``nav`` "map" (the default) or "gt" and the map ``embedder``, the agent's default when None).
    """
    from tqdm import tqdm

    kind, task = resolve_task(task)
    if split not in SPLITS:
        raise DemoError(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
    if n < 0 or workers < 1:
        raise DemoError(f"--n must be >= 0 and --workers >= 1; got n={n}, workers={workers}")
    if view not in VIEWS:
        raise DemoError(f"unknown view '{view}'; choose robot (the robot's own view) or workspace-gt (oracle)")
    if kind == "tabletop" and (nav is not None or embedder is not None):
        raise DemoError(f"'{task}' is a tabletop task (no navigation); --nav and --embedder apply to OVMM tasks A-P")
    nav = (nav or "map") if kind == "household" else None
    if nav not in (None, *AGENT_NAV_MODES):
        raise DemoError(f"unknown navigation '{nav}'; choose map or gt (the canonical standing poses: oracle)")
    if nav == "gt" and embedder is not None:
        raise DemoError("--embedder applies with --nav map (--nav gt uses no map)")
    labels = _labels(kind, view, nav, embedder)
    folder = Path(out) / task / split
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*.tmp"):  # left by a run killed mid-write
        stale.unlink()
    index_path = folder / "index.json"
    index = _read_index(index_path, task, split)
    failed = {int(s) for s in index.get("failed_seeds", [])} if _same_labels(index, labels) else set()
    entries: dict[int, dict[str, Any]] = {}
    known = {int(e["seed"]): e for e in index["episodes"] if "seed" in e}
    for path in sorted(folder.glob("[0-9]*.npz")):
        try:
            seed = int(path.stem)
            data = load_episode(path)
            meta = json.loads(str(data["meta_json"]))
            if meta.get("task") != task or meta.get("split") != split:
                raise EpisodeFileError(f"demo file {path} belongs to {meta.get('task')}/{meta.get('split')}")
            if kind == "household":
                json.loads((folder / f"{seed:06d}.json").read_text())
        except (EpisodeFileError, ValueError, OSError) as exc:
            print(f"lovmm demos: corrupt demo file {path}: {exc}; regenerating it", file=sys.stderr)
            path.unlink()
            continue
        made_with = {k: meta.get(k, "tabletop" if k == "kind" else "robot" if k == "view" else None) for k in labels}
        if made_with != labels:
            raise DemoError(f"{folder} holds demos made with {made_with}, not {labels}; use another --out "
                            "or the same options")
        entries[seed] = known.get(seed) or {
            "seed": seed, "file": path.name, "lang": meta.get("lang", str(data["lang"][0])),
            "tsr": float(meta.get("tsr", 1.0)), "n_steps": len(data["lang"]),
            **({"record": f"{seed:06d}.json", "instruction": meta.get("instruction", "")} if kind == "household" else {}),
        }

    def write_index() -> dict[str, Any]:
        chosen = sorted(entries)[: max(n, 0)] if len(entries) > n else sorted(entries)
        doc = {"task": task, "split": split, **labels, "episodes": [entries[s] for s in chosen],
               "failed_seeds": sorted(failed)}
        atomic_write_json(index_path, doc)
        return doc

    doc = write_index()
    opts: dict[str, Any] = {"view": view, "nav": nav, "embedder": embedder}
    if nav == "map" and len(entries) < n:
        from lovmm.demos.household import default_embedder, scene_map
        from lovmm.task_table import BY_NAME

        scene = BY_NAME[task].scene
        if progress:
            print(f"lovmm demos: building the map of '{scene}' ({labels['embedder']} embedder)...", file=sys.stderr)
        opts["map"] = str(scene_map(scene, default_embedder() if embedder is None else embedder)
                          .save(folder / f".map-{scene}.npz"))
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
            jobs = [(kind, task, split, s, str(folder), preview, opts) for s in batch]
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


def _same_labels(index: dict[str, Any], labels: dict[str, Any]) -> bool:
    """Whether an index was written with these labels (old tabletop indexes have none: robot view)."""
    return all(index.get(k, "tabletop" if k == "kind" else "robot" if k == "view" else None) == v
               for k, v in labels.items())


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="lovmm demos", description="Generate oracle demonstrations for a task.")
    ap.add_argument("--task", required=True,
                    help="a tabletop task, or an OVMM task by name or letter A-P (household demos; see `lovmm plugins`)")
    ap.add_argument("--split", required=True, choices=SPLITS)
    ap.add_argument("--n", type=int, required=True, help="number of successful episodes")
    ap.add_argument("--out", required=True, help="output folder (DIR/<task>/<split>/...)")
    ap.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    ap.add_argument("--preview", action="store_true", help="also write PNG previews with pick/place marked")
    ap.add_argument("--view", default="robot", choices=VIEWS,
                    help="observation frame: the robot's own view (default) or workspace-gt (the oracle frame)")
    ap.add_argument("--nav", choices=AGENT_NAV_MODES, default=None,
                    help="OVMM tasks: navigate with the map (default) or to the canonical standing poses (gt: oracle)")
    ap.add_argument("--embedder", default=None,
                    help="OVMM tasks with --nav map: the map embedder spec (default: the OVMM agent's)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _terminate(signum: int, frame: Any) -> None:  # turn SIGTERM into an exception so temp files get removed
    raise SystemExit(128 + signum)


def main(argv: list[str] | None = None) -> int:
    """The ``lovmm demos`` verb."""
    from lovmm.core.grid import MapFileError
    from lovmm.mapping.builder import MapBuildError
    from lovmm.registry import RegistryError

    args = _parser().parse_args(argv)
    signal.signal(signal.SIGTERM, _terminate)
    try:
        doc = make_demos(args.task, args.split, args.n, args.out, args.workers, args.preview, progress=not args.quiet,
                         view=args.view, nav=args.nav, embedder=args.embedder)
    except (DemoError, EpisodeFileError, OSError, RegistryError, MapBuildError, MapFileError) as exc:
        print(f"lovmm demos: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("lovmm demos: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    folder = Path(args.out) / doc["task"] / args.split
    print(f"{len(doc['episodes'])} episodes in {folder} ({len(doc['failed_seeds'])} seeds skipped: oracle failed)")
    return 0
