"""Localisation of categories withheld from the pixel embedder's labels (issue 22, point 7), as JSON.

    python -m lovmm.eval.studies.withheld_localisation [--seeds 2] [--embedders lseg-tiny-withheld lseg-tiny]
        [--table-v-tasks A B ... P] [--out benchmarks/results/withheld_localisation.json]

``lseg-tiny`` was trained with every category the unseen scenes' workspaces name among its labels
(the extra furniture of its training frames builds sinks, dressers, baskets...), so asking it for
"the bathroom sink" tests no open vocabulary. ``lseg-tiny-withheld`` is the same training with the
unseen scenes' own fixtures and containers withheld (``lovmm.perception.data.WITHHELD_UNSEEN``: their
pixels ignored, no extra furniture of them; the card beside its weights lists its training labels).
On its maps a withheld category can only be found through the frozen text encoder: the query's
category competes with the embedder's training labels, and the cells whose features are nearer
the withheld name's text embedding than every training label's are its region.

Withheld phrases: every phrase of the unseen tasks I-P naming a workspace whose furniture's
category is withheld, and naming no other category -- the Table V wording ("in front of the
bathroom sink", "beside the drawer dresser", "from the kitchen pantry basket"), what the ``rules``
parser makes of the episode's instruction, the plain phrases ``PLAIN`` ("the sink in the
bathroom", "the dresser", "the basket"), and the phrasings of held-out sets 1-9 of
``lovmm.eval.studies.localisation`` whose thing or anchor the vocabulary's synonym lists resolve to the
workspace's category (a held-out phrase only the text-similarity guess resolves is left out: it
would test the guess, not the map). A query succeeds as there: the standing pose it gives observes
the task's workspace (the scene's ground truth ``observed_from``).

Withheld fixtures without a workspace (the laundry room's washing machine and dryer, the bathroom's
toilet; task J's scene): "the washing machine", "the dryer", "the toilet". Such a query succeeds when
the region it finds is that body: the region's centre lies in the body's footprint (its
axis-aligned box, 0.2 m margin) and the standing pose is within ``BODY_REACH`` of that centre.

Comparison: the same phrases on the same episodes' maps with ``lseg-tiny`` (trained on those
categories), and the Table V and parser phrasings of every task A-P with both embedders (as
``lovmm.eval.studies.localisation`` measures them).
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from typing import Any

import numpy as np

from lovmm.eval.studies import command
from lovmm.eval.studies import localisation as loc

WITHHELD_EMBEDDER = "lseg-tiny-withheld"
# plain phrases per workspace, as the issue names them (written before any map was built)
PLAIN: dict[str, list[str]] = {
    "bathroom sink": ["the sink in the bathroom", "the sink"],
    "drawer dresser": ["the dresser", "the dresser in the bedroom"],
    "kitchen pantry basket": ["the basket", "the basket in the kitchen"],
}
# withheld fixtures that are no workspace: the phrases asking for each, per scene
BODY_PHRASES: dict[str, dict[str, str]] = {
    "laundry-bathroom": {"washing machine": "the washing machine", "dryer": "the dryer", "toilet": "the toilet"},
}
BODY_MARGIN, BODY_REACH = 0.2, 1.6  # metres


def _category(words: str, vocab: Any) -> str | None:
    """The vocabulary category ``words`` name by the vocabulary alone (synonyms, head nouns; no similarity)."""
    from lovmm.mapping.phrases import referent_category

    return referent_category(words, vocab) if words else None


def _names_only(phrase: str, category: str, vocab: Any) -> bool:
    """Whether ``phrase`` names ``category`` (its thing, or its anchor for a relation) and no other category."""
    from lovmm.mapping.phrases import parse_phrase

    parts = parse_phrase(phrase)
    named = [w for w in (parts.thing, parts.anchor) if w]
    if parts.place is not None or not named:  # "the floor by ..." names the floor
        return False
    return all(_category(w, vocab) == category for w in named)


def withheld_phrases(spec: Any, instruction: str, withheld: set[str], vocab: Any) -> list[dict[str, str]]:
    """(workspace, phrasing, phrase) of every phrase of task ``spec`` naming only a withheld workspace category."""
    phrases = loc._phrases(spec, instruction)
    out: list[dict[str, str]] = []
    for i, ws in enumerate(spec.workspaces):
        cat = loc._expected(ws, vocab)[2]
        if cat not in withheld:
            continue
        cands = [("table_v", phrases["table_v"][i]), ("parser", phrases["parser"][i])]
        cands += [("plain", p) for p in PLAIN.get(ws, [])]
        cands += [(k, v[ws]) for k, v in loc.HELD_OUT_SETS.items() if ws in v]
        seen: set[str] = set()
        for phrasing, phrase in cands:
            if phrase is None or phrase in seen:
                continue
            seen.add(phrase)
            if _names_only(phrase, cat, vocab):
                out.append({"workspace": ws, "category": cat, "phrasing": phrasing, "phrase": phrase})
    return out


def _body_boxes(env: Any, category: str, vocab: Any) -> list[np.ndarray]:
    """(2, 2) [[x0, x1], [y0, y1]] footprints of the scene's bodies whose generic label is ``category``."""
    import pybullet as p

    out = []
    for uid, c in env.layout.categories.items():
        if vocab.generic_label(c) != category:
            continue
        lo, hi = p.getAABB(int(uid), physicsClientId=env.layout.client)
        out.append(np.array([[lo[0], hi[0]], [lo[1], hi[1]]]))
    return out


