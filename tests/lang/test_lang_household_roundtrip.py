"""The household tasks' instructions parse back into their workspaces and manipulation phrase.

``lovmm.sim.ovmm_tasks`` writes each OVMM task's instruction from its tabletop language goal;
the parser must undo exactly that, so the model hears in the house what it heard in training.
"""

from __future__ import annotations

import pytest
from test_lang_table_v import SLOTS

from lovmm.lang.families import FAMILIES
from lovmm.lang.rules import RulesParser

household = pytest.importorskip("lovmm.sim.ovmm_tasks")
task_table = pytest.importorskip("lovmm.task_table")


@pytest.mark.parametrize("spec", task_table.TASK_TABLE, ids=lambda s: s.letter)
def test_household_instruction_round_trips(spec) -> None:
    family = FAMILIES[spec.letter]
    assert family.task == spec.name and family.verbs == spec.verbs and family.workspaces == spec.workspaces
    goal = family.manipulation(spec.verbs[0], **SLOTS[spec.letter])  # the tabletop task's language goal
    for verb in spec.verbs:
        instruction = household.household_instruction(spec, goal, verb)
        assert instruction == family.instruction(verb, **SLOTS[spec.letter])
        subtasks = RulesParser().parse(instruction)
        assert tuple(s.workspace for s in subtasks) == family.phrases  # the places as said
        assert {s.manipulation for s in subtasks} == {family.manipulation(verb, **SLOTS[spec.letter])}
