"""Why episodes failed: each failed episode of a result folder in one failure class, per method and
task, and the strips of a few of them, run again from their checkpoints.

    lovmm eval --review runs/experiments/paper_grid/eval/seen/lovmm-se3fine/* --out runs/review/lovmm --strips 2

The classes, in order; an episode (TSR < 1) is put in the first that holds:

1. ``parse``, ``localise``, ``navigate``: the episode ended in that phase (``lovmm.eval.phases``);
2. ``never picked``: no step lifted anything; ``reason`` says what the suction touched most;
3. ``not seated``: a 6-DoF task that the CLIPort-style planar check counts as done (its pieces
   are where they belong in x, y and yaw, but not seated within the tilt and height tolerance);
4. ``partial``: some of the task done (0 < TSR < 1) when the step budget ran out;
5. ``nothing matched``: objects were picked and placed but no goal was met (TSR 0).

Beside the class, every failed episode counts the steps whose pick lifted nothing (the suction on
a fixed surface, or on an object it cannot lift such as a box or a bowl): ``missed picks`` is their
share of the failed episodes' steps.

The strips (``--strips K``: K failed episodes per method and task, the most common classes first;
household and tabletop)
come from running the episode again with the checkpoint, split, seed, navigation, extra step, view,
embedder and step budget that its record and ``run.json`` name: the same code gives the same
episode, and ``reproduced`` says whether the new record's TSR, step outcomes and every step's poses
(within 1e-6: a thread count other than the evaluation's sums floats in another order) equal the
stored ones (a strip whose episode did not reproduce is drawn, and said to differ).
Only what the evaluator recorded is read; nothing here changes what an agent does.
"""

from __future__ import annotations

import re
from collections import Counter, defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from lovmm.errors import LovmmError
from lovmm.eval.phases import NAV_PHASES, episode_phases, step_outcome
from lovmm.eval.tables import NAME_INDEX, collect_episodes, load_run_meta
from lovmm.protocol import SOLVED_TSR

CLASSES = (*NAV_PHASES, "never picked", "not seated", "partial", "nothing matched")
_SEED_SUFFIX = re.compile(r"-seed\d+(?=@|$)")
_STEP_PREFIX = re.compile(r"^step \d+( \(extra\))?: ")


class ReviewError(LovmmError, ValueError):
    """A review that cannot be made (no folder, no failed episode to draw): one line for the user."""


def base_method(method: str) -> str:
    """A run's method without its seed (``lovmm-se3fine-seed2`` -> ``lovmm-se3fine``): rows pool seeds."""
    return _SEED_SUFFIX.sub("", str(method))


def missed_pick_reason(step: dict[str, Any]) -> str | None:
    """What a step's pick touched when it lifted nothing (``a fixed surface``, ``brown box``), else None."""
    pick_ok, _ = step_outcome(step)
    if pick_ok is not False:
        return None
    reason = _STEP_PREFIX.sub("", str(step.get("reason") or ""))
    hit = re.search(r"the suction touched (.+)$", reason)
    return hit.group(1).strip() if hit else (reason or "unknown")


def row_of(record: dict[str, Any]) -> str:
    """The review's row of a record: its method without the seed, ``FNR+`` for fixed routes, and
    ``n=N`` when the record names its demonstration count (``lovmm-se3fine n=100``)."""
    row = base_method(record.get("method") or "unknown")
    if record.get("nav") == "fnr":
        row = f"FNR+{row}"
    return row if record.get("n") is None else f"{row} n={record['n']}"