def _query_workspace(env: Any, grid: Any, phrase: str, truth: str, base: Any) -> dict[str, Any]:
    from lovmm.mapping.query import QueryError, localize

    q: dict[str, Any] = {"ok": False}
    try:
        r = localize(grid, phrase, start_xy=base[:2])
        q["ok"] = bool(env.layout.workspace(truth).observed_from(r.standing_xy_yaw))
        q["standing"] = [round(float(v), 3) for v in r.standing_xy_yaw]
        q["referent"], q["anchor"], q["cells"] = r.referent, r.anchor, int(r.n_cells)
        if not q["ok"]:
            seen = env.layout.observed_workspace(r.standing_xy_yaw)
            q["observes"] = seen.name if seen is not None else None
    except QueryError as exc:
        q["error"] = str(exc)
    return q


def _query_body(grid: Any, phrase: str, boxes: list[np.ndarray], base: Any) -> dict[str, Any]:
    from lovmm.mapping.query import QueryError, localize

    q: dict[str, Any] = {"ok": False}
    try:
        r = localize(grid, phrase, start_xy=base[:2])
        cx, cy = float(r.center[0]), float(r.center[1])
        inside = any(b[0, 0] - BODY_MARGIN <= cx <= b[0, 1] + BODY_MARGIN and b[1, 0] - BODY_MARGIN <= cy <= b[1, 1] + BODY_MARGIN
                     for b in boxes)
        reach = float(np.hypot(r.standing_xy_yaw[0] - cx, r.standing_xy_yaw[1] - cy))
        q.update(ok=bool(inside and reach <= BODY_REACH), center=[round(cx, 3), round(cy, 3)],
                 reach=round(reach, 3), referent=r.referent, cells=int(r.n_cells))
    except QueryError as exc:
        q["error"] = str(exc)
    return q


def diagnose(grid: Any, embedder: Any, category: str, boxes: list[np.ndarray]) -> dict[str, Any]:
    """What the map's cells on a withheld body's footprint are labelled (argmax over the embedder's training
    labels plus ``category``, as ``localize`` scores them) and how far ``category``'s similarity is behind the best."""
    from lovmm.mapping.query import _Scorer
    from lovmm.mapping.vocabulary import load_vocabulary

    vocab = load_vocabulary()
    trained = embedder.info().get("trained_labels")
    labels = [c for c in vocab.names if not trained or c in trained or c == vocab.other]
    labels += [category] if category not in labels else []
    scorer = _Scorer(grid, embedder, 0.05)
    label_map, _ = scorer.label_map(labels, labels.index(category))
    rows, cols = np.indices(grid.shape)
    xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1)).reshape(*grid.shape, 2)
    on = np.zeros(grid.shape, dtype=bool)
    for b in boxes:
        on |= (xy[..., 0] >= b[0, 0]) & (xy[..., 0] <= b[0, 1]) & (xy[..., 1] >= b[1, 0]) & (xy[..., 1] <= b[1, 1])
    on &= label_map >= 0
    got = label_map[on]
    counts = {labels[i]: int(n) for i, n in zip(*np.unique(got, return_counts=True))} if got.size else {}
    idx = np.full(on.size, -1)
    idx[grid.observed] = scorer.codes  # the unique-embedding row of every observed cell
    codes = idx[on.ravel()]
    gap = None
    if len(codes):
        sims = scorer.emb[codes] @ embedder.embed_text(labels).T
        k = labels.index(category)
        gap = round(float(np.median(np.delete(sims, k, axis=1).max(axis=1) - sims[:, k])), 4)
    return {"cells": int(on.sum()), "argmax": [[k, v] for k, v in sorted(counts.items(), key=lambda kv: -kv[1])],
            "share_won": round(counts.get(category, 0) / max(1, int(on.sum())), 4),
            "median_similarity_gap": gap}


