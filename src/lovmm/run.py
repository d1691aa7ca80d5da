"""``lovmm run``: one household instruction end to end, and the pictures of the episode.

``lovmm run "INSTRUCTION" --scene S [--checkpoint CKPT] [--out DIR] [--seed N] [--task NAME]``
parses the instruction, sets up the objects of the OVMM task it names (``--task`` to choose
one), lets ``lovmm.agent.OvmmAgent`` localise, navigate, observe and act (the trained
checkpoint's ``act``, or the simulator's oracle without ``--checkpoint``), prints each subtask
and the final TSR and writes into ``--out``:

* ``run.json``: what was run and what happened (schema below);
* ``strip.png``: the observations of every manipulation step, pick in red, place in green;
* ``map.png``: the map used, with the driven path.

``lovmm run --task NAME --seed N`` without an instruction runs the episode's own Table V
instruction (whose words match the objects the seed put down).

``run_instruction`` is the one implementation: the CLI and the quickstart call it. ``run.json`` is
the household episode record ``lovmm eval`` writes per episode (``lovmm.eval.record.HouseholdRecord``,
its keys listed there; ``max_steps`` is the step budget the episode had), plus what ran it:
``checkpoint, parser, subtasks, path, pictures, embedder, view`` and, when it came from a command
line, ``argv`` and ``command`` (paste it to run the same episode again).

``--extra-step`` (the default: the paper's protocol) takes the additional pick-and-place step
after each cross-workspace place; ``--no-extra-step`` leaves it out. ``--embedder NAME[:CKPT]``
builds the map with that pixel embedder (``semantic`` is the ground-truth segmentation);
``--view workspace-gt`` renders the observation in the workspace's ground-truth frame (oracle). A model of any ``image_shape`` that
divides the simulator's 320 x 160 observations acts on them directly (``LOVMMModule.act``
reduces them itself).
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from lovmm import geometry
from lovmm.agent import OvmmAgent, RunError, task_for_instruction
from lovmm.errors import exit_on_user_error
from lovmm.eval.labels import add_protocol_arguments
from lovmm.eval.record import RUN_FIELDS, HouseholdRecord
from lovmm.protocol import AGENT_NAV_MODES, SPLITS, VIEWS

# the keys of every run.json (``argv`` and ``command`` are added when it came from a command line)
RUN_JSON_KEYS = (*(f.name for f in fields(HouseholdRecord)), "letter", "solved", "phases", *RUN_FIELDS)
DEFAULT_OUT = "runs/ovmm-run"

# -- one instruction --------------------------------------------------------------------


def _check_resolution(model: Any) -> None:
    """Refuse, before the scene is set up, a model that cannot act on the simulator's observations.

    ``LOVMMModule.act`` takes observations at any integer multiple of its ``image_shape``; the
    simulator renders ``geometry.IMAGE_SHAPE``.
    """
    from lovmm.data.resolution import block_factor

    shape = getattr(model, "image_shape", None)
    if shape is not None:
        try:
            block_factor(geometry.IMAGE_SHAPE, shape, "the simulator's observation")
        except ValueError as exc:
            raise RunError(f"{exc}; train the model at such an image_shape") from None


def _resolve_task(agent: OvmmAgent, instruction: str | None, scene: str | None,
                  task: str | None) -> tuple[str, str, list[Any] | None]:
    """(task, scene, subtasks) of a run: the task named, or the one of ``scene`` the instruction names.

    ``subtasks`` is the instruction's parse (None without an instruction: the episode's own is parsed later).
    """
    from lovmm.lang.subtask import ParserError
    from lovmm.registry import SCENES
    from lovmm.sim.ovmm_tasks import ovmm_spec

    if scene is not None and scene not in SCENES:
        raise RunError(f"unknown scene '{scene}'; known scenes: {', '.join(SCENES.names())}")
    if instruction is None and task is None:
        raise RunError("give an instruction (or --task NAME to run that task's own instruction)")
    if task is None and scene is None:
        raise RunError("give the household scene of the instruction with --scene (`lovmm plugins scene` lists them)")
    if task is not None:  # a paper letter (A-P, Task-A) names its OVMM task
        from lovmm.task_table import BY_LETTER

        letter = task.removeprefix("Task-").removeprefix("task-").upper()
        task = BY_LETTER[letter].name if len(letter) == 1 and letter in BY_LETTER else task
    subtasks = None
    if instruction is not None:
        try:
            subtasks = agent.parse(instruction)
        except ParserError as exc:
            raise RunError(f"could not parse the instruction: {exc}") from None
    task = task or task_for_instruction(scene, subtasks)
    spec = ovmm_spec(task)
    if scene is not None and spec.scene != scene:
        raise RunError(f"task '{task}' takes place in scene '{spec.scene}', not '{scene}'")
    return task, spec.scene, subtasks


def run_instruction(
    instruction: str | None,
    scene: str | None,
    model: Any,
    out: str | os.PathLike,
    seed: int = 0,
    task: str | None = None,
    nav: str = "map",
    max_steps: int | None = None,
    split: str = "test",
    parser: str | dict = "rules",
    grid: Any = None,
    checkpoint: str | os.PathLike | None = None,
    log: Callable[[str], None] | None = print,
    argv: list[str] | None = None,
    embedder: str | None = None,
    extra_step: bool = True,
    view: str | None = None,
    manipulation: str | None = None,
) -> dict[str, Any]:
    """Run one instruction with ``OvmmAgent``; write run.json, strip.png and map.png into ``out``.

    ``model``: anything with ``act(pick_obs, place_obs, lang)`` (a loaded checkpoint), or None
    for the simulator's oracle. ``instruction=None`` runs the episode's own instruction of
    ``task``; otherwise the task is ``task`` or the one of ``scene`` the instruction names.
    ``grid``: a map of the scene built earlier (default: built now). ``checkpoint`` and
    ``argv`` are only recorded in run.json. Bad input raises ``RunError`` (one line).
    A fault inside the model's ``act`` is not caught: it is a bug, not a failed episode.
    ``embedder`` (default the agent's), ``extra_step`` and ``view`` (default the env's): see the
    module docstring; ``manipulation`` labels the model (default ``checkpoint``; ``oracle``
    without a model).
    """
    import time

    from lovmm.core.atomic import atomic_write_json
    from lovmm.eval.labels import make_labels, rooms_label
    from lovmm.eval.ovmm import make_env
    from lovmm.eval.plots import save_episode_pictures
    from lovmm.eval.record import household_record

    log = log or (lambda msg: None)
    if instruction is not None and not instruction.strip():
        raise RunError("the instruction is empty; give one such as \"pack all the red blocks on the bedroom sofa to the brown box\"")
    if int(seed) < 0:
        raise RunError(f"the seed must be a non-negative integer, got {seed}")
    if split not in SPLITS:
        raise RunError(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
    if max_steps is not None and int(max_steps) < 1:
        raise RunError(f"the step cap must be at least 1, got {max_steps}")
    if model is not None:
        _check_resolution(model)
    if view is not None and view not in VIEWS:
        raise RunError(f"unknown view '{view}'; choose one of {', '.join(VIEWS)}")
    kwargs = {} if embedder is None else {"embedder": embedder}
    agent = OvmmAgent(model=model, parser=parser, nav=nav, log=log, extra_step=extra_step, **kwargs)  # refuses an unknown nav mode
    task, scene, subtasks = _resolve_task(agent, instruction, scene, task)
    out = Path(out)
    if checkpoint is not None:
        log(f"model: {checkpoint}")
    t0 = time.perf_counter()
    with make_env(task, split, int(seed), view) as env:
        env.reset()
        instruction = instruction if instruction is not None else env.instruction
        log(f"instruction: {instruction}")
        log(f"scene: {scene}; task: {task} (seed {int(seed)})")
        log(f"robot starts at ({env.base[0]:.2f}, {env.base[1]:.2f}, yaw {np.degrees(env.base[2]):.0f} deg)")
        episode = agent.run(env, instruction, max_steps=max_steps, grid=grid if nav == "map" else None,
                            subtasks=subtasks)
        written = save_episode_pictures(episode, out, env)
        observation = str(getattr(env, "view", "workspace-gt"))
        # the evaluator's side, recorded beside what the agent did (the agent never read it)
        tsr, done, driven = float(env.tsr), bool(env.done), np.asarray(env.driven)
        tsr_planar = float(env.tsr_planar)
        budget = int(env.max_steps if max_steps is None else min(int(max_steps), env.max_steps))
        expected = len(env.spec.workspaces)
    used_embedder = agent.embedder if grid is None else grid.meta.get("embedder", agent.embedder)
    labels = make_labels(observation, used_embedder, nav, "oracle" if model is None else (manipulation or "checkpoint"),
                         rooms=rooms_label(episode.grid))
    parse = {"ok": bool(episode.parse_ok), "subtasks": [s.to_dict() for s in episode.subtasks], "expected": expected,
             "error": None}
    map_source = None if nav != "map" else ("given" if grid is not None else "built")
    record = household_record(task=task, split=split, seed=seed, scene=scene, instruction=instruction,
                              nav=nav, labels=labels, episode=episode, tsr=tsr, done=done,
                              driven=driven, budget=budget, extra_step=extra_step, parse=parse,
                              map_source=map_source, t0=t0, tsr_planar=tsr_planar)
    summary: dict[str, Any] = {
        **record.to_dict(),
        "checkpoint": None if checkpoint is None else str(checkpoint),
        "parser": parser if isinstance(parser, str) else dict(parser),
        "subtasks": [s.to_dict() for s in episode.subtasks],
        "path": np.round(episode.path, 3).tolist(),
        "pictures": {k: str(v) for k, v in written.items()},
        "embedder": labels["embedder"], "view": observation,
    }
    if argv is not None:
        summary["argv"] = list(argv)
        summary["command"] = command_line(argv)
    atomic_write_json(out / "run.json", summary)
    for name, path in written.items():
        log(f"wrote {name}: {path}")
    log(f"wrote run.json: {out / 'run.json'}")
    log("labels: " + "; ".join(f"{k} {v}" for k, v in labels.items()))
    log(f"TSR: {episode.tsr:.3f}")
    return summary


# -- the CLI ------------------------------------------------------------------------------


def command_line(argv: list[str]) -> str:
    """The shell command of a ``lovmm run`` argument list (argv without the verb)."""
    return "lovmm run " + shlex.join(argv)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lovmm run``."""
    ap = argparse.ArgumentParser(prog="lovmm run", description="Run one instruction end to end in a household scene.")
    ap.add_argument("instruction", nargs="?", default=None,
                    help='e.g. "toss the food boxes on the office room desk to the grey trash bin in the corner" '
                    "(default with --task: the episode's own instruction)")
    ap.add_argument("--scene", default=None, help="a household scene (`lovmm plugins scene`); default: the --task's")
    ap.add_argument("--checkpoint", default=None, help="a LOVMM checkpoint `lovmm fit` wrote; without it the oracle manipulates")
    ap.add_argument("--out", default=DEFAULT_OUT, help=f"output folder for run.json, strip.png and map.png ({DEFAULT_OUT})")
    ap.add_argument("--seed", type=int, default=0, help="episode seed (object layout and robot start)")
    ap.add_argument("--task", default=None,
                    help="the OVMM task whose objects to set up, a name or letter A-P (default: from the instruction)")
    ap.add_argument("--split", default="test", choices=SPLITS)
    ap.add_argument("--parser", default="rules", help="instruction parser plugin (default rules)")
    ap.add_argument("--nav", default="map", choices=AGENT_NAV_MODES, help="map: the vision-language map; gt: ground-truth poses")
    ap.add_argument("--max-steps", type=int, default=None, help="cap on manipulation steps (default: the task's budget)")
    ap.add_argument("--map", default=None, help="a map file of the scene (`lovmm map build`); default: build it now")
    add_protocol_arguments(ap)
    return ap


