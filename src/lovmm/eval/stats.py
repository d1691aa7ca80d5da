"""The statistics of every results table: paired differences and the seed-and-episode bootstrap.

Records are dicts with ``method``, ``train_seed`` (absent = 0), ``task``, ``seed`` (the test
episode) and ``tsr`` (0-1). Every figure is in TSR points (0-100) and every task weighs the same.
"""

from __future__ import annotations

from typing import Any


def common_episodes(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records of the test episodes every (method, training seed) has, per task.

    An interrupted, resumed or larger evaluation of one model leaves it more seeds than the others;
    the comparisons are paired by episode, so each model is scored on the same seeds.
    """
    seeds: dict[str, set[int]] = {}
    groups: dict[tuple[str, int, str], set[int]] = {}
    for r in records:
        groups.setdefault((r["method"], r.get("train_seed", 0), r["task"]), set()).add(int(r["seed"]))
    for (_, _, task), got in groups.items():
        seeds[task] = got if task not in seeds else seeds[task] & got
    return [r for r in records if int(r["seed"]) in seeds[r["task"]]]


def paired_difference(records: list[dict[str, Any]], a: str, b: str, n_boot: int = 10000, seed: int = 0) -> dict[str, Any] | None:
    """TSR of method ``a`` minus method ``b`` over the (task, seed) episodes both ran: mean, standard
    error and a 95 % bootstrap interval, in TSR points (0-100). None when they share no episode."""
    import numpy as np

    by = {(r["method"], r["task"], r["seed"]): float(r["tsr"]) for r in records}
    keys = sorted({(t, s) for m, t, s in by if m == a} & {(t, s) for m, t, s in by if m == b})
    if not keys:
        return None
    d = 100.0 * np.array([by[(a, t, s)] - by[(b, t, s)] for t, s in keys])
    boot = np.random.default_rng(seed).choice(d, (n_boot, len(d))).mean(axis=1)
    return {
        "a": a, "b": b, "episodes": len(d), "mean": round(float(d.mean()), 2),
        "se": round(float(d.std(ddof=1) / np.sqrt(len(d))) if len(d) > 1 else 0.0, 2),
        "ci95": [round(float(np.percentile(boot, 2.5)), 2), round(float(np.percentile(boot, 97.5)), 2)],
        "a_better": int((d > 0).sum()), "b_better": int((d < 0).sum()),
    }


def _tsr_arrays(records: list[dict[str, Any]], method: str) -> tuple[list, list[str], list[list[int]]]:
    """Per training seed of ``method``: a (tasks, test seeds) array of TSR (NaN where missing).

    ``records`` carry ``method``, ``train_seed``, ``task``, ``seed`` (the test episode) and ``tsr``.
    Returns (arrays, tasks, test seeds per task); tasks and test seeds are those any seed ran.
    """
    import numpy as np

    mine = [r for r in records if r["method"] == method and r.get("tsr") is not None]
    tasks = sorted({r["task"] for r in mine})
    seeds_of = {t: sorted({int(r["seed"]) for r in mine if r["task"] == t}) for t in tasks}
    width = max((len(v) for v in seeds_of.values()), default=0)
    arrays = []
    for ts in sorted({r.get("train_seed", 0) for r in mine}):
        a = np.full((len(tasks), width), np.nan)
        for r in mine:
            if r.get("train_seed", 0) == ts:
                a[tasks.index(r["task"]), seeds_of[r["task"]].index(int(r["seed"]))] = float(r["tsr"])
        arrays.append(a)
    return arrays, tasks, [seeds_of[t] for t in tasks]


def seed_episode_bootstrap(records: list[dict[str, Any]], a: str, b: str | None = None, n_boot: int = 4000,
                           seed: int = 0) -> dict[str, Any] | None:
    """Mean TSR (0-100, every task weighs the same) of method ``a`` over its training seeds, or of ``a``
    minus ``b``, with a 95 % interval bootstrapped over both training seeds and test episodes.

    Each replicate draws the training seeds of each method with replacement, and the test episodes
    of each task with replacement (the same draw for ``a`` and ``b``: both ran the same test seeds,
    so the difference is paired by episode); a seed's value is the mean over tasks of its mean TSR
    over the drawn episodes. ``records`` as ``_tsr_arrays``. None when ``a`` (or ``b``) has none.
    """
    import numpy as np

    rng = np.random.default_rng(seed)
    arr_a, tasks, seeds = _tsr_arrays(records, a)
    if not arr_a:
        return None
    arr_b = None
    if b is not None:
        arr_b, tasks_b, seeds_b = _tsr_arrays(records, b)
        if not arr_b or tasks_b != tasks or seeds_b != seeds:
            return None
    width = arr_a[0].shape[1]

    def value(arrays: list, pick_seeds: np.ndarray, idx: np.ndarray) -> np.ndarray:
        # arrays: seeds x (tasks, width); idx: (n_boot, tasks, width) episode draws; -> (n_boot,)
        stack = np.stack(arrays)  # (S, T, W)
        drawn = stack[pick_seeds[:, :, None, None], np.arange(len(tasks))[None, None, :, None], idx[:, None]]
        return np.nanmean(np.nanmean(drawn, axis=3), axis=2).mean(axis=1)  # episodes, tasks, seeds

    counts = np.array([len(s) for s in seeds])
    idx = (rng.random((n_boot, len(tasks), width)) * counts[None, :, None]).astype(int)
    def point(arrays: list) -> float:
        return float(np.mean([np.nanmean(np.nanmean(x, axis=1)) for x in arrays]))

    boot = value(arr_a, rng.integers(0, len(arr_a), (n_boot, len(arr_a))), idx)
    est = point(arr_a)
    if arr_b is not None:
        boot = boot - value(arr_b, rng.integers(0, len(arr_b), (n_boot, len(arr_b))), idx)
        est -= point(arr_b)
    return {
        "a": a, "b": b, "train_seeds": len(arr_a) if b is None else [len(arr_a), len(arr_b)],
        "tasks": len(tasks), "episodes_per_task": int(counts.max()) if len(counts) else 0,
        "mean": round(100 * est, 2),
        "ci95": [round(100 * float(np.percentile(boot, 2.5)), 2), round(100 * float(np.percentile(boot, 97.5)), 2)],
    }