def classify(record: dict[str, Any]) -> dict[str, Any] | None:
    """The failure class of one episode record (None when it is solved or unbuildable), with its
    missed picks (``missed``: steps whose pick lifted nothing; ``touched``: what those touched)."""
    tsr = record.get("tsr")
    if tsr is None or float(tsr) >= SOLVED_TSR:
        return None
    phases = episode_phases(record)
    steps = record.get("steps") or []
    touched = [t for t in (missed_pick_reason(s) for s in steps) if t is not None]
    failed = phases.get("failed_phase")
    if failed in NAV_PHASES:
        cls = failed
    elif failed == "pick":
        cls = "never picked"
    elif _is_six_dof(record) and float(record.get("tsr_planar") or 0.0) >= SOLVED_TSR:
        cls = "not seated"
    elif float(tsr) > 0.0:
        cls = "partial"
    else:
        cls = "nothing matched"
    reasons = [_STEP_PREFIX.sub("", str(r)) for r in record.get("failure_reasons") or []]
    reason = (f"the suction touched {Counter(touched).most_common(1)[0][0]}" if cls == "never picked" and touched
              else (reasons[0] if reasons else ""))
    return {"class": cls, "steps": len(steps), "missed": len(touched), "touched": touched, "reason": reason}


def _is_six_dof(record: dict[str, Any]) -> bool:
    hit = NAME_INDEX.get(str(record.get("task")))
    return bool(hit and hit[0].six_dof)


def _letter(record: dict[str, Any]) -> str:
    hit = NAME_INDEX.get(str(record.get("task")))
    return hit[0].letter if hit else str(record.get("letter") or record.get("task"))


