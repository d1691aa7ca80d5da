"""Studies: measurements of one part of the system (localisation, rooms, the oracle, the parser,
the SE(3) heads, the view), each run by ``lovmm experiment configs/experiments/<name>.yaml``
(a config with ``study: <module>`` and the study's ``args``), or as ``python -m
lovmm.eval.studies.<name> [flags]``. Their data (the held-out phrase sets) is in ``data/``."""

from __future__ import annotations

import json
import shlex
from importlib import resources
from typing import Any


def command(study: str, argv: list[str]) -> str:
    """The command line a result records: ``python -m lovmm.eval.studies.<study> <argv>``."""
    return shlex.join(["python", "-m", f"lovmm.eval.studies.{study}", *argv])


def load_data(name: str) -> Any:
    """A JSON file of ``lovmm/eval/studies/data/`` (package data), e.g. ``load_data("paraphrases.json")``."""
    return json.loads(resources.files(__name__).joinpath("data", name).read_text(encoding="utf-8"))
