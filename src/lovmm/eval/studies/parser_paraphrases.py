"""Exact-parse rate of an instruction parser on the paraphrase sets of ``data/paraphrases.json``.

``dev`` holds the cases the rules grammar was written against; ``held_out`` was written after the
grammar and never used to change it, so only its rate says how the grammar does on new text;
``held_out_22`` holds everyday instructions in homes other than the benchmark's, written before
issue 22's place grammar was run on them. A paraphrase counts when the parser gives exactly the
expected (workspace, manipulation) list; ``manipulation`` counts the cases whose manipulation
phrases alone are exact (one per expected subtask), which does not depend on how workspace
phrases are written (issue 22 changed them from benchmark names, "guest room bed", to the place as
said, "the bed"), so it compares across that change::

    python -m lovmm.eval.studies.parser_paraphrases    # rules, writes benchmarks/results/parser_paraphrases.json
    LOVMM_LLM_BASE_URL=http://localhost:11434/v1 LOVMM_LLM_MODEL=llama3.1:8b \\
        python -m lovmm.eval.studies.parser_paraphrases --parser openai --out /tmp/openai_paraphrases.json
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from lovmm.eval.studies import command, load_data

ROOT = Path(__file__).resolve().parents[4]  # the checkout (an editable install)
PARAPHRASES_FILE = "paraphrases.json"  # in lovmm/eval/studies/data/, read by tests/lang too
DEFAULT_OUT = ROOT / "benchmarks" / "results" / "parser_paraphrases.json"
Cases = list[tuple[str, list[tuple[str, str]]]]
NOTE = (
    "issue 22: workspace phrases are the places as said ('the bed', 'the table in the guest room'), no "
    "benchmark names; the expected workspaces of dev and held_out were rewritten to that rule (manipulations "
    "unchanged). Before (benchmark names, a09231c): dev 99/100, held_out 34/40 exact, the same counts for "
    "manipulation. The place grammar was rewritten with held_out's earlier misses known (they were listed in "
    "this file), so held_out is not strictly held out for it; held_out_22 was written before the new grammar "
    "was run on it and was not used to change it."
)


def load_paraphrases() -> dict[str, Any]:
    """The paraphrase sets by name (``dev``, ``held_out``, ``held_out_22``): (text, [(workspace,
    manipulation), ...]) each; ``unsupported`` lists the dev texts the rules grammar does not read yet."""
    doc = load_data(PARAPHRASES_FILE)
    sets: dict[str, Any] = {name: [(c["text"], [tuple(p) for p in c["expected"]]) for c in s["cases"]]
                            for name, s in doc["sets"].items()}
    sets["unsupported"] = list(doc["unsupported"]["texts"])
    return sets


def score(parser: Any, cases: Cases) -> dict[str, Any]:
    """Exact parses of ``cases``: count, rate and every miss with what the parser gave."""
    from lovmm.lang import ParserError

    misses = []
    manipulation = 0
    for text, expected in cases:
        try:
            got: Any = [[s.workspace, s.manipulation] for s in parser.parse(text)]
        except ParserError as exc:
            got = f"error: {exc}"
        if isinstance(got, list) and [m for _, m in got] == [m for _, m in expected]:
            manipulation += 1
        if got != [list(pair) for pair in expected]:
            misses.append({"text": text, "expected": [list(p) for p in expected], "got": got})
    n = len(cases)
    exact = n - len(misses)
    return {"n": n, "exact": exact, "rate": round(exact / n, 4) if n else 0.0, "manipulation": manipulation,
            "manipulation_rate": round(manipulation / n, 4) if n else 0.0, "misses": misses}


def measure(parser_name: str = "rules") -> dict[str, Any]:
    """Both sets' scores for the named parser (from the PARSERS registry)."""
    from lovmm.registry import PARSERS

    sets = load_paraphrases()
    parser = PARSERS.build(parser_name)
    return {
        "parser": parser_name,
        "command": command("parser_paraphrases", ["--parser", parser_name]),
        "sets": {name: score(parser, sets[name]) for name in ("dev", "held_out", "held_out_22")},
        "note": NOTE,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--parser", default="rules", help="a parser of the PARSERS registry (default rules)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"JSON to write (default {DEFAULT_OUT})")
    args = ap.parse_args(argv)
    from lovmm.core.atomic import atomic_write_json

    result = measure(args.parser)
    for name, row in result["sets"].items():
        print(f"{args.parser} {name}: {row['exact']}/{row['n']} exact ({100 * row['rate']:.1f} %), "
              f"manipulation {row['manipulation']}/{row['n']}")
    atomic_write_json(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
