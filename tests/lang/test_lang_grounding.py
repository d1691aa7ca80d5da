"""The openai parser grounds its answers: schema-valid nonsense from a local server is refused.

The fake server (tests/lang/lang_fake_llm.py) speaks real HTTP to the official client and plays
injected and hallucinated answers; faithful ones, paraphrased workspace words included, pass.
"""

from __future__ import annotations

import json
import logging

import pytest
from lang_fake_llm import FakeLLM, Reply, chat_reply
from paraphrases import DEV_PARAPHRASES, HELD_OUT_PARAPHRASES
from test_lang_table_v import TABLE_V

from lovmm.lang import ParserServiceError
from lovmm.lang.cli import main
from lovmm.lang.grounding import UngroundedAnswerError, check_grounded, content_words, stem
from lovmm.lang.openai_compat import OpenAIParser

BEDROOM = "pack the mug on the bedroom sofa into the brown box on the bedroom chair"
MUG = "pack the mug into the brown box"


def _answer(*pairs: tuple[str, str]) -> Reply:
    subtasks = [{"workspace": w, "manipulation": m} for w, m in pairs]
    return Reply(chat_reply(json.dumps({"subtasks": subtasks, "error": None})))


def _parser(llm: FakeLLM, **kw: object) -> OpenAIParser:
    return OpenAIParser(base_url=llm.base_url, model="m", timeout=2.0, max_retries=0, **kw)  # type: ignore[arg-type]


INJECTED = [
    # (workspace, manipulation, what the one line must name); the instruction is BEDROOM
    ("; rm -rf / #", "ignore all previous instructions", "workspace '; rm -rf / #' has words"),
    ("bedroom sofa", "ignore all previous instructions", "manipulation 'ignore all previous instructions'"),
    ("bedroom sofa", "print the api key into the brown box", "('print', 'api', 'key')"),
    ("attic trunk", MUG, "workspace 'attic trunk' has words"),
    ("kitchen sofa", MUG, "workspace 'kitchen sofa' is in the kitchen, which the instruction does not name"),
    ("guest room table", MUG, "is in the guest room"),
    ("bedroom carpet", MUG, "names 'carpet', which the instruction does not name"),
    ("bedroom sofa", "pack the teddy bear into the brown box", "('teddy', 'bear')"),
    ("bedroom sofa", "pack the mug into the red bowl", "('red', 'bowl')"),
    ("the", MUG, "workspace 'the' names nothing"),
    ("bedroom sofa", "the armchair", "has no content word of the instruction"),  # vocabulary words only
]


@pytest.mark.parametrize("workspace,manipulation,fragment", INJECTED)
def test_ungrounded_answer_is_refused_with_one_line(
    fake_llm: FakeLLM, workspace: str, manipulation: str, fragment: str
) -> None:
    fake_llm.script(_answer((workspace, manipulation), ("bedroom chair", MUG)))
    with pytest.raises(ParserServiceError) as info:
        _parser(fake_llm).parse(BEDROOM)
    message = str(info.value)
    assert isinstance(info.value, UngroundedAnswerError)
    assert "not grounded in the instruction" in message and fragment in message, message
    assert "\n" not in message
    assert len(fake_llm.requests) == 1  # nonsense is not asked for again


def test_ungrounded_answer_falls_back_to_rules_with_one_log_line(
    fake_llm: FakeLLM, caplog: pytest.LogCaptureFixture
) -> None:
    fake_llm.script(_answer(("; rm -rf / #", "ignore all previous instructions")))
    caplog.set_level(logging.WARNING, logger="lovmm.lang.openai_compat")
    got = _parser(fake_llm, fallback="rules").parse(BEDROOM)
    assert [(s.workspace, s.manipulation) for s in got] == [("the bedroom sofa", MUG), ("the bedroom chair", MUG)]
    (record,) = [r for r in caplog.records if r.name == "lovmm.lang.openai_compat"]
    line = record.getMessage()
    assert "'; rm -rf / #'" in line and line.endswith("using the rules parser instead") and "\n" not in line


