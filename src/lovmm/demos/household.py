"""Household demonstrations (the paper's D_i): one OVMM episode solved by the oracle, with its record.

``household_episode(task, split, seed, grid)`` resets the OVMM episode (the robot at a random
start), navigates with the map ``grid`` (``scene_map``) to each workspace and records the oracle's
pick/place steps with the observations the robot took where it stopped (its own view, unless
``view="workspace-gt"``). ``nav="gt"`` drives to the canonical standing poses instead (an oracle
navigation, labelled so). The steps are in the tabletop npz format (``DemoDataModule`` reads
both); ``meta`` carries the D_i record (``meta["ovmm"]``: per subtask the instruction, workspace
phrase, navigation target and step) and the labels ``view``, ``nav`` and ``embedder``.
``lovmm demos --task <OVMM name | letter A-P>`` (``lovmm.demos.make``) writes them to disk.
"""

from __future__ import annotations

from typing import Any

from lovmm.core.observation import Step
from lovmm.demos.oracle import path_length, run_oracle, run_oracle_with_map
from lovmm.protocol import AGENT_NAV_MODES, SOLVED_TSR
from lovmm.sim.household_env import OvmmEnv
from lovmm.sim.tasks.base import TaskResetError


def default_embedder() -> Any:
    """The map embedder the OVMM agent uses by default (what demos and evaluation share)."""
    from lovmm.agent import OvmmAgent

    return OvmmAgent().embedder


def embedder_label(embedder: Any) -> str:
    """A short printable name of a map-embedder spec (a name, ``name:checkpoint`` or a config dict)."""
    if isinstance(embedder, dict):
        name = str(embedder.get("name", "custom"))
        extra = {k: v for k, v in embedder.items() if k != "name"}
        return name + (f" {extra}" if extra else "")
    return str(embedder)


def scene_map(scene: str, embedder: Any = None, cell_size: float = 0.05) -> Any:
    """The vision-language map of a household scene as it is furnished (no task objects, seed 0 looks)."""
    from lovmm.mapping.builder import build_map
    from lovmm.registry import SCENES
    from lovmm.sim.world import World

    with World() as world:
        layout = SCENES.build(scene).load(world.cid)
        return build_map(layout, cell_size=cell_size, embedder=default_embedder() if embedder is None else embedder,
                         scene_name=scene)


def household_episode(task: str, split: str, seed: int, grid: Any = None, embedder: Any = None, nav: str = "map",
                      view: str = "robot", renderer: str | None = None) -> tuple[list[Step], dict[str, Any]]:
    """The oracle's OVMM episode of (task, split, seed); returns the steps and meta whatever the outcome.

    ``nav="map"`` needs ``grid``, the map of the task's scene (built with ``embedder``, the
    agent's default when None); a failed episode has ``meta["failure"]``.
    """
    if nav not in AGENT_NAV_MODES:
        raise ValueError(f"unknown navigation '{nav}'; choose map or gt (ground-truth standing poses)")
    if nav == "map" and grid is None:
        raise ValueError("nav='map' needs the scene's map (lovmm.demos.household.scene_map)")
    embedder = default_embedder() if embedder is None else embedder
    with OvmmEnv(task, split, seed, renderer=renderer, view=view) as env:
        meta: dict[str, Any] = {"task": env.spec.name, "split": split, "seed": int(seed), "tsr": 0.0, "lang": "",
                                "kind": "household", "scene": env.spec.scene, "view": view, "nav": nav,
                                "embedder": embedder_label(embedder) if nav == "map" else None}
        try:
            env.reset()
        except TaskResetError as exc:
            return [], {**meta, "failure": str(exc)}
        meta["instruction"], meta["start"] = env.instruction, [float(v) for v in env.start]
        episode = run_oracle(env) if nav == "gt" else run_oracle_with_map(env, grid, embedder)
        meta.update(tsr=float(episode.tsr), ovmm=episode.record, localized=bool(episode.localized),
                    path_length_m=round(path_length(episode.path), 3))
    if episode.steps:
        meta["lang"] = episode.steps[0].lang
    if episode.tsr < SOLVED_TSR:
        meta["failure"] = "; ".join(episode.failures[:2]) or f"tsr {episode.tsr:.3f}"
    return episode.steps, meta


def generate_ovmm_episode(task: str, split: str, seed: int, grid: Any = None, embedder: Any = None,
                          nav: str = "gt") -> tuple[list[Step], dict[str, Any]] | None:
    """A successful oracle demonstration of an OVMM task, or None when the oracle failed."""
    steps, meta = household_episode(task, split, seed, grid=grid, embedder=embedder, nav=nav)
    return (steps, meta) if steps and meta["tsr"] >= SOLVED_TSR else None
