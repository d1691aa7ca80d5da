"""Free-text localisation per task, and the pixel embedder's own quality, as JSON.

    python -m lovmm.eval.studies.localisation [--embedders lseg-tiny semantic] [--tasks A B ...] [--seeds 2]
        [--phrasings table_v parser held_out ... held_out_9] [--weights FILE]
        [--out benchmarks/results/localisation_NAME.json]
        [--quality-out benchmarks/results/embedder_NAME.json] [--quality-seeds 2]
    python -m lovmm.eval.studies.localisation --text-only [--seeds 1] [--out FILE]

Localisation: for every task and seed, the OVMM episode is reset (the task's objects on its
workspaces), the robot is moved out of view, and the map is built with each embedder the way the
agent builds it. Every workspace of the task is then queried in each phrasing (the held-out sets'
phrases are a data file, ``lovmm/eval/studies/data/held_out_phrasings.json``):

- ``table_v``: the paper's Table V wording around the workspace ("in front of the bathroom sink");
- ``parser``: what the ``rules`` parser makes of the episode's instruction (the agent's input);
- ``held_out``: held-out set 1, synonyms and other room names (written before any of these numbers
  were measured): "the couch in the bedroom", "the rug in the lounge". Its failures ('daybed',
  'washbasin', 'chest of drawers') were then fixed in the vocabulary's synonyms and the query's
  compound and stop-word rules: set 1 was used while fixing them.
- ``held_out_2``: held-out set 2, written after those fixes were committed and before any check of
  it, with words outside the vocabulary's synonym lists where possible (the text-similarity
  fallback and the compound rule decide); not changed after, and the text side was not changed
  after it was measured.
- ``held_out_3``: held-out set 3, written in a later session before any check of
  it; everyday phrasings, not chosen for being hard or easy; not changed after. Its text check
  (10 of 15 phrases before any change) then showed generic failures that were fixed: set 3 was
  used while fixing.
- ``held_out_4``: held-out set 4, written after set 3's check and before that
  fix, and before any check of it; not changed after. It was measured (text check and maps) with
  that fix in, before the next: its failures (rooms the vocabulary does not know, modifiers before
  a room name) were then fixed too, so after that set 4 was used while fixing as well.
- ``held_out_5``: held-out set 5, written after set 4's fix was committed and
  before any check of it; not changed after. Measured held out in
  ``benchmarks/results/archive/localisation_lseg_tiny_heldout_5.json``; its one failure ("the armchair by the bedroom
  window": a map without windows) then led to the anchor fallback of ``localize``, so after that
  set 5 was used while fixing too.
- ``held_out_6``: held-out set 6, written at the start of a later session, after set
  5's fix was committed and before any check of it; not changed after. Measured held out in
  ``benchmarks/results/archive/localisation_lseg_tiny_heldout_6.json``; its failures then led to the changes of that
  session, so after that set 6 was used while fixing too.
- ``held_out_7``: held-out set 7, written right after set 6 was measured and before
  any change for it, and before any check of this set; not changed after. Measured held out (with
  set 6's fixes in) in ``benchmarks/results/archive/localisation_lseg_tiny_heldout_7.json``; its one failure ("the
  floor next to the bedroom sofa" in scenes whose bedroom has no sofa) then led to the place-alone
  fallback, so after that set 7 was used while fixing too.
- ``held_out_8``: held-out set 8, written after set 7's fix was committed and before
  any check of it; each place named by itself; not changed after. Measured held out in
  ``benchmarks/results/archive/localisation_lseg_tiny_heldout_8.json``; its failures (filler words: "my", "out") then
  led to the possessive and adverb stop words, so after that set 8 was used while fixing too.
- ``held_out_9``: held-out set 9, written at the seventh session's start, before any
  check of it and before any text-side change that session; not changed after. Measured held out
  in ``benchmarks/results/archive/localisation_lseg_tiny_heldout_9.json``.

``--text-only`` builds no map: it prints, for every phrase of every phrasing, the room, place and
vocabulary category the query's text side resolves it to (``parse_phrase``, ``referent_category``
with each embedder's text embedding) against the workspace's own category.

A query succeeds when the standing pose it gives observes the task's workspace (the scene's
ground truth ``observed_from``: every corner within reach, the centre in view) -- the check the
agent records as ``localised``. A task succeeds in a phrasing when all its workspaces do.
``semantic`` reads the simulator's segmentation: it is the ground-truth oracle.

Embedder quality (``--quality-out``): frames rendered in the unseen scenes (tasks I-P, test
episodes; no training frame came from them) and, for comparison, in the seen scenes (test
episodes); each pixel's label is the argmax over the vocabulary of the learned features, scored
against the generic label of the body the segmentation shows: pixel accuracy and mIoU.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from lovmm.eval.studies import command, load_data
from lovmm.models.precision import cpu_label

# The held-out phrasing sets 1-9 (see the module docstring): per set, the workspace's benchmark name ->
# the phrase, with when it was written; a data file (``data/held_out_phrasings.json``), not changed after.
HELD_OUT_DATA: dict[str, dict[str, Any]] = load_data("held_out_phrasings.json")["sets"]
HELD_OUT_SETS: dict[str, dict[str, str]] = {name: s["phrases"] for name, s in HELD_OUT_DATA.items()}
PHRASINGS = ("table_v", "parser", "held_out", "held_out_2", "held_out_3", "held_out_4", "held_out_5", "held_out_6",
             "held_out_7", "held_out_8", "held_out_9")
# The abstract's example, "pack the bottles from the bed to the box in the guest room": two subtasks,
# its place phrase names the box (on the guest room table in task I), not a workspace; the map
# finds the box's workspace (``_abstract_queries``).
ABSTRACT = {"task": "I", "phrase": "the box in the guest room", "workspace": "guest room table",
            "instruction": "pack the bottles from the bed to the box in the guest room"}


def _phrases(spec: Any, instruction: str) -> dict[str, list[str | None]]:
    """Per phrasing, one phrase per workspace of the task (None where the parser gave none)."""
    from lovmm.registry import PARSERS

    table_v = [spec.pick_phrase] + ([spec.place_phrase] if spec.place_workspace else [])
    try:
        subs = PARSERS.build("rules").parse(instruction)
        parsed = [s.workspace for s in subs]
    except ValueError:
        parsed = []
    parsed = parsed if len(parsed) == len(spec.workspaces) else [None] * len(spec.workspaces)
    return {"table_v": table_v, "parser": parsed,
            **{k: [v[w] for w in spec.workspaces] for k, v in HELD_OUT_SETS.items()}}


def _episode_maps(spec: Any, seed: int, embedders: dict[str, Any]) -> tuple[Any, dict[str, Any], dict[str, float], str, Any]:
    """Reset the task's test episode ``seed``; its map with every embedder (and the build seconds)."""
    from lovmm.mapping import build_map
    from lovmm.sim.household_env import OvmmEnv

    env = OvmmEnv(spec.name, "test", seed)
    env.reset()
    base = env.base.copy()
    maps, secs = {}, {}
    with env.robot_hidden():
        for name, emb in embedders.items():
            t0 = time.perf_counter()
            maps[name] = build_map(env.layout, embedder=emb, scene_name=env.layout.name)
            secs[name] = time.perf_counter() - t0
    return env, maps, secs, env.instruction, base


