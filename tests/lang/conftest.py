"""Fixtures of the lang tests: a fake OpenAI-compatible endpoint on 127.0.0.1."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from lang_fake_llm import FakeLLM, serve_fake_llm


@pytest.fixture
def fake_llm() -> Iterator[FakeLLM]:
    """A running fake chat-completions server; script its replies with ``fake_llm.script``."""
    with serve_fake_llm() as state:
        yield state
