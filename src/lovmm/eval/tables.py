"""TSR tables shaped like the paper's Tables I, II, III, IV and VI, from any set of result folders.

A *result folder* is what ``lovmm eval --out DIR`` writes: ``DIR/run.json`` (method, n, nav,
checkpoint, ...) and one JSON per episode under ``DIR/episodes/<task>/<seed>.json``. Tables
are assembled from every episode found under the folders given, grouped by (method, n, nav)
and keyed by the paper's task letters, so any mix of runs (a sweep, a baseline, the FNR runs)
lands in the right rows and columns. Values are mean TSR in percent with one decimal, as in
the paper; the best value of each column is bold in Markdown.

The shards of one evaluation (``lovmm eval --shard K/N``, one folder each) are rows of the same
run, so their folders together give the tables of the unsharded run. An episode found twice
(the same run, split, task and seed in two folders) counts once; twice with different
checkpoints is an error. Seeds whose layout could not be built (``"status": "unbuildable"``)
are left out of every table and mean.

Every table's caption ends with the labels of its rows (observation frame, map embedder,
navigation, manipulation: what was oracle or ground truth, ``lovmm.eval.labels``), and every
table comes with its phase breakdown (``lovmm.eval.phases``: the share of its episodes that got
past parse, localise, navigate, pick, place and success), written by ``write_tables`` beside
the tables (``phases.md``, ``phases.json``) and after each table in ``tables.md``; ``lovmm eval``
draws ``phases.png`` from ``phases.json`` (``lovmm.eval.cli.write_tables_and_chart``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
from lovmm.errors import LovmmError
from lovmm.eval.episodes import scored
from lovmm.eval.labels import caption_line, run_labels
from lovmm.eval.phases import breakdown, phases_markdown
from lovmm.eval.tasks import BY_LETTER, NAME_INDEX, SEEN_LETTERS, UNSEEN_LETTERS
from lovmm.protocol import SOLVED_TSR

METHOD_LABELS: dict[str, str] = {
    "lovmm": "LOVMM",
    "cliport": "CLIPort",
    "transporter6dof": "Transporter6DoF",
    "oracle": "Oracle",
    "untrained": "Untrained",
    "no_aug": "LOVMM (no aug)",
    "input_crop": "LOVMM (input crop)",
    "no_bottleneck": "LOVMM (no bottleneck)",
    "3dof": "LOVMM (3-DoF)",
}

# Table III: the ablation runs' method names and the paper's row labels, in the paper's order.
ABLATION_LABELS: dict[str, str] = {
    "no_aug": "W/o data augmentation",
    "input_crop": "Crop for input observation",
    "no_bottleneck": "No additional bottleneck layers",
    "3dof": "3-DoF manipulation",
    "lovmm": "Original",
}

PAPER_NS = (1, 10, 100)


class ResultsError(LovmmError, ValueError):
    """A result folder that holds no episode results or a malformed result file."""


@dataclass(frozen=True)
class RunKey:
    """What a table row stands for: the method, its number of demonstrations and the navigation."""

    method: str
    n: int | None
    nav: str  # "map" (the vision-language map), "fnr" (fixed routes) or "none" (tabletop)


@dataclass
class Cell:
    """Mean TSR of one (run, task) over its episodes."""

    total: float = 0.0
    count: int = 0

    def add(self, tsr: float) -> None:
        self.total += float(tsr)
        self.count += 1

    @property
    def mean(self) -> float:
        return self.total / self.count if self.count else math.nan


@dataclass
class Summary:
    """Mean TSR per (run, kind, letter-or-task); ``tasks`` maps a letter to the task names seen."""

    cells: dict[tuple[RunKey, str, str], Cell] = field(default_factory=lambda: defaultdict(Cell))
    names: dict[tuple[str, str], str] = field(default_factory=dict)

    def runs(self, kind: str, letters: Iterable[str] | None = None) -> list[RunKey]:
        wanted = set(letters) if letters is not None else None
        keys = {k for (k, kd, letter) in self.cells if kd == kind and (wanted is None or letter in wanted)}
        return sorted(keys, key=_run_order)

    def get(self, run: RunKey, kind: str, letter: str) -> Cell | None:
        return self.cells.get((run, kind, letter))


def _run_order(k: RunKey) -> tuple:
    order = list(METHOD_LABELS)
    base = k.method.partition("@")[0].split("-")[0]
    return (
        0 if k.nav == "fnr" else 1,
        order.index(base) if base in order else len(order),
        k.method,
        -1 if k.n is None else k.n,
    )


def method_label(method: str, nav: str = "map") -> str:
    """The paper's display name of a method (``cliport`` -> ``CLIPort``; FNR runs get ``FNR+``).

    An experiment names its runs ``<method>@n<N>-seed<S>`` or ``<method>-seed<S>``
    (``lovmm-3dof@n100-seed0`` -> ``LOVMM (3-DoF), seed 0``; the n has its own column or suffix);
    a variant after the first hyphen that is a known ablation takes its paper label, any other is
    kept in brackets.
    """
    name, at, run = method.partition("@")
    parts = name.split("-")
    seed = parts.pop()[4:] if len(parts) > 1 and re.fullmatch(r"seed\d+", parts[-1]) else None
    base, rest = parts[0], "-".join(parts[1:])
    label = METHOD_LABELS.get(base, base)
    if rest:
        label = METHOD_LABELS.get(rest.replace("-", "_"), f"{label} ({rest})")
    if at:
        seed = next((part[4:] for part in run.split("-") if re.fullmatch(r"seed\d+", part)), None)
        label = f"{label}, seed {seed}" if seed is not None else f"{label} ({run})"
    elif seed is not None:
        label = f"{label}, seed {seed}"
    return f"FNR+{label}" if nav == "fnr" else label


# --- reading results ---------------------------------------------------------------------------


def load_run_meta(folder: Path) -> dict[str, Any]:
    """The run.json of a result folder ({} when absent)."""
    path = folder / "run.json"
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ResultsError(f"{path} is not valid JSON ({exc}); delete it and rerun `lovmm eval`") from None


def collect_all(folders: Iterable[str | Path]) -> list[dict[str, Any]]:
    """Every episode record under the folders (unbuildable seeds' too), method, n and nav filled in
    from its run.json; an episode found in more than one folder once."""
    records: list[dict[str, Any]] = []
    seen: dict[tuple, dict[str, Any]] = {}
    for folder in map(Path, folders):
        if not folder.exists():
            raise ResultsError(f"result folder {folder} does not exist")
        files = sorted(folder.rglob("episodes/*/*.json")) if folder.is_dir() else [folder]
        for path in files:
            run_dir = path.parent.parent.parent
            meta = load_run_meta(run_dir)
            try:
                rec = json.loads(path.read_text())
            except json.JSONDecodeError as exc:
                raise ResultsError(f"episode result {path} is not valid JSON ({exc}); delete it and rerun") from None
            if "task" not in rec or "tsr" not in rec:
                raise ResultsError(f"episode result {path} lacks 'task' or 'tsr'; it is not a lovmm eval result")
            rec.setdefault("method", meta.get("method", "unknown"))
            rec.setdefault("n", meta.get("n"))
            rec.setdefault("nav", meta.get("nav", "map"))
            rec["_path"] = str(path)
            key = (rec["method"], rec["n"], rec["nav"], rec.get("split", meta.get("split")), rec["task"], rec.get("seed"))
            checkpoint = rec.get("checkpoint", meta.get("checkpoint"))
            if rec.get("seed") is not None and key in seen:
                first = seen[key]
                if first.get("checkpoint") != checkpoint:
                    raise ResultsError(
                        f"{first['_path']} and {path} are the same episode ({rec['task']} seed {rec['seed']}) of method "
                        f"'{rec['method']}' from different checkpoints ({first.get('checkpoint')} vs {checkpoint}); "
                        "evaluate them with different --method names"
                    )
                continue  # the same episode of the same run (a folder given twice, or inside another)
            rec.setdefault("checkpoint", checkpoint)
            seen[key] = rec
            records.append(rec)
    return records


def collect_episodes(folders: Iterable[str | Path]) -> list[dict[str, Any]]:
    """The episode records under the folders that have a TSR (``collect_all`` without unbuildable seeds)."""
    return scored(collect_all(folders))


def summarise(records: Iterable[dict[str, Any]]) -> Summary:
    """Group episode records into mean-TSR cells keyed by run, task kind and paper letter."""
    summary = Summary()
    for rec in records:
        task = str(rec["task"])
        hit = NAME_INDEX.get(task)
        letter, kind = (hit[0].letter, hit[1]) if hit else (task, rec.get("kind", "tabletop"))
        nav = str(rec.get("nav") or "map") if kind == "ovmm" else "none"
        n = rec.get("n")
        key = RunKey(str(rec.get("method") or "unknown"), None if n is None else int(n), nav)
        summary.cells[(key, kind, letter)].add(float(rec["tsr"]))
        summary.names[(kind, letter)] = task
    return summary


# --- table model and rendering -----------------------------------------------------------------


@dataclass
class Block:
    """One Markdown table: a header row and rows of cells (values are TSR % or None)."""

    columns: list[str]
    rows: list[tuple[str, list[float | None]]]


@dataclass
class Table:
    """A paper-shaped table: a title, one or more blocks (the paper wraps wide tables) and a caption."""

    name: str
    title: str
    blocks: list[Block]
    caption: str = ""

    def is_empty(self) -> bool:
        return not any(b.rows for b in self.blocks)

    def to_markdown(self) -> str:
        """Markdown with the best value of each column in bold."""
        lines = [f"### {self.title}", ""]
        for block in self.blocks:
            lines.append("| " + " | ".join(["Method", *block.columns]) + " |")
            lines.append("|" + "|".join([":---"] + [":---:"] * len(block.columns)) + "|")
            best = _column_best(block)
            for label, values in block.rows:
                cells = []
                for j, v in enumerate(values):
                    text = _fmt(v)
                    if v is not None and best[j] is not None and len(block.rows) > 1 and _fmt(v) == _fmt(best[j]):
                        text = f"**{text}**"
                    cells.append(text)
                lines.append("| " + " | ".join([label, *cells]) + " |")
            lines.append("")
        if self.caption:
            lines += [self.caption, ""]
        return "\n".join(lines)

    def to_csv(self) -> str:
        """One CSV row per method; the blocks' columns side by side; empty cells where no result."""
        rows: dict[str, dict[str, str]] = {}
        columns: list[str] = []
        for block in self.blocks:
            columns += [c for c in block.columns if c not in columns]
            for label, values in block.rows:
                row = rows.setdefault(label, {})
                for c, v in zip(block.columns, values):
                    row[c] = "" if v is None else f"{v:.1f}"
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["method", *columns])
        for label, row in rows.items():
            writer.writerow([label, *[row.get(c, "") for c in columns]])
        return buf.getvalue()


