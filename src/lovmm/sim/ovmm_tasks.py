"""The 16 OVMM tasks A-P in the task registry, and their household instructions.

An OVMM task is a household scene (``lovmm.sim.scenes``) plus a tabletop task (``TASKS``)
built onto the frames of the scene's workspaces, plus the household instruction of the paper's
Table V (with its verb variants). The tasks themselves are rows of ``lovmm.task_table``; this
module registers one class per row in ``TASKS`` under the paper's names
(``bedroom-sofa-pack-boxes`` ...) and their aliases, so the registry lists them next to the
tabletop tasks. Every OVMM class has ``ovmm = True`` and ``spec`` (its table row).

``lovmm.sim.household_env.OvmmEnv`` runs an episode of one; ``lovmm.demos.oracle``
solves it with ground-truth navigation; ``lovmm.demos.household`` writes demonstrations.
"""

from __future__ import annotations

from typing import ClassVar

from lovmm.errors import LovmmError
from lovmm.registry import TASKS, RegistryError
from lovmm.sim.tasks.base import Task
from lovmm.task_table import BY_NAME, TASK_TABLE, OvmmTaskSpec


class OvmmError(LovmmError, ValueError):
    """An OVMM task, scene or action that cannot be used (one line saying what was wrong)."""


def household_instruction(spec: OvmmTaskSpec, manipulation: str, verb: str | None = None) -> str:
    """The Table V instruction of a manipulation phrase: workspace phrases inserted, verb swapped.

    "pack all the red blocks to the brown box" -> "pack all the red blocks on the bedroom sofa to
    the brown box"; with ``verb="put"`` the leading verb is replaced.
    """
    text = " ".join(manipulation.split())
    if verb and text.split(" ", 1)[0] in spec.verbs and verb != text.split(" ", 1)[0]:
        text = verb + " " + text.split(" ", 1)[1] if " " in text else verb
    if spec.separator and spec.separator in text:
        head, tail = text.split(spec.separator, 1)
        parts = [head, spec.pick_phrase, spec.separator.strip(), tail, spec.place_phrase]
    else:
        parts = [text, spec.pick_phrase, spec.place_phrase]
    return " ".join(s for s in parts if s)


class OvmmTask:
    """A registered OVMM task: ``TASKS.build(name)`` gives one, ``.spec`` says what it is made of."""

    ovmm: ClassVar[bool] = True
    spec: ClassVar[OvmmTaskSpec]

    def __init__(self) -> None:
        try:
            self.tabletop: Task = TASKS.build(self.spec.tabletop)
        except RegistryError:
            raise OvmmError(
                f"OVMM task '{self.spec.name}' needs the tabletop task '{self.spec.tabletop}', which is not "
                f"registered; registered tasks: {', '.join(n for n in TASKS.names() if n not in BY_NAME)}"
            ) from None


def _register_all() -> None:
    for spec in TASK_TABLE:
        doc = (f"Task-{spec.letter} (OVMM, {spec.scene}: {' -> '.join(spec.workspaces)}): {spec.tabletop}; "
               f"verbs {'/'.join(spec.verbs)}.")
        cls = type(f"OvmmTask{spec.letter}", (OvmmTask,), {"spec": spec, "__doc__": doc,
                                                              "__module__": __name__})
        TASKS.add(spec.name, cls)
        for alias in spec.aliases:
            TASKS.add_alias(alias, spec.name)


_register_all()


def ovmm_spec(name: str) -> OvmmTaskSpec:
    """The spec of an OVMM task by its registry name or an alias (one clear line for an unknown name)."""
    if name not in BY_NAME:
        raise OvmmError(f"unknown OVMM task '{name}'; OVMM tasks: {', '.join(t.name for t in TASK_TABLE)}")
    return BY_NAME[name]


def is_ovmm_task(name: str) -> bool:
    """Whether ``name`` is one of the 16 OVMM tasks (or an alias of one)."""
    return name in BY_NAME
