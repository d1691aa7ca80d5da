"""Glue between evaluation and the other areas' APIs: building a model from a training config,
and running one OVMM episode with the household simulator and agent.

Kept apart from ``episodes`` so that the tabletop path does not import the household stack.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any


def _deep_merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    out = dict(a)
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            # a new class_path replaces the init_args of the old class rather than merging into them
            if "class_path" in v and v.get("class_path") != out[k].get("class_path"):
                out[k] = dict(v)
            else:
                out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


def merged_config(configs: list[str]) -> dict[str, Any]:
    """The LightningCLI configs merged left to right, as ``--config A --config B`` does."""
    import yaml

    merged: dict[str, Any] = {}
    for c in configs:
        data = yaml.safe_load(Path(c).read_text()) or {}
        if not isinstance(data, dict):
            from lovmm.eval.episodes import EvalError

            raise EvalError(f"config {c} is not a mapping (model:, data:, trainer:, ...)")
        merged = _deep_merge(merged, data)
    return merged


def model_from_configs(configs: list[str]) -> Any:
    """Build the (untrained) model a training config describes: its ``model`` section's class and arguments."""
    from lovmm.eval.episodes import EvalError

    cfg = merged_config(configs)
    model_cfg = cfg.get("model")
    if not isinstance(model_cfg, dict):
        raise EvalError(f"config(s) {', '.join(configs)} have no 'model' section; give a `lovmm fit` config")
    if "class_path" in model_cfg:
        module_name, _, cls_name = str(model_cfg["class_path"]).rpartition(".")
        cls = getattr(importlib.import_module(module_name), cls_name)
        kwargs = dict(model_cfg.get("init_args") or {})
    else:
        from lovmm.models import LOVMMModule as cls

        kwargs = dict(model_cfg)
    try:
        return cls(**kwargs)
    except TypeError as exc:
        raise EvalError(f"model of {', '.join(configs)} cannot be built: {exc}") from None


# --- models trained at a lower resolution than the simulator renders ------------------------------
#
# The tiny CPU config runs at 64 x 32 pixels, the simulator renders the contract's 320 x 160.
# `ResolutionAdapter` shows such a model block-averaged observations (colour: mean, height: max,
# so thin object tops survive) and maps its pixels back to workspace positions at the model's
# pixel size; `downsample_demos` writes demo folders at the model's resolution so training
# sees the same images. Neither DemoDataModule nor LOVMMModule.act resizes by itself.


def _block_factor(src: tuple[int, int], dst: tuple[int, int]) -> tuple[int, int]:
    from lovmm.eval.episodes import EvalError

    fr, fc = src[0] // dst[0], src[1] // dst[1]
    if fr < 1 or fc < 1 or src[0] != fr * dst[0] or src[1] != fc * dst[1] or fr != fc:
        raise EvalError(
            f"cannot show a {src[0]}x{src[1]} observation to a model of image_shape {dst[0]}x{dst[1]}: "
            "the sizes must differ by one integer factor"
        )
    return fr, fc


def downsample_observation(obs: Any, shape: tuple[int, int]) -> Any:
    """An Observation block-reduced to ``shape`` (colour averaged, height max-pooled); same bounds."""
    import numpy as np

    from lovmm.data.episode import Observation

    h, w = obs.color.shape[:2]
    if (h, w) == tuple(shape):
        return obs
    f, _ = _block_factor((h, w), tuple(shape))
    color = obs.color.reshape(shape[0], f, shape[1], f, 3).mean(axis=(1, 3)).round().astype(np.uint8)
    height = obs.height.reshape(shape[0], f, shape[1], f).max(axis=(1, 3)).astype(np.float32)
    return Observation(color, height, np.asarray(obs.bounds, dtype=np.float64))


