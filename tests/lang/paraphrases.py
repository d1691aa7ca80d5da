"""The parser's paraphrase sets, read from the package's data file
``lovmm/eval/studies/data/paraphrases.json`` (the one ``lovmm.eval.studies.parser_paraphrases``
measures; each set's provenance is in the file's ``about`` fields):

- :data:`DEV_PARAPHRASES`: the cases the rules grammar was written and debugged against (its pass
  rate says little about new text); :data:`UNSUPPORTED`: those it does not read yet.
- :data:`HELD_OUT_PARAPHRASES`: written after the grammar and never used to change it; its rate is
  measured (``lovmm experiment configs/experiments/parser_paraphrases.yaml``), not tuned.
- :data:`HELD_OUT_22`: everyday instructions in homes other than the benchmark's (issue 22).

Each case is (text, [(workspace, manipulation), ...]), the expected parse.
"""

from __future__ import annotations

from lovmm.eval.studies.parser_paraphrases import load_paraphrases

_SETS = load_paraphrases()
DEV_PARAPHRASES: list[tuple[str, list[tuple[str, str]]]] = _SETS["dev"]
UNSUPPORTED: frozenset[str] = frozenset(_SETS["unsupported"])
HELD_OUT_PARAPHRASES: list[tuple[str, list[tuple[str, str]]]] = _SETS["held_out"]
HELD_OUT_22: list[tuple[str, list[tuple[str, str]]]] = _SETS["held_out_22"]
