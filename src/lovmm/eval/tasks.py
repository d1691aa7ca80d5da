"""The named task sets of ``--tasks``, and which paper task (letter, kind) a task name is.

The paper's 16 tasks are the rows of ``lovmm.task_table``. The paper names each OVMM task
after its scene, its workspaces and its manipulation (``bedroom-sofa-pack-boxes``, Task-A) and
each tabletop version after the same name without the scene words (``sofa-pack-boxes``, its
Table IV). Tables are keyed by letter, so a result JSON of either version lands in the right
column.
"""

from __future__ import annotations

from lovmm.errors import LovmmError
from lovmm.task_table import BY_LETTER, SEEN_LETTERS, TASK_TABLE, UNSEEN_LETTERS, OvmmTaskSpec

__all__ = ["BY_LETTER", "NAME_INDEX", "SEEN_LETTERS", "TASK_SETS", "UNSEEN_LETTERS", "UnknownTaskError",
           "resolve_tasks", "task_kind", "task_letter"]


class UnknownTaskError(LovmmError, ValueError):
    """A task name or task-set name that is not one of the paper's tasks or the registry's."""


# The named sets of `lovmm eval --tasks`: OVMM seen (Table I), OVMM unseen (Tables II, VI),
# tabletop versions of the unseen tasks (Table IV) and of the seen (training) tasks.
TASK_SETS: dict[str, str] = {
    "seen": "the 8 seen OVMM tasks A-H (Table I)",
    "unseen": "the 8 unseen OVMM tasks I-P (Tables II and VI)",
    "tabletop": "the tabletop versions of the unseen tasks I-P (Table IV)",
    "tabletop-seen": "the tabletop versions of the seen tasks A-H (the training tasks)",
    "ovmm": "all 16 OVMM tasks",
    "all-tabletop": "all 16 tabletop tasks",
}
_SET_MEMBERS: dict[str, tuple[str, ...]] = {
    "seen": tuple(BY_LETTER[x].name for x in SEEN_LETTERS),
    "unseen": tuple(BY_LETTER[x].name for x in UNSEEN_LETTERS),
    "tabletop": tuple(BY_LETTER[x].tabletop for x in UNSEEN_LETTERS),
    "tabletop-seen": tuple(BY_LETTER[x].tabletop for x in SEEN_LETTERS),
    "ovmm": tuple(t.name for t in TASK_TABLE),
    "all-tabletop": tuple(t.tabletop for t in TASK_TABLE),
}

# every paper task name (OVMM names, their aliases, tabletop names) -> (its row, "ovmm" | "tabletop")
NAME_INDEX: dict[str, tuple[OvmmTaskSpec, str]] = {
    **{t.tabletop: (t, "tabletop") for t in TASK_TABLE},
    **{name: (t, "ovmm") for t in TASK_TABLE for name in t.ovmm_names},
}


def _registered(name: str) -> object:
    """The registered builder of ``name``; an unknown name is one line listing the choices."""
    from lovmm.registry import TASKS, RegistryError

    try:
        return TASKS.get(name)
    except RegistryError:
        raise UnknownTaskError(
            f"unknown task '{name}'; use a task set ({', '.join(TASK_SETS)}), a letter A-P, "
            f"or a registered task: {', '.join(TASKS.names())}"
        ) from None


def task_kind(name: str) -> str:
    """'ovmm' for a household task, 'tabletop' for a tabletop one.

    The paper's tasks are decided by the task table; any other registered task by its class
    (household task classes carry ``ovmm = True``, as ``lovmm.sim.ovmm_tasks.OvmmTask`` does).
    """
    if name in NAME_INDEX:
        return NAME_INDEX[name][1]
    return "ovmm" if getattr(_registered(name), "ovmm", False) is True else "tabletop"


def task_letter(name: str) -> str | None:
    """The paper's letter of a task name (OVMM or tabletop), or None for a task outside the paper."""
    hit = NAME_INDEX.get(name)
    return hit[0].letter if hit else None


def resolve_tasks(spec: str) -> list[str]:
    """Turn ``seen|unseen|tabletop|NAME,...`` (names, letters like ``A`` or ``Task-A``) into task names.

    Letters give the OVMM task; names must be registered (an alias stays as given, so its
    results keep the name the user asked for). Duplicates are dropped, order is kept.
    """
    out: list[str] = []
    for part in [p.strip() for p in spec.split(",") if p.strip()]:
        letter = part.removeprefix("Task-").removeprefix("task-")
        if part in _SET_MEMBERS:
            out += _SET_MEMBERS[part]
        elif len(letter) == 1 and letter.upper() in BY_LETTER:
            out.append(BY_LETTER[letter.upper()].name)
        else:
            _registered(part)
            out.append(part)
    if not out:
        raise UnknownTaskError(f"no task given; use a task set ({', '.join(TASK_SETS)}) or task names")
    seen: set[str] = set()
    return [t for t in out if not (t in seen or seen.add(t))]