def _abstract_queries(env: Any, grid: Any, base: Any) -> dict[str, Any]:
    """The abstract's instruction as the agent localises it: the rules parser's subtasks in order,
    each phrase on the map with the earlier ones' regions excluded for an object the map has no
    region of (``OvmmAgent._go``); ``ok`` when the place phrase's pose observes the box's workspace."""
    from lovmm.mapping.query import QueryError, localize
    from lovmm.registry import PARSERS

    subs = PARSERS.build("rules").parse(ABSTRACT["instruction"])
    out: dict[str, Any] = {"workspace": ABSTRACT["workspace"], "phrase": subs[-1].workspace, "ok": False,
                           "subtasks": [s.workspace for s in subs]}
    done: list[Any] = []
    try:
        for sub in subs:
            done.append(localize(grid, sub.workspace, start_xy=base[:2], exclude=[d.mask for d in done]))
        r = done[-1]
        seen = env.layout.observed_workspace(r.standing_xy_yaw)
        out.update(ok=len(subs) == 2 and seen is not None and seen.name == ABSTRACT["workspace"],
                   observes=seen.name if seen is not None else None, referent=r.referent, support_of=r.support_of)
    except QueryError as exc:
        out["error"] = str(exc)
    return out


def bench_localisation(letters: list[str], seeds: int, embedders: dict[str, Any],
                       phrasings: tuple[str, ...] = PHRASINGS) -> dict[str, Any]:
    """Localisation success per task, embedder and phrasing (see the module docstring)."""
    from lovmm.mapping.query import QueryError, localize
    from lovmm.task_table import BY_LETTER

    rows: list[dict[str, Any]] = []
    abstract: list[dict[str, Any]] = []
    for letter in letters:
        spec = BY_LETTER[letter]
        for seed in range(seeds):
            env, maps, secs, instruction, base = _episode_maps(spec, seed, embedders)
            try:
                phrases = _phrases(spec, instruction)
                for name, grid in maps.items():
                    for phrasing in phrasings:
                        queries = []
                        for truth, phrase in zip(spec.workspaces, phrases[phrasing]):
                            q: dict[str, Any] = {"workspace": truth, "phrase": phrase, "ok": False}
                            if phrase is None:
                                q["error"] = "the rules parser gave no subtask for this workspace"
                            else:
                                try:
                                    r = localize(grid, phrase, start_xy=base[:2])
                                    q["ok"] = bool(env.layout.workspace(truth).observed_from(r.standing_xy_yaw))
                                    q["standing"] = [round(float(v), 3) for v in r.standing_xy_yaw]
                                    q["referent"], q["anchor"] = r.referent, r.anchor
                                    if not q["ok"]:
                                        seen = env.layout.observed_workspace(r.standing_xy_yaw)
                                        q["observes"] = seen.name if seen is not None else None
                                except QueryError as exc:
                                    q["error"] = str(exc)
                            queries.append(q)
                        rows.append({"task": letter, "seen": spec.seen, "seed": seed, "embedder": name,
                                     "phrasing": phrasing, "ok": all(q["ok"] for q in queries), "queries": queries,
                                     "map_build_s": round(secs[name], 2), "frames": grid.meta["n_frames"]})
                if letter == ABSTRACT["task"]:
                    for name, grid in maps.items():
                        abstract.append({"seed": seed, "embedder": name, **_abstract_queries(env, grid, base)})
            finally:
                env.close()
            print(f"  task {letter} seed {seed}: " + ", ".join(
                f"{r['embedder']}/{r['phrasing']} {'ok' if r['ok'] else 'FAIL'}"
                for r in rows if r["task"] == letter and r["seed"] == seed), file=sys.stderr)
    out = {"rows": rows, "summary": _summary(rows, phrasings)}
    if abstract:
        from lovmm.registry import PARSERS

        subs = PARSERS.build("rules").parse(ABSTRACT["instruction"])
        out["abstract_example"] = {**ABSTRACT, "rules_parser": [s.to_dict() for s in subs], "queries": abstract}
    return out


