"""An experiment's report: per set and method the TSR of each training seed, their mean with a 95 %
interval bootstrapped over seeds and test episodes, paired differences, the selection, the goals.

It reads only the evaluation folders and checkpoints under the experiment's output folder, so a
report can be rebuilt at any time (``lovmm experiment CONFIG --phase report``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from lovmm.eval.experiment.config import TABLE6_TITLE, Experiment
from lovmm.eval.experiment.protocol import (
    EARLIER,
    LAST,
    Run,
    borrowed_runs,
    earlier_models,
    earlier_runs,
    eval_folder,
    row_name,
    runs,
    saved_config_differences,
    selection_of,
    set_models,
    set_progress,
)
from lovmm.eval.stats import common_episodes, seed_episode_bootstrap
from lovmm.models.checkpoints import budget_cpus, budget_used, find_checkpoint, load_checkpoint

PAPER_TABLE_EXPERIMENTS = ("table1", "paper_grid")  # their sets carry the paper's table numbers
# the paper's Table I, LOVMM, TSR % per seen task A-H at n = 1, 10 and 100 demos per task (its means:
# 53.4, 49.8, 60.7), for the report's comparison with the paper
PAPER_LOVMM_TABLE1: dict[int, dict[str, float]] = {
    1: dict(zip("ABCDEFGH", (52.7, 91.3, 68.0, 5.6, 63.0, 43.1, 59.0, 44.3))),
    10: dict(zip("ABCDEFGH", (19.7, 80.6, 73.1, 1.7, 34.0, 82.9, 34.0, 72.7))),
    100: dict(zip("ABCDEFGH", (53.5, 83.9, 64.6, 6.3, 69.0, 82.5, 62.0, 63.9))),
}
PAPER_LOVMM_MEAN = {1: 53.4, 10: 49.8, 100: 60.7}
FNR = "fnr+"  # the prefix of a Table VI row: the model with fixed navigation routes


def load_records(exp: Experiment, set_name: str) -> list[dict[str, Any]]:
    """The scored episode records of a set, with ``method`` (the row), ``train_seed`` (-1: untrained)
    and ``n_demos`` (the model's demos per task, 0: untrained)."""
    from lovmm.eval.tables import collect_episodes

    out = []
    for model in set_models(exp, set_name) + earlier_models(exp, set_name):
        folder = eval_folder(exp, set_name, model)
        if not folder.is_dir():
            continue
        seed = -1 if model.run is None else model.run.seed
        out += [{**rec, "method": model.row, "train_seed": seed, "n_demos": model.n} for rec in collect_episodes([folder])]
    return out


def set_common_episodes(exp: Experiment, set_name: str, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The episodes a set's table scores: those every row has (``common_episodes``), or, in a set with
    ``episodes_by_n``, those every row of the same test-episode count has (the n = 100 rows keep their
    100 episodes; a difference across counts pairs the episodes both rows have)."""
    s = exp.sets[set_name]
    if not s.episodes_by_n:
        return common_episodes(records)
    groups: dict[int, list[dict[str, Any]]] = {}
    for r in records:
        groups.setdefault(s.episodes_of(r.get("n_demos", 0)), []).append(r)
    return [r for g in groups.values() for r in common_episodes(g)]


def method_summary(records: list[dict[str, Any]], method: str) -> dict[str, Any] | None:
    """Per training seed: mean TSR (tasks weigh the same) and per-task TSR; the mean over seeds with the
    seed-and-episode bootstrap interval."""
    mine = [r for r in records if r["method"] == method]
    if not mine:
        return None
    per_seed: dict[str, Any] = {}
    for s in sorted({r["train_seed"] for r in mine}):
        by_task: dict[str, list[float]] = {}
        for r in mine:
            if r["train_seed"] == s:
                by_task.setdefault(r["task"], []).append(float(r["tsr"]))
        tasks = {t: round(100 * sum(v) / len(v), 2) for t, v in sorted(by_task.items())}
        per_seed["untrained" if s == -1 else str(s)] = {"mean": round(sum(tasks.values()) / len(tasks), 2), "tasks": tasks,
                                                        "episodes": {t: len(v) for t, v in sorted(by_task.items())}}
    boot = seed_episode_bootstrap(mine, method)
    return {"per_seed": per_seed, "mean": boot["mean"], "ci95": boot["ci95"], "train_seeds": boot["train_seeds"]}


def row_n(row: str) -> str | None:
    """The demo count of a demo-count grid's row (``lovmm@n100`` and ``lovmm@n100@last``: "100"), else None."""
    _, sep, rest = row.partition("@n")
    return rest.split("@")[0] if sep else None


def _paired(a: str, b: str) -> bool:
    """Whether row ``a`` is differenced against row ``b``: another row, of the same n in a grid."""
    na, nb = row_n(a), row_n(b)
    return a != b and (na is None or nb is None or na == nb)


def summarise(records: list[dict[str, Any]], rows: list[str], compare: list[str], title: str) -> dict[str, Any]:
    """Per row its summary; each row of ``compare`` minus every other row (paired; in a demo-count grid,
    every other row of the same n: Fig. 5 compares across n); the labels of each."""
    from lovmm.eval.labels import run_labels

    rows = [m for m in rows if any(r["method"] == m for r in records)]
    result: dict[str, Any] = {"title": title, "methods": {m: method_summary(records, m) for m in rows}}
    result["differences"] = {a: {b: seed_episode_bootstrap(records, a, b) for b in rows if _paired(a, b)}
                             for a in compare if a in rows}
    result["labels"] = {m: run_labels(r for r in records if r["method"] == m) for m in rows}
    return result


def _rows(exp: Experiment, set_name: str) -> list[str]:
    tested = set_models(exp, set_name)
    trained = list(dict.fromkeys(m.row for m in tested if m.run is not None and not m.row.endswith(LAST)))
    lasts = list(dict.fromkeys(m.row for m in tested if m.row.endswith(LAST)))
    earlier = list(dict.fromkeys(m.row for m in earlier_models(exp, set_name)))
    return [*trained, *earlier, *lasts, *(["untrained"] if exp.untrained else [])]


def _compare(exp: Experiment) -> list[str]:
    return [row_name(exp, m, n) for m in (exp.reference, *exp.variants) for n in exp.demos]


def set_title(exp: Experiment, table: str, title: str) -> str:
    """A set's title with the experiment's task letters; its paper table number only in the experiments
    that are the paper's benchmark (Table I v4's and the whole grid's)."""
    if table and exp.name in PAPER_TABLE_EXPERIMENTS:
        title = f"{table}: {title}"
    if exp.seen != "ABCDEFGH":
        title = title.replace("A-H", ", ".join(exp.seen))
    if exp.unseen != "IJKLMNOP":
        title = title.replace("I-P", ", ".join(exp.unseen))
    return title


def summarise_set(exp: Experiment, set_name: str, loaded: list[dict[str, Any]] | None = None) -> dict[str, Any] | None:
    """A set's table from its records (``loaded``: ``load_records`` of it, read once by the caller)."""
    records = set_common_episodes(exp, set_name, load_records(exp, set_name) if loaded is None else loaded)
    if not records:
        return None
    s = exp.sets[set_name]
    return summarise(records, _rows(exp, set_name), _compare(exp), set_title(exp, s.table, s.title))


def summarise_table6(exp: Experiment, loaded: dict[str, list[dict[str, Any]]] | None = None) -> dict[str, Any] | None:
    """Table VI: every model with fixed routes (rows ``fnr+<row>``) against the reference with the map,
    on the unseen tasks' common test episodes (the map row is the ``unseen`` set's). ``loaded``: the
    sets' ``load_records``, read once by the caller."""
    if "unseen-fnr" not in exp.sets:
        return None
    loaded = loaded if loaded is not None else {n: load_records(exp, n) for n in ("unseen-fnr", "unseen") if n in exp.sets}
    from lovmm.eval.tasks import task_letter

    fnr = [{**r, "method": FNR + r["method"]} for r in loaded["unseen-fnr"]]
    if not fnr:
        return None
    # the reference with the map at each n the FNR set tests (a grid's Table VI is its n = 100 models')
    ref = [row_name(exp, exp.reference, n) for n in (exp.sets["unseen-fnr"].n or exp.demos)]
    unseen = [r for r in loaded["unseen"] if r["method"] in ref] if "unseen" in exp.sets else []
    records = common_episodes(fnr + unseen)
    rows = [*ref, *(FNR + m for m in _rows(exp, "unseen-fnr"))]
    out = summarise(records, rows, ref, set_title(exp, *TABLE6_TITLE))
    # per task, the map row minus each FNR row of its n, paired by episode (the paper's per-task claim)
    by_task: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        by_task.setdefault(task_letter(r["task"]), []).append(r)
    out["per_task_differences"] = {
        a: {b: {x: seed_episode_bootstrap(rs, a, b) for x, rs in sorted(by_task.items())}
            for b in out["methods"] if b.startswith(FNR) and _paired(a, b)}
        for a in ref if a in out["methods"]}
    return out


def household_vs_tabletop(seen: dict[str, Any] | None, tabletop: dict[str, Any] | None) -> dict[str, Any]:
    """Per row and seen task: household TSR, tabletop TSR (the same checkpoints, seeds averaged), their ratio."""
    from lovmm.eval.tasks import NAME_INDEX

    out: dict[str, Any] = {}
    if not seen or not tabletop:
        return out
    for method, hs in seen["methods"].items():
        ts = tabletop["methods"].get(method)
        if not hs or not ts:
            continue
        rows = {}
        for task in next(iter(hs["per_seed"].values()))["tasks"]:
            spec = NAME_INDEX[task][0]
            h = [s["tasks"].get(task) for s in hs["per_seed"].values()]
            t = [s["tasks"].get(spec.tabletop) for s in ts["per_seed"].values()]
            h = sum(h) / len(h) if None not in h else None
            t = sum(t) / len(t) if None not in t and t else None
            rows[spec.letter] = {"household": None if h is None else round(h, 2),
                                 "tabletop": None if t is None else round(t, 2),
                                 "ratio": None if h is None or not t else round(h / t, 3)}
        out[method] = rows
    return out


def check_goals(exp: Experiment, report: dict[str, Any]) -> dict[str, Any]:
    """The config's goals checked on the numbers (None where a number is missing)."""
    out: dict[str, Any] = {}
    for g in exp.goals:
        s = (report.get("sets") or {}).get(g.get("set", "seen")) or {}
        value: Any = None
        if "household_over_tabletop_at_least" in g:
            rows = (report.get("household_vs_tabletop") or {}).get(g["method"]) or {}
            value = {k: (None if v["ratio"] is None else v["ratio"] >= float(g["household_over_tabletop_at_least"]))
                     for k, v in rows.items()} or None
        elif "b" in g:
            d = ((s.get("differences") or {}).get(g["a"]) or {}).get(g["b"])
            if d:
                value = d["ci95"][0] > 0 if g.get("difference_ci_excludes_0") else d["mean"] > float(g.get("above", 0))
        else:
            ms = (s.get("methods") or {}).get(g["method"])
            if ms:
                value = ms["ci95"][0] > 0 if g.get("ci_excludes_0") else ms["mean"] >= float(g["mean_at_least"])
        out[g["name"]] = value
    return out


def training_summary(exp: Experiment) -> dict[str, Any]:
    """Per run: the steps its last checkpoint reached, the CPU minutes it used and on which CPU
    (``cpus``: minutes per ``cpu_label``; a CPU minute buys different steps on different CPU models)."""
    out: dict[str, Any] = {}
    earlier = earlier_runs(exp)
    for run in runs(exp) + borrowed_runs(exp) + earlier:
        last = find_checkpoint(run.folder(exp, "train") / "checkpoints", "last")
        if last is not None:
            data = load_checkpoint(last)
            used, steps = budget_used(data)
            name = f"{run.label}-n{run.n}" + (f"-earlier-{run.key}" if run in earlier else "")
            out[name] = {"steps": steps, "cpu_minutes": round(used, 2), "cpus": budget_cpus(data),
                         "method": run.method + (EARLIER if run in earlier else ""), "n": run.n}
    return out


def uneven_steps(training: dict[str, Any], budget: float | None, ratio: float = 1.25) -> list[str]:
    """Per method and n whose finished runs (their whole CPU budget used) reached steps more than
    ``ratio`` apart: ``"lovmm n = 100: 2478 to 4060 steps"``. The same config on the same CPU model
    can get that far apart when the machine's work per CPU second changes (a shared host)."""
    groups: dict[tuple[str, int], list[int]] = {}
    for v in training.values():
        if "method" not in v or (budget and v["cpu_minutes"] < 0.99 * budget):
            continue
        groups.setdefault((v["method"], v["n"]), []).append(int(v["steps"]))
    return [f"{m} n = {n}: {min(st)} to {max(st)} steps" for (m, n), st in groups.items()
            if len(st) > 1 and min(st) > 0 and max(st) / min(st) > ratio]


def _cpus_cell(cpus: dict[str, float]) -> str:
    if len(cpus) <= 1:
        return next(iter(cpus), "not recorded")
    return " + ".join(f"{cpu} {m:.1f} min" for cpu, m in cpus.items())


def _score(entry: dict[str, Any]) -> float | None:
    return None if entry.get("mean_tsr") is None else round(100 * entry["mean_tsr"], 2)


def selection_summary(exp: Experiment) -> dict[str, Any]:
    """Per row and training seed: the chosen checkpoint, every checkpoint's selection score and last.ckpt's."""
    out: dict[str, Any] = {}
    earlier = earlier_runs(exp)
    for run in runs(exp) + borrowed_runs(exp) + earlier:
        sel = selection_of(exp, run)
        if sel is None:
            continue
        last = next((s for s in sel["scores"] if Path(s["checkpoint"]).name.startswith("last")), None)
        key = "val_loss" if sel.get("by") == "val_loss" else "val_tsr"
        pick = (lambda e: e.get("val_loss")) if key == "val_loss" else _score
        row = row_name(exp, run.method, run.n) + (EARLIER if run in earlier else "")
        out.setdefault(row, {})[str(run.seed)] = {
            "chosen": Path(sel["best"]["checkpoint"]).name, f"chosen_{key}": pick(sel["best"]),
            f"last_{key}": None if last is None else pick(last),
            "scores": {Path(x["checkpoint"]).name: pick(x) for x in sel["scores"]},
            "episodes_per_task": sel.get("episodes"), "by": sel.get("by", "episodes"),
        }
    return out


def six_dof_checks(exp: Experiment, loaded: dict[str, list[dict[str, Any]]] | None = None) -> dict[str, Any]:
    """Per household set and row, each 6-DoF task's TSR (%) under lovmm's seated check (the headline
    ``tsr``) and the planar, CLIPort-style check (``tsr_planar``), from the same episodes (the set's
    table's: its common episodes). ``loaded``: the sets' ``load_records``, read once by the caller."""
    from lovmm.eval.tasks import task_letter
    from lovmm.task_table import TASK_TABLE

    six_dof = {t.letter for t in TASK_TABLE if t.six_dof}  # G, H, O, P
    out: dict[str, Any] = {}
    for name in exp.sets:
        if name.startswith("tabletop"):
            continue
        cells: dict[str, dict[str, list[float]]] = {}
        for r in set_common_episodes(exp, name, load_records(exp, name) if loaded is None else loaded[name]):
            letter = task_letter(r["task"])
            if letter in six_dof and r.get("tsr_planar") is not None:
                c = cells.setdefault(r["method"], {}).setdefault(letter, [0.0, 0.0, 0])
                c[0], c[1], c[2] = c[0] + float(r["tsr"]), c[1] + float(r["tsr_planar"]), c[2] + 1
        if cells:
            out[name] = {m: {x: {"seated": round(100 * a / n, 2), "planar": round(100 * b / n, 2), "episodes": int(n)}
                             for x, (a, b, n) in sorted(by.items())} for m, by in cells.items()}
    return out


def borrowed_summary(exp: Experiment) -> list[dict[str, Any]]:
    """What each ``borrow`` took: the other experiment, its folder, the n, the sets and the runs."""
    out = []
    every = borrowed_runs(exp)
    for b in exp.borrow:
        mine = [r for r in every if r.borrow is b]
        out.append({"experiment": b.experiment.name, "config": str(b.experiment.source), "out": str(b.experiment.root),
                    "config_digest": b.experiment.digest(), "n": b.n, "sets": b.sets, "methods": b.methods,
                    "runs": [f"{r.label}-n{r.n}" for r in mine],
                    "trained": [f"{r.label}-n{r.n}" for r in mine if find_checkpoint(r.folder(exp, "train") / "checkpoints", "last")]})
    return out


def earlier_summary(exp: Experiment) -> list[dict[str, Any]]:
    """Each earlier run (:func:`earlier_runs`): its row, folder key, the current run's key, when it
    finished, and how its saved fit config differs from the current run's."""
    current = {(r.method, r.seed, r.n): r for r in runs(exp)}
    out = []
    for r in earlier_runs(exp):
        now: Run = current[(r.method, r.seed, r.n)]
        done = json.loads((r.folder(exp, "train") / "done.json").read_text())
        out.append({"row": row_name(exp, r.method, r.n) + EARLIER, "seed": r.seed, "key": r.key, "current_key": now.key[:8],
                    "finished": done.get("finished"), "cpu": done.get("cpu"),
                    "config_differences": saved_config_differences(exp, r, now)})
    return out


def paper_comparison(exp: Experiment, seen: dict[str, Any] | None) -> dict[str, Any]:
    """The reference row's per-task TSR against the paper's LOVMM at each n (the paper's benchmark only)."""
    from lovmm.eval.tasks import task_letter

    if not seen or exp.name not in PAPER_TABLE_EXPERIMENTS:
        return {}
    out: dict[str, Any] = {}
    for n in exp.demos:
        ms = (seen.get("methods") or {}).get(row_name(exp, exp.reference, n))
        if not ms or n not in PAPER_LOVMM_TABLE1:
            continue
        per_task: dict[str, list[float]] = {}
        for p in ms["per_seed"].values():
            for task, v in p["tasks"].items():
                per_task.setdefault(task_letter(task), []).append(v)
        ours = {x: round(sum(v) / len(v), 2) for x, v in sorted(per_task.items())}
        paper = PAPER_LOVMM_TABLE1[n]
        out[str(n)] = {"row": row_name(exp, exp.reference, n), "ours": ours, "paper": paper,
                       "mean": ms["mean"], "ci95": ms["ci95"], "paper_mean": PAPER_LOVMM_MEAN[n],
                       "at_or_above": {x: v >= paper[x] for x, v in ours.items() if x in paper}}
    return out


def build_report(exp: Experiment, seconds: dict[str, float], commands: list[str], ran: list[str],
                 command: str) -> dict[str, Any]:
    """The report dict (``<name>.json``)."""
    import os

    from lovmm.models.precision import cpu_label

    loaded = {name: load_records(exp, name) for name in exp.sets}  # every set's episode files, read once
    sets = {name: summarise_set(exp, name, loaded[name]) for name in exp.sets}
    sets["table6"] = summarise_table6(exp, loaded)
    report: dict[str, Any] = {
        "name": exp.name, "title": exp.title, "config": str(exp.source), "config_digest": exp.digest(),
        "budget_minutes": exp.budget_minutes, "seeds": {m: v.seeds for m, v in exp.methods.items()},
        "methods": {m: {"label": v.label, "configs": v.configs} for m, v in exp.methods.items()},
        "reference": exp.reference, "variants": exp.variants, "untrained": exp.untrained,
        "demos": exp.demos, "val_demos": exp.val_demos,
        "set_episodes": {k: v.episodes for k, v in exp.sets.items()}, "select_episodes": exp.select_episodes,
        "select_by": exp.select_by, "ckpt_every": exp.ckpt_every, "embedder": exp.embedder,
        "extra_step": exp.extra_step, "cores": os.cpu_count() or 1, "cpu_model": cpu_label(),
        "training": training_summary(exp), "selection": selection_summary(exp), "sets": sets,
        "household_vs_tabletop": household_vs_tabletop(sets.get("seen"), sets.get("tabletop-seen")),
        "six_dof_checks": six_dof_checks(exp, loaded),
        "borrowed": borrowed_summary(exp), "earlier": earlier_summary(exp), "progress": set_progress(exp),
        "seconds": seconds, "commands": commands, "ran_now": ran, "command": command,
    }
    report["paper"] = paper_comparison(exp, sets.get("seen"))
    report["goals"] = check_goals(exp, report)
    return report


# --- Markdown ------------------------------------------------------------------------------------


def label(exp_or_report: Any, row: str) -> str:
    """The display name of a report row (``fnr+cliport``: the CLIPort row with fixed routes)."""
    labels = {m: v["label"] for m, v in (exp_or_report.get("methods") or {}).items()}
    if row.startswith(FNR):
        return "FNR + " + label(exp_or_report, row[len(FNR):])
    if row.endswith(LAST):
        return label(exp_or_report, row[:-len(LAST)]) + ", last.ckpt"
    if row.endswith(EARLIER):
        return label(exp_or_report, row[:-len(EARLIER)]) + ", earlier fit command"
    method, _, n = row.partition("@n")
    if row == "untrained":
        return "Untrained"
    return labels.get(method, method) + (f", n = {n}" if n else "")


def _num(v: float | None) -> str:
    return "–" if v is None else f"{v:.1f}"


def _partial_note(report: dict[str, Any], names: list[str], tables: str = "The table scores") -> str:
    """"" when the sets ``names`` have all their test jobs done, else a line saying how far they are."""
    ps = [(n, (report.get("progress") or {}).get(n)) for n in names]
    left = [(n, p) for n, p in ps if p and p["done"] < p["jobs"]]
    if not left:
        return ""
    return ("**Partial** (the test phase has not finished; these numbers change): " + "; ".join(
        f"set `{n}` {p['done']} of {p['jobs']} test jobs done, {p['episodes']:,} of {p['planned']:,} episodes written"
        for n, p in left) + f". {tables} the episodes its rows have in common.")


def _set_markdown(report: dict[str, Any], s: dict[str, Any], set_name: str) -> list[str]:
    from lovmm.eval.labels import caption_line

    seeds = sorted({k for m in s["methods"].values() if m for k in m["per_seed"]})
    partial = _partial_note(report, ["unseen-fnr", "unseen"] if set_name == "table6" else [set_name])
    lines = [f"## {s['title']}", "", *([partial, ""] if partial else []),
             "| Method | " + " | ".join("no training" if k == "untrained" else f"seed {k}" for k in seeds)
             + " | mean | 95 % CI (seeds x episodes) |", "|:---|" + "---:|" * (len(seeds) + 1) + ":---:|"]
    for m, ms in s["methods"].items():
        if ms:
            cells = [_num(ms["per_seed"].get(k, {}).get("mean")) for k in seeds]
            lines.append(f"| {label(report, m)} | " + " | ".join(cells)
                         + f" | **{ms['mean']:.1f}** | {ms['ci95'][0]:.1f} to {ms['ci95'][1]:.1f} |")
    for a, diffs in (s.get("differences") or {}).items():
        for b, d in diffs.items():
            if d and b != "untrained":
                lines.append(f"| {label(report, a)} - {label(report, b)} | " + " | ".join("" for _ in seeds)
                             + f" | {d['mean']:+.1f} | {d['ci95'][0]:.1f} to {d['ci95'][1]:.1f} |")
    eps = {m: sorted({n for p in ms["per_seed"].values() for n in p["episodes"].values()})
           for m, ms in s["methods"].items() if ms}
    lines += ["", (f"Mean TSR (%) over the tasks (each task weighs the same); test episodes per task: {eps}. "
                   "The interval resamples both the training seeds and the test episodes (paired for differences)."),
              "", caption_line((label(report, m), lab) for m, lab in (s.get("labels") or {}).items()), ""]
    return lines


def markdown(report: dict[str, Any]) -> str:
    """The Markdown of a report: one table per set, differences, household vs tabletop, selection, goals."""
    n = report["demos"]
    lines = [(f"# {report['title']} ({report['budget_minutes']:g} CPU min of training per run, "
              f"n = {', '.join(map(str, n))} household demos per seen task)"), "",
             f"Config `{report['config']}` (digest {report['config_digest']}); this report written on {report['cpu_model']} (each run's own CPU: the training table).", ""]
    for b in report.get("borrowed") or []:
        lines += [(f"Borrowed: the rows of {', '.join(b['methods'])} at n = {', '.join(map(str, b['n']))} are experiment "
                   f"`{b['experiment']}`'s (config `{b['config']}`, digest {b['config_digest']}, folder `{b['out']}`): "
                   f"trained, chosen and tested there under the same protocol, sets "
                   f"{', '.join(f'{k} = its {v}' for k, v in b['sets'].items())}; "
                   f"{len(b['trained'])} of its {len(b['runs'])} runs found."), ""]
    partial = _partial_note(report, list(report.get("progress") or {}), tables="Each table scores")
    if partial:
        lines += [partial, ""]
    lines += _earlier_lines(report)
    for set_name, s in report["sets"].items():
        if s:
            lines += _set_markdown(report, s, set_name)
    t6 = (report.get("sets") or {}).get("table6") or {}
    for a, diffs in (t6.get("per_task_differences") or {}).items():
        letters = sorted({x for by in diffs.values() for x in by})
        if not diffs or not letters:
            continue
        lines += [f"### Table VI per task: {label(report, a)} with the map minus each FNR row (TSR points, 95 % CI)", "",
                  "| FNR row | " + " | ".join(f"Task-{x}" for x in letters) + " |", "|:---|" + ":---:|" * len(letters)]
        for b, by in diffs.items():
            lines.append(f"| {label(report, b)} | " + " | ".join(
                "–" if not by.get(x) else f"{by[x]['mean']:+.1f} ({by[x]['ci95'][0]:.1f} to {by[x]['ci95'][1]:.1f})"
                for x in letters) + " |")
        lines.append("")
    for n, c in (report.get("paper") or {}).items():
        letters = list(c["paper"])
        lines += [f"## Against the paper's LOVMM, n = {n} (TSR %, seeds averaged)", "",
                  "| | " + " | ".join(f"Task-{x}" for x in letters) + " | mean |", "|:---|" + "---:|" * (len(letters) + 1),
                  f"| {label(report, c['row'])} | " + " | ".join(
                      _num(c["ours"].get(x)) + ("" if c["at_or_above"].get(x, True) else " ↓") for x in letters)
                  + f" | **{c['mean']:.1f}** ({c['ci95'][0]:.1f} to {c['ci95'][1]:.1f}) |",
                  "| LOVMM (paper) | " + " | ".join(_num(c["paper"][x]) for x in letters) + f" | {c['paper_mean']:.1f} |",
                  "", "↓: below the paper's cell.", ""]
    hvt = report.get("household_vs_tabletop") or {}
    if hvt:
        letters = sorted({k for rows in hvt.values() for k in rows})
        lines += ["## The same checkpoint on a task's household and tabletop versions (TSR %, seeds averaged)", "",
                  "| Method | " + " | ".join(f"Task-{x} house / table" for x in letters) + " |",
                  "|:---|" + ":---:|" * len(letters)]
        for m, rows in hvt.items():
            lines.append(f"| {label(report, m)} | " + " | ".join(
                f"{_num(rows.get(x, {}).get('household'))} / {_num(rows.get(x, {}).get('tabletop'))}" for x in letters) + " |")
        lines.append("")
    for set_name, rows in (report.get("six_dof_checks") or {}).items():
        letters = sorted({x for by in rows.values() for x in by})
        lines += [f"## 6-DoF tasks under both success checks ({set_name} set; TSR %, seeds averaged)", "",
                  "| Method | " + " | ".join(f"Task-{x} seated / planar" for x in letters) + " |",
                  "|:---|" + ":---:|" * len(letters)]
        for m, by in rows.items():
            lines.append(f"| {label(report, m)} | " + " | ".join(
                f"{_num(by.get(x, {}).get('seated'))} / {_num(by.get(x, {}).get('planar'))}" for x in letters) + " |")
        lines += ["", ("seated: lovmm's check (inside, flush on the container's floor and aligned with it: "
                       "`Task.seated`), the headline; planar: the same episodes' final states with a seated object "
                       "needing only to lie over its container, the kind of check CLIPort's benchmark makes "
                       "(`Task.is_match`: x-y and yaw), for the paper's cells."), ""]
    if report.get("training"):
        lines += ["## Training runs (steps reached in each run's CPU minutes, and the CPU it trained on)", "",
                  "| Run | steps | CPU minutes | CPU |", "|:---|---:|---:|:---|"]
        lines += [f"| {k} | {v['steps']} | {v['cpu_minutes']:.1f} | {_cpus_cell(v.get('cpus') or {})} |"
                  for k, v in report["training"].items()]
        uneven = uneven_steps(report["training"], report.get("budget_minutes"))
        if uneven:
            lines += ["", ("The same config reached very different steps in the same CPU minutes ("
                           + "; ".join(uneven) + "): the machine's work per CPU second changed between its runs "
                           "(a shared host's load, or another CPU), so these runs differ in compute as well as "
                           "in seed.")]
        seen = sorted({c for v in report["training"].values() for c in (v.get("cpus") or {}) if c != "not recorded"})
        if len(seen) > 1:
            lines += ["", (f"The runs trained on {len(seen)} CPU models ({'; '.join(seen)}): the same CPU minutes buy "
                           "different steps on each, so rows that trained on different CPUs differ in compute too "
                           "(compare their steps).")]
        lines.append("")
    if report.get("selection"):
        by = report.get("select_by", "episodes")
        what = (f"validation TSR %, {report.get('select_episodes')} validation episodes per seen task"
                if by == "episodes" else "validation loss, lower is better")
        key = "val_loss" if by == "val_loss" else "val_tsr"
        lines += [f"## Checkpoint selection ({what})", "",
                  "| Run | chosen | chosen | last.ckpt | every checkpoint |", "|:---|:---|---:|---:|:---|"]
        for m, rs in report["selection"].items():
            for seed, r in rs.items():
                every = ", ".join(f"{k} {_num(v)}" for k, v in r["scores"].items())
                lines.append(f"| {label(report, m)} seed {seed} | {r['chosen']} | {_num(r.get('chosen_' + key))} | "
                             f"{_num(r.get('last_' + key))} | {every} |")
        lines += ["", f"Rows `{LAST}` test each run's last.ckpt on the same test episodes.", ""]
    lines += ["## Goals (from the config)", "", *([partial, ""] if partial else []), "```json", json.dumps(report.get("goals", {}), indent=1), "```", "",
              *_wall_lines(report.get("wall_per_phase") or {}),
              "## Seconds per job (this invocation)", "", "```json", json.dumps(report.get("seconds", {}), indent=1), "```", "",
              "## Commands", "", "```bash", *report.get("commands", []), "```", ""]
    return "\n".join(lines)


def _earlier_lines(report: dict[str, Any]) -> list[str]:
    """What the rows "earlier fit command" are: each such run, and how its saved config differs."""
    earlier = report.get("earlier") or []
    if not earlier:
        return []
    lines = [("Rows marked \"earlier fit command\" are finished runs in this experiment's folder that its "
              "current fit commands no longer write (same method, seed and n; another content key). They are "
              "reported beside the current rows and never rerun; the goals use the current rows. Their saved "
              "fit config against the current run's:"), ""]
    for e in earlier:
        diffs = "; ".join(f"`{k}`: {json.dumps(v['earlier'])} (current {json.dumps(v['current'])})"
                          for k, v in e["config_differences"].items()) or "no saved config to compare"
        lines.append(f"- {label(report, e['row'])} seed {e['seed']} (run `{e['key']}`, current `{e['current_key']}`, "
                     f"finished {e['finished']}): {diffs}")
    return [*lines, ""]


def _wall_lines(walls: dict[str, dict[str, float]]) -> list[str]:
    """The wall time per phase over every session, from the finished jobs' done markers."""
    if not walls:
        return []
    lines = ["## Wall time per phase (every session; the finished jobs' own runs)", "",
             "| phase | jobs | wall h (at least one job running) | job h (summed) |", "|:---|---:|---:|---:|"]
    lines += [f"| {p} | {w['jobs']} | {w['wall_h']:.2f} | {w['job_h']:.2f} |" for p, w in walls.items()]
    total = sum(w["wall_h"] for w in walls.values())
    return [*lines, (f"| all | {sum(w['jobs'] for w in walls.values())} | {total:.2f} | "
                    f"{sum(w['job_h'] for w in walls.values()):.2f} |"), "",
            "Interrupted attempts of a job (a session that ended while it ran) are not in these hours.", ""]