def _fmt(v: float | None) -> str:
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.1f}"


def _column_best(block: Block) -> list[float | None]:
    """Per column the value to bold: the best of the non-oracle rows, None when all of them tie."""
    best: list[float | None] = []
    for j in range(len(block.columns)):
        vals = [
            vals_[j]
            for label, vals_ in block.rows
            if vals_[j] is not None and not label.startswith("Oracle")
        ]
        best.append(max(vals) if vals and len({_fmt(v) for v in vals}) > 1 else None)
    return best


def _pct(cell: Cell | None) -> float | None:
    return None if cell is None or not cell.count else 100.0 * cell.mean


def _mean(values: list[float | None]) -> float | None:
    vals = [v for v in values if v is not None]
    return sum(vals) / len(vals) if vals else None


def _ns(runs: list[RunKey]) -> list[int | None]:
    ns = sorted({r.n for r in runs if r.n is not None})
    return ns + ([None] if any(r.n is None for r in runs) else [])


def _n_label(n: int | None) -> str:
    return f"n={n}" if n is not None else "n=–"


def _methods(runs: list[RunKey]) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for r in runs:
        if (r.method, r.nav) not in out:
            out.append((r.method, r.nav))
    return out


def _task_by_n_table(
    summary: Summary, name: str, title: str, kind: str, letters: tuple[str, ...], column_names: list[str],
    per_block: int, caption: str, nav_filter: tuple[str, ...],
) -> Table:
    """Methods as rows, (task x n) as columns, wrapped into blocks of ``per_block`` tasks + an average."""
    runs = [r for r in summary.runs(kind, letters) if r.nav in nav_filter]
    ns = _ns(runs)
    methods = _methods(runs)
    groups = [list(range(i, min(i + per_block, len(letters)))) for i in range(0, len(letters), per_block)]
    values: dict[tuple[str, str], dict[tuple[str, int | None], float | None]] = {}
    for method, nav in methods:
        v: dict[tuple[str, int | None], float | None] = {}
        for n in ns:
            key = RunKey(method, n, nav)
            for letter in letters:
                v[(letter, n)] = _pct(summary.get(key, kind, letter))
            v[("avg", n)] = _mean([v[(letter, n)] for letter in letters])
        values[(method, nav)] = v
    blocks = []
    for gi, group in enumerate(groups):
        cols: list[str] = []
        keys: list[tuple[str, int | None]] = []
        suffix = (lambda n: "") if ns == [None] else (lambda n: f" {_n_label(n)}")  # no n known: plain task names
        for i in group:
            for n in ns:
                cols.append(f"{column_names[i]}{suffix(n)}")
                keys.append((letters[i], n))
        if gi == len(groups) - 1:
            for n in ns:
                cols.append(f"Average{suffix(n)}")
                keys.append(("avg", n))
        rows = []
        for method, nav in methods:
            row = [values[(method, nav)].get(k) for k in keys]
            rows.append((method_label(method, nav), row))
        # keep only (method) rows that have at least one value somewhere in the table
        blocks.append(Block(cols, rows))
    keep = [any(b.rows[i][1][j] is not None for b in blocks for j in range(len(b.columns))) for i in range(len(methods))]
    for b in blocks:
        b.rows = [row for row, k in zip(b.rows, keep) if k]
    return Table(name, title, blocks, caption)


