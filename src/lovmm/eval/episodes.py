"""Running evaluation episodes: policies (a checkpoint, the oracle, an untrained model) and one episode.

An episode result is one JSON file (``<out>/episodes/<task>/<seed:06d>.json``, written
atomically) with the task, seed, TSR, steps and, per step, the pick and place poses, whether
the step succeeded and why not. A finished file is never recomputed, so a rerun resumes.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from lovmm.data.episode import Observation, atomic_write_json
from lovmm.eval.tasks import task_kind, task_letter


class EvalError(ValueError):
    """Bad evaluation input (missing checkpoint, wrong architecture, unknown mode): one clear line."""


# --- policies ------------------------------------------------------------------------------------


class Policy(Protocol):
    """Chooses a pick and a place pose for the current step."""

    name: str

    def act(self, env: Any, pick_obs: Observation, place_obs: Observation | None, lang: str) -> dict[str, Any]:
        """A dict with at least ``pick_pose`` and ``place_pose`` ((7,) arrays, workspace frames)."""
        ...


class PolicyStop(RuntimeError):
    """The policy has no move for this state (the oracle sees nothing left to do): the episode ends."""


class OraclePolicy:
    """The expert of the simulator (``env.oracle_act()``): the sanity upper bound of every table."""

    name = "oracle"
    model = None

    def act(self, env: Any, pick_obs: Observation, place_obs: Observation | None, lang: str) -> dict[str, Any]:
        try:
            pick_pose, place_pose = env.oracle_act()
        except Exception as exc:
            raise PolicyStop(f"oracle has no move: {exc}") from exc
        return {"pick_pose": np.asarray(pick_pose, dtype=np.float64), "place_pose": np.asarray(place_pose, dtype=np.float64)}


class ModelPolicy:
    """A LOVMMModule (trained or not) choosing poses with ``act``."""

    def __init__(self, model: Any, name: str = "model") -> None:
        from lovmm.eval.glue import ResolutionAdapter

        self.model = model
        self.name = name
        # a model built for smaller images (the tiny CPU config) sees block-reduced observations
        self._adapter = ResolutionAdapter(model)

    def act(self, env: Any, pick_obs: Observation, place_obs: Observation | None, lang: str) -> dict[str, Any]:
        import torch

        with torch.no_grad():
            out = self._adapter.act(pick_obs, place_obs, lang)
        return dict(out)


def _pick_device(device: str) -> str:
    import torch

    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise EvalError(f"--device {device} asked for, but no CUDA device is available; use --device cpu")
    return device


def load_checkpoint_model(path: str | Path, device: str = "auto") -> Any:
    """A trained LOVMMModule from a checkpoint file, in eval mode, on ``device``; clear errors for bad files."""
    path = Path(path)
    if not path.is_file():
        hint = " (a folder: use `lovmm eval --select DIR` to pick its best checkpoint)" if path.is_dir() else ""
        raise EvalError(f"checkpoint {path} does not exist{hint}; give a .ckpt file, 'oracle' or 'untrained:CONFIG'")
    try:
        from lovmm.models import load_agent
    except ImportError as exc:
        raise EvalError(f"cannot load checkpoints: lovmm.models.load_agent is unavailable ({exc})") from None
    try:
        model = load_agent(str(path))
    except EvalError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure to load is one line for the user
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise EvalError(f"checkpoint {path} cannot be loaded as a LOVMM model: {msg}") from None
    model.eval()
    return model.to(_pick_device(device))


def build_untrained_model(configs: list[str], device: str = "auto", seed: int = 0) -> Any:
    """A randomly initialised model of a training config (the lower baseline), seeded for repeatability."""
    import torch

    for c in configs:
        if not Path(c).is_file():
            raise EvalError(f"config {c} (of 'untrained:{'+'.join(configs)}') does not exist; give a YAML file")
    torch.manual_seed(seed)
    from lovmm.eval import glue

    model = glue.model_from_configs(configs)
    model.eval()
    return model.to(_pick_device(device))


def build_policy(spec: str, device: str = "auto") -> Policy:
    """``oracle``, ``untrained:CONFIG[+CONFIG2]`` or a checkpoint path -> a policy."""
    if spec == "oracle":
        return OraclePolicy()
    if spec.startswith("untrained:"):
        configs = [c for c in spec.split(":", 1)[1].split("+") if c]
        if not configs:
            raise EvalError("'untrained:' needs a config, e.g. untrained:configs/tiny.yaml")
        return ModelPolicy(build_untrained_model(configs, device), name="untrained")
    return ModelPolicy(load_checkpoint_model(spec, device), name="checkpoint")


# --- one episode ------------------------------------------------------------------------------------


def episode_path(out: str | Path, task: str, seed: int) -> Path:
    """Where the result JSON of (task, seed) lives under a result folder."""
    return Path(out) / "episodes" / task / f"{int(seed):06d}.json"


def read_finished(path: Path) -> dict[str, Any] | None:
    """The finished result at ``path``, or None when it is absent or unreadable (then it is rerun)."""
    if not path.is_file():
        return None
    try:
        rec = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError):
        return None
    return rec if isinstance(rec, dict) and "tsr" in rec else None


def _pose_list(pose: Any) -> list[float] | None:
    if pose is None:
        return None
    return [float(x) for x in np.asarray(pose, dtype=np.float64).reshape(-1)]


def _px(v: Any) -> list[int] | None:
    if v is None:
        return None
    return [int(x) for x in np.asarray(v).reshape(-1)[:2]]


@dataclass
class EpisodeFrames:
    """What an episode looked like, for strips and affordance figures (not written to the JSON)."""

    pick_obs: list[Observation]
    place_obs: list[Observation | None]
    actions: list[dict[str, Any]]
    langs: list[str]
    results: list[bool]


def run_tabletop_episode(
    task: str,
    split: str,
    seed: int,
    policy: Policy,
    max_steps: int | None = None,
    keep_frames: bool = False,
    env_factory: Callable[..., Any] | None = None,
) -> tuple[dict[str, Any], EpisodeFrames | None]:
    """Run one tabletop episode to completion or its step budget; the result record (and frames)."""
    if env_factory is None:
        from lovmm.sim.env import TabletopEnv as env_factory
    t0 = time.perf_counter()
    env = env_factory(task, split=split, seed=int(seed))
    frames = EpisodeFrames([], [], [], [], []) if keep_frames else None
    steps: list[dict[str, Any]] = []
    reasons: list[str] = []
    try:
        env.reset()
        budget = int(env.max_steps if max_steps is None else min(max_steps, env.max_steps))
        while not env.done and len(steps) < budget:
            lang = env.lang
            pick_obs = env.observe("pick")
            # place_obs None = the pick workspace is also the place workspace (the agent API)
            place_obs = None if getattr(env, "same_workspace", False) else env.observe("place")
            try:
                action = policy.act(env, pick_obs, place_obs, lang)
            except PolicyStop as exc:
                reasons.append(f"step {len(steps) + 1}: {exc}")
                break
            result = env.step(action["pick_pose"], action["place_pose"])
            step = {
                "lang": lang,
                "pick_pose": _pose_list(action["pick_pose"]),
                "place_pose": _pose_list(action["place_pose"]),
                "pick_px": _px(action.get("pick_px")),
                "place_px": _px(action.get("place_px")),
                "ok": bool(result.ok),
                "reason": str(result.reason or ""),
                "tsr": float(result.tsr),
            }
            steps.append(step)
            if not result.ok:
                reasons.append(f"step {len(steps)}: {result.reason or 'failed'}")
            if frames is not None:
                frames.pick_obs.append(pick_obs)
                frames.place_obs.append(place_obs)
                frames.actions.append(action)
                frames.langs.append(lang)
                frames.results.append(bool(result.ok))
            if result.done:
                break
        tsr = float(env.tsr)
        done = bool(env.done)
        if not done:
            reasons.append(f"step budget of {budget} spent with TSR {tsr:.2f}")
    finally:
        env.close()
    record = {
        "task": task,
        "letter": task_letter(task),
        "kind": "tabletop",
        "split": split,
        "seed": int(seed),
        "tsr": tsr,
        "solved": tsr >= 1.0 - 1e-6,
        "done": done,
        "n_steps": len(steps),
        "max_steps": budget,
        "steps": steps,
        "failure_reasons": reasons,
        "wall_s": round(time.perf_counter() - t0, 3),
    }
    return record, frames


def run_episode(
    task: str,
    split: str,
    seed: int,
    policy: Policy,
    nav: str = "map",
    keep_frames: bool = False,
    max_steps: int | None = None,
) -> tuple[dict[str, Any], EpisodeFrames | None]:
    """One episode of a tabletop or an OVMM task (the kind decides which simulator runs it)."""
    if task_kind(task) == "ovmm":
        from lovmm.eval import glue

        return glue.run_ovmm_episode(task, split, seed, policy, nav=nav, keep_frames=keep_frames, max_steps=max_steps)
    return run_tabletop_episode(task, split, seed, policy, max_steps=max_steps, keep_frames=keep_frames)


def write_episode(out: str | Path, record: dict[str, Any]) -> Path:
    """Write an episode record atomically; NaNs become null so the file is strict JSON."""
    path = episode_path(out, record["task"], record["seed"])
    atomic_write_json(path, _finite(record))
    return path


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    return obj
