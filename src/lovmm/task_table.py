"""The paper's 16 tasks A-P, defined once: names, scene, workspaces, Table V wording, flags.

Each row is one task in both of its versions: the OVMM task (a household scene, registered in
``TASKS`` by ``lovmm.sim.ovmm_tasks`` under ``name`` and its ``aliases``) and its tabletop
version (``tabletop``, a ``Task`` class in ``lovmm.sim.tasks``; the paper's Table IV names).
The evaluation's task sets and result tables (``lovmm.eval.tasks``), the household simulator
and the agent read this table; it imports nothing heavy (no torch, no pybullet), so the CLIs
can list tasks without starting a simulator.

``pick_phrase``/``place_phrase``/``verbs``/``separator`` are how Table V words the household
instruction around the tabletop task's manipulation phrase (``lovmm.sim.ovmm_tasks.
household_instruction``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class OvmmTaskSpec:
    """One of the paper's tasks: its OVMM and tabletop names, scene, workspaces and wording."""

    letter: str
    name: str  # the OVMM task's registry name (the paper's spelling)
    aliases: tuple[str, ...]  # other accepted spellings of the OVMM name
    tabletop: str  # the tabletop version's registry name
    scene: str
    pick_workspace: str
    place_workspace: str | None  # None: pick and place on the same workspace
    pick_phrase: str  # inserted after the objects: "on the bedroom sofa"
    place_phrase: str  # inserted after the target: "on the bedroom chair" ("" for none)
    verbs: tuple[str, ...]  # Table V verb variants; the first is the tabletop task's own verb
    separator: str  # between the objects and the target in the manipulation phrase
    seen: bool  # a training task (A-H) or held out (I-P)
    six_dof: bool  # targets tilted out of the table plane (full SE(3) placement)

    @property
    def workspaces(self) -> tuple[str, ...]:
        """The workspaces visited, in order."""
        return (self.pick_workspace,) if self.place_workspace is None else (self.pick_workspace, self.place_workspace)

    @property
    def ovmm_names(self) -> tuple[str, ...]:
        """The OVMM name and its aliases."""
        return (self.name, *self.aliases)


def _task(letter: str, name: str, tabletop: str, scene: str, workspaces: tuple[str, str | None],
          phrases: tuple[str, str], verbs: str, *, aliases: tuple[str, ...] = (), separator: str = " to ") -> OvmmTaskSpec:
    return OvmmTaskSpec(
        letter=letter, name=name, aliases=aliases, tabletop=tabletop, scene=scene,
        pick_workspace=workspaces[0], place_workspace=workspaces[1], pick_phrase=phrases[0], place_phrase=phrases[1],
        verbs=tuple(verbs.split("/")), separator=separator, seen=letter <= "H", six_dof=name.endswith("-6dof"),
    )


_SOFA = ("bedroom sofa", None), ("on the bedroom sofa", "")
_SOFA_CHAIR = ("bedroom sofa", "bedroom chair"), ("on the bedroom sofa", "on the bedroom chair")
_CARPET_BED = ("living room carpet", "balcony bed"), ("on the living room carpet", "on the balcony bed")
_GROUND_DRAWER = ("bedroom floor", "drawer dresser"), ("on the bedroom ground", "beside the drawer dresser")
_BASKET_TABLE = ("kitchen pantry basket", "living room table"), ("from the kitchen pantry basket", "on the living room table")
_PUT_ON = " and put it on "

TASK_TABLE: tuple[OvmmTaskSpec, ...] = (
    _task("A", "bedroom-sofa-pack-boxes", "sofa-pack-boxes", "bedroom-a", *_SOFA, "pack"),
    _task("B", "bedroom-sofa-pack-google-group", "sofa-pack-google-group", "bedroom-a", *_SOFA, "pack"),
    _task("C", "bedroom-sofa-chair-pack-google-seq", "sofa-chair-pack-google-seq", "bedroom-a", *_SOFA_CHAIR, "pack"),
    _task("D", "bedroom-sofa-chair-assemble-kits", "sofa-chair-assemble-kits", "bedroom-a", *_SOFA_CHAIR, "put"),
    _task("E", "livingroom-carpet-bed-pack-shapes", "carpet-bed-pack-shapes", "living-room-a", *_CARPET_BED, "put"),
    _task("F", "livingroom-carpet-bed-put-block-in-bowl", "carpet-bed-put-block-in-bowl", "living-room-a",
          *_CARPET_BED, "put"),
    _task("G", "livingroom-carpet-bed-pack-shapes-6dof", "carpet-bed-pack-shapes-6dof", "living-room-a",
          *_CARPET_BED, "put"),
    _task("H", "livingroom-carpet-bed-put-block-in-bowl-6dof", "carpet-bed-put-block-in-bowl-6dof", "living-room-a",
          *_CARPET_BED, "put"),
    _task("I", "guestroom-bed-table-organize-bottles", "bed-table-organize-bottles", "guest-room",
          ("guest room bed", "guest room table"), ("from the bed", "on the table in the guest room"), "pack/put/pick"),
    _task("J", "laundry-bathroom-basket-pack-shoes", "basket-pack-shoes", "laundry-bathroom",
          ("laundry room floor", "bathroom sink"), ("in the laundry room", "in front of the bathroom sink"),
          "pack/put/pick"),
    _task("K", "officeroom-table-corner-tidy-food", "desk-corner-tidy-food", "office-room",
          ("office room desk", "office room corner"), ("on the office room desk", "in the corner"), "toss/put/pick",
          aliases=("officeroom-desk-corner-tidy-food",)),
    _task("L", "livingroom-carpet-corner-stack-cups", "carpet-corner-stack-cups", "living-room-b",
          ("living room carpet", "living room corner"), ("from the living room carpet", "to the living room corner"),
          "stack", separator=""),
    _task("M", "bedroom-ground-drawer-sort-toys", "ground-drawer-sort-toys", "bedroom-b", *_GROUND_DRAWER,
          "pick/pack/take"),
    _task("N", "kitchen-livingroom-basket-table-put-towels", "basket-table-put-towels", "kitchen-living-room-c",
          *_BASKET_TABLE, "take/put/pick", separator=_PUT_ON),
    _task("O", "bedroom-ground-drawer-sort-toys-6dof", "ground-drawer-sort-toys-6dof", "bedroom-b", *_GROUND_DRAWER,
          "pick/pack/take"),
    _task("P", "kitchen-livingroom-basket-table-put-towels-6dof", "basket-table-put-towels-6dof",
          "kitchen-living-room-c", *_BASKET_TABLE, "take/put/pick", separator=_PUT_ON),
)

BY_LETTER: dict[str, OvmmTaskSpec] = {t.letter: t for t in TASK_TABLE}
BY_NAME: dict[str, OvmmTaskSpec] = {n: t for t in TASK_TABLE for n in t.ovmm_names}  # OVMM names and aliases
BY_TABLETOP: dict[str, OvmmTaskSpec] = {t.tabletop: t for t in TASK_TABLE}
SEEN_LETTERS: tuple[str, ...] = tuple(t.letter for t in TASK_TABLE if t.seen)
UNSEEN_LETTERS: tuple[str, ...] = tuple(t.letter for t in TASK_TABLE if not t.seen)