def _task_table(
    summary: Summary, name: str, title: str, kind: str, letters: tuple[str, ...], column_names: list[str],
    per_block: int, caption: str, nav_filter: tuple[str, ...],
) -> Table:
    """(method, n) as rows, one column per task, wrapped into blocks of ``per_block`` tasks + an average."""
    runs = [r for r in summary.runs(kind, letters) if r.nav in nav_filter]
    rows_all: list[tuple[str, list[float | None]]] = []
    for r in runs:
        vals = [_pct(summary.get(r, kind, letter)) for letter in letters]
        label = method_label(r.method, r.nav)
        if _same_method_many_n(runs, r):
            label = f"{label} ({_n_label(r.n)})"
        rows_all.append((label, vals + [_mean(vals)]))
    blocks = []
    groups = [list(range(i, min(i + per_block, len(letters)))) for i in range(0, len(letters), per_block)]
    for gi, group in enumerate(groups):
        cols = [column_names[i] for i in group]
        idx = list(group)
        if gi == len(groups) - 1:
            cols.append("Average")
            idx.append(len(letters))
        blocks.append(Block(cols, [(label, [vals[i] for i in idx]) for label, vals in rows_all]))
    return Table(name, title, blocks, caption)


def _same_method_many_n(runs: list[RunKey], r: RunKey) -> bool:
    return sum(1 for x in runs if x.method == r.method and x.nav == r.nav) > 1