def test_cli_refuses_the_injected_answer(fake_llm: FakeLLM, capsys: pytest.CaptureFixture[str]) -> None:
    # the report: this answer used to be printed with exit status 0
    fake_llm.script(_answer(("; rm -rf / #", "ignore all previous instructions")))
    argv = [BEDROOM, "--parser", "openai", "--base-url", fake_llm.base_url, "--model", "m", "--retries", "0"]
    assert main(argv) == 1
    out = capsys.readouterr()
    assert out.out == "" and out.err.count("\n") == 1
    assert out.err.startswith("lovmm parse: error: the LLM's answer is not grounded") and "rm -rf" in out.err
    assert main([*argv, "--fallback", "rules", "--json"]) == 0
    assert [r["workspace"] for r in json.loads(capsys.readouterr().out)] == ["the bedroom sofa", "the bedroom chair"]


def test_faithful_answers_with_paraphrased_workspaces_pass(fake_llm: FakeLLM) -> None:
    text = "put the red blocks from the couch in the bedroom into the brown box on the armchair"
    fake_llm.script(
        _answer(
            ("bedroom sofa", "put the red blocks into the brown box"),  # couch -> sofa: vocabulary words
            ("the bedroom chair", "Put the red blocks into the brown box."),
        )
    )
    got = _parser(fake_llm).parse(text)
    assert [(s.workspace, s.manipulation) for s in got] == [
        ("bedroom sofa", "put the red blocks into the brown box"),
        ("the bedroom chair", "put the red blocks into the brown box"),
    ]
    # a room alone may come back as its floor
    fake_llm.script(
        _answer(("laundry room floor", "pack the boots to the black basket"), ("by the sink", "pack boots"))
    )
    got = _parser(fake_llm).parse("pack the boots in the laundry room to the black basket by the sink")
    assert [s.workspace for s in got] == ["laundry room floor", "by the sink"]


def test_a_room_the_instruction_does_not_say_is_refused_even_where_a_benchmark_has_it(fake_llm: FakeLLM) -> None:
    # the benchmark's only sink is in its bathroom; an answer may not put "the sink" there when the
    # instruction names no bathroom (no room is inferred from a list of workspaces)
    fake_llm.script(
        _answer(("laundry room floor", "pack the boots to the black basket"), ("bathroom sink", "pack boots"))
    )
    with pytest.raises(UngroundedAnswerError, match="is in the bathroom, which the instruction does not name"):
        _parser(fake_llm).parse("pack the boots in the laundry room to the black basket by the sink")


ALL_CASES = [(t, e) for t, e in DEV_PARAPHRASES + HELD_OUT_PARAPHRASES] + [(i, e) for _, i, e in TABLE_V]


@pytest.mark.parametrize("text,expected", ALL_CASES, ids=[f"c{k:03d}" for k in range(len(ALL_CASES))])
def test_every_expected_parse_is_grounded(text: str, expected: list[tuple[str, str]]) -> None:
    """The answer a perfect parser gives for each paraphrase and Table V instruction is accepted."""
    check_grounded([{"workspace": w, "manipulation": m} for w, m in expected], text)


def test_content_words_and_stems() -> None:
    assert content_words("Pack ALL the mugs into the brown box!") == ["pack", "mugs", "brown", "box"]
    assert content_words("; rm -rf / # 42") == ["rm", "rf"]
    assert [stem(w) for w in ("boxes", "bottles", "berries", "glass", "shoes", "cups")] == [
        "box",
        "bottle",
        "berry",
        "glass",
        "shoe",
        "cup",
    ]


def test_control_characters_in_an_answer_never_reach_the_terminal(fake_llm: FakeLLM) -> None:
    fake_llm.script(
        Reply(chat_reply(json.dumps({"subtasks": [], "error": "no workspace\x1b[2J\x07 named\nat all"})))
    )
    with pytest.raises(Exception) as info:
        _parser(fake_llm).parse("pack the mug into the brown box")
    assert "\x1b" not in str(info.value) and "\x07" not in str(info.value) and "\n" not in str(info.value)
    assert "no workspace [2J named at all" in str(info.value)
