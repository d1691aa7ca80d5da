"""One OVMM evaluation episode: the household simulator and the agent (parse, localise, navigate, act).

Apart from ``episodes`` so that tabletop-only evaluation does not import the household stack.
The record has the fields of a tabletop record plus the scene, instruction, navigation mode,
localisation per workspace phrase and the driven path length.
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
from lovmm.eval.tasks import task_letter


def run_ovmm_episode(task: str, split: str, seed: int, policy: Policy, nav: str = "map", keep_frames: bool = False,
                     max_steps: int | None = None, grid: Any = None) -> tuple[dict[str, Any], EpisodeFrames | None]:
    """One OVMM episode with OvmmAgent: ``nav='map'`` queries the map, ``'fnr'`` drives fixed, annotated routes.

    The agent acts with ``policy.model`` (the simulator's oracle when it is None). ``grid`` is a
    map of the scene built before (otherwise the agent builds one from the scene as it is).
    A seed whose layout cannot be built gives the unbuildable record; anything the agent or the
    model raises goes up to the caller (``runner.run_episode`` names the episode).
    """
    from lovmm.agent import OvmmAgent
    from lovmm.sim.household_env import OvmmEnv

    t0 = time.perf_counter()
    reasons: list[str] = []
    with OvmmEnv(task, split, int(seed)) as env:
        unbuildable = reset_or_reason(env)
        if unbuildable is not None:
            return unbuildable_record(task, "ovmm", split, seed, unbuildable, time.perf_counter() - t0), None
        instruction = env.instruction
        # FNR: the scene's ground-truth standing poses of the task's workspaces, in the task's order
        agent = OvmmAgent(model=policy.model, nav="gt" if nav == "fnr" else "map")
        episode = agent.run(env, instruction, max_steps=max_steps, grid=grid)
        tsr = float(env.tsr)
        done = bool(env.done)
        budget = int(env.max_steps if max_steps is None else min(max_steps, env.max_steps))
        path = np.asarray(env.driven)
        scene = env.spec.scene
    frames_src = episode.frames
    steps = [
        {"lang": f.lang, "pick_pose": _pose_list(f.pick_pose), "place_pose": _pose_list(f.place_pose),
         "ok": bool(f.ok), "reason": str(f.reason or ""), "tsr": None}
        for f in frames_src
    ]
    reasons += [f"step {i + 1}: {s['reason']}" for i, s in enumerate(steps) if not s["ok"]]
    reasons += [r for r in episode.failures if not any(r in x for x in reasons)]
    if not done and tsr < 1.0 - 1e-6:
        reasons.append(f"stopped after {episode.n_steps} of {budget} steps with TSR {tsr:.2f}")
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
    record = {
        "task": task, "letter": task_letter(task), "kind": "ovmm", "split": split, "seed": int(seed),
        "status": STATUS_FINISHED, "scene": scene, "instruction": instruction, "nav": nav, "tsr": tsr,
        "solved": tsr >= 1.0 - 1e-6, "done": done, "n_steps": episode.n_steps, "max_steps": budget, "steps": steps,
        "failure_reasons": reasons, "localized": dict(episode.localized), "path_length_m": round(length, 3),
        "wall_s": round(time.perf_counter() - t0, 3),
    }
    frames = None
    if keep_frames:
        frames = EpisodeFrames([f.pick_obs for f in frames_src], [f.place_obs for f in frames_src],
                               [{"pick_pose": f.pick_pose, "place_pose": f.place_pose} for f in frames_src],
                               [f.lang for f in frames_src], [bool(f.ok) for f in frames_src])
    return record, frames
