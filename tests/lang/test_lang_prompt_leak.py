"""No held-out task (I-P) leaks into what the openai parser sends: not its instructions in any verb
variant, not its manipulation phrases, not its workspaces in a few-shot answer.

The unseen tasks' language goals are enumerated from the tabletop tasks' own word lists (verbs,
shoe and toy kinds, containers, colours) and checked against real resets, then turned into the
household instructions exactly as the simulator writes them (``household_instruction``).
"""

from __future__ import annotations

import json
import re
from itertools import permutations

import pytest
from lang_fake_llm import FakeLLM, Reply, chat_reply

from lovmm.lang.openai_compat import FEW_SHOT, SYSTEM_PROMPT, OpenAIParser

ovmm_tasks = pytest.importorskip("lovmm.sim.ovmm_tasks")
from lovmm.sim import objects
from lovmm.sim import unseen_objects as uo
from lovmm.sim.tasks import (
    basket_pack_shoes,
    basket_table_put_towels,
    bed_table_organize_bottles,
    desk_corner_tidy_food,
    ground_drawer_sort_toys,
)
from lovmm.task_table import TASK_TABLE

UNSEEN = [spec for spec in TASK_TABLE if not spec.seen]
SEEN_WORKSPACES = {w for spec in TASK_TABLE if spec.seen for w in spec.workspaces}
COLORS = tuple(objects.COLORS)


def _goals(tabletop: str) -> set[str]:
    """Every language goal the tabletop version of an unseen task can state."""
    if tabletop == "bed-table-organize-bottles":
        return {
            f"{v} all the supplement bottles to the brown wood box"
            for v in bed_table_organize_bottles.VERBS_PACK
        }
    if tabletop == "basket-pack-shoes":
        kinds = set(basket_pack_shoes.SEEN_SHOE_KINDS) | set(uo.SHOE_KINDS)
        return {
            f"{v} the {k} to the black basket" for v in bed_table_organize_bottles.VERBS_PACK for k in kinds
        }
    if tabletop == "desk-corner-tidy-food":
        return {f"{v} the food boxes to the grey trash bin" for v in desk_corner_tidy_food.VERBS_TOSS}
    if tabletop == "carpet-corner-stack-cups":
        return {f"stack the {c} cups" for c in COLORS}
    if tabletop.startswith("ground-drawer-sort-toys"):
        kinds = set(ground_drawer_sort_toys.SEEN_TOY_KINDS) | set(uo.TOY_KINDS)
        whats = kinds | {f"{a} and the {b}" for a, b in permutations(kinds, 2)}
        containers = [n for n, _, _ in uo.STORAGE_CONTAINERS]
        return {
            f"{v} the {w} to the {c}"
            for v in ground_drawer_sort_toys.VERBS_TOYS
            for w in whats
            for c in containers
        }
    if tabletop.startswith("basket-table-put-towels"):
        return {
            f"{v} the {t} towel and put it on the {p} plate"
            for v in basket_table_put_towels.VERBS_TOWELS
            for t in COLORS
            for p in COLORS
        }
    raise AssertionError(f"no goal list for the unseen task {tabletop}")


def _unseen_phrases() -> tuple[set[str], set[str]]:
    """(every household instruction, every manipulation phrase) of the unseen tasks, all verbs."""
    instructions: set[str] = set()
    manipulations: set[str] = set()
    for spec in UNSEEN:
        for goal in _goals(spec.tabletop):
            for verb in spec.verbs:
                head, _, rest = goal.partition(" ")
                manipulations.add(f"{verb} {rest}" if head in spec.verbs else goal)
                instructions.add(ovmm_tasks.household_instruction(spec, goal, verb))
    return instructions, manipulations


def _flat(text: str) -> str:
    return " ".join(re.sub(r"[^a-z0-9]+", " ", text.lower()).split())


def test_goal_lists_cover_what_the_unseen_tasks_say() -> None:
    from lovmm.sim.env import TabletopEnv

    for tabletop in sorted({spec.tabletop for spec in UNSEEN}):
        goals = _goals(tabletop)
        for split in ("train", "val", "test"):
            for seed in range(3):
                env = TabletopEnv(tabletop, split, seed)
                try:
                    env.reset()
                    said = list(env.task.steps_lang)
                finally:
                    env.close()
                assert set(said) <= goals, (tabletop, split, seed, said)


def test_the_messages_sent_hold_no_unseen_task_instruction(fake_llm: FakeLLM) -> None:
    instructions, manipulations = _unseen_phrases()
    assert len(instructions) > 1000 and len(manipulations) > 500
    answer = {
        "subtasks": [
            {"workspace": "bedroom sofa", "manipulation": "pack all the red blocks to the brown box"}
        ]
    }
    fake_llm.script(Reply(chat_reply(json.dumps(answer))))
    parser = OpenAIParser(base_url=fake_llm.base_url, model="m", max_retries=0)
    parser.parse("pack all the red blocks on the bedroom sofa to the brown box")  # Task A: seen
    (request,) = fake_llm.requests
    sent = request["json"]["messages"]
    assert sent == parser.messages("pack all the red blocks on the bedroom sofa to the brown box")
    haystack = _flat(" | ".join(m["content"] for m in sent))
    assert _flat(SYSTEM_PROMPT) in haystack and all(_flat(text) in haystack for text, _ in FEW_SHOT)
    leaked = sorted(p for p in instructions | manipulations if _flat(p) in haystack)
    assert leaked == [], leaked[:5]


def test_a_leak_would_be_found() -> None:
    """The check above is not vacuous: Table V's Task I, K and N instructions are in the phrase sets."""
    instructions, manipulations = _unseen_phrases()
    assert (
        "pack all the supplement bottles from the bed to the brown wood box on the table in the guest room"
        in instructions
    )
    assert "toss the food boxes on the office room desk to the grey trash bin in the corner" in instructions
    assert (
        "take the red towel from the kitchen pantry basket and put it on the blue plate on the living room table"
        in instructions
    )
    assert (
        "pick the toy car to the blue plastic bin" in manipulations
        and "stack the green cups" in manipulations
    )


def test_few_shot_answers_visit_only_seen_or_invented_workspaces() -> None:
    unseen_workspaces = {w for spec in UNSEEN for w in spec.workspaces} - SEEN_WORKSPACES
    for text, answer in FEW_SHOT:
        for item in answer["subtasks"]:
            assert item["workspace"] not in unseen_workspaces, (text, item["workspace"])