def _rate(items: list[dict[str, Any]]) -> float | None:
    return round(sum(bool(i["ok"]) for i in items) / len(items), 4) if items else None


def summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for emb in sorted({r["embedder"] for r in rows}):
        mine = [r for r in rows if r["embedder"] == emb]
        ws = [r for r in mine if r["kind"] == "workspace"]
        body = [r for r in mine if r["kind"] == "body"]
        tv = [r for r in mine if r["kind"] == "table_v"]
        out[emb] = {
            "withheld_phrases": {"queries": len(ws), "success": _rate(ws),
                                 "table_v_only": _rate([r for r in ws if r["phrasing"] == "table_v"]),
                                 "per_category": {c: _rate([r for r in ws if r["category"] == c])
                                                  for c in sorted({r["category"] for r in ws})},
                                 "per_phrasing": {p: _rate([r for r in ws if r["phrasing"] == p])
                                                  for p in sorted({r["phrasing"] for r in ws})}},
            "withheld_bodies": {"queries": len(body), "success": _rate(body),
                                "per_category": {c: _rate([r for r in body if r["category"] == c])
                                                 for c in sorted({r["category"] for r in body})}},
            "withheld_all": {"queries": len(ws) + len(body), "success": _rate(ws + body)},
        }
        for phrasing in ("table_v", "parser"):
            sel = [r for r in tv if r["phrasing"] == phrasing]
            out[emb][phrasing] = {"seen_tasks": _rate([r for r in sel if r["seen"]]),
                                  "unseen_tasks": _rate([r for r in sel if not r["seen"]]),
                                  "per_task": {t: _rate([r for r in sel if r["task"] == t])
                                               for t in sorted({r["task"] for r in sel})}}
    return out


def run(seeds: int, embedders: dict[str, Any], table_v_letters: list[str], withheld: set[str]) -> dict[str, Any]:
    """Every row: the withheld phrases and bodies on the unseen tasks' maps, Table V / parser on every task's."""
    from lovmm.mapping.vocabulary import load_vocabulary
    from lovmm.task_table import BY_LETTER, TASK_TABLE

    vocab = load_vocabulary()
    unseen = [t.letter for t in TASK_TABLE if not t.seen]
    letters = sorted(set(unseen) | set(table_v_letters))
    rows: list[dict[str, Any]] = []
    cells: list[dict[str, Any]] = []
    for letter in letters:
        spec = BY_LETTER[letter]
        if letter not in table_v_letters and not withheld_phrases(spec, "", withheld, vocab) and \
                not set(BODY_PHRASES.get(spec.scene, {})) & withheld:
            continue  # nothing to ask of this task's maps
        for seed in range(seeds):
            env, maps, secs, instruction, base = loc._episode_maps(spec, seed, embedders)
            try:
                wphrases = withheld_phrases(spec, instruction, withheld, vocab) if not spec.seen else []
                bodies = BODY_PHRASES.get(spec.scene, {}) if not spec.seen else {}
                body_boxes = {c: _body_boxes(env, c, vocab) for c in bodies if c in withheld}
                phrases = loc._phrases(spec, instruction)
                for name, grid in maps.items():
                    common = {"task": letter, "seen": spec.seen, "seed": seed, "embedder": name,
                              "map_build_s": round(secs[name], 2)}
                    cats = {w["category"] for w in wphrases} | set(body_boxes)
                    for cat in sorted(cats):
                        boxes = body_boxes.get(cat) or _body_boxes(env, cat, vocab)
                        cells.append({**common, "category": cat, **diagnose(grid, embedders[name], cat, boxes)})
                    for w in wphrases:
                        rows.append({**common, "kind": "workspace", **w,
                                     **_query_workspace(env, grid, w["phrase"], w["workspace"], base)})
                    for cat, boxes in body_boxes.items():
                        rows.append({**common, "kind": "body", "category": cat, "phrase": bodies[cat],
                                     "phrasing": "plain", **_query_body(grid, bodies[cat], boxes, base)})
                    if letter in table_v_letters:
                        for phrasing in ("table_v", "parser"):
                            qs = []
                            for truth, phrase in zip(spec.workspaces, phrases[phrasing]):
                                q = {"workspace": truth, "phrase": phrase}
                                q.update(_query_workspace(env, grid, phrase, truth, base) if phrase is not None
                                         else {"ok": False, "error": "the rules parser gave no subtask"})
                                qs.append(q)
                            rows.append({**common, "kind": "table_v", "phrasing": phrasing,
                                         "ok": all(q["ok"] for q in qs), "queries": qs})
            finally:
                env.close()
            done = [r for r in rows if r["task"] == letter and r["seed"] == seed]
            print(f"  task {letter} seed {seed}: " + ", ".join(
                f"{r['embedder']}/{r.get('phrase') if r['kind'] != 'table_v' else r['phrasing']} "
                f"{'ok' if r['ok'] else 'FAIL'}" for r in done), file=sys.stderr)
    return {"rows": rows, "summary": summary(rows), "withheld_cells": cells}


