"""The ``lovmm`` command.

``fit | validate | test | predict`` go to LightningCLI (``lovmm.models.cli``); the tool verbs
each live beside the code they drive and are imported only when used, so ``lovmm parse`` does
not pay for importing torch.
"""

from __future__ import annotations

import importlib
import sys

# verb -> (module, function, one-line help)
VERBS: dict[str, tuple[str, str, str]] = {
    "fit": ("lovmm.models.cli", "main", "train a model (LightningCLI; --config FILE ...)"),
    "validate": ("lovmm.models.cli", "main", "validate a checkpoint (LightningCLI)"),
    "test": ("lovmm.models.cli", "main", "test a checkpoint (LightningCLI)"),
    "predict": ("lovmm.models.cli", "main", "predict with a checkpoint (LightningCLI)"),
    "plugins": ("lovmm.plugins_cli", "main", "list every plugin kind and its registered names"),
    "demos": ("lovmm.demos.make", "main", "generate oracle demonstrations for a task"),
    "map": ("lovmm.map_cli", "main", "build or show a vision-language map of a scene"),
    "parse": ("lovmm.lang.cli", "main", "parse an instruction into subtasks"),
    "run": ("lovmm.run", "main", "run one instruction end to end in a household scene"),
    "eval": ("lovmm.eval.cli", "main", "evaluate a checkpoint on tasks, write TSR tables"),
    "checkpoints": ("lovmm.models.checkpoint_cli", "main", "slim older checkpoints (leave out the installed frozen text encoder)"),
    "experiment": ("lovmm.eval.experiment.cli", "main", "run one of the paper's experiments from its config (configs/experiments/)"),
    "quickstart": ("lovmm.quickstart", "main", "the README's main job: demos, train, eval, OVMM run, report"),
}


def usage() -> str:
    width = max(map(len, VERBS))
    lines = ["usage: lovmm VERB [ARGS]", "", "verbs:"]
    lines += [f"  {v.ljust(width)}  {h}" for v, (_, _, h) in VERBS.items()]
    lines += ["", "`lovmm VERB --help` describes each verb."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0
    if argv[0] in ("-V", "--version"):
        from lovmm import __version__

        print(__version__)
        return 0
    verb = argv[0]
    if verb not in VERBS:
        print(f"lovmm: unknown verb '{verb}'; known verbs: {', '.join(VERBS)}", file=sys.stderr)
        return 2
    module, func, _ = VERBS[verb]
    from lovmm import allocator

    try:
        allocator.tune()  # big tensors reuse freed heap memory instead of page-faulting (see lovmm.allocator)
    except ValueError as exc:
        print(f"lovmm {verb}: error: {exc}", file=sys.stderr)
        return 2
    from lovmm.errors import exit_on_user_error

    def run_verb(argv: list[str]) -> int | None:
        entry = getattr(importlib.import_module(module), func)
        # LightningCLI verbs keep the verb in argv; tool verbs get only their own arguments.
        return entry(argv) if module == "lovmm.models.cli" else entry(argv[1:])

    try:
        # user errors the verb did not handle itself: one line, no traceback (LOVMM_DEBUG=1 shows it)
        return exit_on_user_error(run_verb, argv, f"lovmm {verb}", also=(FileNotFoundError,))
    except KeyboardInterrupt:
        print(f"lovmm {verb}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