class ResolutionAdapter:
    """Wraps a LOVMMModule whose ``image_shape`` is smaller than the observations it is shown."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self.image_shape = tuple(int(v) for v in getattr(model, "image_shape", (0, 0)))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)

    def act(self, pick_obs: Any, place_obs: Any = None, lang: str = "") -> dict[str, Any]:
        """``model.act`` on block-reduced observations; poses at full-resolution workspace positions."""
        import numpy as np

        from lovmm import geometry

        full = tuple(pick_obs.color.shape[:2])
        if full == self.image_shape:
            return dict(self.model.act(pick_obs, place_obs, lang))
        f, _ = _block_factor(full, self.image_shape)
        small_pick = downsample_observation(pick_obs, self.image_shape)
        small_place = None if place_obs is None else downsample_observation(place_obs, self.image_shape)
        out = dict(self.model.act(small_pick, small_place, lang))
        pixel = geometry.PIXEL_SIZE * f
        place_ref = small_place if small_place is not None else small_pick
        for key, pose_key, obs in (("pick_px", "pick_pose", small_pick), ("place_px", "place_pose", place_ref)):
            r, c = (int(v) for v in out[key])
            pose = np.asarray(out[pose_key], dtype=np.float64).copy()
            pose[0] = obs.bounds[0, 0] + (r + 0.5) * pixel
            pose[1] = obs.bounds[1, 0] + (c + 0.5) * pixel
            if key == "pick_px":
                pose[2] = obs.bounds[2, 0] + float(obs.height[r, c])
            out[pose_key] = pose
            out[key] = (r * f + f // 2, c * f + f // 2)  # the centre of the block, in full-resolution pixels
        # heatmaps stay at the model's resolution; plots scale them to the observation
        out["model_image_shape"] = self.image_shape
        return out


def model_image_shape(model: Any) -> tuple[int, int] | None:
    """The (rows, cols) a model was built for, if it says."""
    shape = getattr(model, "image_shape", None)
    return None if shape is None else (int(shape[0]), int(shape[1]))


def downsample_steps(steps: list[Any], shape: tuple[int, int]) -> tuple[list[Any], int]:
    """Demonstration steps at a lower resolution (see ``downsample_demos``) and the factor used."""
    import numpy as np

    from lovmm.data.episode import Observation, Step

    if not steps:
        return [], 1
    f, _ = _block_factor(tuple(steps[0].pick_obs.color.shape[:2]), tuple(shape))
    out = []
    for s in steps:
        obs = []
        for o in (s.pick_obs, s.place_obs):
            small = downsample_observation(o, shape)
            bounds = np.array(o.bounds, dtype=np.float64)
            bounds[:2] /= f
            obs.append(Observation(small.color, small.height, bounds))
        poses = []
        for pose in (s.pick_pose, s.place_pose):
            pose = np.array(pose, dtype=np.float64)
            pose[:2] /= f
            poses.append(pose)
        out.append(Step(obs[0], obs[1], poses[0], poses[1], s.lang))
    return out, f


def downsample_demos(src: str | Path, dst: str | Path, tasks: list[str], shape: tuple[int, int],
                     splits: tuple[str, ...] = ("train", "val")) -> Path:
    """Copy demo folders at a lower resolution (resumable): images block-reduced, labels kept exact.

    The contract maps positions to pixels at the fixed 3.125 mm pixel, so the copies express x
    and y in a workspace frame scaled by 1/f about its origin (poses and bounds alike): every
    label lands on the block that holds it, heights, z and all angles unchanged.
    """
    import json

    from lovmm.data.episode import (
        Observation,
        Step,
        atomic_write_json,
        episode_meta,
        load_episode,
        save_episode,
    )

    src, dst = Path(src), Path(dst)
    for task in tasks:
        for split in splits:
            index_path = src / task / split / "index.json"
            if not index_path.is_file():
                continue
            index = json.loads(index_path.read_text())
            for ep in index["episodes"]:
                out = dst / task / split / ep["file"]
                if out.is_file():
                    continue
                data = load_episode(src / task / split / ep["file"])
                steps = [
                    Step(Observation(data["pick_color"][t], data["pick_height"][t], data["pick_bounds"][t]),
                         Observation(data["place_color"][t], data["place_height"][t], data["place_bounds"][t]),
                         data["pick_pose"][t], data["place_pose"][t], str(data["lang"][t]))
                    for t in range(len(data["lang"]))
                ]
                steps, f = downsample_steps(steps, shape)
                meta = episode_meta(data)
                meta.pop("n_steps", None)
                save_episode(out, steps, {**meta, "downsampled_from": str(src / task / split / ep["file"]), "scale": f})
            atomic_write_json(dst / task / split / "index.json", index)
    return dst


# --- OVMM episodes through the household agent ----------------------------------------------------


class _PolicyAsModel:
    """Presents an eval Policy as the ``model.act`` the household agent calls."""

    def __init__(self, policy: Any, env: Any) -> None:
        self.policy, self.env = policy, env

    def act(self, pick_obs: Any, place_obs: Any = None, lang: str = "") -> dict[str, Any]:
        return self.policy.act(self.env, pick_obs, place_obs, lang)


def run_ovmm_episode(task: str, split: str, seed: int, policy: Any, nav: str = "map", keep_frames: bool = False,
                     max_steps: int | None = None) -> tuple[dict[str, Any], Any]:
    """One OVMM episode with OvmmAgent: ``nav='map'`` queries the map, ``'fnr'`` drives fixed, annotated routes."""
    import time

    import numpy as np

    from lovmm.agent import OvmmAgent
    from lovmm.eval.episodes import EpisodeFrames, OraclePolicy, _pose_list
    from lovmm.eval.tasks import task_letter
    from lovmm.sim.household_env import OvmmEnv

    t0 = time.perf_counter()
    reasons: list[str] = []
    with OvmmEnv(task, split, int(seed)) as env:
        env.reset()
        instruction = env.instruction
        # FNR: the scene's ground-truth standing poses of the task's workspaces, in the task's order
        agent = OvmmAgent(model=None if isinstance(policy, OraclePolicy) else _PolicyAsModel(policy, env),
                          nav="gt" if nav == "fnr" else "map")
        try:
            episode = agent.run(env, instruction, max_steps=max_steps)
            frames_src, failures = episode.frames, list(episode.failures)
            localized, n_steps = dict(episode.localized), episode.n_steps
        except Exception as exc:  # noqa: BLE001 - a parse/localisation error fails this episode, not the eval
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            frames_src, failures, localized, n_steps = [], [f"{type(exc).__name__}: {msg}"], {}, 0
        tsr = float(env.tsr)
        done = bool(env.done)
        budget = int(env.max_steps if max_steps is None else min(max_steps, env.max_steps))
        path = np.asarray(env.driven)
        scene = env.spec.scene
    steps = [
        {"lang": f.lang, "pick_pose": _pose_list(f.pick_pose), "place_pose": _pose_list(f.place_pose),
         "ok": bool(f.ok), "reason": str(f.reason or ""), "tsr": None}
        for f in frames_src
    ]
    reasons += [f"step {i + 1}: {s['reason']}" for i, s in enumerate(steps) if not s["ok"]]
    reasons += [r for r in failures if not any(r in x for x in reasons)]
    if not done and tsr < 1.0 - 1e-6:
        reasons.append(f"stopped after {n_steps} of {budget} steps with TSR {tsr:.2f}")
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0
    record = {
        "task": task, "letter": task_letter(task), "kind": "ovmm", "split": split, "seed": int(seed),
        "scene": scene, "instruction": instruction, "nav": nav, "tsr": tsr, "solved": tsr >= 1.0 - 1e-6,
        "done": done, "n_steps": n_steps, "max_steps": budget, "steps": steps, "failure_reasons": reasons,
        "localized": localized, "path_length_m": round(length, 3), "wall_s": round(time.perf_counter() - t0, 3),
    }
    frames = None
    if keep_frames:
        frames = EpisodeFrames([f.pick_obs for f in frames_src], [f.place_obs for f in frames_src],
                               [{"pick_pose": f.pick_pose, "place_pose": f.place_pose} for f in frames_src],
                               [f.lang for f in frames_src], [bool(f.ok) for f in frames_src])
    return record, frames


def run_instruction(instruction: str | None, scene: str | None, policy: Any, out: str | Path, seed: int = 0,
                    task: str | None = None, nav: str = "map", max_steps: int | None = None,
                    log: Any = None) -> dict[str, Any]:
    """``lovmm run`` with an eval Policy (so low-resolution models work): run.json, strip.png, map.png.

    ``instruction=None`` runs the episode's own Table V instruction of ``task`` (whose objects
    then match the words); otherwise the task is the one of ``scene`` the instruction names.
    """
    import numpy as np

    from lovmm.agent import OvmmAgent, save_episode_pictures, task_for_instruction
    from lovmm.data.episode import atomic_write_json
    from lovmm.eval.episodes import EvalError, OraclePolicy
    from lovmm.registry import PARSERS
    from lovmm.sim.household_env import OvmmEnv
    from lovmm.sim.ovmm_tasks import ovmm_spec

    out = Path(out)
    if instruction is None:
        if task is None:
            raise EvalError("give an instruction or the OVMM task whose own instruction to run")
    else:
        if scene is None and task is None:
            raise EvalError("give the scene (or the task) of the instruction")
        task = task or task_for_instruction(scene, PARSERS.build("rules").parse(instruction))
    scene = scene or ovmm_spec(task).scene
    if ovmm_spec(task).scene != scene:
        raise EvalError(f"task '{task}' takes place in scene '{ovmm_spec(task).scene}', not '{scene}'")
    with OvmmEnv(task, "test", int(seed)) as env:
        env.reset()
        instruction = instruction or env.instruction
        agent = OvmmAgent(model=None if isinstance(policy, OraclePolicy) else _PolicyAsModel(policy, env),
                          nav="gt" if nav == "fnr" else nav, log=log)
        episode = agent.run(env, instruction, max_steps=max_steps)
        written = save_episode_pictures(episode, out, env)
        summary = {
            "instruction": instruction, "scene": scene, "task": task, "seed": int(seed), "nav": nav,
            "tsr": float(episode.tsr), "n_steps": episode.n_steps,
            "subtasks": [f"go to the '{s.workspace}', then '{s.manipulation}'" for s in episode.subtasks],
            "localized": episode.localized, "failures": episode.failures,
            "path": np.round(episode.path, 3).tolist(), **{k: str(v) for k, v in written.items()},
        }
    atomic_write_json(out / "run.json", summary)
    return summary

def demos_for_model(configs: list[str], root: str | Path, tasks: list[str]) -> Path:
    """The demo folder a training config can read: ``root`` itself, or block-reduced copies at its image_shape."""
    from lovmm import geometry

    model_cfg = merged_config(configs).get("model") or {}
    if "init_args" in model_cfg:
        model_cfg = model_cfg["init_args"]
    shape = tuple(int(v) for v in model_cfg.get("image_shape", geometry.IMAGE_SHAPE))
    if shape == tuple(geometry.IMAGE_SHAPE):
        return Path(root)
    root = Path(root)
    return downsample_demos(root, root.with_name(f"{root.name}_{shape[0]}x{shape[1]}"), tasks, shape)


# --- CPU threads -----------------------------------------------------------------------------------
#
# Measured on this project's 2-core machines while other processes were busy (load ~9): the tiny
# config's training step took 10-45 s with 2 intra-op threads and 0.5 s with 1; act() 0.5-4.5 s
# against 0.05 s. Multi-threaded kernels spin-wait on preempted threads, so on an oversubscribed
# CPU one thread per process is much faster.


def auto_threads() -> int:
    """Intra-op threads for torch: all cores on an idle machine (1-minute load < 0.5), else 1."""
    import os

    n = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except (OSError, AttributeError):
        load = 0.0
    # Any other runnable process takes a core from a multi-threaded step, and one preempted thread
    # stalls the rest (the quickstart trained 85 instead of 600 steps in its cap with 2 threads
    # beside one busy core), so all cores only on a machine that is really idle.
    return 1 if load >= 0.5 else n


def thread_env(threads: int | None) -> dict[str, str]:
    """The environment for a subprocess (``lovmm fit``) limited to ``threads`` intra-op threads."""
    import os

    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if threads:
        for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, str(int(threads)))
    return env
