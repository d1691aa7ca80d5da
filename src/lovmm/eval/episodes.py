"""Running evaluation episodes: policies (a checkpoint, the oracle, an untrained model) and one tabletop episode.

An episode result is one JSON file (``<out>/episodes/<task>/<seed:06d>.json``, written
atomically) with the task, seed, TSR, steps and, per step, the pick and place poses, whether
the step succeeded and why not (``pick_ok``, ``place_ok``, ``failed_phase``), the ``labels``
saying what was oracle or ground truth (``lovmm.eval.labels``) and the ``phases`` the episode
got past (``lovmm.eval.phases``). A finished file is never recomputed, so a rerun resumes.

Two outcomes are not a TSR:

- a seed whose layout the task cannot build (``TaskResetError`` from ``env.reset()``) gives a
  record with ``"status": "unbuildable"`` and ``"tsr": null``; tables and means leave it out
  (:func:`scored`), ``run.json`` lists it;
- a fault of the policy, the model or the simulator during an episode is no failed episode: it
  stops the run (``EpisodeError``, one line naming the task and seed; see ``runner.run_episode``).

OVMM episodes (the household simulator and agent) are in ``lovmm.eval.ovmm``; this module
imports nothing of the household stack.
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

from lovmm.core.atomic import atomic_write_json
from lovmm.core.observation import Observation
from lovmm.errors import LovmmError
from lovmm.eval.labels import make_labels, manipulation_label
from lovmm.eval.phases import episode_phases, step_failed_phase, step_outcome
from lovmm.eval.tasks import task_letter
from lovmm.protocol import SOLVED_TSR


class EvalError(LovmmError, ValueError):
    """Bad evaluation input (missing checkpoint, wrong architecture, unknown mode): one clear line."""


class EpisodeError(EvalError):
    """A fault of the policy, model or simulator in one episode: the run stops, naming the episode."""

    @classmethod
    def of(cls, task: str, seed: int, exc: BaseException) -> EpisodeError:
        """``episode <task> seed <n>: <Type>: <first line of the message>``."""
        text = str(exc).strip()
        msg = text.splitlines()[0] if text else "(no message)"
        return cls(f"episode {task} seed {int(seed)}: {type(exc).__name__}: {msg}")


STATUS_FINISHED = "finished"
STATUS_UNBUILDABLE = "unbuildable"


def is_unbuildable(record: dict[str, Any]) -> bool:
    """Whether an episode record is of a seed whose layout could not be built (no TSR)."""
    return record.get("status") == STATUS_UNBUILDABLE


def scored(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The records that have a TSR (unbuildable seeds left out): what means and tables count."""
    return [r for r in records if not is_unbuildable(r)]


# --- policies ------------------------------------------------------------------------------------


class Policy(Protocol):
    """Chooses a pick and a place pose for the current step."""

    name: str
    model: Any  # what the household agent calls ``act`` on (None: the simulator's oracle)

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
        from lovmm.sim.tasks.base import TaskResetError

        try:
            pick_pose, place_pose = env.oracle_act()
        except TaskResetError as exc:  # nothing left to move (or the target is hidden): the episode ends
            raise PolicyStop(f"oracle has no move: {exc}") from exc
        return {"pick_pose": np.asarray(pick_pose, dtype=np.float64), "place_pose": np.asarray(place_pose, dtype=np.float64)}


class ModelPolicy:
    """A LOVMMModule (trained or not) choosing poses with ``act``.

    The model takes the simulator's observations at any integer multiple of its ``image_shape``
    (the tiny CPU config runs at 64 x 32) and answers in the observation's frame and pixels.
    """

    def __init__(self, model: Any, name: str = "model") -> None:
        self.model = model
        self.name = name

    def act(self, env: Any, pick_obs: Observation, place_obs: Observation | None, lang: str) -> dict[str, Any]:
        import torch

        with torch.no_grad():
            return dict(self.model.act(pick_obs, place_obs, lang))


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
    from lovmm.config import ConfigError
    from lovmm.models.loading import model_from_configs

    try:
        model = model_from_configs(configs)
    except ConfigError as exc:
        raise EvalError(f"untrained:{'+'.join(configs)}: {exc}") from None
    except (TypeError, ValueError) as exc:  # a model argument of the wrong type or value
        if isinstance(exc, EvalError):
            raise
        raise EvalError(f"the model of untrained:{'+'.join(configs)} cannot be built: {type(exc).__name__}: "
                        f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''}") from None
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
    """The finished result at ``path`` (an unbuildable seed's too), or None when it is absent or
    unreadable (then it is rerun)."""
    if not path.is_file():
        return None
    try:
        rec = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError):
        return None
    return rec if isinstance(rec, dict) and "tsr" in rec and (rec["tsr"] is not None or is_unbuildable(rec)) else None


def _pose_list(pose: Any) -> list[float] | None:
    if pose is None:
        return None
    return [float(x) for x in np.asarray(pose, dtype=np.float64).reshape(-1)]


def _px(v: Any) -> list[int] | None:
    if v is None:
        return None
    return [int(x) for x in np.asarray(v).reshape(-1)[:2]]


def reset_or_reason(env: Any) -> str | None:
    """``env.reset()``; the reason when the seed's layout cannot be built (``TaskResetError``), else None.

    The one place that decides a seed is unbuildable: ``lovmm eval`` and the tests use it.
    """
    from lovmm.sim.tasks.base import TaskResetError

    try:
        env.reset()
    except TaskResetError as exc:
        return str(exc).strip().splitlines()[0] if str(exc).strip() else "TaskResetError"
    return None


def unbuildable_record(task: str, kind: str, split: str, seed: int, reason: str, wall_s: float = 0.0) -> dict[str, Any]:
    """The record of a seed whose layout could not be built: no TSR, left out of tables and means."""
    return {
        "task": task, "letter": task_letter(task), "kind": kind, "split": split, "seed": int(seed),
        "status": STATUS_UNBUILDABLE, "tsr": None, "solved": False, "done": False, "n_steps": 0, "max_steps": 0,
        "steps": [], "failure_reasons": [f"layout cannot be built: {reason}"], "wall_s": round(float(wall_s), 3),
    }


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
        unbuildable = reset_or_reason(env)
        if unbuildable is not None:
            return unbuildable_record(task, "tabletop", split, seed, unbuildable, time.perf_counter() - t0), None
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
                "kind": "pick-place",
                "pick_pose": _pose_list(action["pick_pose"]),
                "place_pose": _pose_list(action["place_pose"]),
                "pick_px": _px(action.get("pick_px")),
                "place_px": _px(action.get("place_px")),
                "ok": bool(result.ok),
                "reason": str(result.reason or ""),
                "tsr": float(result.tsr),
            }
            step["pick_ok"], step["place_ok"] = step_outcome(step)
            step["failed_phase"] = step_failed_phase(step)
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
        observation = str(getattr(env, "view", "workspace-gt"))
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
        "status": STATUS_FINISHED,
        "labels": make_labels(observation, None, "none", manipulation_label(getattr(policy, "name", None),
                                                                             getattr(policy, "model", None))),
        "tsr": tsr,
        "solved": tsr >= SOLVED_TSR,
        "done": done,
        "n_steps": len(steps),
        "max_steps": budget,
        "steps": steps,
        "failure_reasons": reasons,
        "wall_s": round(time.perf_counter() - t0, 3),
    }
    record["phases"] = episode_phases(record)
    return record, frames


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