def _rate(rows: list[dict[str, Any]], key: str = "ok") -> float | None:
    return round(sum(bool(r[key]) for r in rows) / len(rows), 4) if rows else None


def _summary(rows: list[dict[str, Any]], phrasings: tuple[str, ...] = PHRASINGS) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for emb in sorted({r["embedder"] for r in rows}):
        out[emb] = {}
        for phrasing in phrasings:
            sel = [r for r in rows if r["embedder"] == emb and r["phrasing"] == phrasing]
            qs = [(r, q) for r in sel for q in r["queries"]]
            out[emb][phrasing] = {
                "seen_tasks": _rate([r for r in sel if r["seen"]]),
                "unseen_tasks": _rate([r for r in sel if not r["seen"]]),
                "seen_workspace_queries": _rate([q for r, q in qs if r["seen"]]),
                "unseen_workspace_queries": _rate([q for r, q in qs if not r["seen"]]),
                "per_task": {t: _rate([r for r in sel if r["task"] == t]) for t in sorted({r["task"] for r in sel})},
            }
    return out


def _expected(workspace: str, vocab: Any) -> tuple[str, str | None, str | None]:
    """(room, place, category) a workspace's phrase should resolve to (its furniture's vocabulary category)."""
    from lovmm.lang.scene_names import WORKSPACES
    from lovmm.mapping.phrases import PLACE_WORDS, referent_category

    w = next(w for w in WORKSPACES if w.name == workspace)
    if w.furniture in PLACE_WORDS:
        return w.room, PLACE_WORDS[w.furniture], None
    return w.room, None, referent_category(w.furniture, vocab)


