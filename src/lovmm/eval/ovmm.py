"""One OVMM evaluation episode: the household simulator and the agent (parse, localise, navigate, act).

Apart from ``episodes`` so that tabletop-only evaluation does not import the household stack.
The record has the fields of a tabletop record plus the scene, instruction, navigation mode,
localisation per workspace phrase, the driven path length and what the phase breakdown
(``lovmm.eval.phases``) reads:

- ``labels``: observation frame, map embedder, navigation, manipulation (``lovmm.eval.labels``);
- ``parse``: ``{"ok", "subtasks": [{workspace, manipulation, role}], "expected", "error"}``;
- ``navigation``: one entry per drive (``lovmm.agent.OvmmAgent._go``);
- ``steps``: per step also ``kind`` (``pick-place``, ``cross``, ``extra``), ``pick_ok``,
  ``place_ok`` and ``failed_phase``; ``extra_step`` (whether the protocol had it) and
  ``extra_steps`` (the extra steps, taken or skipped with the reason);
- ``phases``: ``lovmm.eval.phases.episode_phases`` of the record;
- ``map``: ``scene`` (the scene's map, built once per scene and embedder in this process from
  the furnished scene without the task's objects, as the household demonstrations use it:
  ``lovmm.demos.household.scene_map``) or ``given`` (the caller's).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lovmm.eval.episodes import (
    STATUS_FINISHED,
    EpisodeFrames,
    Policy,
    _pose_list,
    reset_or_reason,
    unbuildable_record,
)
from lovmm.eval.labels import make_labels, manipulation_label, rooms_label
from lovmm.eval.phases import episode_phases, step_failed_phase
from lovmm.eval.tasks import task_letter
from lovmm.protocol import AGENT_NAV_OF_EVAL_NAV, SOLVED_TSR


def make_env(task: str, split: str, seed: int, view: str | None = None) -> Any:
    """``OvmmEnv(task, split, seed)`` with ``view`` when one is asked for (default: the env's own)."""
    from lovmm.sim.household_env import OvmmEnv

    return OvmmEnv(task, split, int(seed)) if view is None else OvmmEnv(task, split, int(seed), view=view)


def agent_fields(episode: Any) -> dict[str, list[dict[str, Any]]]:
    """``steps`` (per frame: lang, kind, poses, ok, reason, pick_ok, place_ok, failed_phase),
    ``navigation`` and ``extra_steps`` of an ``AgentEpisode`` (None: an episode that never ran)
    as the episode record and ``lovmm run``'s run.json write them."""
    if episode is None:
        return {"steps": [], "navigation": [], "extra_steps": []}
    steps = []
    for f in episode.frames:
        step = {"lang": f.lang, "kind": f.kind, "pick_pose": _pose_list(f.pick_pose), "place_pose": _pose_list(f.place_pose),
                "ok": bool(f.ok), "reason": str(f.reason or ""), "tsr": None, "pick_ok": f.pick_ok, "place_ok": f.place_ok}
        step["failed_phase"] = step_failed_phase(step)
        steps.append(step)
    return {"steps": steps, "navigation": list(episode.navigation), "extra_steps": list(episode.extra)}


_SCENE_MAPS: dict[tuple[str, str], Any] = {}


def cached_scene_map(scene: str, embedder: Any) -> Any:
    """The map of a household scene with an embedder (``lovmm.demos.household.scene_map``), built
    once per process and kept (a few MB per scene)."""
    from lovmm.demos.household import scene_map
    from lovmm.eval.labels import embedder_name

    key = (scene, embedder_name(embedder))
    if key not in _SCENE_MAPS:
        _SCENE_MAPS[key] = scene_map(scene, embedder=embedder)
    return _SCENE_MAPS[key]


def run_ovmm_episode(task: str, split: str, seed: int, policy: Policy, nav: str = "map", keep_frames: bool = False,
                     max_steps: int | None = None, grid: Any = None, embedder: Any = None,
                     extra_step: bool = True, view: str | None = None) -> tuple[dict[str, Any], EpisodeFrames | None]:
    """One OVMM episode with OvmmAgent: ``nav='map'`` queries the map, ``'fnr'`` drives fixed, annotated routes.

    The agent acts with ``policy.model`` (the simulator's oracle when it is None). ``grid`` is a
    map of the scene built before (default: the scene's map with ``embedder``, a map-embedder
    spec, default the agent's; built once per process, ``cached_scene_map``). ``extra_step``: the paper's
    additional pick-and-place step after each cross-workspace place (on: the paper's protocol).
    ``view``: the env's observation frame (default the env's: the robot's own view).
    A seed whose layout cannot be built gives the unbuildable record; an instruction the parser
    cannot parse is an episode that failed at ``parse``; anything else the agent or the model
    raises goes up to the caller (``runner.run_episode`` names the episode).
    """
    from lovmm.agent import OvmmAgent, RunError
    from lovmm.lang.subtask import ParserError

    t0 = time.perf_counter()
    reasons: list[str] = []
    kwargs = {} if embedder is None else {"embedder": embedder}
    # FNR: the scene's ground-truth standing poses of the task's workspaces, in the task's order
    agent = OvmmAgent(model=policy.model, nav=AGENT_NAV_OF_EVAL_NAV[nav], extra_step=extra_step, **kwargs)
    with make_env(task, split, seed, view) as env:
        unbuildable = reset_or_reason(env)
        if unbuildable is not None:
            return unbuildable_record(task, "ovmm", split, seed, unbuildable, time.perf_counter() - t0), None
        instruction = env.instruction
        observation = str(getattr(env, "view", "workspace-gt"))
        map_source = "given" if grid is not None or nav == "fnr" else "scene"
        if grid is None and nav != "fnr":
            grid = cached_scene_map(env.spec.scene, agent.embedder)
        labels = make_labels(observation, agent.embedder if grid is None else grid.meta.get("embedder", agent.embedder),
                             nav, manipulation_label(getattr(policy, "name", None), policy.model), rooms=rooms_label(grid))
        budget = int(env.max_steps if max_steps is None else min(max_steps, env.max_steps))
        scene = env.spec.scene
        expected = len(env.spec.workspaces)
        parse: dict[str, Any] = {"ok": False, "subtasks": [], "expected": expected, "error": None}
        episode = None
        try:
            subtasks = agent.parse(instruction)
        except ParserError as exc:
            parse["error"] = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            reasons.append(f"parse failed: {parse['error']}")
        else:
            parse["subtasks"] = [s.to_dict() for s in subtasks]
            try:
                episode = agent.run(env, instruction, max_steps=max_steps, grid=grid, subtasks=subtasks)
            except RunError as exc:  # the parse names no workspace of the scene
                parse["error"] = str(exc).strip().splitlines()[0]
                reasons.append(f"parse failed: {parse['error']}")
            else:
                parse["ok"] = bool(episode.parse_ok)
                if not episode.parse_ok:
                    reasons.append(f"parse gave {len(subtasks)} subtask(s) for the task's {expected} workspace(s)")
        tsr = float(env.tsr)
        done = bool(env.done)
        path = np.asarray(env.driven)
    frames_src = episode.frames if episode is not None else []
    fields = agent_fields(episode)
    steps = fields["steps"]
    reasons += [f"step {i + 1}{' (extra)' if s['kind'] == 'extra' else ''}: {s['reason']}"
                for i, s in enumerate(steps) if not s["ok"]]
    if episode is not None:
        reasons += [r for r in episode.failures if not any(r in x for x in reasons)]
    n_steps = episode.n_steps if episode is not None else 0
    if not done and tsr < SOLVED_TSR:
        reasons.append(f"stopped after {n_steps} of {budget} steps with TSR {tsr:.2f}")
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
    record = {
        "task": task, "letter": task_letter(task), "kind": "ovmm", "split": split, "seed": int(seed),
        "status": STATUS_FINISHED, "scene": scene, "instruction": instruction, "nav": nav, "labels": labels,
        "tsr": tsr, "solved": tsr >= SOLVED_TSR, "done": done, "n_steps": n_steps, "max_steps": budget,
        "steps": steps, "extra_step": bool(extra_step), "extra_steps": fields["extra_steps"],
        "parse": parse, "navigation": fields["navigation"],
        "instructions": list(episode.instructions) if episode is not None else [],
        "failure_reasons": reasons, "localized": dict(episode.localized) if episode else {},
        "path_length_m": round(length, 3), "map": None if nav == "fnr" else map_source,
        "wall_s": round(time.perf_counter() - t0, 3),
    }
    record["phases"] = episode_phases(record)
    frames = None
    if keep_frames:
        frames = EpisodeFrames([f.pick_obs for f in frames_src], [f.place_obs for f in frames_src],
                               [{"pick_pose": f.pick_pose, "place_pose": f.place_pose} for f in frames_src],
                               [f.lang for f in frames_src], [bool(f.ok) for f in frames_src])
    return record, frames
