"""The paper's 16 tasks: letters, OVMM names, tabletop names, and the named task sets of ``--tasks``.

The paper names each OVMM task after its scene, its workspaces and its manipulation
(``bedroom-sofa-pack-boxes``, Task-A) and each tabletop version after the same name without the
scene words (``sofa-pack-boxes``, its Table IV). Tables are keyed by letter, so a result JSON
of either version lands in the right column.
"""

from __future__ import annotations

from dataclasses import dataclass


class UnknownTaskError(ValueError):
    """A task name or task-set name that is not one of the paper's tasks or the registry's."""


@dataclass(frozen=True)
class PaperTask:
    """One of the paper's 16 tasks: its letter, OVMM name(s) and tabletop name."""

    letter: str
    ovmm: tuple[str, ...]  # the first is the paper's spelling; the others are accepted aliases
    tabletop: str
    seen: bool

    @property
    def ovmm_name(self) -> str:
        return self.ovmm[0]


PAPER_TASKS: tuple[PaperTask, ...] = (
    PaperTask("A", ("bedroom-sofa-pack-boxes",), "sofa-pack-boxes", True),
    PaperTask("B", ("bedroom-sofa-pack-google-group",), "sofa-pack-google-group", True),
    PaperTask("C", ("bedroom-sofa-chair-pack-google-seq",), "sofa-chair-pack-google-seq", True),
    PaperTask("D", ("bedroom-sofa-chair-assemble-kits",), "sofa-chair-assemble-kits", True),
    PaperTask("E", ("livingroom-carpet-bed-pack-shapes",), "carpet-bed-pack-shapes", True),
    PaperTask("F", ("livingroom-carpet-bed-put-block-in-bowl",), "carpet-bed-put-block-in-bowl", True),
    PaperTask("G", ("livingroom-carpet-bed-pack-shapes-6dof",), "carpet-bed-pack-shapes-6dof", True),
    PaperTask(
        "H", ("livingroom-carpet-bed-put-block-in-bowl-6dof",), "carpet-bed-put-block-in-bowl-6dof", True
    ),
    PaperTask("I", ("guestroom-bed-table-organize-bottles",), "bed-table-organize-bottles", False),
    PaperTask("J", ("laundry-bathroom-basket-pack-shoes",), "basket-pack-shoes", False),
    PaperTask(
        "K",
        ("officeroom-table-corner-tidy-food", "officeroom-desk-corner-tidy-food"),
        "desk-corner-tidy-food",
        False,
    ),
    PaperTask("L", ("livingroom-carpet-corner-stack-cups",), "carpet-corner-stack-cups", False),
    PaperTask("M", ("bedroom-ground-drawer-sort-toys",), "ground-drawer-sort-toys", False),
    PaperTask(
        "N", ("kitchen-livingroom-basket-table-put-towels",), "basket-table-put-towels", False
    ),
    PaperTask("O", ("bedroom-ground-drawer-sort-toys-6dof",), "ground-drawer-sort-toys-6dof", False),
    PaperTask(
        "P", ("kitchen-livingroom-basket-table-put-towels-6dof",), "basket-table-put-towels-6dof", False
    ),
)

BY_LETTER: dict[str, PaperTask] = {t.letter: t for t in PAPER_TASKS}
SEEN_LETTERS: tuple[str, ...] = tuple(t.letter for t in PAPER_TASKS if t.seen)
UNSEEN_LETTERS: tuple[str, ...] = tuple(t.letter for t in PAPER_TASKS if not t.seen)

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


def _name_index() -> dict[str, tuple[PaperTask, str]]:
    index: dict[str, tuple[PaperTask, str]] = {}
    for t in PAPER_TASKS:
        index[t.tabletop] = (t, "tabletop")
        for name in t.ovmm:
            index[name] = (t, "ovmm")
    return index


NAME_INDEX = _name_index()


def task_kind(name: str) -> str:
    """'ovmm' for a household task, 'tabletop' for a tabletop one (paper names or the registry's class)."""
    if name in NAME_INDEX:
        return NAME_INDEX[name][1]
    try:
        from lovmm.registry import TASKS

        builder = TASKS.get(name)
    except Exception as exc:  # noqa: BLE001 - any lookup failure is an unknown task to the user
        raise UnknownTaskError(str(exc)) from None
    module = getattr(builder, "__module__", "") or ""
    return "ovmm" if "household" in module or getattr(builder, "is_ovmm", False) else "tabletop"


def task_letter(name: str) -> str | None:
    """The paper's letter of a task name (OVMM or tabletop), or None for a task outside the paper."""
    hit = NAME_INDEX.get(name)
    return hit[0].letter if hit else None


def _registered_names() -> set[str] | None:
    try:
        from lovmm.registry import TASKS

        return set(TASKS.names())
    except Exception:  # noqa: BLE001 - registry not importable yet: fall back to the paper names
        return None


def _ovmm_registered_name(task: PaperTask, registered: set[str] | None) -> str:
    if registered:
        for name in task.ovmm:
            if name in registered:
                return name
    return task.ovmm_name


def resolve_tasks(spec: str) -> list[str]:
    """Turn ``seen|unseen|tabletop|NAME,...`` (names, letters like ``A`` or ``Task-A``) into task names."""
    registered = _registered_names()
    out: list[str] = []
    for part in [p.strip() for p in spec.split(",") if p.strip()]:
        if part in TASK_SETS:
            if part == "seen":
                out += [_ovmm_registered_name(BY_LETTER[x], registered) for x in SEEN_LETTERS]
            elif part == "unseen":
                out += [_ovmm_registered_name(BY_LETTER[x], registered) for x in UNSEEN_LETTERS]
            elif part == "tabletop":
                out += [BY_LETTER[x].tabletop for x in UNSEEN_LETTERS]
            elif part == "tabletop-seen":
                out += [BY_LETTER[x].tabletop for x in SEEN_LETTERS]
            elif part == "ovmm":
                out += [_ovmm_registered_name(t, registered) for t in PAPER_TASKS]
            elif part == "all-tabletop":
                out += [t.tabletop for t in PAPER_TASKS]
            continue
        letter = part.removeprefix("Task-").removeprefix("task-")
        if len(letter) == 1 and letter.upper() in BY_LETTER:
            out.append(_ovmm_registered_name(BY_LETTER[letter.upper()], registered))
            continue
        if registered is not None and part not in registered:
            known = ", ".join(sorted(registered)) or "(none registered yet)"
            raise UnknownTaskError(
                f"unknown task '{part}'; use a task set ({', '.join(TASK_SETS)}), a letter A-P, "
                f"or a registered task: {known}"
            )
        if registered is None and part not in NAME_INDEX:
            raise UnknownTaskError(
                f"unknown task '{part}'; use a task set ({', '.join(TASK_SETS)}), a letter A-P, "
                f"or one of the paper's task names: {', '.join(sorted(NAME_INDEX))}"
            )
        out.append(part)
    if not out:
        raise UnknownTaskError(f"no task given; use a task set ({', '.join(TASK_SETS)}) or task names")
    seen: set[str] = set()
    return [t for t in out if not (t in seen or seen.add(t))]