def text_check(letters: list[str], seeds: int, embedders: dict[str, Any],
               phrasings: tuple[str, ...] = PHRASINGS) -> dict[str, Any]:
    """Per phrase: the room, place and category the text side resolves it to, against the workspace's (no maps)."""
    from lovmm.mapping.phrases import parse_phrase, referent_category
    from lovmm.mapping.vocabulary import load_vocabulary
    from lovmm.sim.household_env import OvmmEnv
    from lovmm.task_table import BY_LETTER

    vocab = load_vocabulary()
    rows: list[dict[str, Any]] = []
    seen_phrases: set[tuple[str, str, str, str]] = set()
    for letter in letters:
        spec = BY_LETTER[letter]
        for seed in range(seeds):
            if "parser" in phrasings:
                env = OvmmEnv(spec.name, "test", seed)
                try:
                    env.reset()
                    instruction = env.instruction
                finally:
                    env.close()
            else:
                instruction = ""
            phrases = _phrases(spec, instruction)
            for phrasing in phrasings:
                for truth, phrase in zip(spec.workspaces, phrases[phrasing]):
                    room, place, cat = _expected(truth, vocab)
                    for name, emb in embedders.items():
                        key = (phrasing, truth, str(phrase), name)
                        if key in seen_phrases:
                            continue
                        seen_phrases.add(key)
                        row: dict[str, Any] = {"phrasing": phrasing, "task": letter, "seed": seed, "workspace": truth,
                                               "phrase": phrase, "embedder": name,
                                               "expected": {"room": room, "place": place, "category": cat}}
                        if phrase is None:
                            row.update(ok=False, error="the rules parser gave no subtask for this workspace")
                            rows.append(row)
                            continue
                        parts = parse_phrase(phrase)
                        words = parts.thing or parts.anchor
                        got = referent_category(words, vocab, emb.embed_text) if words else None
                        row["resolved"] = {"room": parts.room, "place": parts.place, "thing": parts.thing,
                                           "relation": parts.relation, "anchor": parts.anchor, "category": got}
                        row["ok"] = bool((parts.room in (None, room)) and parts.place == place
                                         and (place is not None or got == cat))
                        rows.append(row)
    summary = {f"{p}/{e}": f"{sum(r['ok'] for r in sel)}/{len(sel)}"
               for p in phrasings for e in embedders
               for sel in [[r for r in rows if r["phrasing"] == p and r["embedder"] == e]]}
    for r in rows:
        res = r.get("resolved") or {}
        exp = r["expected"]
        print(f"{'ok  ' if r['ok'] else 'FAIL'} {r['phrasing']:10s} {r['embedder']:9s} {r['workspace']:21s} "
              f"{str(r['phrase'])!r:48s} -> room={res.get('room')} place={res.get('place')} "
              f"cat={res.get('category')} (expected room={exp['room']} place={exp['place']} cat={exp['category']})",
              file=sys.stderr)
    return {"rows": rows, "summary": summary}


def bench_quality(embedder: Any, seeds: int, frames: int) -> dict[str, Any]:
    """Pixel accuracy and mIoU of a learned embedder over the vocabulary, on unseen and seen test frames."""
    import numpy as np
    import torch

    from lovmm.mapping.vocabulary import load_vocabulary
    from lovmm.perception.data import render_frames
    from lovmm.perception.module import confusion_stats
    from lovmm.task_table import TASK_TABLE

    vocab = load_vocabulary()
    names = vocab.names
    text = embedder.embed_text(names)  # (L, dim) projected vocabulary
    trained = set(embedder.weights_info.get("trained_labels") or names)
    out: dict[str, Any] = {}
    for group, seen in (("unseen_scenes", False), ("seen_scenes", True)):
        tasks = [t.name for t in TASK_TABLE if t.seen == seen]
        fs = render_frames(tasks, "test", range(seeds), frames, seed=12345, recolor=0.0, extra_furniture=0,
                           vocabulary=vocab, allow_unseen=not seen)
        n = len(names)
        conf = np.zeros((n, n), dtype=np.int64)
        conf_trained = np.zeros((n, n), dtype=np.int64)
        keep = np.array([nm in trained for nm in names])
        for i in range(len(fs)):
            with torch.no_grad():
                feat = embedder.net(torch.from_numpy(fs.inputs(i))[None])
                feat = torch.nn.functional.interpolate(feat, size=fs.labels.shape[1:], mode="bilinear", align_corners=False)
            sims = np.einsum("chw,lc->lhw", feat[0].numpy(), text)
            pred = sims.argmax(0)
            sims[~keep] = -np.inf
            pred_t = sims.argmax(0)
            y = fs.labels[i].astype(np.int64)
            v = y >= 0
            conf += np.bincount(y[v] * n + pred[v], minlength=n * n).reshape(n, n)
            conf_trained += np.bincount(y[v] * n + pred_t[v], minlength=n * n).reshape(n, n)
        out[group] = {
            "frames": len(fs), "scenes": sorted(set(fs.scenes)),
            "over_vocabulary": confusion_stats(conf, names),
            "over_trained_labels": {k: v for k, v in confusion_stats(conf_trained, names).items() if k != "pixels"},
        }
    return out



