"""Free-text localisation per task, and the pixel embedder's own quality, as JSON.

    python benchmarks/localisation.py [--embedders lseg-tiny semantic] [--tasks A B ...] [--seeds 2]
        [--phrasings table_v parser held_out ... held_out_9] [--weights FILE]
        [--out benchmarks/results/localisation_NAME.json]
        [--quality-out benchmarks/results/embedder_NAME.json] [--quality-seeds 2]
    python benchmarks/localisation.py --text-only [--seeds 1] [--out FILE]

Localisation: for every task and seed, the OVMM episode is reset (the task's objects on its
workspaces), the robot is moved out of view, and the map is built with each embedder the way the
agent builds it. Every workspace of the task is then queried with four phrasings:

- ``table_v``: the paper's Table V wording around the workspace ("in front of the bathroom sink");
- ``parser``: what the ``rules`` parser makes of the episode's instruction (the agent's input);
- ``held_out``: held-out set 1, synonyms and other room names (``HELD_OUT`` below, written before
  any of these numbers were measured): "the couch in the bedroom", "the rug in the lounge". Its
  failures ('daybed', 'washbasin', 'chest of drawers') were then fixed in the vocabulary's synonyms
  and the query's compound and stop-word rules: set 1 was used while fixing them.
- ``held_out_2``: held-out set 2 (``HELD_OUT_2``), written after those fixes were committed and
  before any check of it, with words outside the vocabulary's synonym lists where possible (the
  text-similarity fallback and the compound rule decide); not changed after, and the text side
  was not changed after it was measured.
- ``held_out_3``: held-out set 3 (``HELD_OUT_3``), written in a later session before any check of
  it; everyday phrasings, not chosen for being hard or easy; not changed after. Its text check
  (10 of 15 phrases before any change) then showed generic failures that were fixed: set 3 was
  used while fixing.
- ``held_out_4``: held-out set 4 (``HELD_OUT_4``), written after set 3's check and before that
  fix, and before any check of it; not changed after. It was measured (text check and maps) with
  that fix in, before the next: its failures (rooms the vocabulary does not know, modifiers before
  a room name) were then fixed too, so after that set 4 was used while fixing as well.
- ``held_out_5``: held-out set 5 (``HELD_OUT_5``), written after set 4's fix was committed and
  before any check of it; not changed after. Measured held out in
  ``results/archive/localisation_lseg_tiny_heldout_5.json``; its one failure ("the armchair by the bedroom
  window": a map without windows) then led to the anchor fallback of ``localize``, so after that
  set 5 was used while fixing too.
- ``held_out_6``: held-out set 6 (``HELD_OUT_6``), written at the start of a later session, after set
  5's fix was committed and before any check of it; not changed after. Measured held out in
  ``results/archive/localisation_lseg_tiny_heldout_6.json``; its failures then led to the changes of that
  session, so after that set 6 was used while fixing too.
- ``held_out_7``: held-out set 7 (``HELD_OUT_7``), written right after set 6 was measured and before
  any change for it, and before any check of this set; not changed after. Measured held out (with
  set 6's fixes in) in ``results/archive/localisation_lseg_tiny_heldout_7.json``; its one failure ("the
  floor next to the bedroom sofa" in scenes whose bedroom has no sofa) then led to the place-alone
  fallback, so after that set 7 was used while fixing too.
- ``held_out_8``: held-out set 8 (``HELD_OUT_8``), written after set 7's fix was committed and before
  any check of it; each place named by itself; not changed after. Measured held out in
  ``results/archive/localisation_lseg_tiny_heldout_8.json``; its failures (filler words: "my", "out") then
  led to the possessive and adverb stop words, so after that set 8 was used while fixing too.
- ``held_out_9``: held-out set 9 (``HELD_OUT_9``), written at the seventh session's start, before any
  check of it and before any text-side change that session; not changed after. Measured held out
  in ``results/archive/localisation_lseg_tiny_heldout_9.json``.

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
import platform
import sys
import time
from pathlib import Path
from typing import Any

# Synonym and room-name phrasings per workspace, fixed before measuring (see the module docstring).
HELD_OUT: dict[str, str] = {
    "bedroom sofa": "the couch in the bedroom",
    "bedroom chair": "the armchair in the bedroom",
    "living room carpet": "the rug in the lounge",
    "balcony bed": "the daybed on the balcony",
    "guest room bed": "the bed in the spare room",
    "guest room table": "the side table in the guest bedroom",
    "laundry room floor": "the floor of the utility room",
    "bathroom sink": "in front of the washbasin in the washroom",
    "office room desk": "the writing desk in the study",
    "office room corner": "the corner of the study",
    "living room corner": "the corner of the sitting room",
    "bedroom floor": "the floor in the bedroom",
    "drawer dresser": "next to the chest of drawers",
    "kitchen pantry basket": "the wicker basket in the kitchen",
    "living room table": "the coffee table in the lounge",
}
# Held-out set 2: written after the synonym lists, the compound rule and the stop-word rule were
# committed (6633f33), before any text check or localisation run of it; words outside the
# vocabulary's synonym lists where possible. Not changed after.
HELD_OUT_2: dict[str, str] = {
    "bedroom sofa": "the two-seater in the bedroom",
    "bedroom chair": "the seat in the bed room",
    "living room carpet": "the floor covering in the living-room",
    "balcony bed": "the airbed on the balcony",
    "guest room bed": "the bedframe in the guestroom",
    "guest room table": "the lamp table in the guest room",
    "laundry room floor": "the open floor of the laundryroom",
    "bathroom sink": "in front of the washbowl in the restroom",
    "office room desk": "the workstation in the office",
    "office room corner": "the far corner of the officeroom",
    "living room corner": "the corner spot in the livingroom",
    "bedroom floor": "on the bare ground in the bedroom",
    "drawer dresser": "beside the drawer cabinet",
    "kitchen pantry basket": "the breadbasket in the kitchen",
    "living room table": "the cocktail table in the living room",
}
# Held-out set 3: written on 2026-12-16 (fifth session) before any text check or localisation run
# of it; everyday phrasings a user might type, not chosen for being hard or easy. Not changed after.
# The text side was not changed between set 2's measurement and this set's.
HELD_OUT_3: dict[str, str] = {
    "bedroom sofa": "the settee in the bedroom",
    "bedroom chair": "the chair in the master bedroom",
    "living room carpet": "the area rug in the family room",
    "balcony bed": "the bunk on the balcony",
    "guest room bed": "the double bed in the guest room",
    "guest room table": "the nightstand in the guest room",
    "laundry room floor": "the tiled floor in the laundry",
    "bathroom sink": "in front of the basin in the bathroom",
    "office room desk": "the computer desk in the home office",
    "office room corner": "the corner of the home office",
    "living room corner": "the empty corner of the lounge",
    "bedroom floor": "the floor space in the bedroom",
    "drawer dresser": "next to the bureau",
    "kitchen pantry basket": "the hamper in the pantry",
    "living room table": "the low table in the sitting room",
}
# Held-out set 4: written on 2026-12-16 right after set 3's text check showed its failures
# (room names with modifiers, "home office", "laundry", "pantry"; place words that are not the
# last word) and before the text side was changed for them, and before any check of this set.
# Not changed after: after that change, sets 1-3 were used while fixing and this one measures it.
HELD_OUT_4: dict[str, str] = {
    "bedroom sofa": "the sofa in the master bedroom",
    "bedroom chair": "the reading chair in the bedroom",
    "living room carpet": "the carpet in the front room",
    "balcony bed": "the bed out on the balcony",
    "guest room bed": "the single bed in the guest bedroom",
    "guest room table": "the bedside table in the spare bedroom",
    "laundry room floor": "the laundry room floor",
    "bathroom sink": "in front of the wash basin in the bathroom",
    "office room desk": "the desk in the study room",
    "office room corner": "the empty corner in the office",
    "living room corner": "a corner of the living room",
    "bedroom floor": "the bedroom floor",
    "drawer dresser": "in front of the dresser drawers",
    "kitchen pantry basket": "the basket in the kitchen pantry",
    "living room table": "the coffee table in the front room",
}
# Held-out set 5: written on 2026-12-16 after the fix for set 4's failures was committed, before any
# check of it; everyday phrasings. Not changed after.
HELD_OUT_5: dict[str, str] = {
    "bedroom sofa": "the comfy couch in the bedroom",
    "bedroom chair": "the armchair by the bedroom window",
    "living room carpet": "the big rug in the living room",
    "balcony bed": "the balcony bed",
    "guest room bed": "the guest bed",
    "guest room table": "the small table in the guest room",
    "laundry room floor": "the floor of the laundry",
    "bathroom sink": "at the bathroom sink",
    "office room desk": "the office desk",
    "office room corner": "a corner in the office",
    "living room corner": "the living room corner",
    "bedroom floor": "the floor of the bedroom",
    "drawer dresser": "by the dresser",
    "kitchen pantry basket": "the pantry basket in the kitchen",
    "living room table": "the table in the lounge",
}
# Held-out set 6: written on 2026-12-16 (sixth session) at the session's start, before any check of it
# and with the text side as set 5's measurement and the anchor fallback left it; everyday phrasings,
# not chosen for being hard or easy. Not changed after.
HELD_OUT_6: dict[str, str] = {
    "bedroom sofa": "the sofa by the bed",
    "bedroom chair": "the chair in my bedroom",
    "living room carpet": "the living room rug",
    "balcony bed": "the lounger on the balcony",
    "guest room bed": "the spare bed in the guest room",
    "guest room table": "the table next to the guest bed",
    "laundry room floor": "the floor by the washing machine",
    "bathroom sink": "the sink in the bathroom",
    "office room desk": "my desk in the office",
    "office room corner": "the corner of the office room",
    "living room corner": "the corner by the living room sofa",
    "bedroom floor": "the ground in the bedroom",
    "drawer dresser": "in front of the chest of drawers",
    "kitchen pantry basket": "the basket in the pantry",
    "living room table": "the living room coffee table",
}
# Held-out set 7: written on 2026-12-16 (sixth session) right after set 6 was measured and before any
# change for set 6's failures, and before any check of this set; everyday phrasings. Not changed after.
HELD_OUT_7: dict[str, str] = {
    "bedroom sofa": "the little sofa in the bedroom",
    "bedroom chair": "the bedroom armchair",
    "living room carpet": "on the carpet in the lounge",
    "balcony bed": "the bed outside on the balcony",
    "guest room bed": "the bed in the guest bedroom",
    "guest room table": "the guest room side table",
    "laundry room floor": "the floor in the laundry room",
    "bathroom sink": "by the bathroom basin",
    "office room desk": "the study desk",
    "office room corner": "the corner in the study",
    "living room corner": "the far corner of the lounge",
    "bedroom floor": "the floor next to the bedroom sofa",
    "drawer dresser": "the drawers in the bedroom",
    "kitchen pantry basket": "the kitchen basket",
    "living room table": "the table in the sitting room",
}
# Held-out set 8: written on 2026-12-16 (sixth session) after set 7's fix was committed and before any
# check of this set; everyday phrasings. Sets 6 and 7 failed mostly on relations the writer made up
# without knowing the scenes ("the sofa by the bed" 1.5 m away, "next to the bedroom sofa" in a
# bedroom without one), which a user who knows the home would not say; this set names each place by
# itself. Not changed after.
HELD_OUT_8: dict[str, str] = {
    "bedroom sofa": "the bedroom couch",
    "bedroom chair": "the seat in the bedroom",
    "living room carpet": "the rug in the living room",
    "balcony bed": "the daybed out on the balcony",
    "guest room bed": "the guest room's bed",
    "guest room table": "the little table in the spare room",
    "laundry room floor": "the utility room floor",
    "bathroom sink": "the washbasin in the bathroom",
    "office room desk": "the desk in my study",
    "office room corner": "an empty corner of the office",
    "living room corner": "the corner of the lounge",
    "bedroom floor": "the floor of my bedroom",
    "drawer dresser": "the chest of drawers",
    "kitchen pantry basket": "the basket in the kitchen",
    "living room table": "the coffee table",
}
# Held-out set 9: written on 2026-12-16 (seventh session) at the session's start, before any check of it
# and before any change to the text side this session (as set 8's fixes left it at a646e75);
# everyday phrasings, not chosen for being hard or easy. Not changed after.
HELD_OUT_9: dict[str, str] = {
    "bedroom sofa": "the sofa in our bedroom",
    "bedroom chair": "the easy chair in the bedroom",
    "living room carpet": "the rug in the lounge room",
    "balcony bed": "the sun lounger on the balcony",
    "guest room bed": "the bed in the guest room",
    "guest room table": "the end table in the guest room",
    "laundry room floor": "the floor of the laundry room",
    "bathroom sink": "the bathroom washbasin",
    "office room desk": "the work desk in the office",
    "office room corner": "the corner of my office",
    "living room corner": "a corner of the sitting room",
    "bedroom floor": "the bedroom's floor",
    "drawer dresser": "the dresser",
    "kitchen pantry basket": "the pantry basket",
    "living room table": "the coffee table in the living room",
}
HELD_OUT_SETS = {"held_out": HELD_OUT, "held_out_2": HELD_OUT_2, "held_out_3": HELD_OUT_3, "held_out_4": HELD_OUT_4,
                 "held_out_5": HELD_OUT_5, "held_out_6": HELD_OUT_6, "held_out_7": HELD_OUT_7, "held_out_8": HELD_OUT_8,
                 "held_out_9": HELD_OUT_9}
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
    from lovmm.lang.vocabulary import WORKSPACES
    from lovmm.mapping.query import PLACE_WORDS, referent_category

    w = next(w for w in WORKSPACES if w.name == workspace)
    if w.furniture in PLACE_WORDS:
        return w.room, PLACE_WORDS[w.furniture], None
    return w.room, None, referent_category(w.furniture, vocab)


def text_check(letters: list[str], seeds: int, embedders: dict[str, Any],
               phrasings: tuple[str, ...] = PHRASINGS) -> dict[str, Any]:
    """Per phrase: the room, place and category the text side resolves it to, against the workspace's (no maps)."""
    from lovmm.mapping.query import parse_phrase, referent_category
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
        "command": "python " + " ".join(["benchmarks/localisation.py", *(argv if argv is not None else sys.argv[1:])]),
        "note": args.note, "threads": args.threads, "cpu": platform.processor() or platform.machine(),
        "embedders": {n: {"spec": e.spec(), **e.info()} for n, e in embedders.items()},
        "oracle": {n: bool(e.info().get("oracle")) for n, e in embedders.items()},
        "success": "the standing pose the query gives observes the task's workspace (scene ground truth)",
        "phrasings": {"table_v": "Table V wording", "parser": "rules parser output of the episode instruction",
                      "held_out": {"about": "held-out set 1: written before any localisation number was measured; "
                                            "used while fixing the synonyms (its daybed / washbasin / chest of drawers "
                                            "failures were fixed in commit 6633f33)", **HELD_OUT},
                      "held_out_2": {"about": "held-out set 2: written after the synonym fix was committed (6633f33), "
                                              "before any text check or localisation run of it; words outside the "
                                              "vocabulary's synonym lists where possible; not changed after",
                                     **HELD_OUT_2},
                      "held_out_3": {"about": "held-out set 3: written 2026-12-16 before any check of it, with the "
                                              "text side as it was when set 2 was measured; everyday phrasings, not "
                                              "chosen for being hard or easy; not changed after", **HELD_OUT_3},
                      "held_out_4": {"about": "held-out set 4: written 2026-12-16 after set 3's text check and before "
                                              "the text side was changed for set 3's failures, and before any check "
                                              "of it; measured with set 3's fix in; its failures were then fixed, "
                                              "so it was used while fixing after that", **HELD_OUT_4},
                      "held_out_5": {"about": "held-out set 5: written 2026-12-16 after set 4's fix was committed, "
                                              "before any check of it; not changed after", **HELD_OUT_5},
                      "held_out_6": {"about": "held-out set 6: written 2026-12-16 (sixth session) before any check "
                                              "of it, after set 5's anchor fallback was committed; not changed "
                                              "after", **HELD_OUT_6},
                      "held_out_7": {"about": "held-out set 7: written 2026-12-16 right after set 6 was measured, "
                                              "before any change for set 6's failures and before any check of it; "
                                              "not changed after", **HELD_OUT_7},
                      "held_out_8": {"about": "held-out set 8: written 2026-12-16 after set 7's fix was committed, "
                                              "before any check of it; each place named by itself (no made-up "
                                              "relations); not changed after", **HELD_OUT_8},
                      "held_out_9": {"about": "held-out set 9: written 2026-12-16 (seventh session) at its start, "
                                              "before any check of it and before any text-side change that "
                                              "session; not changed after", **HELD_OUT_9}},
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
