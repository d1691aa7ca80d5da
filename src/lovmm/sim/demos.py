"""Tabletop oracle demonstrations: ``split_seed``, ``resolve_task``, ``run_episode``, ``generate_episode``.

``generate_episode(task, split, seed)`` runs the tabletop task's oracle (the robot at each
workspace's canonical standing pose, no navigation) and returns its steps and meta when it
succeeds; ``split_seed`` gives the seeds of a split (they never repeat across splits). The
``lovmm demos`` verb, which writes them (and household demonstrations) to disk, is
``lovmm.demos.make``.
"""

from __future__ import annotations

from typing import Any

from lovmm.core.observation import Step
from lovmm.errors import LovmmError
from lovmm.protocol import SOLVED_TSR, SPLITS

KINDS = ("tabletop", "household")
_SPLIT_OFFSET = {"train": 0, "val": 1, "test": 2}


class DemoError(LovmmError, ValueError):
    """Bad arguments or an unusable demo folder."""


def split_seed(split: str, i: int) -> int:
    """The seed of the ``i``-th episode of a split; seeds never repeat across splits."""
    if split not in _SPLIT_OFFSET:
        raise DemoError(f"unknown split '{split}'; choose one of {', '.join(SPLITS)}")
    if int(i) < 0:
        raise DemoError(f"episode index must be >= 0; got {i}")
    return 3 * int(i) + _SPLIT_OFFSET[split]


def resolve_task(name: str) -> tuple[str, str]:
    """(``"tabletop"``, name) for a tabletop task; (``"household"``, OVMM name) for an OVMM task,
    an alias or a letter A-P; anything else raises ``DemoError`` listing both kinds."""
    from lovmm.sim.env import tabletop_task_names
    from lovmm.task_table import BY_LETTER, BY_NAME

    if name in BY_NAME:
        return "household", BY_NAME[name].name
    if len(name) == 1 and name.upper() in BY_LETTER:
        return "household", BY_LETTER[name.upper()].name
    known = tabletop_task_names()
    if name in known:
        return "tabletop", name
    raise DemoError(f"unknown task '{name}'; tabletop tasks: {', '.join(known)}; OVMM tasks: letters A-P or "
                    f"{', '.join(sorted({s.name for s in BY_NAME.values()}))}")


def run_episode(task: str, split: str, seed: int, renderer: str | None = None,
                view: str = "robot") -> tuple[list[Step], dict[str, Any]]:
    """Roll out the oracle for (task, split, seed); returns the steps and meta whatever the outcome."""
    from lovmm.core.observation import Observation
    from lovmm.sim.env import TabletopEnv
    from lovmm.sim.tasks.base import TaskResetError

    env = TabletopEnv(task, split, seed, renderer=renderer, view=view)
    steps: list[Step] = []
    failure = ""
    try:
        try:
            env.reset()
        except TaskResetError as exc:
            return [], {"task": task, "split": split, "seed": int(seed), "tsr": 0.0, "lang": "", "kind": "tabletop",
                        "view": view, "failure": str(exc)}
        lang0 = env.lang
        while not env.done:
            pick_obs = env.observe("pick")
            place_obs = pick_obs if env.same_workspace else env.observe("place")
            lang = env.lang
            try:
                pick_pose, place_pose = env.oracle_act()
            except TaskResetError as exc:
                failure = str(exc)
                break
            steps.append(Step(
                Observation(pick_obs.color.copy(), pick_obs.height.copy(), pick_obs.bounds.copy()),
                Observation(place_obs.color.copy(), place_obs.height.copy(), place_obs.bounds.copy()),
                pick_pose, place_pose, lang,
            ))
            res = env.step(pick_pose, place_pose)
            if not res.ok:
                failure = res.reason
                break
        meta = {"task": task, "split": split, "seed": int(seed), "tsr": float(env.tsr), "lang": lang0,
                "kind": "tabletop", "view": view, "scene": env.spec.scene}
        if failure:
            meta["failure"] = failure
        return steps, meta
    finally:
        env.close()


def generate_episode(task: str, split: str, seed: int) -> tuple[list[Step], dict[str, Any]] | None:
    """The oracle episode of (task, split, seed), or None when the oracle did not succeed."""
    steps, meta = run_episode(task, split, seed)
    if not steps or meta["tsr"] < SOLVED_TSR:
        return None
    return steps, meta
