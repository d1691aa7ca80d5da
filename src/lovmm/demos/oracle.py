"""The OVMM oracle: with the scene's ground-truth standing poses, or navigating with the map.

``run_oracle(env)`` solves a reset ``OvmmEnv`` with ground-truth navigation: it drives to the
pick workspace's canonical standing pose, asks the tabletop task's oracle for the move, picks,
drives to the place workspace's and places there (``env.oracle_place``: the pose in the frame
of the view the robot has then), until the task is done. ``run_oracle_with_map(env, grid)``
does the same with the map: each step's instruction goes through the OVMM agent
(``lovmm.agent.OvmmAgent(model=None, nav="map")``: parse, localise on the map, plan on the
map, drive), so the observations are the ones the robot takes where the map query made it stop.

Both return an ``OvmmEpisode``: the manipulation steps (tabletop npz format) and the paper's
demonstration record D_i (per subtask: instruction, workspace phrase, navigation target, step).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lovmm.core.observation import Step
from lovmm.nav.controller import plan_and_drive
from lovmm.sim.household_env import OvmmEnv
from lovmm.sim.tasks.base import TaskResetError


@dataclass
class OvmmEpisode:
    """What one OVMM episode produced: manipulation steps, the D_i record and outcome."""

    steps: list[Step]
    record: list[dict[str, Any]]  # D_i: one entry per subtask
    tsr: float
    localized: bool  # every standing pose reached observed its workspace
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    failures: list[str] = field(default_factory=list)


def _observes(env: OvmmEnv, workspace: str) -> bool:
    ws = env.observed_workspace()
    return ws is not None and ws.name == workspace


def run_oracle(env: OvmmEnv) -> OvmmEpisode:
    """Solve the reset ``env`` with the oracle and the scene's ground-truth standing poses."""
    spec = env.spec
    ep = OvmmEpisode([], [], env.tsr, True)
    steps, record, failures, localized = ep.steps, ep.record, ep.failures, True
    while not env.done:
        instruction, lang = env.instruction, env.lang
        pick_stand = env.standing_pose(spec.pick_workspace)
        nav = plan_and_drive(env, pick_stand)
        localized &= nav.ok and _observes(env, spec.pick_workspace)
        if not localized:
            failures.append(f"navigation to the {spec.pick_workspace}: {nav.reason}")
            break
        pick_obs = env.observe()
        try:
            pick_pose, place_pose = env.oracle_act()
        except TaskResetError as exc:
            failures.append(str(exc))
            break
        entry = {"instruction": instruction, "workspace": spec.pick_workspace, "target": pick_stand.tolist(),
                 "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3)}
        if spec.place_workspace is None:
            res = env.step(pick_pose, place_pose)
            record.append({**entry, "role": "pick-place", "pick_pose": pick_pose.tolist(),
                           "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
            steps.append(Step(pick_obs, pick_obs, pick_pose, place_pose, lang))
            if not res.ok:
                failures.append(res.reason)
            continue
        res = env.pick(pick_pose)
        record.append({**entry, "role": "pick", "pick_pose": pick_pose.tolist(), "lang": lang, "ok": res.ok})
        if not res.ok:
            failures.append(res.reason)
            continue
        place_stand = env.standing_pose(spec.place_workspace)
        nav = plan_and_drive(env, place_stand)
        localized &= nav.ok and _observes(env, spec.place_workspace)
        place_obs = env.observe()
        place_pose = env.oracle_place()
        res = env.place(place_pose)
        record.append({"instruction": instruction, "workspace": spec.place_workspace, "target": place_stand.tolist(),
                       "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3), "role": "place",
                       "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
        steps.append(Step(pick_obs, place_obs, pick_pose, place_pose, lang))
        if not res.ok:
            failures.append(res.reason)
        if not localized:
            failures.append(f"navigation to the {spec.place_workspace}: {nav.reason}")
            break
    return _finish(ep, env, localized)


def run_oracle_with_map(env: OvmmEnv, grid: Any, embedder: Any = None, parser: str = "rules") -> OvmmEpisode:
    """Solve the reset ``env`` with the oracle's manipulation and the agent's map navigation.

    Each step is one ``OvmmAgent.run`` of that step's instruction (``max_steps=1``) on ``grid``,
    the map of the scene (``lovmm.demos.household.scene_map``); ``embedder`` is the map's
    embedder spec (the agent's default when None). The steps record the parsed manipulation
    phrase (the paper's l_m), the observations the robot took where it stopped and the poses
    in their frames; D_i's ``target`` is the standing pose the map query gave. After each
    cross-workspace place the agent takes the paper's additional pick-and-place at the place
    workspace (``OvmmEnv.oracle_extra``), so the demonstrations hold it as the evaluation does
    (a step of kind ``extra``, with the phrase of the step it follows).
    """
    from lovmm.agent import OvmmAgent

    agent = OvmmAgent(model=None, nav="map", parser=parser) if embedder is None else \
        OvmmAgent(model=None, nav="map", parser=parser, embedder=embedder)
    out = OvmmEpisode([], [], env.tsr, True)
    steps, record, failures, localized = out.steps, out.record, out.failures, True
    while not env.done:
        instruction, n_before = env.instruction, env.n_steps
        driven_before = len(env.driven)
        ep = agent.run(env, instruction, max_steps=1, grid=grid)
        localized &= bool(ep.localized) and all(ep.localized.values())
        failures += ep.failures
        length = path_length(env.driven[driven_before - 1:])
        for f in ep.frames:
            steps.append(Step(f.pick_obs, f.place_obs, np.asarray(f.pick_pose), np.asarray(f.place_pose), f.lang))
            for sub in ep.subtasks:
                query = ep.queries.get(sub.workspace)
                truth = next((n.get("truth") for n in ep.navigation if n["workspace"] == sub.workspace), None)
                record.append({
                    "instruction": instruction, "workspace": sub.workspace, "truth": truth, "role": sub.role,
                    "target": None if query is None else [float(v) for v in query.standing_xy_yaw],
                    "step": len(steps) - 1, "kind": f.kind, "lang": f.lang, "ok": bool(f.ok), "reason": f.reason,
                    "localized": bool(ep.localized.get(sub.workspace, False)), "path_length": round(length, 3),
                })
        if env.n_steps == n_before or not localized or any(not f.ok for f in ep.frames):
            break  # no progress (the agent could not localise, drive or act), or a failed step
    return _finish(out, env, localized)


def _finish(episode: OvmmEpisode, env: OvmmEnv, localized: bool) -> OvmmEpisode:
    episode.tsr, episode.localized, episode.path = env.tsr, bool(localized), np.array(env.driven)
    return episode


def path_length(pts: Any) -> float:
    """Length in metres of a polyline of (n, 2) points."""
    a = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return float(np.sum(np.linalg.norm(np.diff(a, axis=0), axis=1))) if len(a) > 1 else 0.0