def table_i(summary: Summary) -> Table:
    """Table I: seen OVMM tasks A-H, methods x n."""
    return _task_by_n_table(
        summary, "table1_seen_ovmm", "Table I: seen OVMM tasks (TSR %)", "ovmm", SEEN_LETTERS,
        [f"Task-{x}" for x in SEEN_LETTERS], 4,
        "Mean task success rate (%) over the test episodes of each seen OVMM task; columns are the number of "
        "training demonstrations per task (FNR rows: fixed navigation routes instead of the map).", ("fnr", "map"),
    )


def table_ii(summary: Summary) -> Table:
    """Table II: unseen OVMM tasks I-P with the vision-language map."""
    return _task_table(
        summary, "table2_unseen_ovmm", "Table II: unseen OVMM tasks (TSR %)", "ovmm", UNSEEN_LETTERS,
        [f"Task-{x}" for x in UNSEEN_LETTERS], 4,
        "Mean task success rate (%) on the unseen OVMM tasks, navigating with the vision-language map.", ("map",),
    )


def table_iv(summary: Summary) -> Table:
    """Table IV: tabletop versions of the unseen tasks, methods x n in {1, 10, 100}."""
    return _task_by_n_table(
        summary, "table4_tabletop", "Table IV: tabletop manipulation tasks (TSR %)", "tabletop", UNSEEN_LETTERS,
        [BY_LETTER[x].tabletop for x in UNSEEN_LETTERS], 3,
        "Mean task success rate (%) on the tabletop versions of the unseen tasks (the robot is placed at each "
        "workspace's standing pose; no navigation).", ("none",),
    )


