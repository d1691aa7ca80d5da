"""Evaluating a policy on many episodes: seeds, a process pool, resume, and the run's metadata.

``evaluate`` writes ``<out>/run.json`` (what was evaluated: method, n, nav, checkpoint, split)
and one JSON per episode; episodes already finished in ``out`` are skipped, so an interrupted
evaluation continues where it stopped.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from lovmm.data.episode import atomic_write_json
from lovmm.eval.episodes import (
    EvalError,
    Policy,
    build_policy,
    episode_path,
    read_finished,
    run_episode,
    write_episode,
)
from lovmm.eval.tasks import task_kind

NAV_MODES = ("map", "fnr")
SPLITS = ("train", "val", "test")


def eval_seeds(split: str, n: int) -> list[int]:
    """The simulator seeds of the first ``n`` episodes of a split (disjoint across splits)."""
    from lovmm.sim.demos import split_seed

    return [int(split_seed(split, i)) for i in range(n)]


# --- what a checkpoint is: method and number of demonstrations ---------------------------------


def _find_up(start: Path, names: tuple[str, ...], levels: int = 4) -> Path | None:
    d = start if start.is_dir() else start.parent
    for _ in range(levels):
        for name in names:
            if (d / name).is_file():
                return d / name
        if d.parent == d:
            break
        d = d.parent
    return None


def _search_key(obj: Any, keys: tuple[str, ...]) -> Any:
    if isinstance(obj, dict):
        for k in keys:
            if k in obj and obj[k] is not None and not isinstance(obj[k], (dict, list)):
                return obj[k]
        for v in obj.values():
            hit = _search_key(v, keys)
            if hit is not None:
                return hit
    return None


KNOWN_METHODS = ("cliport", "transporter6dof", "no_aug", "input_crop", "no_bottleneck", "3dof")


def infer_method(config: dict[str, Any], names: str = "") -> str:
    """The method a training config is: a baseline or ablation named in its config files, else from the model."""
    for method in KNOWN_METHODS:
        if method in names.replace("-", "_").split("+") or method in names:
            return method
    model = config.get("model") or {}
    model = model.get("init_args", model)
    stream = model.get("stream") or {}
    spatial = stream.get("spatial") or {}
    input_crop = (model.get("crop") or {}).get("name") == "input"
    no_se3 = "se3" in model and model.get("se3") is None
    no_bottleneck = spatial.get("bottleneck") is False
    if stream.get("semantic") is None and stream.get("text") is None and "semantic" in stream:
        return "transporter6dof"
    if input_crop and no_se3 and no_bottleneck:
        return "cliport"
    changes = [m for m, hit in (("input_crop", input_crop), ("3dof", no_se3), ("no_bottleneck", no_bottleneck)) if hit]
    augs = ((config.get("data") or {}).get("init_args") or {}).get("augmentations")
    if augs in (["none"], [], None) and "augmentations" in ((config.get("data") or {}).get("init_args") or {}):
        changes.append("no_aug")
    return changes[0] if len(changes) == 1 else "lovmm"


def _training_config(ckpt: Path) -> Path | None:
    """The config.yaml LightningCLI saved for the run that wrote ``ckpt`` (beside it or in a sibling log dir)."""
    d = ckpt.parent
    for _ in range(3):
        if (d / "config.yaml").is_file():
            return d / "config.yaml"
        found = sorted(d.glob("*/version_*/config.yaml"), key=lambda p: p.stat().st_mtime)
        if found:
            return found[-1]
        if d.parent == d:
            break
        d = d.parent
    return None


def describe_policy(spec: str) -> dict[str, Any]:
    """Method name and n of a checkpoint spec, from the sweep's run metadata or the saved training config."""
    if spec == "oracle":
        return {"method": "oracle", "n": None}
    if spec.startswith("untrained:"):
        stems = [Path(c).stem for c in spec.split(":", 1)[1].split("+") if c]
        base = next((s for s in reversed(stems) if s not in ("tiny", "lovmm")), stems[0] if stems else "model")
        suffix = "" if base in ("tiny", "lovmm") else f"-{base}"
        return {"method": f"untrained{suffix}", "n": 0}
    path = Path(spec).resolve()  # a best.ckpt link from `lovmm eval --select` describes its target
    meta = _find_up(path, ("sweep_run.json",))
    if meta is not None:
        data = json.loads(meta.read_text())
        return {"method": data.get("method", "lovmm"), "n": data.get("n"), "source": str(meta)}
    cfg = _training_config(path)
    if cfg is not None:
        try:
            import yaml

            data = yaml.safe_load(cfg.read_text()) or {}
        except Exception:  # noqa: BLE001 - an unreadable config just leaves the defaults
            data = {}
        logger = ((data.get("trainer") or {}).get("logger") or {})
        names = str((logger.get("init_args") or {}).get("name", "")) if isinstance(logger, dict) else ""
        n = _search_key(data, ("n_demos", "n_per_task", "num_demos"))
        return {"method": infer_method(data, names), "n": None if n is None else int(n), "source": str(cfg)}
    return {"method": "lovmm", "n": None}


