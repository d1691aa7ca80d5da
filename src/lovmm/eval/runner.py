"""Evaluating a policy on many episodes: seeds, shards, a process pool, resume, and the run's metadata.

``evaluate`` writes ``<out>/run.json`` (what was evaluated: method, n, nav, checkpoint, split,
shard, and the seeds whose layout could not be built) and one JSON per episode; episodes already
finished in ``out`` are skipped, so an interrupted evaluation continues where it stopped.

``shard=(K, N)`` runs the episodes whose index ``i`` (over tasks, then seeds) has
``i % N == K - 1``: N shards written to N folders hold every episode of the unsharded run once,
and ``lovmm eval --tables`` assembles them into that run's tables.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm

from lovmm.core.atomic import atomic_write_json
from lovmm.eval.episodes import (
    EpisodeError,
    EpisodeFrames,
    EvalError,
    Policy,
    build_policy,
    episode_path,
    is_unbuildable,
    read_finished,
    run_tabletop_episode,
    scored,
    write_episode,
)
from lovmm.eval.tasks import task_kind
from lovmm.protocol import EVAL_NAV_MODES, SPLITS


def eval_seeds(split: str, n: int) -> list[int]:
    """The simulator seeds of the first ``n`` episodes of a split (disjoint across splits)."""
    from lovmm.sim.demos import split_seed

    return [int(split_seed(split, i)) for i in range(n)]


def parse_shard(text: str | None) -> tuple[int, int] | None:
    """``"K/N"`` (1 <= K <= N) -> (K, N); None for None; ``EvalError`` naming the right form otherwise."""
    if text is None:
        return None
    k, sep, n = str(text).strip().partition("/")
    try:
        shard = (int(k), int(n)) if sep else None
    except ValueError:
        shard = None
    if shard is None or not 1 <= shard[0] <= shard[1]:
        raise EvalError(f"--shard '{text}' is not K/N with 1 <= K <= N; e.g. --shard 1/4 runs the first of four shards")
    return shard


def in_shard(index: int, shard: tuple[int, int] | None) -> bool:
    """Whether episode ``index`` (0-based, over tasks then seeds) belongs to ``shard`` (K/N, 1-based K)."""
    return shard is None or index % shard[1] == shard[0] - 1


def run_episode(
    task: str,
    split: str,
    seed: int,
    policy: Policy,
    nav: str = "map",
    keep_frames: bool = False,
    max_steps: int | None = None,
    embedder: Any = None,
    extra_step: bool = True,
    view: str | None = None,
) -> tuple[dict[str, Any], EpisodeFrames | None]:
    """One episode of a tabletop or an OVMM task (the kind decides which simulator runs it).

    ``embedder``, ``extra_step`` and ``view`` are the OVMM episode's (``lovmm.eval.ovmm``).

    A seed whose layout cannot be built comes back as its unbuildable record. Anything raised
    while the episode runs (a model bug, out of memory, a simulator fault) is no failed episode:
    it becomes ``EpisodeError`` naming the task and seed, which stops the evaluation.
    """
    try:
        if task_kind(task) == "ovmm":
            from lovmm.eval.ovmm import run_ovmm_episode

            return run_ovmm_episode(task, split, seed, policy, nav=nav, keep_frames=keep_frames, max_steps=max_steps,
                                    embedder=embedder, extra_step=extra_step, view=view)
        return run_tabletop_episode(task, split, seed, policy, max_steps=max_steps, keep_frames=keep_frames)
    except Exception as exc:  # noqa: BLE001 - re-raised, naming the episode; never a quiet failed episode
        raise EpisodeError.of(task, seed, exc) from exc


# --- what a checkpoint is: method and number of demonstrations ---------------------------------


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


UNNAMED = "lovmm"  # the method of a checkpoint that stores none (trained without ``lovmm fit --method``)


def describe_policy(spec: str) -> dict[str, Any]:
    """Method name and n of a checkpoint spec: what the checkpoint stores (``lovmm fit --method``).

    A checkpoint without a stored method is reported as ``lovmm`` with ``method_stored: False``;
    nothing is inferred from the shape of its config (``lovmm eval --method`` names it instead).
    """
    if spec == "oracle":
        return {"method": "oracle", "n": None}
    if spec.startswith("untrained:"):
        stems = [Path(c).stem for c in spec.split(":", 1)[1].split("+") if c]
        base = next((s for s in reversed(stems) if s not in ("tiny", "lovmm")), stems[0] if stems else "model")
        suffix = "" if base in ("tiny", "lovmm") else f"-{base}"
        return {"method": f"untrained{suffix}", "n": 0}
    from lovmm.models.checkpoints import checkpoint_identity

    path = Path(spec).resolve()  # a best.ckpt link from `lovmm eval --select` describes its target
    try:
        identity = checkpoint_identity(path)
    except Exception:  # noqa: BLE001 - an unreadable checkpoint fails where the policy loads it, with its own line
        identity = {}
    n = None
    if identity.get("config"):
        import yaml

        n = _search_key(yaml.safe_load(identity["config"]) or {}, ("n_demos", "n_per_task", "num_demos"))
    method = identity.get("method")
    return {"method": method or UNNAMED, "method_stored": bool(method), "n": None if n is None else int(n),
            "source": str(path)}


# --- the pool ----------------------------------------------------------------------------------------

_WORKER_POLICY: Policy | None = None


def _init_worker(spec: str, device: str, threads: int) -> None:
    global _WORKER_POLICY
    import torch

    torch.set_num_threads(max(1, threads))
    _WORKER_POLICY = build_policy(spec, device)


Job = tuple[str, str, int, str, str, dict[str, Any], int | None, dict[str, Any]]


def _run_job(policy: Policy, job: Job) -> dict[str, Any]:
    """Run one job of ``evaluate`` and write its record (in this process or a worker)."""
    task, split, seed, nav, out, extra, max_steps, options = job
    record, _ = run_episode(task, split, seed, policy, nav=nav, max_steps=max_steps, **options)
    record.update(extra)
    write_episode(out, record)
    return record


def _worker_run(job: Job) -> dict[str, Any]:
    if _WORKER_POLICY is None:
        raise EvalError("evaluation worker started without a policy (its initializer did not run)")
    return _run_job(_WORKER_POLICY, job)


def labels_of(records: list[dict[str, Any]], old: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """run.json's ``labels``: per episode kind (``ovmm``, ``tabletop``) the labels its records share
    (``lovmm.eval.labels.run_labels``), merged into the ``old`` ones."""
    from lovmm.eval.labels import run_labels

    out = dict(old or {})
    for kind in ("ovmm", "tabletop"):
        found = run_labels(r for r in records if r.get("kind") == kind)
        if found is not None:
            out[kind] = found
    return out or None


def unbuildable_seeds(records: list[dict[str, Any]], old: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """``run.json``'s list of unbuildable seeds, ``{"task", "seed", "reason"}`` sorted: the ``old`` list
    updated with ``records`` (a seed whose record now has a TSR leaves the list)."""
    found = {(str(e["task"]), int(e["seed"])): e for e in (old or [])}
    for r in records:
        key = (str(r["task"]), int(r["seed"]))
        if is_unbuildable(r):
            found[key] = {"task": r["task"], "seed": int(r["seed"]), "reason": (r.get("failure_reasons") or [""])[0]}
        else:
            found.pop(key, None)
    return [found[k] for k in sorted(found)]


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
    shard: tuple[int, int] | None = None,
    embedder: str | None = None,
    extra_step: bool = True,
    view: str | None = None,
) -> list[dict[str, Any]]:
    """Evaluate ``checkpoint`` on ``episodes`` seeds of each task (or the ``shard`` K/N of them).

    OVMM episodes build their map with ``embedder`` (a map-embedder spec ``NAME[:CKPT]``;
    default the agent's), take the paper's extra pick-and-place step when ``extra_step`` and
    render ``view`` (default the env's: the robot's own view); all three are in run.json, and
    every record's ``labels`` say what was oracle or ground truth.

    Every record of the run (finished before or now), unbuildable seeds' included (``scored``
    leaves those out). A fault in an episode raises ``EpisodeError``; the episodes finished
    until then stay written, so a rerun continues after the fix.
    """
    if split not in SPLITS:
        raise EvalError(f"unknown split '{split}'; use one of {', '.join(SPLITS)}")
    if nav not in EVAL_NAV_MODES:
        raise EvalError(f"unknown --nav '{nav}'; use 'map' (the vision-language map) or 'fnr' (fixed routes)")
    if episodes < 1:
        raise EvalError(f"--episodes must be at least 1, got {episodes}")
    if shard is not None:
        shard = parse_shard(f"{shard[0]}/{shard[1]}")
    out = Path(out)
    info = describe_policy(checkpoint)
    meta = {
        "checkpoint": checkpoint if checkpoint == "oracle" or checkpoint.startswith("untrained:") else str(Path(checkpoint).resolve()),
        "method": method or info["method"],
        "n": n if n is not None else info.get("n"),
        "nav": nav,
        "split": split,
        "shard": None if shard is None else f"{shard[0]}/{shard[1]}",
        "embedder": embedder,
        "extra_step": bool(extra_step),
        "view": view,
    }
    options = {"embedder": embedder, "extra_step": bool(extra_step), "view": view}
    extra = {"method": meta["method"], "n": meta["n"], "checkpoint": meta["checkpoint"]}
    seeds = eval_seeds(split, episodes)
    jobs, done = [], []
    for t, task in enumerate(tasks):
        kind = task_kind(task)
        for i, seed in enumerate(seeds):
            if not in_shard(t * len(seeds) + i, shard):
                continue
            rec = read_finished(episode_path(out, task, seed))
            if rec is not None:
                done.append(rec)
            else:
                job_nav = nav if kind == "ovmm" else "none"
                jobs.append((task, split, seed, job_nav, str(out), {**extra, "nav": job_nav}, max_steps, options))
    # build (and so check) the policy before anything is written: a bad checkpoint is one error line
    pol = policy if policy is not None or not jobs else build_policy(checkpoint, device if workers <= 1 else "cpu")
    old = json.loads((out / "run.json").read_text()) if (out / "run.json").is_file() else None
    if old is not None:
        clash = [k for k in ("checkpoint", "method", "n", "nav", "split", "shard") if old.get(k) != meta[k]]
        # what an earlier evaluation recorded of the OVMM protocol must match too
        clash += [k for k in ("embedder", "extra_step", "view") if k in old and old[k] != meta[k]]
        if clash:
            shards = " (one folder per shard; `lovmm eval --tables` assembles them)" if "shard" in clash else ""
            raise EvalError(
                f"{out} holds results of another evaluation ({', '.join(f'{k}={old.get(k)!r}' for k in clash)}); "
                f"use another --out folder{shards}"
            )
        tasks_all = list(dict.fromkeys([*old.get("tasks", []), *tasks]))
    else:
        tasks_all = list(tasks)
    run_meta = {**(old or {}), **meta, "tasks": tasks_all, "episodes": max(episodes, (old or {}).get("episodes", 0))}
    run_meta["unbuildable_seeds"] = unbuildable_seeds(done, run_meta.get("unbuildable_seeds"))
    run_meta["labels"] = labels_of(done, run_meta.get("labels"))
    atomic_write_json(out / "run.json", run_meta)

    bar = tqdm(total=len(jobs) + len(done), initial=len(done), desc=f"eval {meta['method']}", unit="ep",
               disable=not progress)
    records = list(done)

    def finished(record: dict[str, Any]) -> None:
        records.append(record)
        bar.set_postfix(task=record["task"][-24:], tsr="unbuildable" if is_unbuildable(record) else f"{record['tsr']:.2f}")
        bar.update(1)

    try:
        if workers <= 1 or len(jobs) <= 1:
            for job in jobs:
                finished(_run_job(pol, job))
        else:
            threads = max(1, (os.cpu_count() or 1) // workers)
            with ProcessPoolExecutor(
                max_workers=workers,
                mp_context=get_context("spawn"),
                initializer=_init_worker,
                initargs=(checkpoint, device, threads),
            ) as pool:
                futures = [pool.submit(_worker_run, job) for job in jobs]
                try:
                    for fut in as_completed(futures):
                        finished(fut.result())  # a worker's EpisodeError is raised here
                except BaseException:
                    for fut in futures:  # episodes not started yet are not run; running ones finish
                        fut.cancel()
                    raise
    finally:
        bar.close()
        # the unbuildable seeds found so far, also when an episode fault stopped the run
        run_meta["unbuildable_seeds"] = unbuildable_seeds(records, run_meta["unbuildable_seeds"])
        run_meta["labels"] = labels_of(records, run_meta.get("labels"))
        atomic_write_json(out / "run.json", run_meta)
    return records


def mean_tsr(records: list[dict[str, Any]]) -> float:
    """Mean over tasks of each task's mean TSR (every task weighs the same; unbuildable seeds left out)."""
    per_task: dict[str, list[float]] = {}
    for r in scored(records):
        per_task.setdefault(r["task"], []).append(float(r["tsr"]))
    if not per_task:
        return float("nan")
    return sum(sum(v) / len(v) for v in per_task.values()) / len(per_task)