def table_tabletop_seen(summary: Summary) -> Table:
    """The tabletop versions of the seen (training) tasks A-H, methods x n (not in the paper)."""
    return _task_by_n_table(
        summary, "tabletop_seen", "Tabletop versions of the seen tasks (TSR %)", "tabletop", SEEN_LETTERS,
        [BY_LETTER[x].tabletop for x in SEEN_LETTERS], 4,
        "Mean task success rate (%) on the tabletop versions of the seen (training) tasks.", ("none",),
    )


def table_vi(summary: Summary) -> Table:
    """Table VI: FNR + baselines against LOVMM (with the map) on the unseen OVMM tasks I-P; no table
    without an FNR run (the map rows alone are Table II)."""
    title = "Table VI: unseen OVMM tasks, FNR baselines vs LOVMM (TSR %)"
    if not any(r.nav == "fnr" for r in summary.runs("ovmm", UNSEEN_LETTERS)):
        return Table("table6_fnr", title, [])
    return _task_table(
        summary, "table6_fnr", title, "ovmm",
        UNSEEN_LETTERS, [f"Task-{x}" for x in UNSEEN_LETTERS], 4,
        "FNR = fixed, annotated navigation routes (the scene's ground-truth standing poses in the task's "
        "order) instead of the vision-language map.", ("fnr", "map"),
    )


def table_iii(summary: Summary, n: int | None = None) -> Table:
    """Table III: the ablations' average TSR (each run's mean over the tasks it was evaluated on)."""
    rows: list[tuple[str, list[float | None]]] = []
    per_task: list[str] = []
    methods = {k.method for (k, _, _) in summary.cells}
    if not methods & (set(ABLATION_LABELS) - {"lovmm"}):
        return Table("table3_ablations", "Table III: ablation study (TSR %)", [])  # no ablation run: no table
    for kind in ("ovmm", "tabletop"):
        for (_, kd, letter) in summary.cells:
            if kd == kind and f"{kind}:{letter}" not in per_task:
                per_task.append(f"{kind}:{letter}")
    per_task.sort()
    for method, label in ABLATION_LABELS.items():
        runs = [k for (k, _, _) in summary.cells if k.method == method and k.nav != "fnr"]
        if not runs:
            continue
        ns = sorted({r.n for r in runs if r.n is not None})
        chosen_n = n if n is not None else (ns[-1] if ns else None)
        chosen = [r for r in runs if r.n == chosen_n]
        if not chosen:
            continue
        vals: list[float | None] = []
        for col in per_task:
            kind, letter = col.split(":", 1)
            cells = [summary.get(r, kind, letter) for r in chosen]
            vals.append(_mean([_pct(c) for c in cells if c is not None]))
        rows.append((label, [_mean(vals), *vals]))
    columns = ["Average TSR"] + [_column_name(summary, c) for c in per_task]
    # drop task columns no ablation row has
    keep = [0] + [j + 1 for j in range(len(per_task)) if any(r[1][j + 1] is not None for r in rows)]
    block = Block([columns[j] for j in keep], [(label, [vals[j] for j in keep]) for label, vals in rows])
    return Table(
        "table3_ablations", "Table III: ablation study (TSR %)", [block],
        "Average task success rate (%) of each ablation, trained from scratch with the same demonstrations and "
        "evaluated on the same tasks; per-task columns follow the average.",
    )


def _column_name(summary: Summary, col: str) -> str:
    kind, letter = col.split(":", 1)
    if letter in BY_LETTER:
        return f"Task-{letter}" if kind == "ovmm" else BY_LETTER[letter].tabletop
    return summary.names.get((kind, letter), letter)


