"""``lovmm parse "INSTRUCTION"``: print the ordered subtasks an instruction asks for.

Examples::

    lovmm parse "pack the mug on the bedroom sofa into the brown box on the bedroom chair" --json
    LOVMM_LLM_BASE_URL=http://localhost:11434/v1 LOVMM_LLM_MODEL=llama3.1:8b \\
        lovmm parse "toss the food boxes on the office desk into the bin in the corner" --parser openai --fallback rules

Input that cannot be parsed, a failing endpoint and an LLM answer that is not grounded in the
instruction exit with status 1 and one line on stderr saying why; a bad option (or the openai
parser without the ``openai`` package) exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any, NoReturn

from lovmm.errors import LovmmError

PROG = "lovmm parse"
_EXAMPLES = """examples:
  lovmm parse "pack the mug on the bedroom sofa into the brown box on the bedroom chair" --json
  echo "toss the food boxes on the office room desk to the grey trash bin in the corner" | lovmm parse -
  LOVMM_LLM_BASE_URL=http://localhost:11434/v1 LOVMM_LLM_MODEL=llama3.1:8b \\
      lovmm parse "take the red towel from the pantry basket ..." --parser openai --fallback rules

exit status: 0 parsed, 1 the instruction cannot be parsed (one line on stderr says why), 2 bad options"""


class _UsageError(LovmmError):
    """A bad command line (argparse would otherwise print usage and exit)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def build_argparser() -> argparse.ArgumentParser:
    """The argument parser of ``lovmm parse``."""
    ap = _Parser(
        prog=PROG,
        description="Parse an instruction into ordered (workspace, manipulation) subtasks.",
        epilog=_EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "instruction", nargs="+", help="the instruction (quoted, or as several words); '-' reads stdin"
    )
    ap.add_argument(
        "--parser", default="rules", help="a parser from the PARSERS registry: rules (default), openai"
    )
    ap.add_argument("--json", action="store_true", help="print a JSON list of {workspace, manipulation}")
    ap.add_argument(
        "--details", action="store_true", help="with --json, also print role, verb, objects, target"
    )
    llm = ap.add_argument_group(
        "openai parser (pip install lovmm[openai]; the API key comes only from LOVMM_LLM_API_KEY / OPENAI_API_KEY)"
    )
    llm.add_argument("--base-url", help="chat-completions base URL (default: $LOVMM_LLM_BASE_URL)")
    llm.add_argument("--model", help="model name (default: $LOVMM_LLM_MODEL)")
    llm.add_argument("--timeout", type=float, help="seconds per request (default 30)")
    llm.add_argument("--retries", type=int, help="retries after a failed request (default 2)")
    llm.add_argument(
        "--fallback", help="parser to use when the endpoint fails or its answer is not grounded, e.g. rules"
    )
    return ap


def _parser_options(args: argparse.Namespace) -> dict[str, Any]:
    given = {
        "base_url": args.base_url,
        "model": args.model,
        "timeout": args.timeout,
        "max_retries": args.retries,
        "fallback": args.fallback,
    }
    opts = {k: v for k, v in given.items() if v is not None}
    if opts and args.parser not in ("openai", "llm"):
        flags = ", ".join("--" + k.replace("max_retries", "retries").replace("_", "-") for k in opts)
        raise _UsageError(f"{flags} only apply to --parser openai")
    return opts


def _build_parser(name: str, options: dict[str, Any]) -> Any:
    """The named parser; the core ones are built without loading third-party plugins (timm, torch)."""
    from lovmm.lang.openai_compat import OpenAIParser
    from lovmm.lang.rules import RulesParser
    from lovmm.registry import PARSERS, check_arguments

    core = {"rules": RulesParser, "openai": OpenAIParser, "llm": OpenAIParser}
    if name in core:
        check_arguments(core[name], options, f"parser '{name}'")
        return core[name](**options)
    return PARSERS.build(name, **options)


def main(argv: list[str] | None = None) -> int:
    """Run ``lovmm parse``; returns 0 on success, 1 for unparsable input, 2 for a bad command line."""
    from lovmm.errors import exit_on_user_error, one_line
    from lovmm.lang.subtask import ParserConfigError, ParserError

    def run(argv: list[str]) -> int:
        args = build_argparser().parse_args(argv)
        instruction = sys.stdin.read() if args.instruction == ["-"] else " ".join(args.instruction)
        try:
            parser = _build_parser(args.parser, _parser_options(args))
            subtasks = parser.parse(instruction)
        except ParserError as exc:
            if isinstance(exc, ParserConfigError):
                raise  # a bad parser setting is a bad command line: the handler's exit 2
            print(f"{PROG}: error: {one_line(exc)}", file=sys.stderr)  # an instruction it cannot read: exit 1
            return 1
        if args.json:
            print(json.dumps([s.to_dict(details=args.details) for s in subtasks], indent=2))
            return 0
        for k, s in enumerate(subtasks, 1):
            print(f"{k}. [{s.role}] {s.workspace}: {s.manipulation}")
        return 0

    # a usage error, an unknown parser (RegistryError) or a bad parser setting: one line, exit 2
    return exit_on_user_error(run, sys.argv[1:] if argv is None else argv, PROG)


if __name__ == "__main__":
    sys.exit(main())
