"""The OVMM oracle with ground-truth navigation, and the demonstrations it records.

``run_oracle(env)`` solves a reset ``OvmmEnv``: it drives to the pick workspace's standing
pose, asks the tabletop task's oracle for the move, picks, drives to the place workspace and
places, until the task is done. ``generate_ovmm_episode(task, split, seed)`` returns the
manipulation steps (tabletop npz format) and the paper's demonstration record D_i (per
subtask: instruction, workspace phrase, navigation target, the manipulation step).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lovmm.data.episode import Step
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


def run_oracle(env: OvmmEnv) -> OvmmEpisode:
    """Solve the reset ``env`` with the oracle and ground-truth navigation targets."""
    spec = env.spec
    steps: list[Step] = []
    record: list[dict[str, Any]] = []
    localized = True
    while not env.done:
        instruction, lang = env.instruction, env.lang
        pick_stand = env.standing_pose(spec.pick_workspace)
        nav = env.navigate(pick_stand)
        ws = env.observed_workspace()
        localized &= nav.ok and ws is not None and ws.name == spec.pick_workspace
        if not localized:
            break
        pick_obs = env.observe()
        try:
            pick_pose, place_pose = env.oracle_act()
        except TaskResetError:
            break
        entry = {"instruction": instruction, "workspace": spec.pick_workspace, "target": pick_stand.tolist(),
                 "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3)}
        if spec.place_workspace is None:
            res = env.step(pick_pose, place_pose)
            record.append({**entry, "role": "pick-place", "pick_pose": pick_pose.tolist(),
                           "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
            steps.append(Step(pick_obs, pick_obs, pick_pose, place_pose, lang))
            continue
        res = env.pick(pick_pose)
        record.append({**entry, "role": "pick", "pick_pose": pick_pose.tolist(), "lang": lang, "ok": res.ok})
        if not res.ok:
            continue
        place_stand = env.standing_pose(spec.place_workspace)
        nav = env.navigate(place_stand)
        ws = env.observed_workspace()
        localized &= nav.ok and ws is not None and ws.name == spec.place_workspace
        place_obs = env.observe() if ws is not None else pick_obs
        res = env.place(place_pose)
        record.append({"instruction": instruction, "workspace": spec.place_workspace, "target": place_stand.tolist(),
                       "step": len(steps), "nav_ok": nav.ok, "path_length": round(nav.length, 3), "role": "place",
                       "place_pose": place_pose.tolist(), "lang": lang, "ok": res.ok})
        steps.append(Step(pick_obs, place_obs, pick_pose, place_pose, lang))
        if not localized:
            break
    return OvmmEpisode(steps, record, env.tsr, localized, np.array(env.driven))


def generate_ovmm_episode(task: str, split: str, seed: int) -> tuple[list[Step], dict[str, Any]] | None:
    """Oracle demonstration of an OVMM task with ground-truth navigation, or None when it failed.

    ``meta`` has task, split, seed, tsr, lang (the first step's manipulation phrase),
    instruction, scene and ``ovmm`` (the D_i record: per subtask the instruction, workspace
    phrase, navigation target and manipulation step).
    """
    with OvmmEnv(task, split, seed) as env:
        try:
            env.reset()
        except TaskResetError:
            return None
        instruction, lang = env.instruction, env.lang
        episode = run_oracle(env)
    if not episode.steps or episode.tsr < 1.0 - 1e-6:
        return None
    meta = {"task": task, "split": split, "seed": int(seed), "tsr": float(episode.tsr), "lang": lang,
            "instruction": instruction, "scene": env.spec.scene, "ovmm": episode.record,
            "start": [float(v) for v in env.start], "localized": bool(episode.localized)}
    return episode.steps, meta
