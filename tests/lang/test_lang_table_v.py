"""Every Table V family (A-P) with each of its verb variants parses exactly (rules parser).

The workspace is each place phrase as the instruction says it ("the bed", "the table in the guest
room"), not the benchmark's workspace name; the manipulation phrase is the tabletop task's language
goal, word for word (what the demos recorded and the model was trained on).
"""

from __future__ import annotations

import pytest

from lovmm.lang.families import FAMILIES
from lovmm.lang.rules import RulesParser

SOFA, CHAIR = "the bedroom sofa", "the bedroom chair"
CARPET, BALCONY = "the living room carpet", "the balcony bed"

# (task, instruction, [(workspace, manipulation), ...]) written out by hand from Table V.
TABLE_V: list[tuple[str, str, list[tuple[str, str]]]] = [
    (
        "A",
        "pack all the red blocks on the bedroom sofa to the brown box",
        [(SOFA, "pack all the red blocks to the brown box")],
    ),
    (
        "A",
        "pack all the yellow blocks on the bedroom sofa to the brown box",
        [(SOFA, "pack all the yellow blocks to the brown box")],
    ),
    (
        "B",
        "pack all the rubber duck objects on the bedroom sofa to the brown box",
        [(SOFA, "pack all the rubber duck objects to the brown box")],
    ),
    (
        "B",
        "pack all the android toy objects on the bedroom sofa to the brown box",
        [(SOFA, "pack all the android toy objects to the brown box")],
    ),
    (
        "C",
        "pack the rubber duck on the bedroom sofa to the brown box on the bedroom chair",
        [(SOFA, "pack the rubber duck to the brown box"), (CHAIR, "pack the rubber duck to the brown box")],
    ),
    (
        "C",
        "pack the mug on the bedroom sofa to the brown box on the bedroom chair",
        [(SOFA, "pack the mug to the brown box"), (CHAIR, "pack the mug to the brown box")],
    ),
    (
        "D",
        "put the red star on the bedroom sofa to the star hole on the bedroom chair",
        [(SOFA, "put the red star to the star hole"), (CHAIR, "put the red star to the star hole")],
    ),
    (
        "D",
        "put the green letter r shape on the bedroom sofa to the letter r shape hole on the bedroom chair",
        [
            (SOFA, "put the green letter r shape to the letter r shape hole"),
            (CHAIR, "put the green letter r shape to the letter r shape hole"),
        ],
    ),
    (
        "E",
        "put the pentagon on the living room carpet to the brown box on the balcony bed",
        [(CARPET, "put the pentagon to the brown box"), (BALCONY, "put the pentagon to the brown box")],
    ),
    (
        "F",
        "put the red blocks on the living room carpet to the blue bowl on the balcony bed",
        [(CARPET, "put the red blocks to the blue bowl"), (BALCONY, "put the red blocks to the blue bowl")],
    ),
    (
        "G",
        "put the heart on the living room carpet to the brown box on the balcony bed",
        [(CARPET, "put the heart to the brown box"), (BALCONY, "put the heart to the brown box")],
    ),
    (
        "H",
        "put the green blocks on the living room carpet to the yellow bowl on the balcony bed",
        [
            (CARPET, "put the green blocks to the yellow bowl"),
            (BALCONY, "put the green blocks to the yellow bowl"),
        ],
    ),
    *[
        (
            "I",
            f"{v} all the supplement bottles from the bed to the brown wood box on the table in the guest room",
            [
                ("the bed", f"{v} all the supplement bottles to the brown wood box"),
                ("the table in the guest room", f"{v} all the supplement bottles to the brown wood box"),
            ],
        )
        for v in ("pack", "put", "pick")
    ],
    *[
        (
            "J",
            f"{v} the {shoes} in the laundry room to the black basket in front of the bathroom sink",
            [
                ("the laundry room", f"{v} the {shoes} to the black basket"),
                ("in front of the bathroom sink", f"{v} the {shoes} to the black basket"),
            ],
        )
        for v, shoes in (("pack", "boots"), ("put", "sneakers"), ("pick", "sandals"))
    ],
    *[
        (
            "K",
            f"{v} the food boxes on the office room desk to the grey trash bin in the corner",
            [
                ("the office room desk", f"{v} the food boxes to the grey trash bin"),
                ("the corner", f"{v} the food boxes to the grey trash bin"),
            ],
        )
        for v in ("toss", "put", "pick")
    ],
    (
        "L",
        "stack the green cups from the living room carpet to the living room corner",
        [(CARPET, "stack the green cups"), ("the living room corner", "stack the green cups")],
    ),
    (
        "L",
        "stack the red plant cups from the living room carpet to the living room corner",
        [(CARPET, "stack the red plant cups"), ("the living room corner", "stack the red plant cups")],
    ),
    *[
        (
            task,
            f"{v} the {toy} on the bedroom ground to the {box} beside the drawer dresser",
            [
                ("the bedroom ground", f"{v} the {toy} to the {box}"),
                ("beside the drawer dresser", f"{v} the {toy} to the {box}"),
            ],
        )
        for task, (v, toy, box) in [
            ("M", ("pick", "toy car", "blue basket")),
            ("M", ("pack", "teddy bear", "wooden crate")),
            ("M", ("take", "toy dinosaur", "pink bin")),
            ("O", ("pick", "toy train", "green box")),
            ("O", ("pack", "plush rabbit", "blue basket")),
            ("O", ("take", "rubber ball", "wooden crate")),
        ]
    ],
    *[
        (
            task,
            f"{v} the {towel} from the kitchen pantry basket and put it on the {plate} on the living room table",
            [
                ("the kitchen pantry basket", f"{v} the {towel} and put it on the {plate}"),
                ("the living room table", f"{v} the {towel} and put it on the {plate}"),
            ],
        )
        for task, (v, towel, plate) in [
            ("N", ("take", "red towel", "blue plate")),
            ("N", ("put", "yellow towel", "green plate")),
            ("N", ("pick", "white towel", "black plate")),
            ("P", ("take", "blue towel", "red plate")),
            ("P", ("put", "green towel", "white plate")),
            ("P", ("pick", "orange towel", "yellow plate")),
        ]
    ],
]