def table_other(summary: Summary) -> Table:
    """Tasks outside the paper's 16 (a user's own tasks), one column per task."""
    letters = tuple(sorted({letter for (_, _, letter) in summary.cells if letter not in BY_LETTER}))
    kinds = {kd for (_, kd, letter) in summary.cells if letter in letters}
    tables = []
    for kind in sorted(kinds):
        tables.append(
            _task_table(summary, f"other_{kind}", f"Other {kind} tasks (TSR %)", kind, letters, list(letters), 6, "",
                        ("map", "fnr", "none"))
        )
    blocks = [b for t in tables for b in t.blocks]
    return Table("other_tasks", "Other tasks (TSR %)", blocks)


def table_by_task(summary: Summary, kind: str | None = None) -> Table:
    """A compact table of only the tasks evaluated: (method, n) rows, one column per task, an average."""
    cols = sorted({(kd, letter) for (_, kd, letter) in summary.cells if kind is None or kd == kind})
    runs = sorted({k for (k, kd, _) in summary.cells if kind is None or kd == kind}, key=_run_order)
    rows = []
    for r in runs:
        vals = [_pct(summary.get(r, kd, letter)) for kd, letter in cols]
        label = method_label(r.method, r.nav) + ("" if r.n is None else f" (n={r.n})")
        counts = [c.count for kd, letter in cols if (c := summary.get(r, kd, letter)) is not None]
        label += f" [{min(counts)}-{max(counts)} ep]" if counts and min(counts) != max(counts) else (f" [{counts[0]} ep]" if counts else "")
        rows.append((label, vals + [_mean(vals)]))
    names = [summary.names.get(c, c[1]) for c in cols]
    return Table("results_by_task", "Task success rate by task (TSR %)", [Block(names + ["Average"], rows)],
                 "Mean TSR (%) over the test episodes of each task; [k ep] = episodes per task.")


ALL_TABLES = (table_i, table_ii, table_iii, table_iv, table_vi, table_tabletop_seen, table_other, table_by_task)


# which episodes each table holds: (kind or None for any, letters or None for any / "other" for
# tasks outside the paper's, navigation modes or None for any, methods or None for any)
TABLE_SCOPES: dict[str, tuple[str | None, Any, tuple[str, ...] | None, tuple[str, ...] | None]] = {
    "table1_seen_ovmm": ("ovmm", SEEN_LETTERS, ("fnr", "map"), None),
    "table2_unseen_ovmm": ("ovmm", UNSEEN_LETTERS, ("map",), None),
    "table6_fnr": ("ovmm", UNSEEN_LETTERS, ("fnr", "map"), None),
    "table4_tabletop": ("tabletop", UNSEEN_LETTERS, ("none",), None),
    "tabletop_seen": ("tabletop", SEEN_LETTERS, ("none",), None),
    "table3_ablations": (None, None, None, tuple(ABLATION_LABELS)),
    "other_tasks": (None, "other", None, None),
    "results_by_task": (None, None, None, None),
}


def _kind_letter_nav(rec: dict[str, Any]) -> tuple[str, str, str]:
    hit = NAME_INDEX.get(str(rec["task"]))
    kind, letter = (hit[1], hit[0].letter) if hit else (str(rec.get("kind", "tabletop")), str(rec["task"]))
    nav = str(rec.get("nav") or "map") if kind == "ovmm" else "none"
    return kind, letter, nav