def summarise_failures(records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Per row (``row_of``: method and n, seeds pooled) and task letter: episodes, failed, the count of each class, the
    missed-pick share of the failed episodes' steps and what the missed picks touched."""
    rows: dict[str, dict[str, dict[str, Any]]] = defaultdict(dict)
    for rec in records:
        method = row_of(rec)
        cell = rows[method].setdefault(_letter(rec), {
            "task": str(rec["task"]), "episodes": 0, "failed": 0, "classes": dict.fromkeys(CLASSES, 0),
            "failed_steps": 0, "missed_picks": 0, "touched": Counter()})
        cell["episodes"] += 1
        got = classify(rec)
        if got is None:
            continue
        cell["failed"] += 1
        cell["classes"][got["class"]] += 1
        cell["failed_steps"] += got["steps"]
        cell["missed_picks"] += got["missed"]
        cell["touched"].update(got["touched"])
    out: dict[str, Any] = {}
    for method in sorted(rows):
        out[method] = {}
        for letter in sorted(rows[method]):
            c = rows[method][letter]
            out[method][letter] = {**c, "touched": dict(c["touched"].most_common(4)),
                                   "missed_pick_share": round(c["missed_picks"] / c["failed_steps"], 4)
                                   if c["failed_steps"] else None}
    return out


def markdown(summary: dict[str, Any], strips: list[dict[str, Any]], command: str | None = None,
             labels: list[dict[str, Any]] | None = None) -> str:
    """review.md: per method a table of tasks by failure class (% of the task's episodes), then the strips."""
    lines = ["# Why episodes failed", ""]
    if command:
        lines += [f"Command: `{command}`", ""]
    for lab in labels or []:
        lines += ["Labels of the reviewed episodes (what was oracle or ground truth): "
                  + "; ".join(f"{k} = {v}" for k, v in sorted(lab.items())), ""]
    lines += [
             ("Each failed episode (TSR < 1) in its first class: the phase it ended in (parse, localise, navigate), "
             "never picked (no pick lifted anything), not seated (a 6-DoF task the planar check counts as done), "
             "partial (0 < TSR < 1 when the step budget ran out), nothing matched (TSR 0 after picks and places). "
             "Cells: % of the task's episodes. Missed picks: the share of the failed episodes' steps whose pick "
             "lifted nothing, and what those picks touched most."), ""]
    head = ["task", "episodes", "failed %", *CLASSES, "missed picks %", "missed picks touched"]
    for method, cells in summary.items():
        lines += [f"## {method}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for letter, c in cells.items():
            pct = [f"{100.0 * c['classes'][k] / c['episodes']:.1f}" if c["classes"][k] else "–" for k in CLASSES]
            share = "–" if c["missed_pick_share"] is None else f"{100.0 * c['missed_pick_share']:.0f}"
            touched = ", ".join(f"{k} ({v})" for k, v in c["touched"].items()) or "–"
            lines.append(f"| {letter} | {c['episodes']} | {100.0 * c['failed'] / c['episodes']:.1f} | "
                         + " | ".join(pct) + f" | {share} | {touched} |")
        lines.append("")
    if strips:
        lines += ["## Strips", "",
                  ("Each failed episode run again from its record (pick in red, place in green, per step; "
                  "✓/✗: the step's own outcome)."), ""]
        for s in strips:
            same = "reproduced" if s["reproduced"] else "**did not reproduce** (the strip is of the new run)"
            lines += [f"### {s['method']} {s['letter']} seed {s['seed']}: {s['class']}, TSR {s['tsr']:.2f} ({same})", "",
                      f"Instruction: {s['instruction']}", "",
                      "What each step's pick lifted (the evaluator's record of the rerun): " + ("; ".join(
                          f"{i + 1}{' (extra)' if k == 'extra' else ''} {name or 'nothing'}"
                          for i, (name, k) in enumerate(zip(s["lifted"], s.get("step_kinds") or [])))
                          if s.get("lifted") is not None else "not recorded for this kind of episode"), "",
                      "Failure reasons: " + ("; ".join(s["failure_reasons"][:4]) or "none recorded (every step did what "
                                             "it meant to, and the goal was not met)"), "",
                      f"![{s['letter']} seed {s['seed']}]({s['png']})", ""]
    return "\n".join(lines)


def choose_strips(records: list[dict[str, Any]], per_task: int) -> list[dict[str, Any]]:
    """Per row (method and n) and task, ``per_task`` failed records: one of each class in order of how common it
    is there, then the next of each, lowest seeds first."""
    groups: dict[tuple[str, str], dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for rec in sorted(records, key=lambda r: (str(r.get("method")), str(r["task"]), int(r.get("seed") or 0))):
        got = classify(rec)
        if got is not None:
            groups[(row_of(rec), _letter(rec))][got["class"]].append(rec)
    chosen = []
    for key in sorted(groups):
        by_class = sorted(groups[key].values(), key=len, reverse=True)
        picked: list[dict[str, Any]] = []
        depth = 0
        while len(picked) < per_task and any(depth < len(v) for v in by_class):
            picked += [v[depth] for v in by_class if depth < len(v)][: per_task - len(picked)]
            depth += 1
        chosen += picked
    return chosen


POSE_ATOL = 1e-6  # a pose equal within this: the float noise of another thread count's reductions


def same_episode(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two records of one episode agree: TSR, the number of steps, each step's outcome, and
    each step's pick and place pose within ``POSE_ATOL``."""
    import numpy as np

    sa, sb = a.get("steps") or [], b.get("steps") or []
    if a.get("tsr") != b.get("tsr") or len(sa) != len(sb):
        return False
    for x, y in zip(sa, sb):
        if x.get("ok") != y.get("ok"):
            return False
        for key in ("pick_pose", "place_pose"):
            px, py = x.get(key), y.get(key)
            if (px is None) != (py is None):
                return False
            if px is not None and not np.allclose(np.asarray(px, float), np.asarray(py, float), rtol=0.0, atol=POSE_ATOL):
                return False
    return True


def rerun_strip(record: dict[str, Any], out: Path, device: str = "cpu", policies: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run a failed episode again as its record and run.json name it; write its strip PNG under ``out``."""
    from lovmm.eval.episodes import build_policy
    from lovmm.eval.plots import plot_episode_strip
    from lovmm.eval.runner import run_episode

    path = Path(record["_path"])
    meta = load_run_meta(path.parent.parent.parent)
    spec = str(record.get("checkpoint") or meta.get("checkpoint") or "")
    if not spec:
        raise ReviewError(f"{path} names no checkpoint, so its episode cannot be run again")
    if spec not in ("oracle",) and not spec.startswith("untrained:") and not Path(spec).is_file():
        raise ReviewError(f"{path}'s checkpoint {spec} does not exist here; review the folder where it was trained")
    policies = {} if policies is None else policies
    if spec not in policies:
        policies[spec] = build_policy(spec, device)
    nav = str(record.get("nav") or meta.get("nav") or "map")
    extra = record.get("extra_step", meta.get("extra_step", True))
    new, frames = run_episode(str(record["task"]), str(record.get("split") or meta.get("split") or "test"),
                              int(record["seed"]), policies[spec], nav=nav, keep_frames=True,
                              max_steps=record.get("max_steps"), embedder=meta.get("embedder"),
                              extra_step=bool(True if extra is None else extra), view=meta.get("view"))
    got = classify(record) or {"class": "solved"}
    method = row_of(record)
    letter = _letter(record)
    png = out / "strips" / method.replace(" ", "_").replace("=", "") / f"{letter}-seed{int(record['seed'])}.png"
    reproduced = same_episode(new, record)
    kinds = [st.get("kind") for st in new.get("steps") or []]
    if frames is None or not frames.pick_obs:
        png = None
    else:
        title = (f"{method} {letter} seed {int(record['seed'])}: {got['class']}, TSR {float(new['tsr']):.2f}"
                 + ("" if reproduced else " (differs from the record)") + f"\n{record.get('instruction', '')}")
        plot_episode_strip(frames, png, title=title, max_frames=12, step_kinds=kinds)
    return {"method": method, "letter": letter, "task": str(record["task"]), "seed": int(record["seed"]),
            "class": got["class"], "tsr": float(record["tsr"]), "rerun_tsr": float(new["tsr"]),
            "reproduced": bool(reproduced), "instruction": record.get("instruction", ""),
            "failure_reasons": [_STEP_PREFIX.sub("", str(r)) for r in record.get("failure_reasons") or []],
            "png": None if png is None else str(png.relative_to(out)), "record": str(path),
            # the rerun's evaluator record of what each pick lifted (records written before it existed lack it)
            "lifted": ([st.get("lifted") for st in new["steps"]]
                       if new.get("steps") and all("lifted" in st for st in new["steps"]) else None),
            "step_kinds": kinds}


def review(folders: Iterable[str | Path], out: str | Path, strips: int = 2, tasks: list[str] | None = None,
           device: str = "cpu", progress: bool = True, command: str | None = None) -> dict[str, Any]:
    """review.json and review.md under ``out``: the failure classes of every failed episode under
    ``folders`` (restricted to ``tasks`` when given), and ``strips`` strips per row and task in
    ``out/strips`` (an earlier review's strips there are removed first, so none is another run's)."""
    from tqdm import tqdm

    from lovmm.core.atomic import atomic_write_bytes, atomic_write_json

    folders = [Path(f) for f in folders]
    if not folders:
        raise ReviewError("--review needs at least one result folder of `lovmm eval`")
    records = collect_episodes(folders)
    if tasks:
        records = [r for r in records if r["task"] in set(tasks)]
    if not records:
        raise ReviewError(f"no scored episode under {', '.join(map(str, folders))}"
                          + (f" for tasks {', '.join(tasks)}" if tasks else ""))
    if strips < 0:
        raise ReviewError(f"--strips must be 0 or more, got {strips}")
    out = Path(out)
    summary = summarise_failures(records)
    chosen = choose_strips(records, strips) if strips else []
    if (out / "strips").is_dir():
        import shutil

        shutil.rmtree(out / "strips")
    drawn, policies = [], {}
    for rec in tqdm(chosen, desc="review strips", unit="ep", disable=not progress):
        drawn.append(rerun_strip(rec, out, device=device, policies=policies))
    labels = [dict(lab) for lab in {tuple(sorted((r.get("labels") or {}).items())) for r in records}]
    result = {"command": command, "folders": [str(f) for f in folders], "episodes": len(records),
              "labels": labels, "classes": list(CLASSES), "summary": summary, "strips": drawn}
    atomic_write_json(out / "review.json", result)
    atomic_write_bytes(out / "review.md", markdown(summary, drawn, command, labels).encode())
    return result