def _cpu() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=False).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--embedders", nargs="+", default=[WITHHELD_EMBEDDER, "lseg-tiny"])
    ap.add_argument("--seeds", type=int, default=2, help="test episodes per task")
    ap.add_argument("--table-v-tasks", nargs="*", default=None,
                    help="task letters for the Table V / parser comparison (default A-P; none: leave it out)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="JSON file (default: stdout)")
    ap.add_argument("--note", default="")
    ap.add_argument("--quality-seeds", type=int, default=0,
                    help="also pixel accuracy / mIoU of every embedder on that many test episodes per task "
                         "(lovmm.eval.studies.localisation bench_quality; 0: leave it out)")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from lovmm.perception.data import WITHHELD_UNSEEN
    from lovmm.registry import MAP_EMBEDDERS
    from lovmm.task_table import TASK_TABLE

    embedders = {name: MAP_EMBEDDERS.build(name) for name in args.embedders}
    withheld = set(WITHHELD_UNSEEN)
    if WITHHELD_EMBEDDER in embedders:
        withheld = set(embedders[WITHHELD_EMBEDDER].info().get("withheld_labels") or withheld)
    trained = {n: e.info().get("trained_labels") for n, e in embedders.items()}
    for n, t in trained.items():
        if n == WITHHELD_EMBEDDER and set(t or []) & withheld:
            raise SystemExit(f"{n}'s training labels include withheld categories {sorted(set(t) & withheld)}")
    letters = [t.letter for t in TASK_TABLE] if args.table_v_tasks is None else list(args.table_v_tasks)
    meta = {
        "command": command("withheld_localisation", argv if argv is not None else sys.argv[1:]),
        "note": args.note, "threads": args.threads, "cpu": _cpu(), "seeds": args.seeds,
        "embedders": {n: {"spec": e.spec(), **e.info()} for n, e in embedders.items()},
        "withheld": sorted(withheld),
        "withheld_in_training_labels": {n: sorted(set(t or []) & withheld) for n, t in trained.items()},
        "success": {"workspace": "the standing pose the query gives observes the task's workspace (scene ground truth)",
                    "body": f"the found region's centre lies in the body's footprint (+{BODY_MARGIN} m) and the "
                            f"standing pose is within {BODY_REACH} m of it"},
        "phrases": "unseen tasks' phrases naming only a withheld category: Table V, the rules parser's, PLAIN, and "
                   "held-out sets 1-9 of lovmm.eval.studies.localisation whose words the vocabulary resolves to it",
        "plain": PLAIN, "bodies": BODY_PHRASES,
    }
    t0 = time.perf_counter()
    result = {"meta": meta, **run(args.seeds, embedders, letters, withheld)}
    if args.quality_seeds:
        result["quality"] = {n: loc.bench_quality(e, args.quality_seeds, 12) for n, e in embedders.items()}
    result["meta"]["seconds"] = round(time.perf_counter() - t0, 1)
    loc.emit(result, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