def run_argv(argv: list[str], log: Callable[[str], None] | None = print) -> dict[str, Any]:
    """``lovmm run`` with these arguments (without the verb): its run.json as a dict.

    Bad input raises (``RunError``, ``OvmmError``, ``RegistryError``, ``CheckpointMismatchError``,
    ``FileNotFoundError``, ``MapFileError``: one line each); ``main`` prints them.
    """
    args = build_parser().parse_args(argv)
    model = None
    if args.checkpoint:
        if not Path(args.checkpoint).is_file():
            raise RunError(f"checkpoint {args.checkpoint} does not exist; train one with `lovmm fit` or omit --checkpoint")
        from lovmm.models import load_agent

        model = load_agent(args.checkpoint)
    grid = None
    if args.map and args.nav == "map":
        from lovmm.core.grid import GridMap

        grid = GridMap.load(args.map)
        (log or print)(f"map: {args.map}")
    return run_instruction(args.instruction, args.scene, model, args.out, seed=args.seed, task=args.task, nav=args.nav,
                           max_steps=args.max_steps, split=args.split, parser=args.parser, grid=grid,
                           checkpoint=args.checkpoint, log=log, argv=list(argv), embedder=args.embedder,
                           extra_step=args.extra_step, view=args.view)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm run`` (argv without the verb)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # bad input is a LovmmError (RunError, OvmmError, RegistryError, MapFileError, ...) or a missing file
    return exit_on_user_error(run_argv, argv, "lovmm run", also=(FileNotFoundError,))


if __name__ == "__main__":
    sys.exit(main())
