"""Instruction parsing: a free-form instruction -> ordered (workspace, manipulation) subtasks.

``PARSERS`` (lovmm.registry) holds the parsers: ``rules`` (default, a grammar, no network)
and ``openai`` (any OpenAI-compatible chat-completions endpoint, through the official client:
``pip install lovmm[openai]``). :mod:`.vocabulary` holds the generic room and furniture words
the parsers read (no benchmark workspace: a workspace phrase is the place as the instruction says
it, and the map decides which region it means); :mod:`.grounding` checks that an LLM's answer is
made of the instruction's words; :mod:`.places` says whether a place phrase could name a given
workspace (room and furniture), for callers that match a parse against named workspaces.
"""

from __future__ import annotations

from lovmm.lang import openai_compat, rules  # noqa: F401  (register the parsers)
from lovmm.lang.grounding import UngroundedAnswerError
from lovmm.lang.subtask import (
    InstructionError,
    InstructionParser,
    ParserConfigError,
    ParserError,
    ParserServiceError,
    Subtask,
)

DEFAULT_PARSER = "rules"


def parse_instruction(instruction: str, parser: str | dict = DEFAULT_PARSER) -> list[Subtask]:
    """Parse ``instruction`` with the named (or configured) parser from the PARSERS registry."""
    from lovmm.registry import PARSERS

    return PARSERS.build(parser).parse(instruction)


__all__ = [
    "DEFAULT_PARSER",
    "InstructionError",
    "InstructionParser",
    "ParserConfigError",
    "ParserError",
    "ParserServiceError",
    "Subtask",
    "UngroundedAnswerError",
    "parse_instruction",
]
