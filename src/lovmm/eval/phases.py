"""Where episodes fail: the share of episodes that got past each phase, from the episode records.

The phases, in order, and when an episode *got past* each (every phase also needs all before it):

1. ``parse``: the instruction parsed into one subtask per workspace of the task (record field
   ``parse.ok``: the parser raised nothing and gave as many subtasks as the task has workspaces);
2. ``localise``: every workspace phrase the agent looked up gave a standing pose, and from every
   such pose the robot would observe the subtask's true workspace (``navigation[i].localised``,
   checked on the scene's ground truth before driving; with fixed routes the poses are the
   ground truth's, so this holds by construction);
3. ``navigate``: every drive reached its goal (a path was found, nothing was hit) and the robot
   then observed the subtask's true workspace (``navigation[i].arrived`` and
   ``navigation[i].observes == navigation[i].truth``); the agent stops at the first drive
   that fails, so one failed drive ends the episode here;
4. ``pick``: at least one step picked an object (``steps[j].pick_ok``);
5. ``place``: at least one step placed the object it picked (``steps[j].place_ok``);
6. ``success``: the task is done (TSR = 1, ``solved``).

A tabletop episode has no parse, localisation or navigation (``kind == "tabletop"``): those
phases are ``None`` (not applicable) and the episode starts at ``pick``. A record written before
these fields existed gives ``None`` for what it does not say (a step without ``pick_ok`` is
classified from ``ok`` and ``reason`` as the agent does).

``episode_phases(record)`` gives the per-phase booleans and ``failed_phase`` (the first phase not
got past; None when solved). ``breakdown(records)`` counts them; ``lovmm.eval.tables`` groups each
table's records by row (method, n, navigation) into ``phases.md`` / ``phases.json`` / ``phases.png``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from lovmm.core.step import pick_place_outcome
from lovmm.protocol import SOLVED_TSR

PHASES = ("parse", "localise", "navigate", "pick", "place", "success")
NAV_PHASES = PHASES[:3]


def step_outcome(step: dict[str, Any]) -> tuple[bool | None, bool | None]:
    """(pick succeeded, place succeeded) of a step record; the agent's fields, else from ``ok`` / ``reason``."""
    if "pick_ok" in step or "place_ok" in step:
        return step.get("pick_ok"), step.get("place_ok")
    ok = step.get("ok")
    if ok is None:
        return None, None
    return pick_place_outcome(bool(ok), str(step.get("reason") or ""))


def step_failed_phase(step: dict[str, Any]) -> str | None:
    """``pick`` or ``place``: what failed in a step (None when it succeeded or it is not known)."""
    pick_ok, place_ok = step_outcome(step)
    if pick_ok is False:
        return "pick"
    if place_ok is False:
        return "place"
    return None


def episode_phases(record: dict[str, Any]) -> dict[str, Any]:
    """``{phase: True | False | None, ..., "failed_phase": str | None}`` of one episode record.

    True: got past it (and every phase before); False: did not; None: not applicable (tabletop)
    or not recorded.
    """
    raw: dict[str, bool | None] = {p: None for p in PHASES}
    if record.get("kind") != "tabletop":
        parse = record.get("parse")
        raw["parse"] = bool(parse.get("ok")) if isinstance(parse, dict) else None
        nav = record.get("navigation")
        if isinstance(nav, list):
            raw["localise"] = bool(nav) and all(n.get("goal") is not None and n.get("localised") is not False
                                                for n in nav)
            raw["navigate"] = bool(nav) and all(
                bool(n.get("arrived")) and (n.get("truth") is None or n.get("observes") == n.get("truth")) for n in nav)
    if "steps" in record:
        outcomes = [step_outcome(s) for s in record.get("steps") or []]
        raw["pick"] = any(bool(a) for a, _ in outcomes)
        raw["place"] = any(bool(b) for _, b in outcomes)
    if record.get("tsr") is not None:
        raw["success"] = float(record["tsr"]) >= SOLVED_TSR
    out: dict[str, Any] = {}
    so_far = True  # every phase before that applies got past
    for phase in PHASES:
        if raw[phase] is None:  # not applicable or not recorded: it neither passes nor stops the episode
            out[phase] = None
            continue
        so_far = so_far and raw[phase]
        out[phase] = so_far
    out["failed_phase"] = next((p for p in PHASES if out[p] is False), None)
    return out


def breakdown(records: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """``{"episodes": n, "passed": {phase: count or None}, "share": {phase: share or None},
    "failed_at": {phase: count}}`` over the records (a phase that is not applicable to, or not
    recorded by, any of them has ``None``). A phase's share is over the episodes it applies to: in
    a mix of household and tabletop episodes, parse, localise and navigate are shares of the
    household ones (a tabletop episode has none of them), not of all."""
    records = list(records)
    passed: dict[str, int | None] = {p: None for p in PHASES}
    applies = {p: 0 for p in PHASES}
    failed_at = {p: 0 for p in PHASES}
    for rec in records:
        ph = episode_phases(rec)
        for p in PHASES:
            if ph[p] is not None:
                passed[p] = (passed[p] or 0) + int(bool(ph[p]))
                applies[p] += 1
        if ph["failed_phase"]:
            failed_at[ph["failed_phase"]] += 1
    n = len(records)
    share = {p: (None if passed[p] is None or not applies[p] else passed[p] / applies[p]) for p in PHASES}
    return {"episodes": n, "passed": passed, "share": share, "failed_at": failed_at}


def _pct(share: float | None) -> str:
    return "n/a" if share is None else f"{100.0 * share:.1f}"


def phases_markdown(tables: dict[str, dict[str, Any]], per_task: bool = True) -> str:
    """The breakdown as Markdown: per table, a row per method (and per task) with the share past each phase."""
    lines: list[str] = []
    for table, rows in tables.items():
        lines += [f"### Where episodes fail: {table}", "",
                  "| Method | episodes | " + " | ".join(PHASES) + " |",
                  "|:---|---:|" + "---:|" * len(PHASES)]
        for row, b in rows.items():
            lines.append(f"| {row} | {b['episodes']} | " + " | ".join(_pct(b["share"][p]) for p in PHASES) + " |")
            if per_task and len(b.get("tasks", {})) > 1:
                for task, tb in b["tasks"].items():
                    lines.append(f"| · {task} | {tb['episodes']} | "
                                 + " | ".join(_pct(tb["share"][p]) for p in PHASES) + " |")
        lines += ["", PHASES_CAPTION, ""]
    return "\n".join(lines)


PHASES_CAPTION = (
    "Share (%) of episodes that got past each phase (each needs all before it): parse = one subtask per "
    "workspace of the task; localise = every looked-up standing pose views the true workspace (scene ground "
    "truth); navigate = every drive arrived and then observed it; pick = some step picked an object; place = "
    "some step placed it; success = TSR 1. n/a: not part of the episode (tabletop: no parse, localisation or "
    "navigation)."
)