def table_records(name: str, records: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The episode records a table is made of (``TABLE_SCOPES``)."""
    kind, letters, navs, methods = TABLE_SCOPES.get(name, (None, None, None, None))
    out = []
    for rec in records:
        kd, letter, nav = _kind_letter_nav(rec)
        if kind is not None and kd != kind:
            continue
        if letters == "other" and letter in BY_LETTER or letters not in (None, "other") and letter not in letters:
            continue
        if navs is not None and nav not in navs or methods is not None and rec.get("method") not in methods:
            continue
        out.append(rec)
    return out


def row_label(rec: dict[str, Any]) -> str:
    """The row a record is in: the method's display name, its n and navigation (``LOVMM (n=10)``)."""
    n = rec.get("n")
    return method_label(str(rec.get("method") or "unknown"), _kind_letter_nav(rec)[2]) + ("" if n is None else f" (n={n})")


def _rows(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    rows: dict[str, list[dict[str, Any]]] = {}
    for rec in sorted(records, key=lambda r: _run_order(RunKey(str(r.get("method") or "unknown"),
                                                               None if r.get("n") is None else int(r["n"]),
                                                               _kind_letter_nav(r)[2]))):
        rows.setdefault(row_label(rec), []).append(rec)
    return rows


def labels_caption(records: list[dict[str, Any]]) -> str:
    """The labels sentence of a table's caption (``lovmm.eval.labels.caption_line``) for its records."""
    return caption_line((row, run_labels(recs)) for row, recs in _rows(records).items())


def table_phases(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Per row of a table: the phase breakdown of its episodes, with one per task under ``tasks``."""
    out: dict[str, Any] = {}
    for row, recs in _rows(records).items():
        by_task: dict[str, list[dict[str, Any]]] = {}
        for r in recs:
            by_task.setdefault(str(r["task"]), []).append(r)
        out[row] = {**breakdown(recs), "tasks": {t: breakdown(v) for t, v in sorted(by_task.items())}}
    return out


def _records_and_tables(folders: list[str | Path]) -> tuple[list[dict[str, Any]], list[Table]]:
    records = collect_episodes(folders)
    if not records:
        raise ResultsError(
            f"no episode results under {', '.join(map(str, folders))}; run `lovmm eval --out DIR` first"
        )
    summary = summarise(records)
    tables = [t for t in (f(summary) for f in ALL_TABLES) if not t.is_empty()]
    for t in tables:
        line = labels_caption(table_records(t.name, records))
        if line:
            t.caption = f"{t.caption}\n\n{line}" if t.caption else line
    return records, tables


def build_tables(folders: Iterable[str | Path]) -> list[Table]:
    """Every non-empty paper table assembled from the episode results under ``folders``."""
    return _records_and_tables(list(folders))[1]


def long_csv(records: Iterable[dict[str, Any]]) -> str:
    """Tidy CSV, one row per (method, n, nav, task): episodes, mean TSR, fraction fully solved."""
    groups: dict[tuple, list[float]] = defaultdict(list)
    for rec in records:
        hit = NAME_INDEX.get(str(rec["task"]))
        kind = hit[1] if hit else rec.get("kind", "tabletop")
        letter = hit[0].letter if hit else ""
        nav = rec.get("nav", "map") if kind == "ovmm" else "none"
        groups[(rec.get("method"), rec.get("n"), nav, kind, rec["task"], letter)].append(float(rec["tsr"]))
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["method", "n", "nav", "kind", "task", "letter", "episodes", "tsr_mean", "solved_rate"])
    for key in sorted(groups, key=lambda k: tuple("" if x is None else str(x) for x in k)):
        vals = groups[key]
        solved = sum(1 for v in vals if v >= SOLVED_TSR) / len(vals)
        writer.writerow([*("" if x is None else x for x in key), len(vals), f"{sum(vals) / len(vals):.4f}", f"{solved:.4f}"])
    return buf.getvalue()


def write_tables(folders: Iterable[str | Path], out: str | Path) -> list[Path]:
    """Write every table as ``<name>.md`` and ``<name>.csv`` plus ``tables.md`` and ``results_long.csv``."""
    out = Path(out)
    records, tables = _records_and_tables(list(folders))
    written: list[Path] = []
    for t in tables:
        for suffix, text in ((".md", t.to_markdown()), (".csv", t.to_csv())):
            path = out / f"{t.name}{suffix}"
            atomic_write_bytes(path, text.encode())
            written.append(path)
    phases = {t.name: {"title": t.title, "rows": table_phases(table_records(t.name, records))} for t in tables}
    blocks = {t.name: phases_markdown({t.title: phases[t.name]["rows"]}) for t in tables}
    combined = "\n".join(t.to_markdown() + "\n" + blocks[t.name] for t in tables)
    atomic_write_bytes(out / "tables.md", combined.encode())
    atomic_write_bytes(out / "results_long.csv", long_csv(records).encode())
    atomic_write_bytes(out / "phases.md", "\n".join(blocks.values()).encode())
    atomic_write_json(out / "phases.json", phases)
    written += [out / "tables.md", out / "results_long.csv", out / "phases.md", out / "phases.json"]
    return written
