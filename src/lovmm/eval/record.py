"""The one household episode record: ``lovmm eval`` writes it per episode, ``lovmm run`` as ``run.json``.

:class:`HouseholdRecord` is built from the agent's episode (what the agent saw, chose and did) and
the evaluator's side of the env (TSR, the episode's end, the driven path), by :func:`household_record`,
the only place either command assembles one. ``lovmm run`` adds what ran it (:data:`RUN_FIELDS`:
checkpoint, parser, subtasks, path, pictures, embedder, view, and argv/command from a command line).

Keys (``to_dict``): ``task, letter, kind, split, seed, status, scene, instruction, nav, labels, tsr,
tsr_planar, solved, done, n_steps, max_steps, steps, extra_step, extra_steps, parse, navigation, instructions,
failure_reasons, localized, path_length_m, map, wall_s, phases``:

- ``labels``: what was oracle or ground truth (``lovmm.eval.labels``);
- ``tsr_planar``: the same final state under the planar, CLIPort-style check (``Task.tsr_planar``:
  a seated object need only lie over its container; equal to ``tsr`` where nothing must be seated);
- ``parse``: ``{"ok", "subtasks": [{workspace, manipulation, role}], "expected", "error"}``;
- ``steps``: per step ``lang, kind`` (``pick-place``, ``cross``, ``extra``), ``pick_pose, place_pose,
  pick_px, place_px`` (the model's own pixels; None for the oracle), ``ok, reason, pick_ok, place_ok,
  failed_phase``, and ``lifted``: the name of the object the step's pick lifted (None: nothing), the
  evaluator's record beside the step (the agent never reads it);
- ``navigation``: one entry per drive; ``extra_steps``: each extra step, taken or skipped, with why;
- ``phases``: ``lovmm.eval.phases.episode_phases`` of the record;
- ``map``: ``scene`` (built once per scene and embedder, ``eval.ovmm.cached_scene_map``), ``given``
  (the caller's), ``built`` (the agent's own mapping tour) or None (fixed routes).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from lovmm.eval.episodes import STATUS_FINISHED, _pose_list, _px
from lovmm.eval.phases import episode_phases, step_failed_phase
from lovmm.eval.tasks import task_letter
from lovmm.protocol import SOLVED_TSR

# what ``lovmm run`` adds to the record in run.json (``argv`` and ``command`` from a command line)
RUN_FIELDS = ("checkpoint", "parser", "subtasks", "path", "pictures", "embedder", "view")


@dataclass
class HouseholdRecord:
    """One household (OVMM) episode, as both commands write it."""

    task: str
    split: str
    seed: int
    scene: str
    instruction: str
    nav: str
    labels: dict[str, Any]
    tsr: float
    done: bool
    n_steps: int
    max_steps: int
    extra_step: bool
    parse: dict[str, Any]
    steps: list[dict[str, Any]] = field(default_factory=list)
    extra_steps: list[dict[str, Any]] = field(default_factory=list)
    navigation: list[dict[str, Any]] = field(default_factory=list)
    instructions: list[str] = field(default_factory=list)
    failure_reasons: list[str] = field(default_factory=list)
    localized: dict[str, bool] = field(default_factory=dict)
    path_length_m: float = 0.0
    map: str | None = None
    wall_s: float = 0.0
    kind: str = "ovmm"
    status: str = STATUS_FINISHED
    tsr_planar: float | None = None

    @property
    def solved(self) -> bool:
        return self.tsr >= SOLVED_TSR

    def to_dict(self) -> dict[str, Any]:
        """The JSON object (with ``letter``, ``solved`` and ``phases`` derived)."""
        out = asdict(self)
        out["letter"] = task_letter(self.task)
        out["solved"] = self.solved
        out["phases"] = episode_phases(out)
        return out


def step_entries(frames: list[Any]) -> list[dict[str, Any]]:
    """The ``steps`` of a record from the agent's frames."""
    steps = []
    for f in frames:
        step = {"lang": f.lang, "kind": f.kind, "pick_pose": _pose_list(f.pick_pose), "place_pose": _pose_list(f.place_pose),
                "pick_px": _px(f.pick_px), "place_px": _px(f.place_px), "ok": bool(f.ok), "reason": str(f.reason or ""),
                "tsr": None, "pick_ok": f.pick_ok, "place_ok": f.place_ok, "lifted": getattr(f, "lifted", None)}
        step["failed_phase"] = step_failed_phase(step)
        steps.append(step)
    return steps


def household_record(*, task: str, split: str, seed: int, scene: str, instruction: str, nav: str,
                     labels: dict[str, Any], episode: Any, tsr: float, done: bool, driven: Any, budget: int,
                     extra_step: bool, parse: dict[str, Any], map_source: str | None, t0: float,
                     reasons: list[str] | None = None, tsr_planar: float | None = None) -> HouseholdRecord:
    """The record of one episode: the agent's ``episode`` (None when it never ran, e.g. the parse
    failed) and the evaluator's ``tsr``, ``done`` and ``driven`` path; ``reasons`` so far (the parse's)."""
    reasons = list(reasons or [])
    frames = episode.frames if episode is not None else []
    steps = step_entries(frames)
    reasons += [f"step {i + 1}{' (extra)' if s['kind'] == 'extra' else ''}: {s['reason']}"
                for i, s in enumerate(steps) if not s["ok"]]
    if episode is not None:
        reasons += [r for r in episode.failures if not any(r in x for x in reasons)]
    n_steps = episode.n_steps if episode is not None else 0
    if not done and tsr < SOLVED_TSR:
        reasons.append(f"stopped after {n_steps} of {budget} steps with TSR {tsr:.2f}")
    path = np.asarray(driven, dtype=np.float64).reshape(-1, 2) if len(driven) else np.zeros((0, 2))
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
    return HouseholdRecord(
        task=task, split=split, seed=int(seed), scene=scene, instruction=instruction, nav=nav, labels=labels,
        tsr=float(tsr), done=bool(done), n_steps=int(n_steps), max_steps=int(budget), extra_step=bool(extra_step),
        parse=parse, steps=steps, extra_steps=list(episode.extra) if episode is not None else [],
        navigation=list(episode.navigation) if episode is not None else [],
        instructions=list(episode.instructions) if episode is not None else [], failure_reasons=reasons,
        localized={k: bool(v) for k, v in episode.localized.items()} if episode is not None else {},
        path_length_m=round(length, 3), map=map_source, wall_s=round(time.perf_counter() - t0, 3),
        tsr_planar=None if tsr_planar is None else float(tsr_planar),
    )