# --- the pool ----------------------------------------------------------------------------------------

_WORKER_POLICY: Policy | None = None


def _init_worker(spec: str, device: str, threads: int) -> None:
    global _WORKER_POLICY
    import torch

    torch.set_num_threads(max(1, threads))
    _WORKER_POLICY = build_policy(spec, device)


def _worker_run(job: tuple[str, str, int, str, str, dict[str, Any], int | None]) -> dict[str, Any]:
    task, split, seed, nav, out, extra, max_steps = job
    assert _WORKER_POLICY is not None
    record, _ = run_episode(task, split, seed, _WORKER_POLICY, nav=nav, max_steps=max_steps)
    record.update(extra)
    write_episode(out, record)
    return record


def evaluate(
    checkpoint: str,
    tasks: list[str],
    episodes: int,
    out: str | Path,
    split: str = "test",
    nav: str = "map",
    workers: int = 1,
    device: str = "auto",
    method: str | None = None,
    n: int | None = None,
    max_steps: int | None = None,
    policy: Policy | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Evaluate ``checkpoint`` on ``episodes`` seeds of each task; every record (finished before or now)."""
    if split not in SPLITS:
        raise EvalError(f"unknown split '{split}'; use one of {', '.join(SPLITS)}")
    if nav not in NAV_MODES:
        raise EvalError(f"unknown --nav '{nav}'; use 'map' (the vision-language map) or 'fnr' (fixed routes)")
    if episodes < 1:
        raise EvalError(f"--episodes must be at least 1, got {episodes}")
    out = Path(out)
    info = describe_policy(checkpoint)
    meta = {
        "checkpoint": checkpoint if checkpoint == "oracle" or checkpoint.startswith("untrained:") else str(Path(checkpoint).resolve()),
        "method": method or info["method"],
        "n": n if n is not None else info.get("n"),
        "nav": nav,
        "split": split,
    }
    extra = {"method": meta["method"], "n": meta["n"], "checkpoint": meta["checkpoint"]}
    seeds = eval_seeds(split, episodes)
    jobs, done = [], []
    for task in tasks:
        kind = task_kind(task)
        for seed in seeds:
            rec = read_finished(episode_path(out, task, seed))
            if rec is not None:
                done.append(rec)
            else:
                job_nav = nav if kind == "ovmm" else "none"
                jobs.append((task, split, seed, job_nav, str(out), {**extra, "nav": job_nav}, max_steps))
    # build (and so check) the policy before anything is written: a bad checkpoint is one error line
    pol = policy if policy is not None or not jobs else build_policy(checkpoint, device if workers <= 1 else "cpu")
    old = json.loads((out / "run.json").read_text()) if (out / "run.json").is_file() else None
    if old is not None:
        clash = [k for k in ("checkpoint", "method", "n", "nav", "split") if old.get(k) != meta[k]]
        if clash:
            raise EvalError(
                f"{out} holds results of another evaluation ({', '.join(f'{k}={old.get(k)!r}' for k in clash)}); "
                "use another --out folder"
            )
        tasks_all = list(dict.fromkeys([*old.get("tasks", []), *tasks]))
    else:
        tasks_all = list(tasks)
    atomic_write_json(out / "run.json", {**meta, "tasks": tasks_all, "episodes": max(episodes, (old or {}).get("episodes", 0))})

    bar = tqdm(total=len(jobs) + len(done), initial=len(done), desc=f"eval {meta['method']}", unit="ep",
               disable=not progress)
    records = list(done)
    try:
        if workers <= 1 or len(jobs) <= 1:
            for task, sp, seed, job_nav, o, ex, ms in jobs:
                record, _ = run_episode(task, sp, seed, pol, nav=job_nav, max_steps=ms)
                record.update(ex)
                write_episode(o, record)
                records.append(record)
                bar.set_postfix(task=task[-24:], tsr=f"{record['tsr']:.2f}")
                bar.update(1)
        else:
            threads = max(1, (os.cpu_count() or 1) // workers)
            with ProcessPoolExecutor(
                max_workers=workers,
                mp_context=get_context("spawn"),
                initializer=_init_worker,
                initargs=(checkpoint, device, threads),
            ) as pool:
                futures = [pool.submit(_worker_run, job) for job in jobs]
                for fut in as_completed(futures):
                    record = fut.result()
                    records.append(record)
                    bar.set_postfix(task=record["task"][-24:], tsr=f"{record['tsr']:.2f}")
                    bar.update(1)
    finally:
        bar.close()
    return records


def mean_tsr(records: list[dict[str, Any]]) -> float:
    """Mean over tasks of each task's mean TSR (every task weighs the same)."""
    per_task: dict[str, list[float]] = {}
    for r in records:
        per_task.setdefault(r["task"], []).append(float(r["tsr"]))
    if not per_task:
        return float("nan")
    return sum(sum(v) / len(v) for v in per_task.values()) / len(per_task)
