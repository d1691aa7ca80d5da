"""``lovmm eval``: run episodes of a checkpoint, select the best checkpoint, assemble the paper's tables.

Examples::

    lovmm eval --checkpoint runs/lovmm/best.ckpt --tasks seen --episodes 100 --out results/lovmm
    lovmm eval --checkpoint runs/cliport/best.ckpt --tasks unseen --nav fnr --episodes 100 --out results/fnr-cliport
    lovmm eval --checkpoint oracle --tasks tabletop-seen --episodes 5 --out results/oracle
    lovmm eval --checkpoint untrained:configs/tiny.yaml --tasks sofa-pack-boxes --episodes 20 --out results/untrained
    lovmm eval --select runs/lovmm/ --tasks seen --split val --episodes 10 --out results/select
    lovmm eval --tables results/lovmm results/fnr-cliport results/oracle --out results/tables
    lovmm eval --review results/lovmm --strips 2 --out results/lovmm-review   # why episodes failed, with strips

Spread over a cluster (a SLURM job array, or any scheduler): shard K of N runs every N-th
episode into its own folder, and ``--tables`` assembles the shards into the tables of one run::

    lovmm eval --checkpoint best.ckpt --tasks seen --shard ${SLURM_ARRAY_TASK_ID}/8 --out results/lovmm/shard-${SLURM_ARRAY_TASK_ID}
    lovmm eval --tables results/lovmm/shard-* --out results/lovmm/tables

A fault in the policy or model stops the run with one line naming the episode (``LOVMM_DEBUG=1``
shows the traceback); a seed whose layout cannot be built is listed in run.json's
``unbuildable_seeds`` and left out of the means and tables.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path
from typing import Any

from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
from lovmm.errors import exit_on_user_error
from lovmm.eval.episodes import EvalError, is_unbuildable
from lovmm.eval.labels import add_protocol_arguments
from lovmm.eval.runner import evaluate, mean_tsr, parse_shard
from lovmm.eval.tables import collect_all, write_tables
from lovmm.eval.tasks import TASK_SETS, resolve_tasks
from lovmm.protocol import EVAL_NAV_MODES, SPLITS


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lovmm eval``."""
    p = argparse.ArgumentParser(
        prog="lovmm eval",
        description="Evaluate a checkpoint on tasks (one JSON per episode, resumable) and write the paper's TSR tables.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="task sets: " + "; ".join(f"{k} = {v}" for k, v in TASK_SETS.items()) + "\n\n"
        "on a cluster (e.g. a SLURM job array): job K of N runs --shard K/N --out DIR/shard-K;\n"
        "then `lovmm eval --tables DIR/shard-* --out DIR/tables` gives the tables of one run",
    )
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--checkpoint", help="a .ckpt file, 'oracle', or 'untrained:CONFIG[+CONFIG2]'")
    what.add_argument("--select", metavar="CKPT_DIR", help="evaluate every checkpoint under a run folder; link the best")
    what.add_argument("--tables", nargs="+", metavar="RESULT_DIR", help="only assemble tables from result folders")
    what.add_argument("--review", nargs="+", metavar="RESULT_DIR",
                      help="why episodes failed: each failed episode's class per method and task, and --strips of them")
    p.add_argument("--tasks", default=None,
                   help="seen | unseen | tabletop | tabletop-seen | NAME,... | letters A-P (default seen; with --review: all)")
    p.add_argument("--episodes", type=int, default=100, help="episodes per task (default 100, as the paper)")
    p.add_argument("--split", default="test", choices=SPLITS, help="seeds of this split (val for selection)")
    p.add_argument("--nav", default="map", choices=EVAL_NAV_MODES, help="OVMM navigation: the map, or fixed routes (FNR)")
    add_protocol_arguments(p)
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1: in this process)")
    p.add_argument("--device", default="auto", help="auto | cpu | cuda[:i]")
    p.add_argument("--method", default=None, help="method name in the tables (default: from the run's metadata)")
    p.add_argument("--n", type=int, default=None, help="demonstrations per task the model was trained on")
    p.add_argument("--max-steps", type=int, default=None, help="cap the step budget of each episode")
    p.add_argument("--shard", default=None, metavar="K/N",
                   help="run only shard K of N: the episodes i (over tasks, then seeds) with i %% N == K-1; "
                        "one --out folder per shard, assembled with --tables")
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: auto, one per core nothing else is running on)")
    p.add_argument("--out", required=True, help="result folder (episodes/, run.json, tables/)")
    p.add_argument("--strips", type=int, default=2,
                   help="with --review: failed episodes per method and task to run again and draw (default 2; 0: none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def write_tables_and_chart(folders: list[Path], out: Path) -> list[Path]:
    """``tables.write_tables`` and the bar chart of its phase breakdown (``phases.png``): what
    ``lovmm eval`` writes into a tables folder."""
    import json

    from lovmm.eval.plots import plot_phases

    written = write_tables(folders, out)
    written.append(plot_phases(json.loads((out / "phases.json").read_text()), out / "phases.png"))
    return written


def unbuildable_line(records: list[dict[str, Any]]) -> str | None:
    """``N unbuildable seeds left out: task seed, ...`` (None when there are none)."""
    bad = sorted((str(r["task"]), int(r["seed"])) for r in records if is_unbuildable(r))
    if not bad:
        return None
    shown = ", ".join(f"{t} seed {s}" for t, s in bad[:8]) + (", ..." if len(bad) > 8 else "")
    return f"{len(bad)} unbuildable seed(s) left out of the means and tables (layout cannot be built): {shown}"


def checkpoints_to_select(ckpt_dir: Path) -> list[Path]:
    """The checkpoints ``--select`` scores under a run folder: every ``.ckpt`` but links and best.ckpt."""
    return sorted(p for p in Path(ckpt_dir).rglob("*.ckpt") if not p.is_symlink() and p.name != "best.ckpt")


def select_checkpoint(
    ckpt_dir: str | Path, tasks: list[str], episodes: int, out: str | Path, split: str = "val",
    workers: int = 1, device: str = "auto", progress: bool = True, method: str | None = None,
    n: int | None = None, nav: str = "map", embedder: str | None = None, extra_step: bool = True,
    view: str | None = None, max_steps: int | None = None,
) -> dict[str, Any]:
    """Evaluate every ``*.ckpt`` under ``ckpt_dir``; write selection.json/.md and link ``out/best.ckpt``.

    OVMM episodes run with ``nav``, ``embedder``, ``extra_step`` and ``view`` as in ``evaluate``.
    """
    ckpt_dir, out = Path(ckpt_dir), Path(out)
    if not ckpt_dir.is_dir():
        raise EvalError(f"--select {ckpt_dir} is not a folder; give the run folder that holds the .ckpt files")
    ckpts = checkpoints_to_select(ckpt_dir)
    if not ckpts:
        raise EvalError(f"no .ckpt files under {ckpt_dir}; train with `lovmm fit` first")
    scores = []
    for ckpt in ckpts:
        rel = ckpt.relative_to(ckpt_dir).with_suffix("")
        sub = out / "select" / "__".join(rel.parts)
        records = evaluate(str(ckpt), tasks, episodes, sub, split=split, workers=workers, device=device,
                           progress=progress, method=method, n=n, nav=nav, embedder=embedder,
                           extra_step=extra_step, view=view, max_steps=max_steps)
        scores.append({"checkpoint": str(ckpt.resolve()), "mean_tsr": mean_tsr(records), "results": str(sub)})
        print(f"lovmm eval: {ckpt}: mean TSR {scores[-1]['mean_tsr']:.3f} on {split}", file=sys.stderr)
    # ties go to the later checkpoint (more training at the same validation score)
    best = max(reversed(scores), key=lambda s: s["mean_tsr"])
    link = out / "best.ckpt"
    out.mkdir(parents=True, exist_ok=True)
    if link.is_symlink() or link.exists():
        link.unlink()
    try:
        os.symlink(best["checkpoint"], link)
    except OSError:  # filesystems without symlinks get a copy
        import shutil

        shutil.copyfile(best["checkpoint"], link)
    summary = {"best": best, "scores": scores, "split": split, "tasks": tasks, "episodes": episodes,
               "nav": nav, "embedder": embedder, "extra_step": bool(extra_step), "view": view}
    atomic_write_json(out / "selection.json", summary)
    lines = [f"### Checkpoint selection on {split} ({episodes} episodes per task)", "", "| checkpoint | mean TSR % |", "|:---|:---:|"]
    for s in scores:
        mark = " **(best)**" if s is best else ""
        lines.append(f"| {s['checkpoint']}{mark} | {100 * s['mean_tsr']:.1f} |")
    atomic_write_bytes(out / "selection.md", ("\n".join(lines) + "\n").encode())
    return summary


def run(args: argparse.Namespace) -> int:
    """Carry out a parsed ``lovmm eval`` command."""
    out = Path(args.out)
    if args.tables:
        if args.shard is not None:
            raise EvalError("--tables assembles the shard folders as they are; --shard belongs to the runs that "
                            "write them (lovmm eval --checkpoint ... --shard K/N)")
        folders = [Path(f) for f in args.tables]
        written = write_tables_and_chart(folders, out)
        print(f"lovmm eval: wrote {len(written)} table files to {out}")
        print(next(p for p in written if p.name == "tables.md").read_text())
        line = unbuildable_line(collect_all(folders))
        if line:
            print(f"lovmm eval: {line}")
        return 0
    import torch

    from lovmm.threads import auto_threads

    torch.set_num_threads(args.threads or auto_threads())
    if args.review:
        from lovmm.eval.review import review

        tasks = None if args.tasks is None else resolve_tasks(args.tasks)
        result = review(args.review, out, strips=args.strips, tasks=tasks, device=args.device,
                        progress=not args.no_progress, command=args.command_line)
        print((out / "review.md").read_text())
        print(f"lovmm eval: reviewed {result['episodes']} episodes, drew {len(result['strips'])} strips; in {out}")
        return 0
    if args.shard is not None and args.select:
        raise EvalError("--shard splits the episodes of one --checkpoint; --select evaluates every checkpoint "
                        "of a run, so give one of the two")
    shard = parse_shard(args.shard)
    tasks = resolve_tasks(args.tasks or "seen")
    if args.select:
        summary = select_checkpoint(
            args.select, tasks, args.episodes, out, split=args.split, workers=args.workers, device=args.device,
            progress=not args.no_progress, method=args.method, n=args.n, nav=args.nav, embedder=args.embedder,
            extra_step=args.extra_step, view=args.view, max_steps=args.max_steps,
        )
        print((out / "selection.md").read_text())
        print(f"lovmm eval: best checkpoint {summary['best']['checkpoint']} -> {out / 'best.ckpt'}")
        return 0
    records = evaluate(
        args.checkpoint, tasks, args.episodes, out, split=args.split, nav=args.nav, workers=args.workers,
        device=args.device, method=args.method, n=args.n, max_steps=args.max_steps, progress=not args.no_progress,
        shard=shard, embedder=args.embedder, extra_step=args.extra_step, view=args.view,
    )
    line = unbuildable_line(records)
    if len(records) > sum(map(is_unbuildable, records)):
        written = write_tables_and_chart([out], out / "tables")
        print(next(p for p in written if p.name == "tables.md").read_text())
    part = f" (shard {shard[0]}/{shard[1]})" if shard else ""
    print(f"lovmm eval: {len(records)} episodes{part}, mean TSR {mean_tsr(records):.3f}; results in {out}")
    if line:
        print(f"lovmm eval: {line}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm eval`` (argv without the verb)."""
    args = build_parser().parse_args(argv)
    args.command_line = "lovmm eval " + shlex.join(sys.argv[1:] if argv is None else argv)
    return exit_on_user_error(run, args, "lovmm eval")


if __name__ == "__main__":
    sys.exit(main())
