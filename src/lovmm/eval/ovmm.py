"""One OVMM evaluation episode: the household simulator and the agent (parse, localise, navigate, act).

Apart from ``episodes`` so that tabletop-only evaluation does not import the household stack.
The record is :class:`lovmm.eval.record.HouseholdRecord` (its keys are listed there), the same one
``lovmm run`` writes as run.json.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lovmm.eval.episodes import EpisodeFrames, Policy, reset_or_reason, unbuildable_record
from lovmm.eval.labels import make_labels, manipulation_label, rooms_label
from lovmm.eval.record import household_record
from lovmm.protocol import AGENT_NAV_OF_EVAL_NAV


def make_env(task: str, split: str, seed: int, view: str | None = None) -> Any:
    """``OvmmEnv(task, split, seed)`` with ``view`` when one is asked for (default: the env's own)."""
    from lovmm.sim.household_env import OvmmEnv

    return OvmmEnv(task, split, int(seed)) if view is None else OvmmEnv(task, split, int(seed), view=view)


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
        tsr_planar = float(env.tsr_planar)
        done = bool(env.done)
        path = np.asarray(env.driven)
    record = household_record(task=task, split=split, seed=seed, scene=scene, instruction=instruction, nav=nav,
                              labels=labels, episode=episode, tsr=tsr, done=done, driven=path, budget=budget,
                              extra_step=extra_step, parse=parse, map_source=None if nav == "fnr" else map_source,
                              t0=t0, reasons=reasons, tsr_planar=tsr_planar).to_dict()
    frames_src = episode.frames if episode is not None else []
    frames = None
    if keep_frames:
        frames = EpisodeFrames([f.pick_obs for f in frames_src], [f.place_obs for f in frames_src],
                               [{"pick_pose": f.pick_pose, "place_pose": f.place_pose, "pick_px": f.pick_px,
                                 "place_px": f.place_px} for f in frames_src],
                               [f.lang for f in frames_src], [bool(f.ok) for f in frames_src])
    return record, frames
