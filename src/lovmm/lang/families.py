"""The paper's 16 OVMM instruction families (appendix Table V) as data.

Each family has the paper's task name, its verb variants, the instruction template and the
manipulation phrase (the tabletop task's language goal: the instruction without its workspace
phrases), the workspaces it visits (the scenes' names: benchmark data, which the parsers never
read) and the place phrases the instruction says for them (what a parser gives: "the bed", "the
table in the guest room"; the map decides which workspace each means). Templates take
``{verb}``, ``{objects}`` and, where the container varies, ``{target}``::

    >>> FAMILIES["C"].instruction("pack", objects="rubber duck")
    'pack the rubber duck on the bedroom sofa to the brown box on the bedroom chair'
    >>> FAMILIES["C"].manipulation("pack", objects="rubber duck")
    'pack the rubber duck to the brown box'
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class InstructionFamily:
    """One Table V row: task letter and name, verbs, templates and the workspaces visited."""

    letter: str
    task: str
    verbs: tuple[str, ...]
    template: str
    manipulation_template: str
    workspaces: tuple[str, ...]
    phrases: tuple[str, ...]  # the place phrase the template says for each workspace, as a parser gives it

    def instruction(self, verb: str | None = None, **slots: str) -> str:
        """The household instruction with ``verb`` (default: the first variant) and the slots filled."""
        return self.template.format(verb=self._verb(verb), **slots)

    def manipulation(self, verb: str | None = None, **slots: str) -> str:
        """The manipulation phrase (the tabletop language goal) for the same verb and slots."""
        return self.manipulation_template.format(verb=self._verb(verb), **slots)

    def _verb(self, verb: str | None) -> str:
        if verb is None:
            return self.verbs[0]
        if verb not in self.verbs:
            raise ValueError(f"Task-{self.letter} uses the verbs {', '.join(self.verbs)}, not {verb!r}")
        return verb


def _family(
    letter: str, task: str, verbs: str, template: str, manipulation: str, *workspaces: str
) -> InstructionFamily:
    return InstructionFamily(
        letter, task, tuple(verbs.split("/")), template, manipulation, tuple(workspaces), PHRASES[letter]
    )


# What each template says for its workspaces, in order (the place phrase without its preposition).
PHRASES: dict[str, tuple[str, ...]] = {
    **dict.fromkeys("AB", ("the bedroom sofa",)),
    **dict.fromkeys("CD", ("the bedroom sofa", "the bedroom chair")),
    **dict.fromkeys("EFGH", ("the living room carpet", "the balcony bed")),
    "I": ("the bed", "the table in the guest room"),
    "J": ("the laundry room", "in front of the bathroom sink"),
    "K": ("the office room desk", "the corner"),
    "L": ("the living room carpet", "the living room corner"),
    **dict.fromkeys("MO", ("the bedroom ground", "beside the drawer dresser")),
    **dict.fromkeys("NP", ("the kitchen pantry basket", "the living room table")),
}


_SOFA_BOX = (
    "{verb} all the {objects} on the bedroom sofa to the brown box",
    "{verb} all the {objects} to the brown box",
)
_CARPET_BOX = (
    "{verb} the {objects} on the living room carpet to the brown box on the balcony bed",
    "{verb} the {objects} to the brown box",
)
_CARPET_BOWL = (
    "{verb} the {objects} on the living room carpet to the {target} on the balcony bed",
    "{verb} the {objects} to the {target}",
)
_GROUND_DRAWER = (
    "{verb} the {objects} on the bedroom ground to the {target} beside the drawer dresser",
    "{verb} the {objects} to the {target}",
)
_BASKET_TABLE = (
    "{verb} the {objects} from the kitchen pantry basket and put it on the {target} on the living room table",
    "{verb} the {objects} and put it on the {target}",
)

FAMILIES: dict[str, InstructionFamily] = {
    f.letter: f
    for f in (
        _family("A", "bedroom-sofa-pack-boxes", "pack", *_SOFA_BOX, "bedroom sofa"),
        _family("B", "bedroom-sofa-pack-google-group", "pack", *_SOFA_BOX, "bedroom sofa"),
        _family(
            "C",
            "bedroom-sofa-chair-pack-google-seq",
            "pack",
            "{verb} the {objects} on the bedroom sofa to the brown box on the bedroom chair",
            "{verb} the {objects} to the brown box",
            "bedroom sofa",
            "bedroom chair",
        ),
        _family(
            "D",
            "bedroom-sofa-chair-assemble-kits",
            "put",
            "{verb} the {objects} on the bedroom sofa to the {target} hole on the bedroom chair",
            "{verb} the {objects} to the {target} hole",
            "bedroom sofa",
            "bedroom chair",
        ),
        _family(
            "E", "livingroom-carpet-bed-pack-shapes", "put", *_CARPET_BOX, "living room carpet", "balcony bed"
        ),
        _family(
            "F",
            "livingroom-carpet-bed-put-block-in-bowl",
            "put",
            *_CARPET_BOWL,
            "living room carpet",
            "balcony bed",
        ),
        _family(
            "G",
            "livingroom-carpet-bed-pack-shapes-6dof",
            "put",
            *_CARPET_BOX,
            "living room carpet",
            "balcony bed",
        ),
        _family(
            "H",
            "livingroom-carpet-bed-put-block-in-bowl-6dof",
            "put",
            *_CARPET_BOWL,
            "living room carpet",
            "balcony bed",
        ),
        _family(
            "I",
            "guestroom-bed-table-organize-bottles",
            "pack/put/pick",
            "{verb} all the supplement bottles from the bed to the brown wood box on the table in the guest room",
            "{verb} all the supplement bottles to the brown wood box",
            "guest room bed",
            "guest room table",
        ),
        _family(
            "J",
            "laundry-bathroom-basket-pack-shoes",
            "pack/put/pick",
            "{verb} the {objects} in the laundry room to the black basket in front of the bathroom sink",
            "{verb} the {objects} to the black basket",
            "laundry room floor",
            "bathroom sink",
        ),
        _family(
            "K",
            "officeroom-table-corner-tidy-food",
            "toss/put/pick",
            "{verb} the food boxes on the office room desk to the grey trash bin in the corner",
            "{verb} the food boxes to the grey trash bin",
            "office room desk",
            "office room corner",
        ),
        _family(
            "L",
            "livingroom-carpet-corner-stack-cups",
            "stack",
            "{verb} the {objects} from the living room carpet to the living room corner",
            "{verb} the {objects}",
            "living room carpet",
            "living room corner",
        ),
        _family(
            "M",
            "bedroom-ground-drawer-sort-toys",
            "pick/pack/take",
            *_GROUND_DRAWER,
            "bedroom floor",
            "drawer dresser",
        ),
        _family(
            "N",
            "kitchen-livingroom-basket-table-put-towels",
            "take/put/pick",
            *_BASKET_TABLE,
            "kitchen pantry basket",
            "living room table",
        ),
        _family(
            "O",
            "bedroom-ground-drawer-sort-toys-6dof",
            "pick/pack/take",
            *_GROUND_DRAWER,
            "bedroom floor",
            "drawer dresser",
        ),
        _family(
            "P",
            "kitchen-livingroom-basket-table-put-towels-6dof",
            "take/put/pick",
            *_BASKET_TABLE,
            "kitchen pantry basket",
            "living room table",
        ),
    )
}

TASK_FAMILIES: dict[str, InstructionFamily] = {f.task: f for f in FAMILIES.values()}