def emit(result: dict[str, Any], out: str | None, stdout: bool = True) -> None:
    """Write ``result`` to ``out`` (atomically), else to stdout when ``stdout``; its summary to stderr."""
    from lovmm.core.atomic import atomic_write_json

    if out:
        atomic_write_json(out, result)
    elif stdout:
        json.dump(result, sys.stdout, indent=1)
    print(json.dumps(result["summary"], indent=1), file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write its JSON files."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--embedders", nargs="+", default=["lseg-tiny", "semantic"])
    ap.add_argument("--weights", default=None, help="lseg-tiny weights (default: the shipped file)")
    ap.add_argument("--tasks", nargs="*", default=None, help="task letters (default A-P)")
    ap.add_argument("--seeds", type=int, default=2, help="test episodes per task")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default=None, help="localisation JSON (default: stdout)")
    ap.add_argument("--quality-out", default=None, help="embedder-quality JSON (lseg-tiny only)")
    ap.add_argument("--quality-seeds", type=int, default=2)
    ap.add_argument("--quality-frames", type=int, default=12, help="frames per test episode for the quality numbers")
    ap.add_argument("--note", default="", help="recorded in the JSON (e.g. 'shared machine')")
    ap.add_argument("--phrasings", nargs="+", default=list(PHRASINGS), choices=PHRASINGS,
                    help="phrasings to query (default: all)")
    ap.add_argument("--text-only", action="store_true",
                    help="build no map: print what each phrase resolves to (room, place, category) vs the workspace")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from lovmm.core.atomic import atomic_write_json
    from lovmm.registry import MAP_EMBEDDERS
    from lovmm.task_table import TASK_TABLE

    letters = args.tasks or [t.letter for t in TASK_TABLE]
    phrasings = tuple(p for p in PHRASINGS if p in args.phrasings)
    embedders = {}
    for name in args.embedders:
        spec = {"name": name, **({"weights": args.weights} if name == "lseg-tiny" and args.weights else {})}
        embedders[name] = MAP_EMBEDDERS.build(spec)
    meta = {
        "command": command("localisation", argv if argv is not None else sys.argv[1:]),
        "note": args.note, "threads": args.threads, "cpu": cpu_label(),
        "embedders": {n: {"spec": e.spec(), **e.info()} for n, e in embedders.items()},
        "oracle": {n: bool(e.info().get("oracle")) for n, e in embedders.items()},
        "success": "the standing pose the query gives observes the task's workspace (scene ground truth)",
        "phrasings": {"table_v": "Table V wording", "parser": "rules parser output of the episode instruction",
                      **{k: {"about": v["about"], **v["phrases"]} for k, v in HELD_OUT_DATA.items()}},
        "phrasings_run": list(phrasings),
        "rooms": "room extents come from the scene's floor plan (stored in the map), not perceived",
    }
    t0 = time.perf_counter()
    if args.text_only:
        meta["text_only"] = "no maps: what the text side (parse_phrase, referent_category) resolves each phrase to"
        emit({"meta": meta, **text_check(letters, args.seeds, embedders, phrasings)}, args.out, stdout=False)
        return 0
    result = {"meta": meta, **bench_localisation(letters, args.seeds, embedders, phrasings)}
    result["meta"]["seconds"] = round(time.perf_counter() - t0, 1)
    emit(result, args.out)
    if args.quality_out and "lseg-tiny" in embedders:
        q = {"meta": {**meta, "frames_per_episode": args.quality_frames, "seeds": args.quality_seeds,
                      "labels": "generic vocabulary names of the segmentation (ground truth), as in training"},
             **bench_quality(embedders["lseg-tiny"], args.quality_seeds, args.quality_frames)}
        Path(args.quality_out).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(args.quality_out, q)
        print(json.dumps({k: v for k, v in q.items() if k != "meta"}, indent=1)[:3000], file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