def test_every_family_and_verb_variant_is_listed() -> None:
    listed = {(task, instr.split()[0]) for task, instr, _ in TABLE_V}
    wanted = {(f.letter, v) for f in FAMILIES.values() for v in f.verbs}
    assert wanted <= listed, sorted(wanted - listed)


@pytest.mark.parametrize(
    "task,instruction,expected",
    TABLE_V,
    ids=[f"{t}-{i.split()[0]}-{k}" for k, (t, i, _) in enumerate(TABLE_V)],
)
def test_table_v_instruction_parses_exactly(
    task: str, instruction: str, expected: list[tuple[str, str]]
) -> None:
    got = [(s.workspace, s.manipulation) for s in RulesParser().parse(instruction)]
    assert got == expected


def test_cross_workspace_roles_are_pick_then_place() -> None:
    subtasks = RulesParser().parse("pack the mug on the bedroom sofa into the brown box on the bedroom chair")
    assert [s.role for s in subtasks] == ["pick", "place"]
    assert [s.to_dict() for s in subtasks] == [
        {"workspace": "the bedroom sofa", "manipulation": "pack the mug into the brown box"},
        {"workspace": "the bedroom chair", "manipulation": "pack the mug into the brown box"},
    ]
    assert (
        subtasks[0].verb == "pack"
        and subtasks[0].objects == "the mug"
        and subtasks[0].target == "the brown box"
    )
    (single,) = RulesParser().parse("pack all the red blocks on the bedroom sofa to the brown box")
    assert single.role == "pick-place"


SLOTS = {
    "A": {"objects": "blue blocks"},
    "B": {"objects": "hammer objects"},
    "C": {"objects": "rubber duck"},
    "D": {"objects": "red star", "target": "star"},
    "E": {"objects": "pentagon"},
    "F": {"objects": "red blocks", "target": "blue bowl"},
    "G": {"objects": "heart"},
    "H": {"objects": "green blocks", "target": "yellow bowl"},
    "I": {},
    "J": {"objects": "boots"},
    "K": {},
    "L": {"objects": "green cups"},
    "M": {"objects": "toy car", "target": "blue basket"},
    "N": {"objects": "red towel", "target": "blue plate"},
    "O": {"objects": "toy car", "target": "blue basket"},
    "P": {"objects": "red towel", "target": "blue plate"},
}


@pytest.mark.parametrize("letter", sorted(FAMILIES))
def test_family_templates_parse_to_their_workspaces_and_manipulation(letter: str) -> None:
    fam = FAMILIES[letter]
    for verb in fam.verbs:
        text = fam.instruction(verb, **SLOTS[letter])
        got = RulesParser().parse(text)
        assert tuple(s.workspace for s in got) == fam.phrases, text
        assert {s.manipulation for s in got} == {fam.manipulation(verb, **SLOTS[letter])}, text


def test_family_rejects_a_verb_it_does_not_use() -> None:
    with pytest.raises(ValueError, match="Task-L uses the verbs stack"):
        FAMILIES["L"].instruction("toss", objects="green cups")
